#include "phongfit/fit/fit_data.h"

#include <algorithm>
#include <atomic>
#include <cassert>
#include <cmath>
#include <type_traits>
#include <utility>

#include "phongfit/core/shading.h"
#include "util/huge_pages.h"
#include "util/parallel.h"

namespace phongfit {

void FitData::Add(const SampleGeometry& g, int32_t light_index, const Rgb& value, double w) {
  n_dot_l.emplace_back();
  spec_base.emplace_back();
  log_spec.emplace_back();
  distance.emplace_back();
  light.emplace_back();
  observed.emplace_back();
  Set(size() - 1, g, light_index, value);
  if (!weight.empty() || w != 1.0) {
    if (weight.empty()) weight.assign(light.size() - 1, 1.0);
    weight.push_back(w);
  }
}

void FitData::Set(size_t i, const SampleGeometry& g, int32_t light_index, const Rgb& value) {
  n_dot_l[i] = g.n_dot_l;
  spec_base[i] = g.spec_base;
  log_spec[i] = g.spec_base > 0.0 ? std::log(g.spec_base) : 0.0;
  distance[i] = g.directional ? 0.0 : g.distance;
  light[i] = light_index;
  observed[i] = value;
}

void FitData::Reserve(size_t n) {
  n_dot_l.reserve(n);
  spec_base.reserve(n);
  log_spec.reserve(n);
  distance.reserve(n);
  light.reserve(n);
  observed.reserve(n);
}

void FitData::Resize(size_t rows, bool with_weight) {
  n_dot_l.resize(rows);
  spec_base.resize(rows);
  log_spec.resize(rows);
  distance.resize(rows);
  light.resize(rows);
  observed.resize(rows);
  if (with_weight) weight.resize(rows);
}

void FitData::AppendUnsorted(const FitData& other) {
  assert(other.model == model && other.lighting.size() == lighting.size());
  auto append = [](auto& to, const auto& from) { to.insert(to.end(), from.begin(), from.end()); };
  if (!weight.empty() || !other.weight.empty()) {
    if (weight.empty()) weight.assign(size(), 1.0);
    if (other.weight.empty()) {
      weight.insert(weight.end(), other.size(), 1.0);
    } else {
      append(weight, other.weight);
    }
  }
  append(n_dot_l, other.n_dot_l);
  append(spec_base, other.spec_base);
  append(log_spec, other.log_spec);
  append(distance, other.distance);
  append(light, other.light);
  append(observed, other.observed);
  dropped += other.dropped;
}

void FitData::Append(const FitData& other) {
  AppendUnsorted(other);
  SortByLight();
}

void FitData::SortByLight() {
  if (std::is_sorted(light.begin(), light.end())) return;
  // A stable counting sort: the order within a light is kept. start[l] is where light l's samples
  // begin in the sorted order.
  std::vector<size_t> start(lighting.size() + 1, 0);
  for (int32_t l : light) ++start[l + 1];
  for (size_t l = 0; l < lighting.size(); ++l) start[l + 1] += start[l];
  // The 8-byte arrays by scattering each into a spare one through one write cursor a light (the
  // writes are a few sequential streams, not random); the one spare array is reused, so its pages
  // are faulted in once.
  SampleArray<double> spare;
  auto scatter = [&](auto& v, auto& buffer) {
    if (v.empty()) return;
    std::vector<size_t> cursor(start.begin(), start.end() - 1);
    if (buffer.capacity() < v.size()) {
      buffer.reserve(v.size());
      AdviseHugePages(buffer);
    }
    buffer.resize(v.size());
    for (size_t i = 0; i < v.size(); ++i) buffer[cursor[light[i]]++] = v[i];
    v.swap(buffer);
  };
  scatter(n_dot_l, spare);
  scatter(spec_base, spare);
  scatter(log_spec, spare);
  scatter(distance, spare);
  scatter(weight, spare);
  // The values channel by channel the same way (each channel's permutation is the samples'), the
  // spare copied back into the channel: a spare copy of the 24-byte values would take the peak
  // beyond the data plus one 8-byte array, and swapping them along the permutation's cycles
  // (random access) took 5x as long.
  for (int c = 0; c < 3; ++c) {
    std::vector<size_t> cursor(start.begin(), start.end() - 1);
    for (size_t i = 0; i < size(); ++i) spare[cursor[light[i]]++] = observed[i][c];
    for (size_t k = 0; k < size(); ++k) observed[k][c] = spare[k];
  }
  spare = SampleArray<double>();
  SampleArray<int32_t> sorted_light;
  scatter(light, sorted_light);  // last: the others' places come from it
}

FitData EmptyFitData(const Scene& scene, ShadingModel model) {
  FitData data;
  data.model = model;
  for (size_t l = 0; l < scene.lights.size(); ++l) {
    data.lighting.push_back(LightingOf(scene, l));
    data.light_directional.push_back(scene.lights[l].IsDirectional() ? 1 : 0);
  }
  return data;
}

void FitData::PrefaultForWriting(int num_threads) const {
  phongfit::PrefaultForWriting(
      {PagesOf(n_dot_l), PagesOf(spec_base), PagesOf(log_spec), PagesOf(distance), PagesOf(light),
       PagesOf(observed), PagesOf(weight)},
      num_threads);
}

void FitData::ReserveAdvised(size_t n, bool with_weight) {
  Reserve(n);
  if (with_weight) weight.reserve(n);
  AdviseHugePages(n_dot_l);
  AdviseHugePages(spec_base);
  AdviseHugePages(log_spec);
  AdviseHugePages(distance);
  AdviseHugePages(light);
  AdviseHugePages(observed);
  AdviseHugePages(weight);
}

namespace {

// Row `row`'s terms written to row `at` of `data`, which exists (its weight too, `with_weight`);
// or, where it tells the fit nothing (a zero weight, or a point at its light or the viewer, as
// FitDataBuilder::Add drops it), kUnusableRow in its light and false. For the builds that write
// every row to its own place, in parallel, and squeeze the unusable ones out afterwards.
bool PlaceRow(const Scene& scene, const SampleRow& row, size_t at, bool with_weight,
              FitData* data) {
  SampleGeometry g;
  if (row.weight == 0.0 || !ComputeSampleGeometry(scene, row, data->model, &g)) {
    data->light[at] = FitData::kUnusableRow;
    return false;
  }
  data->Set(at, g, row.light, row.value);
  if (with_weight) data->weight[at] = row.weight;
  return true;
}

}  // namespace

FitDataBuilder::FitDataBuilder(const Scene& scene, ShadingModel model)
    : scene_(scene), data_(EmptyFitData(scene, model)) {}

void FitDataBuilder::Begin(size_t expected_rows, bool /*has_viewer*/, bool has_weight) {
  data_.ReserveAdvised(expected_rows, has_weight);
  expected_rows_ = expected_rows;
  has_weight_ = has_weight;
}

template <typename Place>
std::vector<Place> PlacesInLightOrder(const std::vector<int32_t>& light, size_t num_lights,
                                      int num_threads) {
  const size_t n = light.size();
  const int threads = ResolveThreadCount(num_threads);
  // The rows in chunks, each counted, then placed, by one thread: chunk k's rows of light l go
  // after every row of a lower light and after the rows of light l in chunks 0 … k−1, which is
  // the stable order whatever the chunks. A few chunks a thread, of at least 65536 rows and of
  // no fewer rows than there are lights (each chunk has a count per light: no more counts than
  // rows).
  const size_t min_chunk = std::max<size_t>(65536, num_lights);
  const size_t num_chunks =
      std::max<size_t>(1, std::min<size_t>(4 * static_cast<size_t>(threads), n / min_chunk));
  const size_t chunk = std::max<size_t>(1, (n + num_chunks - 1) / num_chunks);  // 1: no rows
  std::vector<Place> start(num_chunks * num_lights, 0);  // chunk k's rows of light l: k·L + l
  // Each chunk counts and places with counts of its own (copied in and out): the chunks' rows of
  // `start` share cache lines, which two threads writing them at once would pass back and forth
  // (measured: 3.5x the serial count's CPU time).
  const int32_t* row_light = light.data();
  ForEachChunk(n, chunk, threads, [&](size_t k, size_t begin, size_t end) {
    std::vector<Place> count(num_lights, 0);
    for (size_t i = begin; i < end; ++i) ++count[row_light[i]];
    std::copy(count.begin(), count.end(), start.begin() + k * num_lights);
  });
  Place first = 0;
  for (size_t l = 0; l < num_lights; ++l) {
    for (size_t k = 0; k < num_chunks; ++k) {
      const Place count = start[k * num_lights + l];
      start[k * num_lights + l] = first;
      first += count;
    }
  }
  std::vector<Place> place;
  place.reserve(n);
  AdviseHugePages(place);
  PrefaultForWriting(place, threads);
  place.resize(n);
  ForEachChunk(n, chunk, threads, [&](size_t k, size_t begin, size_t end) {
    std::vector<Place> cursor(start.begin() + k * num_lights, start.begin() + (k + 1) * num_lights);
    Place* out = place.data();
    for (size_t i = begin; i < end; ++i) out[i] = cursor[row_light[i]]++;
  });
  return place;
}
template std::vector<uint32_t> PlacesInLightOrder(const std::vector<int32_t>&, size_t, int);
template std::vector<size_t> PlacesInLightOrder(const std::vector<int32_t>&, size_t, int);

void FitDataBuilder::BeginBlocks(const std::vector<int32_t>* lights_ahead, int num_threads) {
  assert(data_.size() == 0);
  blocks_ = true;
  if (lights_ahead == nullptr) return;
  // The rows are known: sized once (not zeroed, SampleArray: every row is written by AddBlock),
  // the pages faulted in at once where the capacity Begin reserved is what they need.
  const size_t rows = lights_ahead->size();
  if (rows == expected_rows_) data_.PrefaultForWriting(num_threads);
  data_.Resize(rows, has_weight_);
  // Slots are 4 bytes a row; beyond 2^32 rows (240 GB of fit data) the rows are sorted instead.
  if (rows <= UINT32_MAX)
    slot_ = PlacesInLightOrder<uint32_t>(*lights_ahead, data_.lighting.size(), num_threads);
}

void FitDataBuilder::SizeBlocks(size_t rows) {
  assert(blocks_);
  if (rows > data_.size()) data_.Resize(rows, has_weight_);
}

void FitDataBuilder::AddBlock(size_t first, const SampleRow* rows, size_t n) {
  assert(blocks_ && first + n <= data_.size());
  size_t dropped = 0;
  for (size_t k = 0; k < n; ++k) {
    const size_t at = slot_.empty() ? first + k : slot_[first + k];
    if (!PlaceRow(scene_, rows[k], at, has_weight_, &data_)) ++dropped;
  }
  block_dropped_ += dropped;
}

void FitDataBuilder::Add(const SampleRow& row) {
  SampleGeometry g;
  // A zero weight, or a point at its light or the viewer, contributes nothing to the fit.
  if (row.weight == 0.0 || !ComputeSampleGeometry(scene_, row, data_.model, &g)) {
    ++data_.dropped;
    return;
  }
  data_.Add(g, row.light, row.value, row.weight);
}

FitData FitDataBuilder::Finish() {
  if (blocks_) {
    // The unusable rows out, in order (a sorted order stays sorted), and, as Add keeps them, no
    // weights where every kept row's is 1.
    data_.dropped += block_dropped_.exchange(0);
    if (data_.dropped > 0) {
      data_.Resize(data_.RemoveUnusableRows([](size_t, size_t) {}), has_weight_);
    }
    if (std::all_of(data_.weight.begin(), data_.weight.end(), [](double w) { return w == 1.0; })) {
      data_.weight = SampleArray<double>();
    }
    slot_ = std::vector<uint32_t>();
    blocks_ = false;
  }
  data_.SortByLight();  // nothing to do where the rows came in their places
  return std::move(data_);
}

namespace {

// Rows 0 … n−1 appended to `data`, as a FitDataBuilder handed them one by one would add them (the
// same bits), on `num_threads` threads: fill_row(i, &row, &viewer) fills row i (its viewer, if
// any, in `viewer`). Every row's terms go to its own slot; the rows that cannot be used are then
// squeezed out in order, so the rows keep the order a builder would give them. Not sorted.
template <typename FillRow>
void AppendRowsFrom(const Scene& scene, size_t n, bool has_weight, int num_threads,
                    const FillRow& fill_row, FitData* data) {
  const size_t base = data->size();
  const bool with_weight = has_weight || !data->weight.empty();
  if (with_weight && data->weight.empty()) data->weight.assign(base, 1.0);
  // Sized, not zeroed (SampleArray): every row is written below (PlaceRow).
  data->Resize(base + n, with_weight);
  std::atomic<size_t> dropped{0};
  ForEachChunk(n, kSampleChunkSize, ResolveThreadCount(num_threads),
               [&](size_t, size_t begin, size_t end) {
                 SampleRow row;
                 glm::dvec3 viewer;
                 size_t chunk_dropped = 0;
                 for (size_t i = begin; i < end; ++i) {
                   row.row = i;
                   fill_row(i, &row, &viewer);
                   if (!PlaceRow(scene, row, base + i, with_weight, data)) ++chunk_dropped;
                 }
                 dropped += chunk_dropped;
               });
  data->dropped += dropped;
  if (dropped > 0) {
    data->Resize(data->RemoveUnusableRows(base, [](size_t, size_t) {}), with_weight);
  }
}

// The fit data of rows 0 … n−1 (AppendRowsFrom), sorted by light.
template <typename FillRow>
FitData BuildFitDataFrom(const Scene& scene, size_t n, bool has_weight, ShadingModel model,
                         int num_threads, const FillRow& fill_row) {
  FitData data = EmptyFitData(scene, model);
  data.ReserveAdvised(n, has_weight);
  AppendRowsFrom(scene, n, has_weight, num_threads, fill_row, &data);
  // As Add keeps them: no weights where every kept row's is 1.
  if (std::all_of(data.weight.begin(), data.weight.end(), [](double w) { return w == 1.0; })) {
    data.weight = SampleArray<double>();
  }
  data.SortByLight();
  return data;
}

// Row i of a SampleSet, for AppendRowsFrom.
auto SampleSetRows(const SampleSet& samples) {
  return [&samples](size_t i, SampleRow* row, glm::dvec3*) {
    row->light = samples.light[i];
    row->position = samples.position[i];
    row->normal = samples.normal[i];
    row->value = samples.value[i];
    row->weight = samples.Weight(i);
    row->viewer = samples.viewer.empty() ? nullptr : &samples.viewer[i];
  };
}

}  // namespace

FitData BuildFitData(const Scene& scene, const SampleSet& samples, ShadingModel model,
                     int num_threads) {
  return BuildFitDataFrom(scene, samples.size(), !samples.weight.empty(), model, num_threads,
                          SampleSetRows(samples));
}

void AppendFitData(const Scene& scene, const SampleSet& samples, int num_threads, FitData* data) {
  AppendRowsFrom(scene, samples.size(), !samples.weight.empty(), num_threads,
                 SampleSetRows(samples), data);
}

FitData BuildFitData(const Scene& scene, const SampleView& samples, ShadingModel model,
                     int num_threads) {
  CheckSampleView(samples, scene.lights.size());
  return BuildFitDataFrom(
      scene, samples.size, samples.weight.present(), model, num_threads,
      [&](size_t i, SampleRow* row, glm::dvec3* viewer) {
        row->light = static_cast<int32_t>(samples.Light(i));  // in range: CheckSampleView
        row->position = samples.Position(i);
        NormalizeNormal(samples.Normal(i), &row->normal);  // CheckSampleView made sure it can be
        row->value = samples.Value(i);
        row->weight = samples.Weight(i);
        row->viewer = nullptr;
        if (samples.HasViewer()) {
          *viewer = samples.ViewerAt(i);
          row->viewer = viewer;
        }
      });
}

}  // namespace phongfit

#include "phongfit/fit/fit_data.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <type_traits>
#include <utility>

#include "phongfit/core/shading.h"
#include "util/huge_pages.h"

namespace phongfit {

void FitData::Add(const SampleGeometry& g, int32_t light_index, const Rgb& value, double w) {
  n_dot_l.push_back(g.n_dot_l);
  spec_base.push_back(g.spec_base);
  log_spec.push_back(g.spec_base > 0.0 ? std::log(g.spec_base) : 0.0);
  distance.push_back(g.directional ? 0.0 : g.distance);
  light.push_back(light_index);
  observed.push_back(value);
  if (!weight.empty() || w != 1.0) {
    if (weight.empty()) weight.assign(light.size() - 1, 1.0);
    weight.push_back(w);
  }
}

void FitData::Reserve(size_t n) {
  n_dot_l.reserve(n);
  spec_base.reserve(n);
  log_spec.reserve(n);
  distance.reserve(n);
  light.reserve(n);
  observed.reserve(n);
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
  std::vector<double> spare;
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
  spare = std::vector<double>();
  std::vector<int32_t> sorted_light;
  scatter(light, sorted_light);  // last: the others' places come from it
}

FitDataBuilder::FitDataBuilder(const Scene& scene, ShadingModel model) : scene_(scene) {
  data_.model = model;
  for (size_t l = 0; l < scene.lights.size(); ++l) {
    data_.lighting.push_back(LightingOf(scene, l));
    data_.light_directional.push_back(scene.lights[l].IsDirectional() ? 1 : 0);
  }
}

void FitDataBuilder::Begin(size_t expected_rows, bool /*has_viewer*/, bool has_weight) {
  data_.Reserve(expected_rows);
  if (has_weight) data_.weight.reserve(expected_rows);
  AdviseHugePages(data_.n_dot_l);
  AdviseHugePages(data_.spec_base);
  AdviseHugePages(data_.log_spec);
  AdviseHugePages(data_.distance);
  AdviseHugePages(data_.light);
  AdviseHugePages(data_.observed);
  AdviseHugePages(data_.weight);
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
  data_.SortByLight();
  return std::move(data_);
}

namespace {

// The fit data of rows 0 … n−1 through one FitDataBuilder (so that every form gives the same
// bits); row(i, &row) fills row i.
template <typename FillRow>
FitData BuildFitDataFrom(const Scene& scene, size_t n, bool has_viewer, bool has_weight,
                         ShadingModel model, const FillRow& fill_row) {
  FitDataBuilder builder(scene, model);
  builder.Begin(n, has_viewer, has_weight);
  SampleRow row;
  for (size_t i = 0; i < n; ++i) {
    row.row = i;
    fill_row(i, &row);
    builder.Add(row);
  }
  return builder.Finish();
}

}  // namespace

FitData BuildFitData(const Scene& scene, const SampleSet& samples, ShadingModel model) {
  return BuildFitDataFrom(scene, samples.size(), !samples.viewer.empty(), !samples.weight.empty(),
                          model, [&](size_t i, SampleRow* row) {
                            row->light = samples.light[i];
                            row->position = samples.position[i];
                            row->normal = samples.normal[i];
                            row->value = samples.value[i];
                            row->weight = samples.Weight(i);
                            row->viewer = samples.viewer.empty() ? nullptr : &samples.viewer[i];
                          });
}

FitData BuildFitData(const Scene& scene, const SampleView& samples, ShadingModel model) {
  CheckSampleView(samples, scene.lights.size());
  glm::dvec3 viewer_position;
  return BuildFitDataFrom(
      scene, samples.size, samples.HasViewer(), samples.weight.present(), model,
      [&](size_t i, SampleRow* row) {
        row->light = static_cast<int32_t>(samples.Light(i));  // in range: CheckSampleView
        row->position = samples.Position(i);
        NormalizeNormal(samples.Normal(i), &row->normal);  // CheckSampleView made sure it can be
        row->value = samples.Value(i);
        row->weight = samples.Weight(i);
        row->viewer = nullptr;
        if (samples.HasViewer()) {
          viewer_position = samples.ViewerAt(i);
          row->viewer = &viewer_position;
        }
      });
}

}  // namespace phongfit

// What the fit needs of each sample, computed once from the scene and the samples: the
// colour-free terms of the model (its descriptor's Geometry(): N·L, the specular base, the
// distance; and the logarithm of the base, which the Phong family's kernel reads) in flat arrays,
// beside the observed values, weights and the light each sample saw. Nothing here changes during
// a fit; no term depends on a colour channel.
#ifndef PHONGFIT_FIT_FIT_DATA_H_
#define PHONGFIT_FIT_FIT_DATA_H_

#include <atomic>
#include <cstdint>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

#include "phongfit/core/model.h"
#include "phongfit/core/samples.h"
#include "phongfit/core/scene.h"

namespace phongfit {

// std::allocator, but for a resize (or the size constructor), which leaves a trivially
// constructible element as it is instead of zeroing it: the fit data's arrays are sized, then
// every row written once by the builds (in parallel, each to its place); zeroing them first was
// a serial pass over all of them (60 MB at 1e6 samples, 17 ms). Copies, fills and emplace_back()
// with a value initialise as always.
template <typename T>
struct UninitializedAllocator : std::allocator<T> {
  template <typename U>
  struct rebind {
    using other = UninitializedAllocator<U>;
  };
  UninitializedAllocator() = default;
  template <typename U>
  UninitializedAllocator(const UninitializedAllocator<U>& /*other*/) noexcept {}
  template <typename U>
  void construct(U* p) noexcept(std::is_nothrow_default_constructible_v<U>) {
    ::new (static_cast<void*>(p)) U;
  }
  template <typename U, typename... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};

// A per-sample array of the fit data.
template <typename T>
using SampleArray = std::vector<T, UninitializedAllocator<T>>;

struct FitData {
  // The model the terms were computed for, and the one the fit fits (FitMaterial reads it here).
  ShadingModel model = ShadingModel::kBlinnPhong;
  // Per sample.
  SampleArray<double> n_dot_l;
  SampleArray<double> spec_base;
  SampleArray<double> log_spec;  // log(spec_base) where spec_base > 0, else 0 (unused)
  SampleArray<double> distance;  // 0 for directional lights
  SampleArray<int32_t> light;
  SampleArray<Rgb> observed;
  SampleArray<double> weight;  // empty: all 1
  // Per light.
  std::vector<SampleLighting> lighting;
  std::vector<uint8_t> light_directional;
  // Samples of the input that could not be used (undefined geometry or zero weight).
  size_t dropped = 0;

  size_t size() const { return light.size(); }
  double Weight(size_t i) const { return weight.empty() ? 1.0 : weight[i]; }
  bool Directional(size_t i) const { return light_directional[light[i]] != 0; }
  // Sample i's terms as its model's descriptor takes them (Shade<T>).
  SampleGeometry Geometry(size_t i) const {
    SampleGeometry g;
    g.n_dot_l = n_dot_l[i];
    g.spec_base = spec_base[i];
    g.distance = distance[i];
    g.directional = Directional(i);
    return g;
  }
  // Room for n rows in every per-sample array (the weights grow only where a weight is not 1).
  void Reserve(size_t n);
  // The same (the weights too, `with_weight`), each array advised for huge pages before any page
  // of it is touched (util/huge_pages.h).
  void ReserveAdvised(size_t n, bool with_weight);
  // Faults in the pages of every array's capacity at once, on `num_threads` threads
  // (util/huge_pages.h), where the capacity is what will be written.
  void PrefaultForWriting(int num_threads) const;
  // Every per-sample array to `rows` rows (the weights only `with_weight`).
  void Resize(size_t rows, bool with_weight);
  void Add(const SampleGeometry& g, int32_t light_index, const Rgb& value, double w);
  // Row i's terms, as Add stores them, into a row that exists (not its weight).
  void Set(size_t i, const SampleGeometry& g, int32_t light_index, const Rgb& value);
  // What a build that writes rows in parallel (Set) puts in `light` for a row it cannot use.
  static constexpr int32_t kUnusableRow = -1;
  // Moves the rows not marked kUnusableRow down over the marked ones, in order, with their
  // weights where there are any; `also(to, from)` moves a caller's own per-row arrays alongside.
  // Returns the rows kept: the caller resizes every array to it.
  template <typename Also>
  size_t RemoveUnusableRows(const Also& also) {
    return RemoveUnusableRows(0, also);
  }
  // The same from row `begin` on (the rows before it stay as they are).
  template <typename Also>
  size_t RemoveUnusableRows(size_t begin, const Also& also) {
    size_t kept = begin;
    const bool has_weight = !weight.empty();
    for (size_t i = begin; i < light.size(); ++i) {
      if (light[i] == kUnusableRow) continue;
      n_dot_l[kept] = n_dot_l[i];
      spec_base[kept] = spec_base[i];
      log_spec[kept] = log_spec[i];
      distance[kept] = distance[i];
      light[kept] = light[i];
      observed[kept] = observed[i];
      if (has_weight) weight[kept] = weight[i];
      also(kept, i);
      ++kept;
    }
    return kept;
  }
  // Appends another set's samples; both must be of one scene (same lights) and model.
  void Append(const FitData& other);
  // The same without the sort: the rows keep their order (for data whose rows carry something
  // alongside, such as PixelFitData's pixels).
  void AppendUnsorted(const FitData& other);
  // Orders the samples by light (stably): the fit sums each light's samples in long runs.
  // BuildFitData and Append leave the data sorted; the order carries no other meaning. A counting
  // pass gives each light's samples their range; the arrays move one at a time (memory: the data
  // plus one 8-byte array, never a second copy of the data).
  void SortByLight();
};

// Each row's place in the order SortByLight gives (a stable counting sort): row i, of light
// light[i] < num_lights, goes after every row of a lower light and every earlier row of its own.
// For uint32_t (n < 2^32) or size_t places. Counted and placed in chunks of rows on
// `num_threads` threads (0: every core); the places are the same for any number.
template <typename Place>
std::vector<Place> PlacesInLightOrder(const std::vector<int32_t>& light, size_t num_lights,
                                      int num_threads);

// Computes the per-sample terms for `model`, on `num_threads` threads (0: as many as the machine
// has); the same bits for any number.
FitData BuildFitData(const Scene& scene, const SampleSet& samples, ShadingModel model,
                     int num_threads = 0);

// Fit data with no rows yet: `model` and the scene's lights.
FitData EmptyFitData(const Scene& scene, ShadingModel model);

// BuildFitData's rows of `samples` (for data->model, seen from `scene`, whose lights must be
// data's) appended to `data`, not sorted: a caller that builds one set from parts reserves once,
// appends each part and sorts once (SortByLight), and gets BuildFitData of all the parts' rows at
// once, bit for bit (each row's terms are its own; the sort is stable).
void AppendFitData(const Scene& scene, const SampleSet& samples, int num_threads, FitData* data);

// The same from columns held elsewhere, read in place (no SampleSet is made): CheckSampleView
// first, then each row's normal normalised as the CSV reader does. Rows equal to a SampleSet's
// give the same FitData, bit for bit.
FitData BuildFitData(const Scene& scene, const SampleView& samples, ShadingModel model,
                     int num_threads = 0);

// Builds FitData row by row as a reader hands the rows on (a SampleSink for ReadSamplesCsv), so
// that the samples are never held twice: each row's terms are computed as it arrives; rows of
// weight 0 or undefined geometry are counted in `dropped`. The result is BuildFitData's, bit for
// bit, for the same rows.
//
// It takes blocks (TakesBlocks: an .npz of stored arrays, a CSV's pieces), on the reader's
// threads: each row's terms go to their own slot, in the light-sorted order where the reader gave
// the lights ahead (an .npz; no sort afterwards), else in file order and sorted at Finish; the
// rows that cannot be used are squeezed out in order at Finish. The same bits as rows handed on
// one by one.
class FitDataBuilder : public SampleSink {
 public:
  FitDataBuilder(const Scene& scene, ShadingModel model);
  void Begin(size_t expected_rows, bool has_viewer, bool has_weight) override;
  void Add(const SampleRow& row) override;
  bool TakesBlocks() const override { return true; }
  void BeginBlocks(const std::vector<int32_t>* lights_ahead, int num_threads) override;
  void SizeBlocks(size_t rows) override;
  void AddBlock(size_t first, const SampleRow* rows, size_t n) override;
  // The data, sorted by light; the builder is then empty.
  FitData Finish();

 private:
  const Scene& scene_;
  FitData data_;
  size_t expected_rows_ = 0;
  bool has_weight_ = false;
  bool blocks_ = false;  // rows came by AddBlock
  // Where blocks come with the lights ahead: row i's place in the light-sorted order.
  std::vector<uint32_t> slot_;
  std::atomic<size_t> block_dropped_{0};
};

}  // namespace phongfit

#endif  // PHONGFIT_FIT_FIT_DATA_H_

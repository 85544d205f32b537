// The per-pixel fit's data (varying_fit.h): the fit data of an image scene's samples, each row
// with the pixel it came from, built in light order on every thread.
#include <algorithm>
#include <atomic>
#include <string>
#include <vector>

#include "phongfit/core/error.h"
#include "phongfit/core/shading.h"
#include "phongfit/fit/varying_fit.h"
#include "util/huge_pages.h"
#include "util/parallel.h"

namespace phongfit {

void PixelFitData::Reserve(size_t rows) {
  data.Reserve(rows);
  pixel.reserve(rows);
}

void PixelFitData::Append(PixelFitData&& other) {
  if (!data.lighting.empty() &&
      (other.width != width || other.height != height || other.data.model != data.model ||
       other.data.lighting.size() != data.lighting.size())) {
    throw InputError("per-pixel fit: appending " + std::to_string(other.width) + "×" +
                     std::to_string(other.height) + " views to " + std::to_string(width) + "×" +
                     std::to_string(height) + " ones, or of another scene or model");
  }
  if (data.lighting.empty()) {
    data.model = other.data.model;
    data.lighting = other.data.lighting;
    data.light_directional = other.data.light_directional;
    width = other.width;
    height = other.height;
  }
  data.AppendUnsorted(other.data);
  pixel.insert(pixel.end(), other.pixel.begin(), other.pixel.end());
  other = PixelFitData();
}

namespace {

// Every sample's pixel inside the width × height views.
void CheckPixels(const std::vector<int32_t>& pixel, int width, int height) {
  const size_t num_pixels = static_cast<size_t>(width) * static_cast<size_t>(height);
  for (size_t i = 0; i < pixel.size(); ++i) {
    if (pixel[i] < 0 || static_cast<size_t>(pixel[i]) >= num_pixels) {
      throw InputError("per-pixel fit: sample " + std::to_string(i) + " has pixel " +
                       std::to_string(pixel[i]) + ", outside the " + std::to_string(width) + "×" +
                       std::to_string(height) + " views");
    }
  }
}

}  // namespace

PixelFitData BuildPixelFitData(const Scene& scene, const SampleSet& samples,
                               const std::vector<int32_t>& pixel, int width, int height,
                               ShadingModel model, int num_threads) {
  const size_t n = samples.size();
  if (pixel.size() != n) {
    throw InputError("per-pixel fit: " + std::to_string(pixel.size()) + " pixel indices for " +
                     std::to_string(n) + " samples");
  }
  // Rows with viewers of their own (views with cameras of their own, LoadImageSamples) are
  // welcome: their indices are texels (FitSceneVarying), the same surface point in every view.
  // Pixel indices of such views would not be, and FitSceneVarying refuses them.
  PixelFitData out;
  out.width = width;
  out.height = height;
  // The lights' terms, as BuildFitData computes them (an empty sample set gives only those).
  out.data = BuildFitData(scene, SampleSet(), model);
  CheckPixels(pixel, width, height);
  // Each row's place in light order (a stable counting sort, as FitData::SortByLight), so that
  // the data need no sort after and each row keeps its pixel.
  const std::vector<size_t> place =
      PlacesInLightOrder<size_t>(samples.light, scene.lights.size(), num_threads);
  FitData& data = out.data;
  const bool has_weight = !samples.weight.empty();
  auto resize = [&](size_t rows) {
    data.Resize(rows, has_weight);
    out.pixel.resize(rows);
  };
  // Advised before the first write: the arrays are fresh memory for every batch of views
  // FitSceneVarying appends, 64 bytes a row, which would otherwise fault in 4 KiB at a time.
  data.Reserve(n);
  if (has_weight) data.weight.reserve(n);
  out.pixel.reserve(n);
  AdviseHugePages(data.n_dot_l);
  AdviseHugePages(data.spec_base);
  AdviseHugePages(data.log_spec);
  AdviseHugePages(data.distance);
  AdviseHugePages(data.light);
  AdviseHugePages(data.observed);
  AdviseHugePages(data.weight);
  AdviseHugePages(out.pixel);
  resize(n);
  // Each row's terms (the costly part: directions, normalisations, powers) written straight to
  // its place, in parallel, as Add would write them; the unusable rows are then squeezed out in
  // order (as BuildFitData does), which leaves the rows Add would have appended in light order.
  constexpr int32_t kUnusable = FitData::kUnusableRow;  // in `light`: the row is dropped below
  std::atomic<size_t> dropped{0};
  ForEachChunk(
      n, kSampleChunkSize, ResolveThreadCount(num_threads), [&](size_t, size_t begin, size_t end) {
        size_t chunk_dropped = 0;
        for (size_t i = begin; i < end; ++i) {
          const size_t k = place[i];
          SampleGeometry g;
          // As BuildFitData: a zero weight, or a point at its light or the viewer, tells nothing.
          if (samples.Weight(i) == 0.0 || !ComputeSampleGeometry(scene, samples, i, model, &g)) {
            data.light[k] = kUnusable;
            ++chunk_dropped;
            continue;
          }
          data.Set(k, g, samples.light[i], samples.value[i]);
          if (has_weight) data.weight[k] = samples.weight[i];
          out.pixel[k] = pixel[i];
        }
        dropped += chunk_dropped;
      });
  data.dropped = dropped;
  if (data.dropped > 0) {
    resize(
        data.RemoveUnusableRows([&](size_t to, size_t from) { out.pixel[to] = out.pixel[from]; }));
  }
  // As Add keeps them: no weights where every kept row's is 1.
  if (std::all_of(data.weight.begin(), data.weight.end(), [](double w) { return w == 1.0; })) {
    data.weight = SampleArray<double>();
  }
  return out;
}

}  // namespace phongfit

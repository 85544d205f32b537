#include "phongfit/fit/fit_scene.h"

#include <algorithm>
#include <utility>

#include "phongfit/core/error.h"
#include "util/huge_pages.h"
#include "util/parallel.h"

namespace phongfit {

namespace {

// The scene's views decoded `batch` at a time, add(images, first, rows) called with each batch's
// samples in view order, so that memory holds the caller's data and
// one batch of decoded rows, not every view's rows beside them. The load's statistics are
// returned, merged over the batches as one load of every view would give them. `first`: the first
// batch, where `rows` is how many rows every view may give (for the caller to reserve; 0 after it).
// With one camera,
// its pixel geometry is computed once for all batches (at 1024² pixels × 50 views, 25 batches on
// 2 threads: each one ray per pixel and 52 MB of fresh memory); views with cameras of their own
// compute theirs where they are read.
template <typename AddBatch>
ImageLoadStats LoadViewsInBatches(const Scene& scene, ImageLoadOptions load, size_t batch,
                                  const AddBatch& add) {
  const std::vector<ImageView>& views = scene.images->views;
  load.view_total = views.size();
  // The views' size, once for all batches: each batch's loader then holds its views to it, as
  // one load of every view would (a batch alone would take its own first view's).
  int width = 0, height = 0;
  ResolveImageSize(*scene.images, &width, &height);
  if (!scene.images->HasViewCameras()) {
    load.geometry = std::make_shared<const PixelGeometry>(ComputePixelGeometry(
        *scene.images, scene.images->camera, width, height, LoadGeometryMesh(*scene.images)));
  }
  ImageLoadStats stats;
  ImageSamples images;  // one for every batch: its arrays' pages are reused
  for (size_t begin = 0; begin < views.size(); begin += batch) {
    Scene part = scene;
    part.images->width = width;
    part.images->height = height;
    part.images->views.assign(views.begin() + begin,
                              views.begin() + std::min(views.size(), begin + batch));
    load.view_offset = begin;
    LoadImageSamples(part, load, &images);
    if (begin == 0) {
      stats = images.stats;
      stats.per_view.clear();
      stats.total = ImageViewStats();
      stats.views = 0;
      stats.seconds = 0.0;
    }
    stats.views += images.stats.views;
    stats.seconds += images.stats.seconds;
    for (const ImageViewStats& view : images.stats.per_view) {
      stats.per_view.push_back(view);
      stats.total.samples += view.samples;
      stats.total.nan += view.nan;
      stats.total.saturated += view.saturated;
      stats.total.dark += view.dark;
      stats.total.shadowed += view.shadowed;
    }
    size_t rows = 0;
    if (begin == 0) {
      // Where the views have cameras of their own, geometry_pixels is summed over this batch's
      // views (CountStats), so it is taken per view.
      const size_t batch_views = std::max<size_t>(1, images.stats.views);
      rows = images.stats.cameras == 1
                 ? views.size() * images.stats.geometry_pixels
                 : (images.stats.geometry_pixels * views.size() + batch_views - 1) / batch_views;
    }
    add(images, begin == 0, rows);
  }
  return stats;
}

// The fit data of the scene's images: with one camera the views are decoded a few at a time (as
// many as there are threads) and each batch's rows appended to arrays reserved once for every
// view, so that memory never holds the decoded samples (84 bytes a row) beside the fit data (60):
// at the DiLiGenT ball's 1.5e6 rows that was 127 MB more at the peak, and its page faults a
// quarter of the load's time. The rows are those of one BuildFitData of every view's samples, bit
// for bit: each row's terms are its own, and the one stable sort by light at the end gives the
// order a sort of all rows at once would. Views with cameras of their own are loaded in one batch,
// so that a camera that several views share is computed once.
FitData BuildImageFitData(const Scene& scene, ShadingModel model, int num_threads,
                          const ProgressCallback& view_progress, ImageLoadStats* stats) {
  ImageLoadOptions load;
  load.num_threads = num_threads;
  load.progress = view_progress;
  const size_t views = scene.images->views.size();
  const size_t batch =
      scene.images->HasViewCameras() ? views : static_cast<size_t>(ResolveThreadCount(num_threads));
  FitData data;
  *stats = LoadViewsInBatches(scene, load, batch,
                              [&](const ImageSamples& images, bool first, size_t rows) {
                                if (first) {
                                  data = EmptyFitData(images.scene, model);
                                  data.ReserveAdvised(rows, /*with_weight=*/false);
                                }
                                // The image rows see the camera as their viewer (images.scene).
                                AppendFitData(images.scene, images.samples, num_threads, &data);
                              });
  data.SortByLight();
  return data;
}

}  // namespace

SceneFitData BuildSceneFitData(const Scene& scene, std::optional<FitData> samples_data,
                               ShadingModel model, int num_threads,
                               const ProgressCallback& view_progress) {
  if (!samples_data && !scene.images) {
    throw InputError(scene.file.string() + ": the scene names neither samples nor images");
  }
  SceneFitData out;
  out.data.model = model;
  if (samples_data) out.data = std::move(*samples_data);
  if (scene.images) {
    // The image rows see the camera as their viewer, the CSV rows the scene's.
    FitData image_data =
        BuildImageFitData(scene, model, num_threads, view_progress, &out.image_stats.emplace());
    if (samples_data) {
      // The image rows may see more lights than the CSV rows: a mesh's shadows add blocked copies
      // of the scene's lights after them (image_scene.h), which no CSV row refers to.
      for (size_t l = out.data.lighting.size(); l < image_data.lighting.size(); ++l) {
        out.data.lighting.push_back(image_data.lighting[l]);
        out.data.light_directional.push_back(image_data.light_directional[l]);
      }
      out.data.Append(image_data);
    } else {
      out.data = std::move(image_data);
    }
  }
  return out;
}

SceneFit FitScene(const Scene& scene, std::optional<FitData> samples_data, ShadingModel model,
                  const FitOptions& options, const ProgressCallback& view_progress) {
  SceneFitData input =
      BuildSceneFitData(scene, std::move(samples_data), model, options.num_threads, view_progress);
  SceneFit out;
  // The fit keeps the data: they are reduced in place, not copied (FitMaterial).
  out.result = FitMaterial(std::move(input.data), options);
  out.image_stats = input.image_stats;
  return out;
}

SceneFitData BuildSceneFitData(const Scene& scene, const SampleSet* samples, ShadingModel model,
                               int num_threads) {
  std::optional<FitData> samples_data;
  if (samples != nullptr) samples_data = BuildFitData(scene, *samples, model, num_threads);
  return BuildSceneFitData(scene, std::move(samples_data), model, num_threads);
}

SceneFitData BuildSceneFitData(const Scene& scene, const SampleView& samples, ShadingModel model,
                               int num_threads) {
  return BuildSceneFitData(scene, BuildFitData(scene, samples, model, num_threads), model,
                           num_threads);
}

SceneFit FitScene(const Scene& scene, const SampleSet* samples, ShadingModel model,
                  const FitOptions& options) {
  std::optional<FitData> samples_data;
  if (samples != nullptr) samples_data = BuildFitData(scene, *samples, model, options.num_threads);
  return FitScene(scene, std::move(samples_data), model, options);
}

SceneFit FitScene(const Scene& scene, const SampleView& samples, ShadingModel model,
                  const FitOptions& options) {
  return FitScene(scene, BuildFitData(scene, samples, model, options.num_threads), model, options);
}

nlohmann::json SceneFitToJson(const SceneFit& fit, const Scene& scene) {
  nlohmann::json out = FitResultToJson(fit.result);
  // Why, for whoever reads the file later (`phongfit export` says it), as the varying fit's JSON
  // does. Here, not in FitResultToJson, whose fingerprints (golden_fits_test) stay as they are.
  if (!fit.result.IsUsable()) out["fit"]["unusable_reason"] = fit.result.UnusableReason();
  if (fit.image_stats && scene.images) {
    out["fit"]["images"] = ImageLoadStatsToJson(*fit.image_stats, *scene.images);
  }
  return out;
}

SceneVaryingFit FitSceneVarying(const Scene& scene, ShadingModel model, const FitOptions& options,
                                const VaryingParameters& vary, int map_size,
                                const ProgressCallback& view_progress) {
  if (!scene.images) {
    throw InputError(
        scene.file.string() +
        ": images: a per-pixel fit needs an image scene, and this one lists no images");
  }
  if (scene.samples) {
    throw InputError(scene.file.string() +
                     ": samples: a per-pixel fit reads only the images (a CSV row has no pixel); "
                     "remove \"samples\" from the scene");
  }
  // A texel's index is an int32 (row·size + column), and each texel holds a few dozen bytes in
  // the fit: 16384² = 2^28 texels is the largest texture that both allow on a machine's memory.
  if (map_size < 0 || map_size > kMaxMapSize) {
    throw InputError(
        "map size: expected 0 (maps in the views' pixels) or a number of texels "
        "from 1 to " +
        std::to_string(kMaxMapSize) + ", got " + std::to_string(map_size));
  }
  const bool texels = map_size > 0;
  if (!texels && scene.images->HasViewCameras()) {
    // A map's pixel is one surface point only where one camera took every view; with moving
    // cameras the maps must be in the surface's texture space.
    throw InputError(scene.file.string() +
                     ": images: per-pixel maps need one camera for all views, and these have "
                     "cameras of their own: fit texture-space maps (--map-size N; the geometry "
                     "needs UVs)");
  }
  ImageLoadOptions load;
  load.num_threads = options.num_threads;
  load.texel_width = map_size;
  load.texel_height = map_size;
  load.progress = view_progress;
  SceneVaryingFit out;
  PixelFitData data;
  // The views are decoded a few at a time (as many as there are threads) and each batch's rows
  // appended to the fit's arrays, reserved once for every view: memory holds the fit data and one
  // batch of decoded rows, not all of them twice over (measured at 1024² pixels × 50 views: 8.05
  // GB peak when all views were loaded first, for 3.1 GB of fit data).
  const size_t batch = static_cast<size_t>(ResolveThreadCount(options.num_threads));
  out.image_stats = LoadViewsInBatches(
      scene, load, batch, [&](const ImageSamples& images, bool first, size_t rows) {
        if (first) {
          data.data.ReserveAdvised(rows, /*with_weight=*/false);
          data.pixel.reserve(rows);
          AdviseHugePages(data.pixel);
        }
        data.Append(texels ? BuildPixelFitData(images.scene, images.samples, images.texel, map_size,
                                               map_size, model, options.num_threads)
                           : BuildPixelFitData(images.scene, images.samples, images.pixel,
                                               images.stats.width, images.stats.height, model,
                                               options.num_threads));
      });
  out.result = FitVaryingMaterial(data, options, vary);
  if (texels) out.result.maps.space = MapSpace::kTexels;
  return out;
}

nlohmann::json SceneVaryingFitToJson(
    const SceneVaryingFit& fit, const Scene& scene,
    const std::vector<std::pair<std::string, std::string>>& map_files) {
  nlohmann::json out = VaryingFitToJson(fit.result, map_files);
  if (scene.images) out["fit"]["images"] = ImageLoadStatsToJson(fit.image_stats, *scene.images);
  return out;
}

}  // namespace phongfit

#include "phongfit/fit/fit_scene.h"

#include <algorithm>
#include <utility>

#include "phongfit/core/error.h"
#include "util/huge_pages.h"
#include "util/parallel.h"

namespace phongfit {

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
    ImageLoadOptions options;
    options.num_threads = num_threads;
    options.progress = view_progress;
    FitData image_data;
    {
      const ImageSamples images = LoadImageSamples(scene, options);
      // The image rows see the camera as their viewer (images.scene), the CSV rows the scene's.
      image_data = BuildFitData(images.scene, images.samples, model, num_threads);
      out.image_stats = images.stats;
    }  // the decoded samples are freed before the data are joined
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
  const SceneFitData input =
      BuildSceneFitData(scene, std::move(samples_data), model, options.num_threads, view_progress);
  SceneFit out;
  out.result = FitMaterial(input.data, options);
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
  load.view_total = scene.images->views.size();
  SceneVaryingFit out;
  PixelFitData data;
  // The views are decoded a few at a time (as many as there are threads) and each batch's rows
  // appended to the fit's arrays, reserved once for every view: memory holds the fit data and one
  // batch of decoded rows, not all of them twice over (measured at 1024² pixels × 50 views: 8.05
  // GB peak when all views were loaded first, for 3.1 GB of fit data).
  const std::vector<ImageView>& views = scene.images->views;
  const size_t batch = static_cast<size_t>(ResolveThreadCount(options.num_threads));
  ImageLoadStats& stats = out.image_stats;
  // The views' size, once for all batches: each batch's loader then holds its views to it, as
  // one load of every view would (a batch alone would take its own first view's).
  int width = 0, height = 0;
  ResolveImageSize(*scene.images, &width, &height);
  // With one camera, its pixel geometry once for all batches, not once a batch (at 1024² pixels ×
  // 50 views, 25 batches on 2 threads: each one ray per pixel and 52 MB of fresh memory).
  if (!scene.images->HasViewCameras()) {
    load.geometry = std::make_shared<const PixelGeometry>(ComputePixelGeometry(
        *scene.images, scene.images->camera, width, height, LoadGeometryMesh(*scene.images)));
  }
  for (size_t begin = 0; begin < views.size(); begin += batch) {
    Scene part = scene;
    part.images->width = width;
    part.images->height = height;
    part.images->views.assign(views.begin() + begin,
                              views.begin() + std::min(views.size(), begin + batch));
    load.view_offset = begin;
    const ImageSamples images = LoadImageSamples(part, load);
    if (begin == 0) {
      stats = images.stats;
      stats.per_view.clear();
      stats.total = ImageViewStats();
      stats.views = 0;
      stats.seconds = 0.0;
      // The rows of every view: where the views have cameras of their own, geometry_pixels is
      // summed over this batch's views (CountStats), so it is taken per view.
      const size_t pixels_per_view =
          images.stats.cameras == 1
              ? images.stats.geometry_pixels
              : images.stats.geometry_pixels / std::max<size_t>(1, images.stats.views);
      data.Reserve(views.size() * pixels_per_view);
      // Advised before any row is written: the 64 bytes a row that every batch appends then
      // fault in 2 MiB at a time, not 4 KiB (util/huge_pages.h).
      AdviseHugePages(data.data.n_dot_l);
      AdviseHugePages(data.data.spec_base);
      AdviseHugePages(data.data.log_spec);
      AdviseHugePages(data.data.distance);
      AdviseHugePages(data.data.light);
      AdviseHugePages(data.data.observed);
      AdviseHugePages(data.pixel);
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
    data.Append(texels ? BuildPixelFitData(images.scene, images.samples, images.texel, map_size,
                                           map_size, model, options.num_threads)
                       : BuildPixelFitData(images.scene, images.samples, images.pixel,
                                           images.stats.width, images.stats.height, model,
                                           options.num_threads));
  }
  load.geometry.reset();  // the pixel geometry (and a mesh's ray tracer) are not the fit's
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

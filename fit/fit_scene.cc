#include "phongfit/fit/fit_scene.h"

#include "phongfit/core/error.h"

namespace phongfit {

namespace {

// The fit data of the rows BuildFitData makes of `samples` (null: none), then of the images.
template <typename Samples>
SceneFitData BuildSceneFitDataFrom(const Scene& scene, const Samples* samples, ShadingModel model,
                                   int num_threads) {
  if (samples == nullptr && !scene.images) {
    throw InputError(scene.file.string() + ": the scene names neither samples nor images");
  }
  SceneFitData out;
  out.data.model = model;
  if (samples != nullptr) out.data = BuildFitData(scene, *samples, model);
  if (scene.images) {
    ImageLoadOptions options;
    options.num_threads = num_threads;
    const ImageSamples images = LoadImageSamples(scene, options);
    // The image rows see the camera as their viewer (images.scene), the CSV rows the scene's.
    const FitData image_data = BuildFitData(images.scene, images.samples, model);
    if (samples != nullptr) {
      out.data.Append(image_data);
    } else {
      out.data = image_data;
    }
    out.image_stats = images.stats;
  }
  return out;
}

template <typename Samples>
SceneFit FitSceneFrom(const Scene& scene, const Samples* samples, ShadingModel model,
                      const FitOptions& options) {
  const SceneFitData input = BuildSceneFitDataFrom(scene, samples, model, options.num_threads);
  SceneFit out;
  out.result = FitMaterial(input.data, options);
  out.image_stats = input.image_stats;
  return out;
}

}  // namespace

SceneFitData BuildSceneFitData(const Scene& scene, const SampleSet* samples, ShadingModel model,
                               int num_threads) {
  return BuildSceneFitDataFrom(scene, samples, model, num_threads);
}

SceneFitData BuildSceneFitData(const Scene& scene, const SampleView& samples, ShadingModel model,
                               int num_threads) {
  return BuildSceneFitDataFrom(scene, &samples, model, num_threads);
}

SceneFit FitScene(const Scene& scene, const SampleSet* samples, ShadingModel model,
                  const FitOptions& options) {
  return FitSceneFrom(scene, samples, model, options);
}

SceneFit FitScene(const Scene& scene, const SampleView& samples, ShadingModel model,
                  const FitOptions& options) {
  return FitSceneFrom(scene, &samples, model, options);
}

nlohmann::json SceneFitToJson(const SceneFit& fit, const Scene& scene) {
  nlohmann::json out = FitResultToJson(fit.result);
  if (fit.image_stats && scene.images) {
    out["fit"]["images"] = ImageLoadStatsToJson(*fit.image_stats, *scene.images);
  }
  return out;
}

SceneVaryingFit FitSceneVarying(const Scene& scene, ShadingModel model, const FitOptions& options,
                                const VaryingParameters& vary) {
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
  ImageLoadOptions load;
  load.num_threads = options.num_threads;
  SceneVaryingFit out;
  PixelFitData data;
  {
    // The decoded rows are freed once the fit's arrays hold them.
    const ImageSamples images = LoadImageSamples(scene, load);
    out.image_stats = images.stats;
    data = BuildPixelFitData(images.scene, images.samples, images.pixel, images.stats.width,
                             images.stats.height, model);
  }
  out.result = FitVaryingMaterial(data, options, vary);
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

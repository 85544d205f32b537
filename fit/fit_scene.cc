#include "phongfit/fit/fit_scene.h"

#include <utility>

#include "phongfit/core/error.h"

namespace phongfit {

SceneFitData BuildSceneFitData(const Scene& scene, const SampleSet* samples, ShadingModel model,
                               int num_threads) {
  std::optional<FitData> samples_data;
  if (samples != nullptr) samples_data = BuildFitData(scene, *samples, model);
  return BuildSceneFitData(scene, std::move(samples_data), model, num_threads);
}

SceneFitData BuildSceneFitData(const Scene& scene, std::optional<FitData> samples_data,
                               ShadingModel model, int num_threads) {
  if (!samples_data && !scene.images) {
    throw InputError(scene.file.string() + ": the scene names neither samples nor images");
  }
  SceneFitData out;
  out.data.model = model;
  if (samples_data) out.data = std::move(*samples_data);
  if (scene.images) {
    ImageLoadOptions options;
    options.num_threads = num_threads;
    FitData image_data;
    {
      const ImageSamples images = LoadImageSamples(scene, options);
      // The image rows see the camera as their viewer (images.scene), the CSV rows the scene's.
      image_data = BuildFitData(images.scene, images.samples, model);
      out.image_stats = images.stats;
    }  // the decoded samples are freed before the data are joined
    if (samples_data) {
      out.data.Append(image_data);
    } else {
      out.data = std::move(image_data);
    }
  }
  return out;
}

SceneFit FitScene(const Scene& scene, const SampleSet* samples, ShadingModel model,
                  const FitOptions& options) {
  std::optional<FitData> samples_data;
  if (samples != nullptr) samples_data = BuildFitData(scene, *samples, model);
  return FitScene(scene, std::move(samples_data), model, options);
}

SceneFit FitScene(const Scene& scene, std::optional<FitData> samples_data, ShadingModel model,
                  const FitOptions& options) {
  const SceneFitData input =
      BuildSceneFitData(scene, std::move(samples_data), model, options.num_threads);
  SceneFit out;
  out.result = FitMaterial(input.data, options);
  out.image_stats = input.image_stats;
  return out;
}

nlohmann::json SceneFitToJson(const SceneFit& fit, const Scene& scene) {
  nlohmann::json out = FitResultToJson(fit.result);
  if (fit.image_stats && scene.images) {
    out["fit"]["images"] = ImageLoadStatsToJson(*fit.image_stats, *scene.images);
  }
  return out;
}

}  // namespace phongfit

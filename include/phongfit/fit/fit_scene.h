// A scene's fit, from whatever the scene holds: the rows of a samples CSV (read by the caller, so
// that it can show its own progress; in the scene's frame, seen by its viewer), its image views
// (loaded here, every row seen by the camera: ImageSamples::scene), or both, appended in that
// order. The one place that turns a scene into FitData: `phongfit fit` on one scene or several
// and `phongfit check` all go through it.
#ifndef PHONGFIT_FIT_FIT_SCENE_H_
#define PHONGFIT_FIT_FIT_SCENE_H_

#include <nlohmann/json.hpp>
#include <optional>

#include "phongfit/core/model.h"
#include "phongfit/core/samples.h"
#include "phongfit/core/scene.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_data.h"
#include "phongfit/fit/fit_options.h"
#include "phongfit/fit/varying_fit.h"
#include "phongfit/image/image_scene.h"

namespace phongfit {

struct SceneFitData {
  FitData data;
  // What loading the images kept and excluded, and its time; absent where the scene has none.
  std::optional<ImageLoadStats> image_stats;
};

// The fit data of `samples` (null: none) followed by those of the scene's images, if it has any,
// for `model`; the images are decoded on up to `num_threads` threads (0: all cores). Throws
// InputError where there is neither, or for an image that cannot be read (image_scene.h).
SceneFitData BuildSceneFitData(const Scene& scene, const SampleSet* samples, ShadingModel model,
                               int num_threads);
// The same from the samples' fit data already built (the samples file read straight into it by a
// FitDataBuilder; empty where there is none): it is moved, not copied, and the images' rows
// appended to it. `view_progress` (if set) is called as the views are decoded
// (ImageLoadOptions::progress).
SceneFitData BuildSceneFitData(const Scene& scene, std::optional<FitData> samples_data,
                               ShadingModel model, int num_threads,
                               const ProgressCallback& view_progress = nullptr);

// The same with the rows of columns held elsewhere (read in place, BuildFitData's SampleView
// form) in place of a SampleSet.
SceneFitData BuildSceneFitData(const Scene& scene, const SampleView& samples, ShadingModel model,
                               int num_threads);

struct SceneFit {
  FitResult result;
  std::optional<ImageLoadStats> image_stats;  // as SceneFitData's
};

// BuildSceneFitData for `model` (images decoded on options.num_threads), then FitMaterial.
SceneFit FitScene(const Scene& scene, const SampleSet* samples, ShadingModel model,
                  const FitOptions& options);
SceneFit FitScene(const Scene& scene, std::optional<FitData> samples_data, ShadingModel model,
                  const FitOptions& options, const ProgressCallback& view_progress = nullptr);

SceneFit FitScene(const Scene& scene, const SampleView& samples, ShadingModel model,
                  const FitOptions& options);

// FitResultToJson(fit.result) with the image statistics, where there are any, in "fit.images"
// (ImageLoadStatsToJson: `scene` names the views' files).
nlohmann::json SceneFitToJson(const SceneFit& fit, const Scene& scene);

struct SceneVaryingFit {
  VaryingFitResult result;
  ImageLoadStats image_stats;
};

// The per-pixel fit (varying_fit.h) of an image scene's views, decoded on options.num_threads,
// with maps in the views' pixels (`map_size` 0: every view must have the set's camera) or in the
// surface's texture space, `map_size` × `map_size` texels (MapSpace::kTexels: the geometry must
// have UVs; the views may have cameras of their own, and every view that sees a texel adds its
// samples to it). `view_progress` (if set) is called as views are decoded (ImageLoadOptions).
// Throws InputError where the scene has no images, or names samples too (a CSV row has no pixel).
constexpr int kMaxMapSize = 16384;  // the largest `map_size` (FitSceneVarying)
SceneVaryingFit FitSceneVarying(const Scene& scene, ShadingModel model, const FitOptions& options,
                                const VaryingParameters& vary, int map_size = 0,
                                const ProgressCallback& view_progress = nullptr);

// VaryingFitToJson with the image statistics in "fit.images".
nlohmann::json SceneVaryingFitToJson(
    const SceneVaryingFit& fit, const Scene& scene,
    const std::vector<std::pair<std::string, std::string>>& map_files);

}  // namespace phongfit

#endif  // PHONGFIT_FIT_FIT_SCENE_H_

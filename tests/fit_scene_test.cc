// FitScene (include/phongfit/fit/fit_scene.h): a scene's samples and images turned into one fit,
// the same fit as FitMaterial on the data built by hand, with the image statistics in its JSON.
// That both CLI paths (one scene, several) write the same file through it: fit_batch_test.cc.
#include "phongfit/fit/fit_scene.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "phongfit/core/error.h"
#include "phongfit/core/synth.h"
#include "test_util.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;
using testing::MakeMaterial;
using testing::PointLight;
using testing::SphereScene;

// The JSON without what depends on the clock.
nlohmann::json WithoutTiming(nlohmann::json json) {
  json["fit"].erase("seconds");
  if (json["fit"].contains("images")) json["fit"]["images"].erase("seconds");
  return json;
}

TEST(FitScene, SamplesGiveTheFitOfTheirData) {
  const Scene scene = SphereScene({PointLight(2, 3, 4), PointLight(-4, 1, 6, {0.9, 0.7, 0.5})});
  SynthOptions synth;
  synth.num_samples = 3000;
  synth.noise = 0.01;
  const SampleSet samples = Synthesize(scene, MakeMaterial(40.0), synth);
  FitOptions options;
  options.num_threads = 2;
  const SceneFit fit = FitScene(scene, &samples, ShadingModel::kBlinnPhong, options);
  const FitResult direct =
      FitMaterial(BuildFitData(scene, samples, ShadingModel::kBlinnPhong), options);
  EXPECT_FALSE(fit.image_stats.has_value());
  // To the last bit: FitScene adds nothing to the fit.
  EXPECT_EQ(WithoutTiming(SceneFitToJson(fit, scene)), WithoutTiming(FitResultToJson(direct)));
  EXPECT_FALSE(SceneFitToJson(fit, scene)["fit"].contains("images"));
  // The fit data built by the caller (as the CLI reads a CSV straight into them) give the same.
  const SceneFit from_data = FitScene(
      scene, std::optional<FitData>(BuildFitData(scene, samples, ShadingModel::kBlinnPhong)),
      ShadingModel::kBlinnPhong, options);
  EXPECT_EQ(WithoutTiming(SceneFitToJson(from_data, scene)),
            WithoutTiming(FitResultToJson(direct)));
}

TEST(FitScene, ImagesGiveTheirStatistics) {
  const Scene scene = ReadScene(fs::path(PHONGFIT_SOURCE_DIR) / "data" / "images" / "scene.json");
  FitOptions options;
  const SceneFit fit = FitScene(scene, nullptr, ShadingModel::kBlinnPhong, options);
  ASSERT_TRUE(fit.image_stats.has_value());
  EXPECT_EQ(fit.image_stats->views, 6u);
  EXPECT_EQ(fit.result.samples, fit.image_stats->total.samples);
  const nlohmann::json json = SceneFitToJson(fit, scene);
  EXPECT_EQ(json["fit"]["images"]["views"], 6);
  EXPECT_EQ(json["fit"]["images"]["per_view"].size(), 6u);
  EXPECT_EQ(json["fit"]["images"]["per_view"][0]["file"],
            scene.images->views[0].file.generic_string());
  // The rows are the image loader's, seen by the camera.
  const ImageSamples images = LoadImageSamples(scene);
  const FitResult direct =
      FitMaterial(BuildFitData(images.scene, images.samples, ShadingModel::kBlinnPhong), options);
  EXPECT_EQ(WithoutTiming(FitResultToJson(fit.result)), WithoutTiming(FitResultToJson(direct)));
}

TEST(FitScene, SamplesAndImagesAreAppended) {
  const Scene scene = ReadScene(fs::path(PHONGFIT_SOURCE_DIR) / "data" / "images" / "scene.json");
  const ImageSamples images = LoadImageSamples(scene);
  // The image rows again, as a CSV of the same scene would give them.
  const SampleSet& csv = images.samples;
  const SceneFitData data = BuildSceneFitData(scene, &csv, ShadingModel::kBlinnPhong, 1);
  EXPECT_EQ(data.data.size(), 2 * images.samples.size());
  ASSERT_TRUE(data.image_stats.has_value());
}

TEST(FitScene, NeitherSamplesNorImagesIsAnError) {
  Scene scene = SphereScene({PointLight(2, 3, 4)});
  scene.file = "lonely.json";
  try {
    BuildSceneFitData(scene, nullptr, ShadingModel::kBlinnPhong, 1);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "lonely.json: the scene names neither samples nor images");
  }
}

}  // namespace
}  // namespace phongfit

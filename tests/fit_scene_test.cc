// FitScene (include/phongfit/fit/fit_scene.h): a scene's samples and images turned into one fit,
// the same fit as FitMaterial on the data built by hand, with the image statistics in its JSON.
// That both CLI paths (one scene, several) write the same file through it: fit_batch_test.cc.
#include "phongfit/fit/fit_scene.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "phongfit/core/error.h"
#include "phongfit/core/shading.h"
#include "phongfit/core/synth.h"
#include "test_util.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;
using testing::ExpectSameData;
using testing::MakeMaterial;
using testing::PointLight;
using testing::SphereScene;

// The JSON without what depends on the clock.
nlohmann::json WithoutTiming(nlohmann::json json) {
  json["fit"].erase("seconds");
  if (json["fit"].contains("images")) json["fit"]["images"].erase("seconds");
  return json;
}

Scene TwoLightScene() {
  return SphereScene({PointLight(2, 3, 4), PointLight(-4, 1, 6, {0.9, 0.7, 0.5})});
}

// 3000 samples of the scene with 1% noise.
SampleSet NoisySamples(const Scene& scene) {
  SynthOptions synth;
  synth.num_samples = 3000;
  synth.noise = 0.01;
  return Synthesize(scene, MakeMaterial(40.0), synth);
}

TEST(FitScene, SamplesGiveTheFitOfTheirData) {
  const Scene scene = TwoLightScene();
  const SampleSet samples = NoisySamples(scene);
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

// The views are loaded a thread's worth at a time and appended to the fit data: the rows, their
// order (by light, stably) and the statistics are those of one load of every view, to the bit,
// for any number of threads (batches of 1 to 4 views of 6, the last one short) and with the
// views' lights out of order (the rows must be sorted across batches).
TEST(FitScene, ViewsLoadedInBatchesGiveTheRowsOfOneLoad) {
  for (bool reversed : {false, true}) {
    Scene scene = ReadScene(fs::path(PHONGFIT_SOURCE_DIR) / "data" / "images" / "scene.json");
    std::vector<ImageView>& views = scene.images->views;
    if (reversed) std::reverse(views.begin(), views.end());
    const ImageSamples images = LoadImageSamples(scene);
    const FitData one_load = BuildFitData(images.scene, images.samples, ShadingModel::kPhong);
    nlohmann::json stats = ImageLoadStatsToJson(images.stats, *scene.images);
    stats.erase("seconds");
    for (int threads = 1; threads <= 4; ++threads) {
      SCOPED_TRACE(std::to_string(threads) + " threads" + (reversed ? ", views reversed" : ""));
      const SceneFitData batched =
          BuildSceneFitData(scene, std::nullopt, ShadingModel::kPhong, threads);
      ExpectSameData(batched.data, one_load);
      ASSERT_TRUE(batched.image_stats.has_value());
      nlohmann::json batched_stats = ImageLoadStatsToJson(*batched.image_stats, *scene.images);
      batched_stats.erase("seconds");
      EXPECT_EQ(batched_stats, stats);
    }
  }
}

// A view that cannot be read is named by its index in the scene, in whichever batch it is read.
TEST(FitScene, AnUnreadableViewIsNamedByItsIndexInTheScene) {
  Scene scene = ReadScene(fs::path(PHONGFIT_SOURCE_DIR) / "data" / "images" / "scene.json");
  scene.images->views[4].file = scene.images->views[4].file.parent_path() / "absent.png";
  try {
    BuildSceneFitData(scene, std::nullopt, ShadingModel::kBlinnPhong, 2);
    FAIL() << "an absent view was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("images.views[4].file"), std::string::npos) << e.what();
  }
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

// The columns of `samples` as a SampleView into their own vectors (glm::dvec3: stride 24).
SampleView ViewOf(const SampleSet& samples) {
  SampleView view;
  view.size = samples.size();
  view.light32 = {samples.light.data(), sizeof(int32_t)};
  auto vec3 = [](const std::vector<glm::dvec3>& v, StridedColumn<double>* x,
                 StridedColumn<double>* y, StridedColumn<double>* z) {
    *x = {&v[0].x, sizeof(glm::dvec3)};
    *y = {&v[0].y, sizeof(glm::dvec3)};
    *z = {&v[0].z, sizeof(glm::dvec3)};
  };
  vec3(samples.position, &view.px, &view.py, &view.pz);
  vec3(samples.normal, &view.nx, &view.ny, &view.nz);
  view.r = {&samples.value[0][0], sizeof(Rgb)};
  view.g = {&samples.value[0][1], sizeof(Rgb)};
  view.b = {&samples.value[0][2], sizeof(Rgb)};
  if (!samples.viewer.empty()) vec3(samples.viewer, &view.vx, &view.vy, &view.vz);
  if (!samples.weight.empty()) view.weight = {samples.weight.data(), sizeof(double)};
  return view;
}

TEST(FitScene, AViewOfTheSamplesGivesTheSameFitToTheBit) {
  const Scene scene = TwoLightScene();
  SampleSet samples = NoisySamples(scene);
  // Weights (one of them 0: dropped) and a per-row viewer, so that every column is read.
  for (size_t i = 0; i < samples.size(); ++i) {
    samples.weight.push_back(i % 11 == 0 ? 0.0 : 1.0 + 0.001 * static_cast<double>(i % 7));
    samples.viewer.emplace_back(0.0, 0.0, 5.0);
  }
  // The view normalises the (unit) normals again as it reads them, as the CSV reader does: give
  // the SampleSet path the same normals.
  SampleSet renormalised = samples;
  for (glm::dvec3& n : renormalised.normal) ASSERT_TRUE(NormalizeNormal(glm::dvec3(n), &n));

  FitOptions options;
  options.num_threads = 2;
  const SceneFit from_set = FitScene(scene, &renormalised, ShadingModel::kBlinnPhong, options);
  const SceneFit from_view = FitScene(scene, ViewOf(samples), ShadingModel::kBlinnPhong, options);
  EXPECT_EQ(WithoutTiming(SceneFitToJson(from_view, scene)),
            WithoutTiming(SceneFitToJson(from_set, scene)));
  EXPECT_EQ(from_view.result.dropped, (samples.size() + 10) / 11);

  const Material material = MakeMaterial(40.0);
  const std::vector<Rgb> rendered = RenderSampleView(scene, material, ViewOf(samples));
  RenderSamples(scene, material, &renormalised);
  ASSERT_EQ(rendered.size(), renormalised.size());
  for (size_t i = 0; i < rendered.size(); ++i) EXPECT_EQ(rendered[i], renormalised.value[i]) << i;
}

TEST(FitScene, PerPixelFitRefusesViewsWithCamerasOfTheirOwn) {
  Scene scene = ReadScene(fs::path(PHONGFIT_SOURCE_DIR) / "data" / "images" / "scene.json");
  Camera moved = scene.images->camera;
  moved.center += glm::dvec3(0.5, 0.0, 0.0);
  scene.images->views[1].camera = moved;
  VaryingParameters vary;
  vary.kd = true;
  try {
    FitSceneVarying(scene, ShadingModel::kBlinnPhong, FitOptions(), vary);
    FAIL() << "no error";
  } catch (const InputError& e) {
    // Pixel maps are refused, naming texture space as the way out.
    EXPECT_NE(std::string(e.what()).find("images: per-pixel maps need one camera for all views"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("--map-size"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace phongfit

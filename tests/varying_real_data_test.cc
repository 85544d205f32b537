// The per-pixel fit on real photographs of painted objects (../shared/data/uw-objects, read from
// beside the project, never copied into it; skipped where absent): fitted on the odd views with
// the normals estimated from them (normal_gt_odd.txt), it predicts the even views, which it never
// saw, far better than one material does, and as well as the independent per-pixel fit in the
// data's README (held-out relative RMS about 0.11 for rock, 0.12 for buddha).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "phongfit/core/prediction_error.h"
#include "phongfit/fit/fit_scene.h"
#include "phongfit/image/diligent.h"
#include "phongfit/image/image_scene.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;

const fs::path kData = fs::path(PHONGFIT_SOURCE_DIR "/../shared/data/uw-objects");

Scene Import(const std::string& object, DiligentImportOptions::Views views,
             const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "phongfit_varying_real_data_test";
  fs::create_directories(dir);
  DiligentImportOptions options;
  options.views = views;
  options.normals_file = "normal_gt_odd.txt";
  const fs::path file = dir / (object + "_" + name + ".json");
  return SceneFromJson(ImportDiligent(kData / object, file, options), file);
}

// Held-out relative RMS of the uniform and the per-pixel fit; `usable` gets the fit's verdict.
void HeldOut(const std::string& object, double* uniform, double* varying, bool* usable,
             std::string* why) {
  const Scene odd = Import(object, DiligentImportOptions::Views::kOdd, "odd");
  const Scene even = Import(object, DiligentImportOptions::Views::kEven, "even");
  FitOptions options;
  VaryingParameters vary;
  vary.kd = true;
  const SceneVaryingFit fit = FitSceneVarying(odd, ShadingModel::kBlinnPhong, options, vary);
  *usable = fit.result.usable;
  *why = fit.result.unusable_reason;
  EXPECT_EQ(fit.result.pixels_fitted, fit.result.pixels);
  const ImageSamples held_out = LoadImageSamples(even);
  const std::vector<Rgb> with_maps = PredictSamples(
      held_out.scene, held_out.samples, fit.result.material, fit.result.maps, held_out.pixel);
  const std::vector<Rgb> one =
      PredictSamples(held_out.scene, held_out.samples, fit.result.uniform.material);
  *varying = ComputePredictionError(held_out.samples, with_maps).relative_rms;
  *uniform = ComputePredictionError(held_out.samples, one).relative_rms;
  std::printf("%s: held-out relative rms %.4f (one material %.4f)\n", object.c_str(), *varying,
              *uniform);
}

#define SKIP_WITHOUT_DATA()                                           \
  if (!fs::exists(kData / "rock" / "normal_gt_odd.txt")) {            \
    GTEST_SKIP() << "uw-objects data not found at " << kData.string() \
                 << " (see /work/shared/data/uw-objects/README.md)";  \
  }

// The bounds are the README's figures to their last digit, half a unit up (measured here: rock
// 0.1112, buddha 0.1194; one material 0.291 and 0.217).
TEST(VaryingRealData, RockPredictsItsHeldOutViews) {
  SKIP_WITHOUT_DATA();
  double uniform = 0.0, varying = 0.0;
  bool usable = false;
  std::string why;
  HeldOut("rock", &uniform, &varying, &usable, &why);
  EXPECT_TRUE(usable) << why;
  EXPECT_LT(varying, 0.115);
  EXPECT_GT(uniform, 2.5 * varying);
}

TEST(VaryingRealData, BuddhaPredictsItsHeldOutViews) {
  SKIP_WITHOUT_DATA();
  double uniform = 0.0, varying = 0.0;
  bool usable = true;
  std::string why;
  HeldOut("buddha", &uniform, &varying, &usable, &why);
  // The glaze's lobe goes to the broadest shininess, 0.01 (from every start of the multi-start:
  // the lowest cost is on the bound), where it is a near-constant offset per light that absorbs
  // the photographs' non-linearity (the data's README: I ∝ (N·L)^0.88). The width is then not
  // measured and the fit says so, as the uniform fit does; its predictions are still good.
  EXPECT_FALSE(usable);
  EXPECT_NE(why.find("lower bound"), std::string::npos) << why;
  EXPECT_LT(varying, 0.125);
  EXPECT_GT(uniform, 1.6 * varying);
}

}  // namespace
}  // namespace phongfit

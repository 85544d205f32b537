// The per-pixel fit on real photographs of painted objects (../shared/data/uw-objects, read from
// beside the project, never copied into it; skipped where absent): fitted on the odd views with
// the normals estimated from them (normal_gt_odd.txt), it predicts the even views, which it never
// saw, far better than one material does, and as well as the independent per-pixel fit in the
// data's README (held-out relative RMS about 0.11 for rock, 0.12 for buddha).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "phongfit/core/prediction_error.h"
#include "phongfit/core/shading.h"
#include "phongfit/fit/fit_scene.h"
#include "phongfit/fit/varying_fit.h"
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

// The round trip on a real normal map: rock's odd views as the importer reads them (its normals,
// lights, mask and excluded pixels), their values replaced by the model's, rendered from a
// checker kd and ks. Every pixel the fit marks as determined gets back its own values to 1e-6,
// and the shared parameters theirs; a pixel that keeps the shared ks is one whose samples show
// too little of the highlight, never one that had it wrong.
struct Truth {
  Material shared;
  MaterialMaps maps;
};

// A checker kd over the pixels; a checker ks where the pixel's samples clearly show its highlight
// (4 samples with the lobe at ≥ 0.1 of its peak, and 1 − ρ² ≥ 0.01 for its kd and ks columns: ten
// times the fit's own thresholds, 3 and 1e-3), the shared ks elsewhere. A pixel whose highlight
// the samples hardly show has no ks of its own to recover, and one given a ks of its own there
// would be data that the model with a shared ks cannot explain (its kd would absorb the
// difference); between the margins both choices of the fit are exact.
Truth CheckerOn(const ImageSamples& images) {
  Truth truth;
  truth.shared.kd = {0.5, 0.4, 0.3};
  truth.shared.ks = {0.3, 0.35, 0.25};
  truth.shared.shininess = 6.0;  // broad: most pixels show the highlight in 3 of the 6 views
  truth.maps.width = images.stats.width;
  truth.maps.height = images.stats.height;
  const size_t n = truth.maps.NumPixels();
  struct Columns {
    int highlights = 0;
    Rgb uu{}, vv{}, uv{};
  };
  std::vector<Columns> columns(n);
  for (size_t i = 0; i < images.samples.size(); ++i) {
    SampleGeometry g;
    if (!ComputeSampleGeometry(images.scene, images.samples, i, ShadingModel::kBlinnPhong, &g)) {
      continue;
    }
    const SampleLighting lighting = LightingOf(images.scene, images.samples.light[i]);
    const double lobe = std::pow(g.spec_base, truth.shared.shininess);
    Columns& pixel = columns[images.pixel[i]];
    const double w = images.samples.Weight(i);
    bool specular = false;
    for (int c = 0; c < 3; ++c) {
      const double u = g.n_dot_l * lighting.diffuse[c], v = lobe * lighting.specular[c];
      pixel.uu[c] += w * u * u;
      pixel.vv[c] += w * v * v;
      pixel.uv[c] += w * u * v;
      specular = specular || lighting.specular[c] > 0.0;
    }
    if (specular && lobe >= 0.1) ++pixel.highlights;
  }
  truth.maps.kd.resize(n);
  truth.maps.ks.resize(n);
  size_t own = 0;
  for (size_t p = 0; p < n; ++p) {
    const int row = static_cast<int>(p) / truth.maps.width;
    const int col = static_cast<int>(p) % truth.maps.width;
    const bool odd = ((row / 7) + (col / 7)) % 2 == 1;      // 7-pixel squares of kd
    const bool shiny = ((row / 23) + (col / 23)) % 2 == 1;  // 23-pixel squares of ks
    const double ramp = static_cast<double>(col) / truth.maps.width;
    truth.maps.kd[p] = odd ? Rgb{0.7, 0.2 + 0.3 * ramp, 0.1} : Rgb{0.15, 0.5, 0.3 + 0.5 * ramp};
    bool separate = columns[p].highlights >= 4;
    for (int c = 0; c < 3 && separate; ++c) {
      const Columns& k = columns[p];
      separate = k.uv[c] * k.uv[c] <= (1.0 - 1e-2) * k.uu[c] * k.vv[c];
    }
    truth.maps.ks[p] = !separate ? truth.shared.ks
                       : shiny   ? Rgb{0.6, 0.5, 0.7}
                                 : Rgb{0.1, 0.2, 0.15};
    own += separate;
  }
  std::printf("the truth: %zu of %zu pixels with a ks of their own\n", own, n);
  return truth;
}

double Relative(double fitted, double truth) {
  return std::abs(fitted - truth) / std::max(std::abs(truth), 1e-300);
}

// Fits `images` with their values rendered from `truth` (kd per pixel; ks per pixel where the
// truth has a ks map) and checks what came back.
void ExpectRoundTrip(ImageSamples images, const Truth& truth) {
  const bool vary_ks = !truth.maps.ks.empty();
  images.samples.value =
      PredictSamples(images.scene, images.samples, truth.shared, truth.maps, images.pixel);
  const PixelFitData data =
      BuildPixelFitData(images.scene, images.samples, images.pixel, images.stats.width,
                        images.stats.height, ShadingModel::kBlinnPhong, 2);
  FitOptions options;
  options.num_threads = 2;
  VaryingParameters vary;
  vary.kd = true;
  vary.ks = vary_ks;
  const VaryingFitResult fit = FitVaryingMaterial(data, options, vary);
  ASSERT_TRUE(fit.usable) << fit.unusable_reason;
  EXPECT_EQ(fit.pixels_fitted, fit.pixels);  // every pixel is lit in some view
  EXPECT_LT(Relative(fit.material.shininess, truth.shared.shininess), 1e-6);
  if (!vary_ks) {
    for (int c = 0; c < 3; ++c) EXPECT_LT(Relative(fit.material.ks[c], truth.shared.ks[c]), 1e-6);
  }
  double worst_kd = 0.0, worst_ks = 0.0;
  size_t own_ks = 0;
  for (size_t p = 0; p < fit.maps.NumPixels(); ++p) {
    if (!(fit.maps.fitted[p] & MaterialMaps::kFittedKd)) continue;
    for (int c = 0; c < 3; ++c) {
      worst_kd = std::max(worst_kd, Relative(fit.maps.kd[p][c], truth.maps.kd[p][c]));
    }
    if (!vary_ks || !(fit.maps.fitted[p] & MaterialMaps::kFittedKs)) continue;
    ++own_ks;
    for (int c = 0; c < 3; ++c) {
      worst_ks = std::max(worst_ks, Relative(fit.maps.ks[p][c], truth.maps.ks[p][c]));
    }
  }
  std::printf("%s: %zu pixels, %zu with their own ks; worst relative error kd %.2e, ks %.2e\n",
              vary_ks ? "kd,ks" : "kd", fit.pixels_fitted, own_ks, worst_kd, worst_ks);
  EXPECT_LT(worst_kd, 1e-6);
  EXPECT_LT(worst_ks, 1e-6);
  if (vary_ks) EXPECT_GT(own_ks, fit.pixels_fitted / 2);
}

TEST(VaryingRealData, RecoversMapsOnARealNormalMap) {
  SKIP_WITHOUT_DATA();
  const ImageSamples images =
      LoadImageSamples(Import("rock", DiligentImportOptions::Views::kOdd, "odd"));
  Truth truth = CheckerOn(images);
  {
    SCOPED_TRACE("kd per pixel, one ks");
    Truth kd_only = truth;
    kd_only.maps.ks.clear();
    ExpectRoundTrip(images, kd_only);
  }
  {
    SCOPED_TRACE("kd and ks per pixel");
    ExpectRoundTrip(images, truth);
  }
}

}  // namespace
}  // namespace phongfit

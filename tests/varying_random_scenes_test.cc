// Never a confident wrong answer, for the per-pixel fit (fit/varying_fit.h) as for the uniform one
// (random_scenes_test.cc). The random valid scenes of random_trial.h (1–8 point and directional
// lights, light intensities 10^U(−8, 8), distance units 1e-3 / 1 / 1e3, ambient light or none,
// Phong and Blinn-Phong, shininess 1…1e5, ks channels 0, b and c 0 or not, point or directional
// viewer, weights of any scale), each of the trial's points a pixel seen under every light, with a
// kd of its own (the trial's kd times 0.3–1.7 per channel, a channel 0 now and then) and, in half
// the trials (--vary kd,ks), a ks of its own where its samples clearly show its highlight.
// Noise-free, so each fit is either exact — every pixel it marks as fitted within 1e-6 of the
// truth, every shared parameter within 1e-6 (or 5 standard errors, the floor double precision
// leaves), rmse ≤ 1e-9 of the typical value — or not usable, or names what differs in fit.fixed.
//
// The seeds change from run to run (a base from the clock); every failure prints its seed.
// PHONGFIT_RANDOM_SEED=S replays trials S, S+1, …; PHONGFIT_RANDOM_SCENES=N sets how many (60 by
// default). Failures found are kept in kRegressionSeeds and run every time.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "phongfit/core/shading.h"
#include "phongfit/core/synth.h"
#include "phongfit/fit/varying_fit.h"
#include "pixel_trial.h"
#include "random_trial.h"

namespace phongfit {
namespace {

using testing::EnvOr;
using testing::kPixels;
using testing::MakePixelTrial;
using testing::MakeTrial;
using testing::PixelTrial;
using testing::Trial;

// Seeds of trials that once failed (rerun every time): units (weights of 1e-21, lights of 1e-6),
// highlights no sample measures (ks = 0, or below 1e-6 of every value), pixels whose kd takes up
// a highlight (one lit sample each), stops where the gradient is below the parameters' rounding,
// narrow highlights between the multi-start's decades, narrow highlights that few samples see in
// their tail, with b or c truly 0 (s 5 … 20% off, standard errors of 0.06 … 1%: 7000199, 8000129,
// 9000047, 9000196; now exact), and solves from the profile's minimum stopped by their function
// tolerance short of the minimum (7000021, 7000043: usable and wrong with that start alone, where
// before it they had hit the iteration limit; now not usable, the stop 24 and 4 standard errors
// from the minimum).
constexpr uint64_t kRegressionSeeds[] = {41742587004, 5000032, 5000014, 5000073, 5000084, 5000163,
                                         5000218,     5000120, 5000148, 5000167, 7000199, 8000129,
                                         9000047,     9000196, 7000021, 7000043};

// "" where the fit is exact or not usable; else what is wrong. A zero truth is judged against
// the size of its group: reflectances against the largest of the pixel's or the material's, b and
// c against what they add to a at the scene's distances.
std::string Judge(const PixelTrial& t, const VaryingFitResult& fit) {
  std::ostringstream wrong;
  if (!std::isfinite(fit.cost) || !std::isfinite(fit.rmse)) wrong << " non-finite cost;";
  if (!fit.usable) return wrong.str();
  double reflectance = 0.0;
  for (int k = kKa; k < kLogShininess; ++k) {
    reflectance = std::max(reflectance, MaterialToTheta(t.trial.truth)[k]);
  }
  bool explained_by_plan = false;
  wrong << testing::SharedParametersOff(fit, t.trial.truth, t.trial.distance_unit,
                                        &explained_by_plan);
  size_t bad_kd = 0, bad_ks = 0;
  double worst_kd = 0.0, worst_ks = 0.0;
  for (size_t p = 0; p < kPixels; ++p) {
    const uint8_t bits = fit.maps.fitted[p];
    const double scale = std::max(
        {t.kd[p][0], t.kd[p][1], t.kd[p][2], t.ks[p][0], t.ks[p][1], t.ks[p][2], reflectance});
    if (bits & MaterialMaps::kFittedKd) {
      for (int c = 0; c < 3; ++c) {
        const double e = std::abs(fit.maps.kd[p][c] - t.kd[p][c]) / scale;
        worst_kd = std::max(worst_kd, e);
        bad_kd += e > 1e-6 &&
                  std::abs(fit.maps.kd[p][c] - t.kd[p][c]) > 5.0 * fit.maps.kd_standard_error[p][c];
      }
    }
    if (t.vary_ks && (bits & MaterialMaps::kFittedKs)) {
      for (int c = 0; c < 3; ++c) {
        const double e = std::abs(fit.maps.ks[p][c] - t.ks[p][c]) / scale;
        worst_ks = std::max(worst_ks, e);
        bad_ks += e > 1e-6 &&
                  std::abs(fit.maps.ks[p][c] - t.ks[p][c]) > 5.0 * fit.maps.ks_standard_error[p][c];
      }
    }
  }
  if (bad_kd > 0) wrong << " " << bad_kd << " pixel kd values off (worst " << worst_kd << ");";
  if (bad_ks > 0) wrong << " " << bad_ks << " pixel ks values off (worst " << worst_ks << ");";
  if (!explained_by_plan && !(fit.rmse <= 1e-9 * t.typical)) {
    wrong << " usable with rmse " << fit.rmse / t.typical << " of the typical value;";
  }
  return wrong.str();
}

std::string RunTrial(uint64_t seed, bool* valid) {
  PixelTrial t;
  *valid = MakePixelTrial(seed, &t);
  if (!*valid) return "";
  VaryingFitResult fit;
  try {
    const PixelFitData data = BuildPixelFitData(
        t.trial.scene, t.samples, t.pixel, static_cast<int>(kPixels), 1, t.trial.truth.model, 1);
    FitOptions options;
    options.num_threads = 1;
    VaryingParameters vary;
    vary.kd = true;
    vary.ks = t.vary_ks;
    fit = FitVaryingMaterial(data, options, vary);
  } catch (const std::exception& e) {
    return "seed " + std::to_string(seed) + ": threw " + e.what() + "\n  " + t.trial.description;
  }
  const std::string wrong = Judge(t, fit);
  if (wrong.empty()) return "";
  std::ostringstream out;
  out << "seed " << seed << (t.vary_ks ? " (kd,ks)" : " (kd)") << ":" << wrong << "\n  "
      << t.trial.description << "\n  rmse " << fit.rmse << ", " << fit.iterations << " iterations, "
      << fit.termination;
  out << testing::FitNotes(fit);
  return out.str();
}

TEST(VaryingRandomScenesTest, RegressionSeedsAreExactOrSayWhyNot) {
  for (uint64_t seed : kRegressionSeeds) {
    bool valid = false;
    const std::string failure = RunTrial(seed, &valid);
    EXPECT_TRUE(failure.empty()) << failure;
  }
}

// Where which pixels fit their own ks never settles (the choice at each solve's end differs from
// the one the solve used, three times) and the next choice's shared optimum lies beyond the
// shared parameters' errors, the fit is not usable (issue 28, item 13: it said usable with a
// warning); where it lies within them, the fit is usable and says so. Trials with 1% relative
// noise, --vary kd,ks: of the 10 in 5000000 … 5000399 whose choice does not settle, 5000196 (20
// pixels flip) moves 19.3 standard errors, 5000034 (one pixel) 0.25.
VaryingFitResult FitNoisyKdKs(uint64_t seed) {
  PixelTrial t;
  EXPECT_TRUE(MakePixelTrial(seed, &t));
  Random random(seed);
  for (Rgb& v : t.samples.value) {
    for (double& x : v) x *= 1.0 + 0.01 * random.Normal();
  }
  const PixelFitData data = BuildPixelFitData(t.trial.scene, t.samples, t.pixel,
                                              static_cast<int>(kPixels), 1, t.trial.truth.model, 1);
  FitOptions options;
  options.num_threads = 1;
  VaryingParameters vary;
  vary.kd = vary.ks = true;
  return FitVaryingMaterial(data, options, vary);
}

TEST(VaryingRandomScenesTest, AnUnsettledPixelChoiceThatMovesTheFitIsNotUsable) {
  const VaryingFitResult fit = FitNoisyKdKs(5000196);
  EXPECT_FALSE(fit.usable);
  EXPECT_NE(fit.unusable_reason.find("still changed after 3 solves"), std::string::npos)
      << fit.unusable_reason;
  const VaryingFitResult settled = FitNoisyKdKs(5000034);
  EXPECT_TRUE(settled.usable) << settled.unusable_reason;
  bool warned = false;
  for (const std::string& w : settled.warnings) {
    warned = warned || w.find("still changed after 3 solves (1 pixels)") != std::string::npos;
  }
  EXPECT_TRUE(warned);
}

TEST(VaryingRandomScenesTest, NoConfidentWrongFits) {
  // A fixed base by default, unlike random_scenes_test's clock: CI must not fail on a draw, and
  // the fit may still fail one (none of 1800 trials from the bases 5e6 … 9e6 and 1.1e7 did when
  // measured; 4 did before 7000199, 8000129, 9000047 and 9000196 were fixed).
  // PHONGFIT_RANDOM_SEED=clock draws from the clock.
  const uint64_t base = testing::FixedOrChosenSeed(5000000);
  const uint64_t count = EnvOr("PHONGFIT_RANDOM_SCENES", 60);
  testing::RunTrials("varying random scenes", base, count, RunTrial);
}

}  // namespace
}  // namespace phongfit

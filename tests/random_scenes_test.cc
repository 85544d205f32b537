// Never a confident wrong answer. Random valid scenes with noise-free samples (1–8 point and
// directional lights, coloured lights with their own specular colours, light intensities
// 10^U(−8, 8) with the material scaled inversely, distance units 1e-3 / 1 / 1e3, ambient light or
// none, Phong and Blinn-Phong, shininess log-uniform in 1…1e5, ks channels and whole ks exactly 0,
// b and c 0 or not, point or directional viewer, weights of any scale): each fit is either exact
// (every parameter within 1e-6 relative, rmse ≤ 1e-9 of the typical value) or names every
// parameter that differs in fit.fixed, fit.unconstrained or fit.warnings — and then a usable fit
// may only differ where its plan left a parameter out on purpose (fit.fixed).
//
// The seeds change from run to run (a base seed from the clock; the scale test's is fixed, see
// there); every failure prints its seed.
// PHONGFIT_RANDOM_SEED=S replays trials S, S+1, …; PHONGFIT_RANDOM_SCENES=N sets how many (300 by
// default), PHONGFIT_RANDOM_SAMPLES=M the samples a scene (3000), PHONGFIT_TRACE=1 prints each
// fit's stages and Ceres' iterations (FitOptions::trace), PHONGFIT_RANDOM_LOSS=huber|cauchy fits
// with that loss. Every failure found is kept in
// kRegressionSeeds and runs every time.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <glm/geometric.hpp>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "estimate_uncertainty.h"
#include "phongfit/core/error.h"
#include "phongfit/core/shading.h"
#include "phongfit/core/synth.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_data.h"
#include "random_trial.h"
#include "test_util.h"

namespace phongfit {
namespace {

using testing::EnvOr;
using testing::MakeTrial;
using testing::Trial;

// Seeds of trials that once failed (kept so that they are rerun every time).
constexpr uint64_t kRegressionSeeds[] = {1003, 1009, 1024, 1037, 1056, 1061, 1078, 1099, 1147, 1210,
                                         1214, 1221, 1298, 5231, 5293, 9009, 9184, 20557, 22468,
                                         40209,
                                         // .ci/sanitize, 2026-12-15: kd 4.6× low, not named
                                         437000191203,
                                         // CI, 2026-12-23: s 0.034 (truth 17008), usable; the
                                         // bound's search beat the exact fit on the sign of a
                                         // rounding-level gradient (solve.cc SolveOnBounds)
                                         755836804012,
                                         // 2026-12-23: not usable, kd.r 1.8e-6 off, not named;
                                         // the refit with ks.r held at 0 reached 1e-30 but was
                                         // refused on the sign of a rounding-level gradient
                                         11000211,
                                         // 2026-12-23: usable, rmse 2.5e-8 of the values, ks 3×
                                         // its truth: stopped on the parameter tolerance while
                                         // crawling (post_fit_checks.cc CheckStopDistance)
                                         12001186,
                                         // 2026-12-23: usable, s 0.28 (truth 35373): the
                                         // search's best start was never freed (multi_start.cc)
                                         121004191};

// ... and of trials with fewer samples than the default (seed, samples).
constexpr std::pair<uint64_t, size_t> kRegressionSeedsWithSamples[] = {
    // 2026-12-23: usable, rmse 1e-7 of the values: c on its bound in the user's gauge, Levenberg-
    // Marquardt's steps cut short by the box (post_fit_checks.cc RefitOnBounds)
    {73000885, 40},
    // 2026-12-23: usable, rmse 1.2e-9 of the values, s and ks named as not determined: the
    // truth's highlight (s = 74276) is below 1e-6 of every value, the fit's threshold of
    // visibility (Judge allows that highlight's residual)
    {73004016, 40}};

// Where the fit names parameter `index`: in fit.fixed (the plan left it out, with a reason), in
// fit.unconstrained (the data do not determine it), in a warning, or nowhere.
enum class Naming { kNowhere, kWarning, kUnconstrained, kFixed };

Naming Named(const FitResult& result, int index) {
  for (const auto& [i, why] : result.fixed) {
    if (i == index) return Naming::kFixed;
  }
  for (const auto& [i, why] : result.unconstrained) {
    if (i == index) return Naming::kUnconstrained;
  }
  const std::string name = ParameterName(index);
  for (const std::string& w : result.warnings) {
    if (w.find(name) != std::string::npos) return Naming::kWarning;
  }
  return Naming::kNowhere;
}

// "" where the fit is exact or honest about what differs; else what is wrong. Exact: every
// parameter the fit says it determined within 1e-6 relative and the rmse within 1e-9 of the
// typical value (beyond a highlight too faint for the fit to see, where it says so: below). Honest:
// every parameter that differs is named; a usable fit may differ only in parameters it did not
// determine (fit.unconstrained: they change no value) or left out on purpose (fit.fixed, with the
// reason).
std::string Judge(const Trial& trial, const FitResult& result) {
  const auto fitted = MaterialToTheta(result.material);
  const auto truth = MaterialToTheta(trial.truth);
  // A zero truth is judged against the size its group has: reflectances against the largest
  // reflectance, b and c against what they add to a at the scene's distances.
  double reflectance = 0.0;
  for (int k = kKa; k < kLogShininess; ++k) reflectance = std::max(reflectance, truth[k]);
  const double unit = trial.distance_unit;
  std::ostringstream wrong;
  bool explained_by_plan = false;
  for (int k = 0; k < kNumParameters; ++k) {
    double f = fitted[k], t = truth[k];
    if (k == kLogShininess) f = std::exp(f), t = std::exp(t);
    double reference = std::abs(t);
    if (k < kLogShininess) reference = std::max(reference, reflectance);
    if (k == kAttLinear) reference = std::max(reference, 1.0 / unit);
    if (k == kAttQuadratic) reference = std::max(reference, 1.0 / (unit * unit));
    if (k == kAttConstant) reference = 1.0;
    const double error = std::abs(f - t) / reference;
    if (!(error > 1e-6)) continue;
    // Beyond 1e-6 yet within 5 of the fit's standard errors: determined only that well in
    // double precision (the standard errors have a floor at the rounding of the residuals,
    // uncertainty.cc), and the fit says so.
    double se = INFINITY;
    for (const auto& [i, e] : result.uncertainty.standard_error) {
      if (i == k) se = e;
    }
    const double off = k == kLogShininess ? std::abs(fitted[k] - truth[k]) : std::abs(f - t);
    if (off <= 5.0 * se) continue;
    const Naming naming = Named(result, k);
    explained_by_plan = explained_by_plan || naming == Naming::kFixed;
    if (naming == Naming::kNowhere) {
      wrong << " " << ParameterName(k) << " " << f << " (truth " << t << ") not named;";
    } else if (result.usable && naming == Naming::kWarning) {
      wrong << " " << ParameterName(k) << " " << f << " (truth " << t
            << ") usable though only warned about;";
    }
  }
  double sum_sq = 0.0;
  for (const Rgb& v : trial.samples.value) {
    for (double x : v) sum_sq += (x / trial.light_scale) * (x / trial.light_scale);
  }
  const double typical = trial.light_scale * std::sqrt(sum_sq / (3.0 * trial.samples.size()));
  // A highlight no sample shows above the fit's threshold of visibility (kVisibleHighlight of
  // the value) is one the fit rightly calls undetermined, and where it says so (the shininess
  // named), it may leave that highlight unexplained, and nothing more: its rmse may exceed the
  // exact fit's by the highlight's own rms, measured as the fit measures its rmse.
  double invisible_highlight = 0.0;
  if (Named(result, kLogShininess) != Naming::kNowhere) {
    SampleSet without = trial.samples;
    Material matte = trial.truth;
    matte.ks = {0.0, 0.0, 0.0};
    RenderSamples(trial.scene, matte, &without);
    bool visible = false;
    double sum_w_sq = 0.0, sum_w = 0.0;
    for (size_t i = 0; i < without.size(); ++i) {
      const double w = trial.samples.Weight(i);
      for (int c = 0; c < 3; ++c) {
        const double highlight = trial.samples.value[i][c] - without.value[i][c];
        visible = visible || std::abs(highlight) > kVisibleHighlight * trial.samples.value[i][c];
        sum_w_sq += w * highlight * highlight;
      }
      sum_w += w;
    }
    if (!visible && sum_w > 0.0) invisible_highlight = std::sqrt(sum_w_sq / (3.0 * sum_w));
  }
  if (result.usable && !explained_by_plan &&
      !(result.rmse <= 1e-9 * typical + invisible_highlight)) {
    wrong << " usable with rmse " << result.rmse / typical << " of the typical value;";
  }
  if (!std::isfinite(result.cost) || !std::isfinite(result.rmse)) wrong << " non-finite cost;";
  return wrong.str();
}

// Runs one seed's trial with `num_samples` samples (0: PHONGFIT_RANDOM_SAMPLES, or 3000); returns
// "" on success, else a message with the seed.
std::string RunTrial(uint64_t seed, bool* valid, size_t num_samples = 0) {
  Trial trial;
  if (num_samples == 0) num_samples = EnvOr("PHONGFIT_RANDOM_SAMPLES", 3000);
  *valid = MakeTrial(seed, num_samples, &trial);
  if (!*valid) return "";
  FitOptions options;
  options.num_threads = 1;
  options.trace = std::getenv("PHONGFIT_TRACE") != nullptr;
  if (const char* loss = std::getenv("PHONGFIT_RANDOM_LOSS")) options.loss = *ParseLossType(loss);
  FitResult result;
  try {
    result = FitMaterial(BuildFitData(trial.scene, trial.samples, trial.truth.model), options);
  } catch (const std::exception& e) {
    return "seed " + std::to_string(seed) + ": threw " + e.what() + "\n  " + trial.description;
  }
  const std::string wrong = Judge(trial, result);
  if (wrong.empty()) return "";
  std::ostringstream out;
  out << "seed " << seed << (result.usable ? " (usable)" : " (not usable)") << ":" << wrong
      << "\n  " << trial.description << "\n  rmse " << result.rmse << ", termination "
      << result.termination;
  for (const auto& [index, why] : result.fixed) {
    out << "\n  fixed: " << ParameterName(index) << ": " << why;
  }
  for (const std::string& w : result.warnings) out << "\n  warning: " << w;
  return out.str();
}

TEST(RandomScenesTest, RegressionSeedsAreExactOrSayWhyNot) {
  for (uint64_t seed : kRegressionSeeds) {
    bool valid = false;
    const std::string failure = RunTrial(seed, &valid);
    EXPECT_TRUE(failure.empty()) << failure;
  }
  for (const auto& [seed, samples] : kRegressionSeedsWithSamples) {
    bool valid = false;
    const std::string failure = RunTrial(seed, &valid, samples);
    EXPECT_TRUE(valid) << seed;
    EXPECT_TRUE(failure.empty()) << failure;
  }
}

TEST(RandomScenesTest, NoConfidentWrongFits) {
  const uint64_t clock = static_cast<uint64_t>(
      std::chrono::system_clock::now().time_since_epoch().count() / 1000 % 1000000000);
  const uint64_t base = EnvOr("PHONGFIT_RANDOM_SEED", clock * 1000);
  const uint64_t count = EnvOr("PHONGFIT_RANDOM_SCENES", 300);
  testing::RunTrials("random scenes", base, count,
                     [](uint64_t seed, bool* valid) { return RunTrial(seed, valid); });
}

}  // namespace
}  // namespace phongfit

namespace phongfit {
namespace {

using testing::EnvOr;
using testing::MakeTrial;
using testing::Trial;

// The trial with lights × k (the material × 1/k) and distances × l (b × 1/l, c × 1/l²): the
// values do not change, so neither may the fit, beyond those factors.
Trial Rescaled(const Trial& trial, double k, double l) {
  Trial out = trial;
  out.scene.ambient = {trial.scene.ambient[0] * k, trial.scene.ambient[1] * k,
                       trial.scene.ambient[2] * k};
  for (Light& light : out.scene.lights) {
    for (double& x : light.diffuse) x *= k;
    for (double& x : light.specular) x *= k;
    if (!light.IsDirectional()) {
      light.position = glm::dvec4(glm::dvec3(light.position) * l, 1.0);
    }
  }
  if (!out.scene.viewer.IsDirectional()) {
    out.scene.viewer.position = glm::dvec4(glm::dvec3(out.scene.viewer.position) * l, 1.0);
  }
  for (glm::dvec3& p : out.samples.position) p *= l;
  for (Rgb* m : {&out.truth.ka, &out.truth.kd, &out.truth.ks}) {
    for (double& x : *m) x /= k;
  }
  out.truth.attenuation.linear /= l;
  out.truth.attenuation.quadratic /= l * l;
  out.distance_unit *= l;
  out.light_scale *= k;
  return out;
}

FitResult FitTrial(const Trial& trial) {
  FitOptions options;
  options.num_threads = 1;
  return FitMaterial(BuildFitData(trial.scene, trial.samples, trial.truth.model), options);
}

// A fixed base by default, unlike NoConfidentWrongFits' clock: CI must not fail on a draw.
// PHONGFIT_RANDOM_SEED=S draws from S + 500000.
TEST(RandomScenesTest, ScalingLightsOrDistancesScalesTheFit) {
  const uint64_t base = EnvOr("PHONGFIT_RANDOM_SEED", 0) + 500000;
  std::printf("scale equivariance: seeds from %llu\n", static_cast<unsigned long long>(base));
  Random random(base);
  int compared = 0;
  for (uint64_t seed = base; compared < 12 && seed < base + 200; ++seed) {
    Trial trial;
    if (!MakeTrial(seed, EnvOr("PHONGFIT_RANDOM_SAMPLES", 3000), &trial)) continue;
    const FitResult reference = FitTrial(trial);
    if (!reference.usable) continue;
    ++compared;
    const auto expected = MaterialToTheta(reference.material);
    for (int round = 0; round < 2; ++round) {
      const double k = std::pow(10.0, -8.0 + 16.0 * random.Uniform());
      const double l = std::pow(10.0, -3.0 + 6.0 * random.Uniform());
      const Trial scaled = Rescaled(trial, round == 0 ? k : 1.0, round == 0 ? 1.0 : l);
      const FitResult result = FitTrial(scaled);
      auto why = [](const FitResult& r) {
        std::string out = "converged " + std::to_string(r.converged) + " (" + r.termination + ")";
        for (const std::string& d : r.distrust) out += "; " + d;
        for (const std::string& w : r.warnings) out += "; warning: " + w;
        return out;
      };
      ASSERT_TRUE(result.usable) << "seed " << seed << ", K " << k << ", L " << l << ": "
                                 << why(result) << "\n  unscaled: " << why(reference) << "\n  "
                                 << trial.description;
      const auto fitted = MaterialToTheta(result.material);
      double reflectance = 0.0;
      for (int j = kKa; j < kLogShininess; ++j) reflectance = std::max(reflectance, expected[j]);
      for (int j = 0; j < kNumParameters; ++j) {
        if (Named(result, j) == Naming::kUnconstrained) continue;
        double want = expected[j], got = fitted[j], reference_size = std::abs(want);
        if (j < kLogShininess) {
          const double factor = round == 0 ? 1.0 / k : 1.0;
          want *= factor;
          reference_size = reflectance * factor;
        }
        if (j == kAttLinear && round == 1) want /= l;
        if (j == kAttQuadratic && round == 1) want /= l * l;
        if (j >= kAttLinear) {
          const double unit = scaled.distance_unit;
          reference_size =
              std::max(std::abs(want), j == kAttLinear ? 1.0 / unit : 1.0 / (unit * unit));
        }
        if (j == kLogShininess || j == kAttConstant) reference_size = 1.0;
        EXPECT_LE(std::abs(got - want), 1e-9 * reference_size)
            << "seed " << seed << ", " << ParameterName(j) << ": " << got << " against " << want
            << " (K " << (round == 0 ? k : 1.0) << ", L " << (round == 1 ? l : 1.0) << ")";
      }
    }
  }
  EXPECT_GE(compared, 6);
}

// Drawn by CI on 2026-12-23 (seed 84904952006: 6 lights, Phong, s = 28273 seen by few samples,
// weights ×1.2e24): usable and exact as it is, but with the lights ×7 or ×1.83e-5 the search's
// starts were all on the plateau where spec^s underflows (RefinementStarts, initialize.cc), the
// basin near s = 1e4 was never started from, and the fit was not usable.
TEST(RandomScenesTest, ScaledNarrowHighlightIsFoundInEveryUnit) {
  Trial trial;
  ASSERT_TRUE(MakeTrial(84904952006, 3000, &trial));
  const FitResult reference = FitTrial(trial);
  ASSERT_TRUE(reference.usable);
  for (double k : {7.0, 1.8324487596621942e-05, 6.5}) {
    const FitResult scaled = FitTrial(Rescaled(trial, k, 1.0));
    ASSERT_TRUE(scaled.usable) << "K " << k;
    EXPECT_LE(std::abs(scaled.material.shininess - reference.material.shininess),
              1e-9 * reference.material.shininess)
        << "K " << k;
  }
}

}  // namespace
}  // namespace phongfit

// The reproductions of the issue that asked for the tests above, each as it was reported.
namespace phongfit {
namespace {

using testing::MakeMaterial;
using testing::PointLight;
using testing::SphereScene;
using testing::SynthFitData;

void ExpectExact(const FitResult& result, const Material& truth, double tolerance = 1e-6) {
  ASSERT_TRUE(result.usable) << result.UnusableReason();
  const auto fitted = MaterialToTheta(result.material), expected = MaterialToTheta(truth);
  for (int k = 0; k < kNumParameters; ++k) {
    EXPECT_LE(std::abs(fitted[k] - expected[k]), tolerance * std::max(1e-3, std::abs(expected[k])))
        << ParameterName(k) << ": " << fitted[k] << " against " << expected[k];
  }
}

TEST(IssueReproductionTest, LightsOfAMillionWithTinyReflectances) {
  Scene scene = SphereScene({PointLight(2, 3, 4, {1e6, 1e6, 1e6})}, {0.0, 0.0, 0.0});
  Material truth = MakeMaterial(40.0);
  truth.ka = {0.0, 0.0, 0.0};
  truth.kd = {6e-7, 4e-7, 3e-7};
  truth.ks = {5e-7, 5e-7, 4.5e-7};
  ExpectExact(FitMaterial(SynthFitData(scene, truth, 20000), FitOptions()), truth);
}

TEST(IssueReproductionTest, AttenuationHoldTheDataReject) {
  Light light = PointLight(-12.6, 6.18, 2.32, {0.48, 0.63, 0.32});
  Scene scene = SphereScene({light}, {0.0, 0.0, 0.0});
  scene.viewer.position = {10.55, -14.24, 0.62, 1.0};
  Material truth = MakeMaterial(19.5, {1.0, 0.722, 0.0});
  truth.ka = {0.0, 0.0, 0.0};
  truth.kd = {0.234, 0.240, 0.873};
  truth.ks = {0.911, 0.885, 0.0};
  const FitResult result = FitMaterial(SynthFitData(scene, truth, 20000), FitOptions());
  ASSERT_TRUE(result.usable) << result.UnusableReason();
  const auto fitted = MaterialToTheta(result.material), expected = MaterialToTheta(truth);
  for (int k : {int{kKd}, kKd + 1, kKd + 2, int{kKs}, kKs + 1, int{kAttLinear}}) {
    EXPECT_NEAR(fitted[k], expected[k], 1e-6 * expected[k]) << ParameterName(k);
  }
}

FitData Example(double value_factor, double weight) {
  const Scene scene = SphereScene({PointLight(2, 3, 4)});
  FitData data = SynthFitData(scene, MakeMaterial(40.0), 20000);
  for (Rgb& v : data.observed) {
    for (double& x : v) x *= value_factor;
  }
  if (weight != 1.0) data.weight.assign(data.size(), weight);
  return data;
}

TEST(IssueReproductionTest, TinyWeightsChangeNothing) {
  ExpectExact(FitMaterial(Example(1.0, 1e-20), FitOptions()), MakeMaterial(40.0));
}

TEST(IssueReproductionTest, TinyAndHugeValuesScaleTheFitExactly) {
  for (double factor : {1e-170, 1e155}) {
    const FitResult result = FitMaterial(Example(factor, 1.0), FitOptions());
    Material truth = MakeMaterial(40.0);
    for (Rgb* m : {&truth.ka, &truth.kd, &truth.ks}) {
      for (double& x : *m) x *= factor;
    }
    ExpectExact(result, truth);
    EXPECT_TRUE(std::isfinite(result.cost) && std::isfinite(result.initial_cost)) << factor;
    EXPECT_EQ(FitResultToJson(result).dump().find("null"), std::string::npos) << factor;
  }
}

TEST(IssueReproductionTest, OneHugeCellIsNamedAndNeverNull) {
  FitData data = Example(1.0, 1.0);
  data.observed[5][0] = 1e308;
  const FitResult result = FitMaterial(data, FitOptions());
  EXPECT_FALSE(result.usable);
  EXPECT_EQ(FitResultToJson(result).dump().find("null"), std::string::npos);
  bool named = false;
  for (const std::string& w : result.warnings) named = named || w.find("one sample") == 0;
  EXPECT_TRUE(named);
}

}  // namespace
}  // namespace phongfit

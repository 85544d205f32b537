// Standard errors, condition numbers and null directions at the solution.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <glm/geometric.hpp>
#include <map>
#include <string>
#include <vector>

#include "estimate_uncertainty.h"
#include "parameter_plan.h"
#include "phongfit/core/synth.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_data.h"
#include "random_trial.h"
#include "test_util.h"

namespace phongfit {
namespace {

using testing::DirectionalLight;
using testing::MakeMaterial;
using testing::PointLight;
using testing::SphereScene;

FitData SynthAbsolute(const Scene& scene, const Material& truth, size_t n, double sigma,
                      uint64_t seed) {
  return testing::SynthFitData(scene, truth, n, sigma, seed, NoiseMode::kAbsolute);
}

// Coverage of the 95% interval θ̂ ± 1.96·SE over `replicates` noisy data sets, per parameter.
// A calibrated interval covers the truth with probability 0.95; over 200 replicates the count is
// Binomial(200, 0.95): mean 190, sd √(200·0.95·0.05) = 3.08, so [181, 199] is the mean ± 3 sd
// (a calibrated estimator falls outside with probability ~0.3% per parameter). An interval a
// factor 1.3 too narrow covers ~86% (172 of 200), a factor 1.3 too wide ~99%: both fail.
void ExpectCalibrated(const Scene& scene, const Material& truth, size_t n, double sigma,
                      const FitOptions& options) {
  constexpr int kReplicates = 200;
  constexpr int kLow = 181, kHigh = 199;
  const testing::Coverage coverage = testing::MeasureCoverage(
      scene, truth, n, sigma, NoiseMode::kAbsolute, options, kReplicates, /*first_seed=*/1000);
  ASSERT_EQ(coverage.converged, kReplicates);
  ASSERT_EQ(coverage.available, kReplicates);
  // Every replicate is usable: without outliers neither breakdown rule of a robust loss fires.
  EXPECT_EQ(coverage.usable, kReplicates);
  for (const auto& [index, count] : coverage.seen) {
    EXPECT_EQ(count, kReplicates) << ParameterName(index) << " lacked a standard error";
    EXPECT_GE(coverage.covered.at(index), kLow) << ParameterName(index);
    EXPECT_LE(coverage.covered.at(index), kHigh) << ParameterName(index);
  }
  // Pooled over the parameters (correlated, so only a looser check of the overall level): the
  // mean coverage is within 2.5 points of 95%.
  EXPECT_NEAR(coverage.Pooled(), 0.95, 0.025);
  std::printf("coverage pooled over %d intervals: %.4f\n", coverage.pooled_seen, coverage.Pooled());
  for (const auto& [index, count] : coverage.covered) {
    std::printf("  %-22s %d/%d\n", ParameterName(index).c_str(), count, kReplicates);
  }
}

TEST(UncertaintyTest, LeastSquaresIntervalsAreCalibrated) {
  const Scene scene =
      SphereScene({DirectionalLight(2, 3, 4), DirectionalLight(-1, 0.5, 2)}, {0.3, 0.3, 0.3});
  ExpectCalibrated(scene, MakeMaterial(20.0, {1.0, 0.0, 0.0}), 300, 0.01, FitOptions());
}

TEST(UncertaintyTest, LeastSquaresIntervalsAreCalibratedWithAttenuation) {
  // Two point lights at different distances so that b and c are determined (the light near the
  // sphere gives d over 1.5 … 3.5).
  const Scene scene =
      SphereScene({PointLight(1.2, 1.6, 2.0), PointLight(-4, 1, 6)}, {0.3, 0.3, 0.3});
  ExpectCalibrated(scene, MakeMaterial(20.0, {1.0, 0.3, 0.2}), 400, 0.003, FitOptions());
}

TEST(UncertaintyTest, SandwichIntervalsAreCalibratedForHuber) {
  const Scene scene =
      SphereScene({DirectionalLight(2, 3, 4), DirectionalLight(-1, 0.5, 2)}, {0.3, 0.3, 0.3});
  FitOptions options;
  options.loss = LossType::kHuber;
  ExpectCalibrated(scene, MakeMaterial(20.0, {1.0, 0.0, 0.0}), 300, 0.01, options);
}

// Coverage of the intervals under the noise `phongfit synth` adds by default (relative: σ ∝ the
// value) and under absolute noise, on a scene with every kind of parameter free (two point lights
// at different distances: b and c determined). Pooled over the parameters, the 95% intervals must
// cover the truth 92…98% of the time (issue 11). The noise model must be found: relative in every
// replicate of relative noise, in none of absolute noise (whose path is then the unchanged
// σ̂²(JᵀJ)⁻¹).
void ExpectCoverage(NoiseMode mode, double noise, uint64_t first_seed) {
  // 400 replicates of 2000 samples: ~6 s in Release. The 12 intervals of a replicate are
  // correlated, so the pooled coverage varies like that of between 400 and 4800 independent
  // ones: its standard deviation is at most √(0.95·0.05/400) = 1.1 points, and 92…98 is at least
  // 2.7 of them from 95%. PHONGFIT_REPLICATES changes the count (1000 for the README's figures).
  const char* replicates = std::getenv("PHONGFIT_REPLICATES");
  const int num_replicates = replicates != nullptr ? std::atoi(replicates) : 400;
  const Scene scene =
      SphereScene({PointLight(1.2, 1.6, 2.0), PointLight(-4, 1, 6)}, {0.3, 0.3, 0.3});
  const Material truth = MakeMaterial(20.0, {1.0, 0.3, 0.2});
  std::printf("seeds %llu … %llu\n", static_cast<unsigned long long>(first_seed),
              static_cast<unsigned long long>(first_seed + num_replicates - 1));
  const testing::Coverage coverage = testing::MeasureCoverage(
      scene, truth, 2000, noise, mode, FitOptions(), num_replicates, first_seed);
  EXPECT_EQ(coverage.converged, num_replicates);
  EXPECT_EQ(coverage.available, num_replicates);
  std::printf("coverage pooled over %d intervals: %.4f; relative noise found in %d of %d\n",
              coverage.pooled_seen, coverage.Pooled(), coverage.relative_noise, num_replicates);
  for (const auto& [index, count] : coverage.covered) {
    std::printf("  %-22s %d/%d\n", ParameterName(index).c_str(), count, coverage.seen.at(index));
  }
  EXPECT_GE(coverage.Pooled(), 0.92);
  EXPECT_LE(coverage.Pooled(), 0.98);
  EXPECT_EQ(coverage.relative_noise, mode == NoiseMode::kRelative ? num_replicates : 0);
}

TEST(UncertaintyTest, IntervalsCoverUnderRelativeNoise) {
  ExpectCoverage(NoiseMode::kRelative, 0.01, /*first_seed=*/5000);
}

TEST(UncertaintyTest, IntervalsCoverUnderAbsoluteNoise) {
  ExpectCoverage(NoiseMode::kAbsolute, 0.003, /*first_seed=*/6000);
}

// Coverage over random scenes of one or two point lights (issue 28, item 1): there the
// attenuation's coefficients are often told apart only weakly, and the fit holds one at 0 where
// the data cannot tell it from 0 (InseparableAttenuation). Intervals conditional on such a hold
// leave out the kd–attenuation trade-off (measured before: 91.1% under 1% relative noise, kd 7–80%
// off at 11–1670 standard errors). Every replicate a new scene: lights 1.5 … 8 away in the upper
// hemisphere, reflectances, shininess and attenuation drawn (b, c each 0 a third of the time);
// pooled coverage 92…98% per noise model, holds included. PHONGFIT_REPLICATES sets the count.
void ExpectRandomSceneCoverage(NoiseMode mode, double noise, uint64_t first_seed) {
  const char* replicates = std::getenv("PHONGFIT_REPLICATES");
  const int num_replicates = replicates != nullptr ? std::atoi(replicates) : 300;
  int covered = 0, seen = 0, held = 0;
  std::map<int, std::pair<int, int>> per_parameter;  // θ index → (covered, seen)
  for (int r = 0; r < num_replicates; ++r) {
    const uint64_t seed = first_seed + r;
    Random random(seed);
    std::vector<Light> lights;
    const int num_lights = random.Uniform() < 0.5 ? 1 : 2;
    for (int l = 0; l < num_lights; ++l) {
      const double distance = 1.5 + 6.5 * random.Uniform();
      glm::dvec3 d = testing::RandomDirection(&random);
      d.z = std::abs(d.z) + 0.3;
      d = glm::normalize(d) * distance;
      lights.push_back(PointLight(d.x, d.y, d.z, testing::RandomColour(&random, 0.5, 1.5)));
    }
    const Scene scene = SphereScene(lights, testing::RandomColour(&random, 0.05, 0.4));
    Material truth = MakeMaterial(testing::LogUniform(&random, 5.0, 200.0));
    truth.ka = testing::RandomColour(&random, 0.05, 0.5);
    truth.kd = testing::RandomColour(&random, 0.05, 0.8);
    truth.ks = testing::RandomColour(&random, 0.05, 0.8);
    truth.attenuation.linear = random.Uniform() < 1.0 / 3.0 ? 0.0 : 0.5 * random.Uniform();
    truth.attenuation.quadratic = random.Uniform() < 1.0 / 3.0 ? 0.0 : 0.3 * random.Uniform();
    const FitData data = testing::SynthFitData(scene, truth, 2000, noise, seed, mode);
    const FitResult result = FitMaterial(data, FitOptions());
    if (!result.usable) continue;
    held += result.fixed.size() > 1;  // more than the gauge
    const auto fitted = MaterialToTheta(result.material);
    const auto theta = MaterialToTheta(truth);
    for (const auto& [index, se] : result.uncertainty.standard_error) {
      const bool in = std::abs(fitted[index] - theta[index]) <= 1.96 * se;
      covered += in;
      ++seen;
      per_parameter[index].first += in;
      ++per_parameter[index].second;
    }
  }
  const double pooled = seen > 0 ? static_cast<double>(covered) / seen : 0.0;
  std::printf("seeds %llu … %llu: coverage pooled over %d intervals %.4f (%d fits with a hold)\n",
              static_cast<unsigned long long>(first_seed),
              static_cast<unsigned long long>(first_seed + num_replicates - 1), seen, pooled, held);
  for (const auto& [index, count] : per_parameter) {
    std::printf("  %-22s %d/%d\n", ParameterName(index).c_str(), count.first, count.second);
  }
  EXPECT_GE(pooled, 0.92);
  EXPECT_LE(pooled, 0.98);
}

TEST(UncertaintyTest, RandomScenesIntervalsCoverUnderRelativeNoise) {
  ExpectRandomSceneCoverage(NoiseMode::kRelative, 0.01, /*first_seed=*/71000);
}

TEST(UncertaintyTest, RandomScenesIntervalsCoverUnderAbsoluteNoise) {
  ExpectRandomSceneCoverage(NoiseMode::kAbsolute, 0.003, /*first_seed=*/72000);
}

TEST(UncertaintyTest, StandardErrorScalesWithNoise) {
  // Doubling σ doubles every standard error (to first order; same seed, so the same noise shape).
  const Scene scene = SphereScene({DirectionalLight(2, 3, 4)}, {0.3, 0.3, 0.3});
  const Material truth = MakeMaterial(20.0, {1.0, 0.0, 0.0});
  const FitResult a = FitMaterial(SynthAbsolute(scene, truth, 5000, 1e-4, 7), FitOptions());
  const FitResult b = FitMaterial(SynthAbsolute(scene, truth, 5000, 2e-4, 7), FitOptions());
  ASSERT_EQ(a.uncertainty.standard_error.size(), b.uncertainty.standard_error.size());
  for (size_t k = 0; k < a.uncertainty.standard_error.size(); ++k) {
    EXPECT_NEAR(b.uncertainty.standard_error[k].second / a.uncertainty.standard_error[k].second,
                2.0, 0.01);
  }
  EXPECT_NEAR(b.uncertainty.residual_sigma / 2e-4, 1.0, 0.05);
  EXPECT_GT(a.uncertainty.condition_number, 1.0);
  EXPECT_TRUE(std::isfinite(a.uncertainty.condition_number));
  // Shininess: SE(s) = s·SE(log s).
  double se_log_s = 0.0;
  for (const auto& [index, se] : a.uncertainty.standard_error) {
    if (index == kLogShininess) se_log_s = se;
  }
  EXPECT_NEAR(a.uncertainty.shininess_standard_error, a.material.shininess * se_log_s, 1e-15);
}

TEST(UncertaintyTest, NullDirectionIsReportedAndMakesTheFitUnusable) {
  // Every sample has the same geometry: ka·La + kd·Id·N·L + ks·Is·spec^s is one number per
  // channel, so ka, kd and ks trade off freely.
  FitData data = testing::DirectionalLightData({0.2, 0.2, 0.3});
  SampleGeometry g;
  g.n_dot_l = 0.7;
  g.spec_base = 0.9;
  for (int i = 0; i < 100; ++i) data.Add(g, 0, {0.4, 0.3, 0.2}, 1.0);
  const FitResult result = FitMaterial(data, FitOptions());
  EXPECT_FALSE(result.usable);
  EXPECT_FALSE(result.unconstrained.empty());
  EXPECT_NE(result.UnusableReason().find("do not determine"), std::string::npos);
  EXPECT_GT(result.uncertainty.condition_number, 1.0 / kNullDirectionRatio);
  const nlohmann::json json = FitResultToJson(result);
  EXPECT_FALSE(json["fit"]["usable"].get<bool>());
  EXPECT_FALSE(json["fit"]["unconstrained"].empty());
  // Unconstrained parameters get no standard error.
  for (const auto& [index, why] : result.unconstrained) {
    EXPECT_FALSE(json["fit"]["uncertainty"]["standard_error"].contains(ParameterName(index)))
        << ParameterName(index);
  }
}

TEST(UncertaintyTest, MatteMaterialReportsShininessButStaysUsable) {
  // ks = 0 in the truth and the samples cover the mirror direction: the fit finds ks = 0, and the
  // shininess then changes nothing. Reported, but the material predicts every sample.
  const Scene scene = SphereScene({DirectionalLight(0, 0, 1)}, {0.1, 0.1, 0.1});
  Material truth = MakeMaterial(20.0, {1.0, 0.0, 0.0});
  truth.ks = {0.0, 0.0, 0.0};
  SynthOptions options;
  options.num_samples = 2000;
  const FitResult result = FitMaterial(
      BuildFitData(scene, Synthesize(scene, truth, options), truth.model), FitOptions());
  for (int c = 0; c < 3; ++c) EXPECT_LT(result.material.ks[c], 1e-9);
  bool shininess = false;
  for (const auto& [index, why] : result.unconstrained) shininess |= index == kLogShininess;
  EXPECT_TRUE(shininess);
  EXPECT_TRUE(result.usable) << result.UnusableReason();
}

// Issue 11, item 6: a parameter on a bound gets no symmetric interval, and says so.
TEST(UncertaintyTest, ParameterAtItsLowerBoundIsReportedAndTheRestIsConditional) {
  // Rendered with ks.r = −0.05, the samples pull ks.r below its bound 0, where the fit holds it.
  const Scene scene =
      SphereScene({PointLight(1.2, 1.6, 2.0), PointLight(-4, 1, 6)}, {0.3, 0.3, 0.3});
  Material truth = MakeMaterial(20.0, {1.0, 0.3, 0.2});
  truth.ks[0] = -0.05;
  const FitData data = SynthAbsolute(scene, truth, 2000, 0.003, 1);
  const FitResult result = FitMaterial(data, FitOptions());
  ASSERT_TRUE(result.converged) << result.termination;
  EXPECT_EQ(result.material.ks[0], 0.0);
  std::map<int, std::string> at_bound(result.uncertainty.at_bound.begin(),
                                      result.uncertainty.at_bound.end());
  EXPECT_EQ(at_bound.count(kKs), 1u);
  EXPECT_NE(at_bound[kKs].find("pull it below"), std::string::npos) << at_bound[kKs];
  EXPECT_EQ(at_bound.size(), 1u);
  std::map<int, double> se(result.uncertainty.standard_error.begin(),
                           result.uncertainty.standard_error.end());
  EXPECT_EQ(se.count(kKs), 0u) << "a symmetric interval for a parameter on its bound";
  bool warned = false;
  for (const std::string& w : result.warnings) warned |= w.find("ks.r is at its lower") == 0;
  EXPECT_TRUE(warned);
  // A bound of a reflectance is a constraint of the model, not a failure: the fit stays usable.
  EXPECT_TRUE(result.usable) << result.UnusableReason();
  const nlohmann::json u = FitResultToJson(result)["fit"]["uncertainty"];
  EXPECT_TRUE(u["at_bound"].contains("ks.r"));
  EXPECT_FALSE(u["standard_error"].contains("ks.r"));
  ASSERT_TRUE(u["one_sided_95"].contains("ks.r"));
  EXPECT_GE(u["one_sided_95"]["ks.r"].get<double>(), 0.0);
  EXPECT_LT(u["one_sided_95"]["ks.r"].get<double>(), 0.05);
  // The others' standard errors are those with ks.r held at 0 (the fit with --fix ks.r=0, whose
  // p is one less: σ̂ differs by √((m − p)/(m − p + 1)), 1e-4 here).
  FitOptions held;
  held.fixed[kKs] = 0.0;
  const FitResult conditional = FitMaterial(data, held);
  // The same optimum: a bound reached through Ceres' box constraint once stopped 2Δcost = 150 σ̂²
  // above it (RefitOnBounds, post_fit_checks.cc).
  EXPECT_LE(result.cost, conditional.cost * (1.0 + 1e-9));
  ASSERT_EQ(conditional.uncertainty.standard_error.size(), se.size());
  for (const auto& [index, value] : conditional.uncertainty.standard_error) {
    ASSERT_EQ(se.count(index), 1u) << ParameterName(index);
    EXPECT_NEAR(se[index] / value, 1.0, 1e-3) << ParameterName(index);
  }
}

TEST(UncertaintyTest, StopDistanceCountsTheStandardErrorsToTheMinimum) {
  // At the fit's minimum the Gauss-Newton step is the noise's: far below one standard error.
  // From θ moved off it, the cost is quadratic to first order, so the distance in standard errors
  // is √(2·Δcost)/σ̂ with Δcost the rise above the minimum, σ̂ the moved point's own; with the
  // costs from σ̂ = √(2·cost/(m − p)) that is √((m − p)·(σ̂² − σ̂₀²))/σ̂.
  const Scene scene = SphereScene({DirectionalLight(2, 3, 4)}, {0.3, 0.3, 0.3});
  const Material truth = MakeMaterial(20.0, {1.0, 0.0, 0.0});
  const FitData data = SynthAbsolute(scene, truth, 5000, 1e-4, 7);
  const FitResult result = FitMaterial(data, FitOptions());
  ASSERT_TRUE(result.usable) << result.UnusableReason();
  EXPECT_LT(result.uncertainty.stop_distance, 0.1);
  std::vector<int> free;
  double se_kd = 0.0;
  for (const auto& [index, se] : result.uncertainty.standard_error) {
    free.push_back(index);
    if (index == kKd) se_kd = se;
  }
  ASSERT_GT(se_kd, 0.0);
  const auto theta = MaterialToTheta(result.material);
  const FitUncertainty at_minimum =
      EstimateUncertainty(data, theta.data(), free, nullptr, "", 3, /*num_threads=*/1);
  EXPECT_LT(at_minimum.stop_distance, 0.1);
  for (double k : {3.0, 30.0}) {
    auto moved = theta;
    moved[kKd] += k * se_kd;
    const FitUncertainty u =
        EstimateUncertainty(data, moved.data(), free, nullptr, "", 3, /*num_threads=*/1);
    const double dof = static_cast<double>(u.residuals - u.parameters);
    const double sigma = u.residual_sigma, sigma0 = at_minimum.residual_sigma;
    const double expected = std::sqrt(dof * (sigma * sigma - sigma0 * sigma0)) / sigma;
    EXPECT_GT(expected, k);  // kd.r's standard error is its marginal one: at least k
    EXPECT_NEAR(u.stop_distance / expected, 1.0, 0.02) << k;
    // Its step takes kd.r back by k standard errors (relative to the largest reflectance, kd.r),
    // to first order, and moves the rest by less.
    double largest = 0.0;
    for (int j = kKa; j < kLogShininess; ++j) largest = std::max(largest, moved[j]);
    EXPECT_NEAR(u.stop_step / (k * se_kd / largest), 1.0, 0.05) << k;
  }
}

TEST(UncertaintyTest, ExactZeroIsReportedAtItsBoundWithoutPull) {
  // Exact data whose truth has ks.g = 0: the fit finds 0, on the bound, and the data agree.
  const Scene scene = SphereScene({DirectionalLight(2, 3, 4)}, {0.3, 0.3, 0.3});
  Material truth = MakeMaterial(20.0, {1.0, 0.0, 0.0});
  truth.ks[1] = 0.0;
  const FitResult result = FitMaterial(testing::SynthFitData(scene, truth, 2000), FitOptions());
  std::map<int, std::string> at_bound(result.uncertainty.at_bound.begin(),
                                      result.uncertainty.at_bound.end());
  EXPECT_EQ(at_bound.count(kKs + 1), 1u) << result.material.ks[1];
  EXPECT_EQ(at_bound[kKs + 1].find("pull"), std::string::npos) << at_bound[kKs + 1];
  EXPECT_TRUE(result.usable) << result.UnusableReason();
}

// 600 samples by hand under one directional light: ka = 0.2 (La = 0.2), kd = 0.5 and a
// "highlight" of 0.4 where `highlight(i)`, at the specular base `spec(i, u)` (u uniform in [0, 1)).
template <typename Spec, typename Highlight>
FitData HandBuiltHighlight(const Spec& spec, const Highlight& highlight) {
  FitData data = testing::DirectionalLightData({0.2, 0.2, 0.2});
  Random random(3);
  for (int i = 0; i < 600; ++i) {
    SampleGeometry g;
    g.n_dot_l = 0.05 + 0.95 * random.Uniform();
    g.spec_base = spec(i, random.Uniform());
    const double value = 0.2 * 0.2 + 0.5 * g.n_dot_l + (highlight(i, g.spec_base) ? 0.4 : 0.0);
    data.Add(g, 0, {value, value * 0.8, value * 0.6}, 1.0);
  }
  return data;
}

// The shininess on `bound` is reported, gets no standard error, and the fit is not usable.
void ExpectShininessOnItsBound(const FitData& data, double bound) {
  const FitResult result = FitMaterial(data, FitOptions());
  EXPECT_NEAR(result.material.shininess / bound, 1.0, 1e-6);
  std::map<int, std::string> at_bound(result.uncertainty.at_bound.begin(),
                                      result.uncertainty.at_bound.end());
  EXPECT_EQ(at_bound.count(kLogShininess), 1u);
  EXPECT_FALSE(result.usable);
  EXPECT_NE(result.UnusableReason().find("shininess"), std::string::npos)
      << result.UnusableReason();
  const nlohmann::json u = FitResultToJson(result)["fit"]["uncertainty"];
  EXPECT_FALSE(u["standard_error"].contains("shininess"));
  EXPECT_TRUE(u["at_bound"].contains("shininess"));
  // Issue 28, item 4: a number, never null, and within the fit's range of s.
  ASSERT_TRUE(u["one_sided_95"]["shininess"].is_number()) << u["one_sided_95"].dump();
  const double limit = u["one_sided_95"]["shininess"].get<double>();
  // (exp of log s: within rounding of the bounds.)
  EXPECT_GE(limit, kMinShininess * (1.0 - 1e-15));
  EXPECT_LE(limit, kMaxShininess * (1.0 + 1e-15));
  // On the side away from the bound.
  if (bound == kMinShininess) {
    EXPECT_GT(limit, bound);
  } else {
    EXPECT_LT(limit, bound);
  }
  testing::ExpectNoNull(FitResultToJson(result));
}

TEST(UncertaintyTest, ShininessAtItsUpperBoundMakesTheFitUnusable) {
  // A highlight only where spec = 1 exactly: at spec = 1 − 1e-6 even s = 1e7 predicts e^−10 of
  // it, where the samples show none, so the data pull s above its bound 1e7. ks is then set by
  // the few samples at the mirror direction, and by nothing that tells a highlight's shape.
  ExpectShininessOnItsBound(HandBuiltHighlight(
                                [](int i, double u) {
                                  return i % 6 == 0 ? 1.0 : i % 6 == 1 ? 1.0 - 1e-6 : u;
                                },
                                [](int i, double) { return i % 6 == 0; }),
                            kMaxShininess);
}

TEST(UncertaintyTest, ShininessAtItsLowerBoundMakesTheFitUnusable) {
  // The same "highlight" wherever one is possible (spec > 0), at every angle: flatter than any
  // lobe spec^s, so the data pull s below its bound 1e-2.
  ExpectShininessOnItsBound(
      HandBuiltHighlight([](int i, double u) { return i % 3 == 0 ? 0.0 : 1e-3 + 0.999 * u; },
                         [](int, double spec) { return spec > 0.0; }),
      kMinShininess);
}

// Issue 28, item 4: the same flat "highlight" seen only where N·H > 0.99999, with 0.1% noise:
// s on its lower bound, and the data barely tell s there from any other, so that log s's
// one-sided limit θ̂ + 1.645·SE is beyond 709 and its exp Inf (measured before: null in the JSON;
// with N·H > 0.999 and 1% noise the limit was 1.4e147, far beyond the fit's largest s). The limit
// is then the fit's upper bound.
TEST(UncertaintyTest, ShininessLimitAtTheLowerBoundIsWithinTheFitsRange) {
  FitData data =
      HandBuiltHighlight([](int i, double u) { return i % 3 == 0 ? 0.0 : 0.99999 + 1e-5 * u; },
                         [](int, double spec) { return spec > 0.0; });
  Random random(5);
  for (Rgb& v : data.observed) {
    for (double& x : v) x *= 1.0 + 1e-3 * random.Normal();
  }
  ExpectShininessOnItsBound(data, kMinShininess);
}

// Issue 11, item 7: samples of which `fraction` are gross outliers, each channel of the sample
// multiplied by 2 … 6 (a specular glint, a saturated pixel, a mismatched pixel).
FitData WithOutliers(const Scene& scene, const Material& truth, size_t n, double fraction,
                     uint64_t seed) {
  FitData data = testing::SynthFitData(scene, truth, n, 0.01, seed);
  Random random(seed + 1);
  for (Rgb& value : data.observed) {
    if (random.Uniform() >= fraction) continue;
    for (double& x : value) x *= 2.0 + 4.0 * random.Uniform();
  }
  return data;
}

// Either the robust fit recovers the truth (every parameter within 10%) or it says it cannot
// be trusted.
void ExpectRobustHonest(LossType loss, double fraction, bool expect_breakdown) {
  const Scene scene =
      SphereScene({PointLight(1.2, 1.6, 2.0), PointLight(-4, 1, 6)}, {0.3, 0.3, 0.3});
  const Material truth = MakeMaterial(20.0, {1.0, 0.3, 0.2});
  FitOptions options;
  options.loss = loss;
  const FitResult result = FitMaterial(WithOutliers(scene, truth, 2000, fraction, 11), options);
  const auto theta = MaterialToTheta(truth), fitted = MaterialToTheta(result.material);
  double worst = 0.0;
  std::string worst_name;
  for (int k = 0; k < kNumParameters; ++k) {
    if (k == kAttConstant) continue;
    const double error = std::abs(fitted[k] - theta[k]) / std::abs(theta[k]);
    if (error > worst) worst = error, worst_name = ParameterName(k);
  }
  std::printf(
      "%s, %.0f%% outliers: down-weighted %.3f, robust σ %.4g, shift %.3g SE, worst %s %.1f%% off, "
      "%s\n",
      std::string(ToString(loss)).c_str(), 100.0 * fraction,
      result.uncertainty.downweighted_fraction, result.uncertainty.robust_sigma,
      result.uncertainty.outlier_shift, worst_name.c_str(), 100.0 * worst,
      result.usable ? "usable" : "not usable");
  EXPECT_GT(result.uncertainty.robust_sigma, 0.0);
  const nlohmann::json u = FitResultToJson(result)["fit"]["uncertainty"];
  EXPECT_TRUE(u.contains("downweighted_fraction"));
  EXPECT_TRUE(u.contains("robust_sigma"));
  if (result.usable) {
    EXPECT_LT(worst, 0.1) << worst_name << " is off and the fit says it is usable";
  }
  bool warned = false;
  for (const std::string& w : result.warnings) warned |= w.find("broken down") != std::string::npos;
  EXPECT_EQ(warned, expect_breakdown);
  EXPECT_EQ(!result.usable, expect_breakdown) << result.UnusableReason();
}

TEST(UncertaintyTest, HuberWithThirtyPercentOutliersSaysItMayHaveBrokenDown) {
  ExpectRobustHonest(LossType::kHuber, 0.3, /*expect_breakdown=*/true);
}

TEST(UncertaintyTest, CauchyWithThirtyPercentOutliersSaysItMayHaveBrokenDown) {
  ExpectRobustHonest(LossType::kCauchy, 0.3, /*expect_breakdown=*/true);
}

TEST(UncertaintyTest, RobustLossesWithFivePercentOutliersRecoverTheTruth) {
  ExpectRobustHonest(LossType::kHuber, 0.05, /*expect_breakdown=*/false);
  ExpectRobustHonest(LossType::kCauchy, 0.05, /*expect_breakdown=*/false);
}

TEST(UncertaintyTest, RobustLossesUnderRelativeNoiseAloneAreTrusted) {
  // Relative noise makes the bright samples' residuals large against a scale from the median:
  // the loss down-weights them (~6% here), symmetrically, which must not pass for a breakdown.
  const Scene scene =
      SphereScene({PointLight(1.2, 1.6, 2.0), PointLight(-4, 1, 6)}, {0.3, 0.3, 0.3});
  const Material truth = MakeMaterial(20.0, {1.0, 0.3, 0.2});
  for (LossType loss : {LossType::kHuber, LossType::kCauchy}) {
    FitOptions options;
    options.loss = loss;
    const testing::Coverage coverage = testing::MeasureCoverage(
        scene, truth, 2000, 0.01, NoiseMode::kRelative, options, 100, /*first_seed=*/7000);
    EXPECT_EQ(coverage.usable, 100) << ToString(loss);
    std::printf("%s: usable %d/100, coverage %.4f\n", std::string(ToString(loss)).c_str(),
                coverage.usable, coverage.Pooled());
  }
}

TEST(UncertaintyTest, JsonHasNoNonFiniteNumbers) {
  FitResult result;
  result.cost = std::numeric_limits<double>::quiet_NaN();
  result.uncertainty.condition_number = std::numeric_limits<double>::infinity();
  const std::string text = FitResultToJson(result).dump();
  EXPECT_EQ(text.find("NaN"), std::string::npos);
  EXPECT_EQ(text.find("nan"), std::string::npos);
  EXPECT_EQ(text.find("inf"), std::string::npos);
  EXPECT_NE(text.find("\"cost\":null"), std::string::npos);
}

}  // namespace
}  // namespace phongfit

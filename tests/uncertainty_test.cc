// Standard errors, condition numbers and null directions at the solution.
#include "uncertainty.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>

#include "fit.h"
#include "fit_data.h"
#include "synth.h"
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
  const auto theta = MaterialToTheta(truth);
  std::map<int, int> covered, seen;
  int pooled_covered = 0, pooled_seen = 0;
  for (int r = 0; r < kReplicates; ++r) {
    const FitData data = SynthAbsolute(scene, truth, n, sigma, 1000 + r);
    const FitResult result = FitMaterial(data, options);
    ASSERT_TRUE(result.converged) << result.termination;
    ASSERT_TRUE(result.uncertainty.available) << result.uncertainty.note;
    const auto fitted = MaterialToTheta(result.material);
    for (const auto& [index, se] : result.uncertainty.standard_error) {
      const bool in = std::abs(fitted[index] - theta[index]) <= 1.96 * se;
      covered[index] += in;
      ++seen[index];
      pooled_covered += in;
      ++pooled_seen;
    }
  }
  for (const auto& [index, count] : seen) {
    EXPECT_EQ(count, kReplicates) << ParameterName(index) << " lacked a standard error";
    EXPECT_GE(covered[index], kLow) << ParameterName(index);
    EXPECT_LE(covered[index], kHigh) << ParameterName(index);
  }
  // Pooled over the parameters (correlated, so only a looser check of the overall level): the
  // mean coverage is within 2.5 points of 95%.
  const double pooled = static_cast<double>(pooled_covered) / pooled_seen;
  EXPECT_NEAR(pooled, 0.95, 0.025);
  std::printf("coverage pooled over %d intervals: %.4f\n", pooled_seen, pooled);
  for (const auto& [index, count] : covered) {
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
  FitData data;
  SampleLighting lighting;
  lighting.ambient = {0.2, 0.2, 0.3};
  data.lighting.push_back(lighting);
  data.light_directional.push_back(1);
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

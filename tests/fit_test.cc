// Round trips: synthesise samples of a known material, fit, and compare.
#include "phongfit/fit/fit.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <string>

#include "parameter_plan.h"
#include "phong_kernel.h"
#include "phongfit/core/error.h"
#include "phongfit/core/shading.h"
#include "phongfit/core/synth.h"
#include "phongfit/fit/fit_data.h"
#include "test_util.h"

namespace phongfit {
namespace {

using testing::DirectionalLight;
using testing::MakeMaterial;
using testing::PointLight;
using testing::SphereScene;

FitData Synth(const Scene& scene, const Material& truth, size_t n, double noise = 0.0,
              uint64_t seed = 1) {
  return testing::SynthFitData(scene, truth, n, noise, seed);
}

double RelativeError(double fitted, double truth) {
  return truth == 0.0 ? std::abs(fitted) : std::abs(fitted - truth) / std::abs(truth);
}

// Every parameter the fit was free to choose is within `tolerance` (relative) of the truth.
void ExpectRecovered(const FitResult& result, const Material& truth, double tolerance) {
  const auto fitted = MaterialToTheta(result.material);
  auto expected = MaterialToTheta(truth);
  for (int i = 0; i < kNumParameters; ++i) {
    double f = fitted[i], t = expected[i];
    if (i == kLogShininess) f = std::exp(f), t = std::exp(t);
    EXPECT_LE(RelativeError(f, t), tolerance)
        << ParameterName(i) << ": fitted " << f << ", truth " << t;
  }
}

struct RoundTripCase {
  std::string name;
  double shininess;
  int num_lights;
  bool coloured;
  ShadingModel model;
  size_t samples;
};

class NoiseFreeRoundTrip : public ::testing::TestWithParam<RoundTripCase> {};

TEST_P(NoiseFreeRoundTrip, RecoversEveryParameter) {
  const RoundTripCase& param = GetParam();
  std::vector<Light> lights = {PointLight(2, 3, 4)};
  if (param.num_lights == 3) {
    lights.push_back(PointLight(-4, 1, 6, {0.9, 0.7, 0.5}));
    lights.push_back(PointLight(1, -3, 2.5, {0.4, 0.6, 1.0}));
  }
  if (param.coloured) {
    lights[0].diffuse = {1.0, 0.8, 0.6};
    lights[0].specular = {0.7, 0.9, 1.2};  // Is ≠ Id
  }
  const Scene scene = SphereScene(lights, {0.1, 0.12, 0.08});
  const Material truth = MakeMaterial(param.shininess, {1.0, 0.1, 0.05}, param.model);
  const FitData data = Synth(scene, truth, param.samples);
  FitOptions options;
  const FitResult result = FitMaterial(data, options);
  ASSERT_TRUE(result.converged) << result.termination;
  EXPECT_EQ(result.samples, param.samples);
  ExpectRecovered(result, truth, 1e-6);
  EXPECT_LT(result.rmse, 1e-9);
  // Only the gauge was fixed.
  ASSERT_EQ(result.fixed.size(), 1u);
  EXPECT_EQ(result.fixed[0].first, kAttConstant);
}

// A highlight of s = 1e4 covers ~1e-4 of the lit sphere: enough samples must land in it.
INSTANTIATE_TEST_SUITE_P(
    Materials, NoiseFreeRoundTrip,
    ::testing::Values(
        RoundTripCase{"s1_one_light", 1.0, 1, false, ShadingModel::kBlinnPhong, 4000},
        RoundTripCase{"s40_one_light", 40.0, 1, false, ShadingModel::kBlinnPhong, 4000},
        RoundTripCase{"s40_coloured", 40.0, 1, true, ShadingModel::kBlinnPhong, 4000},
        RoundTripCase{"s1e3_three_lights", 1e3, 3, false, ShadingModel::kBlinnPhong, 20000},
        RoundTripCase{"s1e4_three_coloured", 1e4, 3, true, ShadingModel::kBlinnPhong, 100000},
        RoundTripCase{"s1e4_one_light", 1e4, 1, false, ShadingModel::kBlinnPhong, 100000},
        RoundTripCase{"phong_s1", 1.0, 1, true, ShadingModel::kPhong, 4000},
        RoundTripCase{"phong_s40_three", 40.0, 3, true, ShadingModel::kPhong, 4000},
        RoundTripCase{"phong_s1e3", 1e3, 3, false, ShadingModel::kPhong, 20000}),
    [](const ::testing::TestParamInfo<RoundTripCase>& info) { return info.param.name; });

// The noisy round trip. With relative noise (σ_i = σ·I_i) the unweighted least-squares estimate
// has covariance C = (JᵀJ)⁻¹ JᵀΣJ (JᵀJ)⁻¹ to first order, Σ = diag(σ_i²), J at the truth over the
// free parameters. Each fitted parameter must lie within 5 standard deviations of the truth
// (a chance of ~6e-7 per parameter for a correct fit; a wrong minimum or bias is far outside).
TEST(FitTest, NoisyRoundTripWithinPredictedError) {
  const Scene scene = SphereScene({PointLight(2, 3, 4), PointLight(-4, 1, 6, {0.9, 0.7, 0.5})});
  const Material truth = MakeMaterial(40.0);
  constexpr double kNoise = 0.01;
  for (uint64_t seed : {11u, 12u, 13u}) {
    const FitData data = Synth(scene, truth, 20000, kNoise, seed);
    const FitResult result = FitMaterial(data, FitOptions());
    ASSERT_TRUE(result.converged) << result.termination;

    const auto theta = MaterialToTheta(truth);
    ParameterPlan plan = PlanParameters(data, FitOptions());
    const std::vector<int> free = plan.FreeIndices();
    const int p = static_cast<int>(free.size());
    Eigen::MatrixXd jtj = Eigen::MatrixXd::Zero(p, p), meat = Eigen::MatrixXd::Zero(p, p);
    for (size_t i = 0; i < data.size(); ++i) {
      double rgb[3];
      ChannelPartials partials[3];
      ShadeRgbWithPartials(theta.data(), truth.shininess, data.n_dot_l[i], data.spec_base[i],
                           data.log_spec[i], data.distance[i], data.Directional(i),
                           data.lighting[data.light[i]], rgb, partials);
      for (int c = 0; c < 3; ++c) {
        Eigen::VectorXd row = Eigen::VectorXd::Zero(p);
        const int index[7] = {kKa + c,      kKd + c,    kKs + c,      kLogShininess,
                              kAttConstant, kAttLinear, kAttQuadratic};
        for (int k = 0; k < 7; ++k) {
          for (int j = 0; j < p; ++j) {
            if (free[j] == index[k]) row(j) = partials[c].d[k];
          }
        }
        const double sigma = kNoise * rgb[c];
        jtj += row * row.transpose();
        meat += sigma * sigma * row * row.transpose();
      }
    }
    const Eigen::MatrixXd inv = jtj.inverse();
    const Eigen::MatrixXd covariance = inv * meat * inv;
    const auto fitted = MaterialToTheta(result.material);
    for (int j = 0; j < p; ++j) {
      const double sd = std::sqrt(covariance(j, j));
      EXPECT_LE(std::abs(fitted[free[j]] - theta[free[j]]), 5.0 * sd)
          << ParameterName(free[j]) << " seed " << seed << ": fitted " << fitted[free[j]]
          << ", truth " << theta[free[j]] << ", predicted sd " << sd;
      // And the error is a real, non-degenerate one: the test is not vacuous.
      EXPECT_GT(sd, 0.0);
    }
  }
}

TEST(FitTest, GaugePinsConstantByDefault) {
  const Scene scene = SphereScene({PointLight(2, 3, 4)});
  const Material truth = MakeMaterial(40.0, {1.0, 0.3, 0.1});
  const FitResult result = FitMaterial(Synth(scene, truth, 4000), FitOptions());
  ASSERT_EQ(result.fixed.size(), 1u);
  EXPECT_EQ(result.fixed[0].first, kAttConstant);
  EXPECT_NE(result.fixed[0].second.find("gauge"), std::string::npos);
  EXPECT_EQ(result.material.attenuation.constant, 1.0);
  const nlohmann::json json = FitResultToJson(result);
  EXPECT_TRUE(json["fit"]["fixed"].contains("attenuation.constant"));
}

TEST(FitTest, UserFixOfAttenuationReplacesGauge) {
  // Pure inverse square: a = 0, c = 1 pinned, b free; truth in that gauge is (0, 0.2, 1).
  const Scene scene = SphereScene({PointLight(2, 3, 4)});
  Material truth = MakeMaterial(40.0, {0.0, 0.2, 1.0});
  const FitData data = Synth(scene, truth, 4000);
  FitOptions options;
  options.fixed[kAttConstant] = 0.0;
  options.fixed[kAttQuadratic] = 1.0;
  const FitResult result = FitMaterial(data, options);
  ASSERT_TRUE(result.converged);
  EXPECT_EQ(result.material.attenuation.constant, 0.0);
  EXPECT_EQ(result.material.attenuation.quadratic, 1.0);
  ExpectRecovered(result, truth, 1e-6);
  // No gauge entry: the user's pins did it.
  for (const auto& [index, why] : result.fixed) EXPECT_EQ(why, "fixed by FitOptions::fixed");
}

TEST(FitTest, HoldAtZeroPinsNoScale) {
  // Linear fall-off (c = 0) held by the user: λ·0 = 0 fixes no scale, so a = 1 is still held as
  // the gauge and b is fitted. (It was taken for the gauge: a went free, b was held at an
  // arbitrary value reported as "held at 0", and the output had a = 0.)
  const Scene scene = SphereScene({PointLight(2, 3, 4), PointLight(-4, 1, 6, {0.9, 0.7, 0.5})});
  const Material truth = MakeMaterial(40.0, {1.0, 0.2, 0.0});
  FitOptions options;
  options.fixed[kAttQuadratic] = 0.0;
  const FitResult result = FitMaterial(Synth(scene, truth, 4000), options);
  ASSERT_TRUE(result.IsUsable()) << result.UnusableReason();
  ExpectRecovered(result, truth, 1e-6);
  bool gauge = false;
  for (const auto& [index, why] : result.fixed) {
    EXPECT_NE(index, kAttLinear) << why;
    gauge = gauge || (index == kAttConstant && why.find("gauge") != std::string::npos);
  }
  EXPECT_TRUE(gauge);
}

TEST(FitTest, ConstantHeldAtZeroAloneSaysNoScaleIsPinned) {
  // --fix a=0 alone pins nothing: the fit is unusable, and says why (not "the data do not
  // determine kd…", which blames the data for a choice of gauge).
  const Scene scene = SphereScene({PointLight(2, 3, 4), PointLight(-4, 1, 6, {0.9, 0.7, 0.5})});
  FitOptions options;
  options.fixed[kAttConstant] = 0.0;
  const FitResult result = FitMaterial(Synth(scene, MakeMaterial(40.0), 4000), options);
  EXPECT_FALSE(result.IsUsable());
  EXPECT_NE(result.UnusableReason().find("no scale is pinned"), std::string::npos)
      << result.UnusableReason();
  EXPECT_NE(result.UnusableReason().find("FitOptions::fixed[attenuation.quadratic] = 1"),
            std::string::npos);
}

TEST(FitTest, GaugeEquivalentTruthIsRecoveredInTheGauge) {
  // The truth (kd, ks, a, b, c) = λ·(…) for λ = 2 renders the same: the fit returns a = 1.
  const Scene scene = SphereScene({PointLight(2, 3, 4)});
  Material truth = MakeMaterial(40.0, {2.0, 0.4, 0.2});
  for (int c = 0; c < 3; ++c) truth.kd[c] *= 2.0, truth.ks[c] *= 2.0;
  const FitResult result = FitMaterial(Synth(scene, truth, 4000), FitOptions());
  Material expected = truth;
  for (int c = 0; c < 3; ++c) expected.kd[c] /= 2.0, expected.ks[c] /= 2.0;
  expected.attenuation = {1.0, 0.2, 0.1};
  ExpectRecovered(result, expected, 1e-6);
}

TEST(FitTest, FixedShininessIsHonoured) {
  const Scene scene = SphereScene({PointLight(2, 3, 4)});
  const Material truth = MakeMaterial(40.0);
  FitOptions options;
  options.fixed[kLogShininess] = 40.0;  // as s, not log s
  const FitResult result = FitMaterial(Synth(scene, truth, 4000), options);
  EXPECT_EQ(result.material.shininess, 40.0);
  ExpectRecovered(result, truth, 1e-6);
}

TEST(FitTest, DirectionalLightsFixAttenuation) {
  const Scene scene = SphereScene({DirectionalLight(1, 1, 2), DirectionalLight(-1, 0.5, 1)});
  Material truth = MakeMaterial(40.0, {1.0, 0.0, 0.0});
  const FitResult result = FitMaterial(Synth(scene, truth, 4000), FitOptions());
  ASSERT_TRUE(result.converged);
  int attenuation_fixed = 0;
  for (const auto& [index, why] : result.fixed) {
    if (index >= kAttConstant) {
      ++attenuation_fixed;
      EXPECT_NE(why.find("point light"), std::string::npos);
    }
  }
  EXPECT_EQ(attenuation_fixed, 3);
  ExpectRecovered(result, truth, 1e-6);
}

TEST(FitTest, NoAmbientLightFixesKa) {
  const Scene scene = SphereScene({PointLight(2, 3, 4)}, {0.0, 0.0, 0.0});
  Material truth = MakeMaterial(40.0);
  truth.ka = {0.0, 0.0, 0.0};
  const FitResult result = FitMaterial(Synth(scene, truth, 4000), FitOptions());
  int ka_fixed = 0;
  for (const auto& [index, why] : result.fixed) ka_fixed += index < kKd;
  EXPECT_EQ(ka_fixed, 3);
  ExpectRecovered(result, truth, 1e-6);
}

TEST(FitTest, WeightsChangeTheObjective) {
  // Two inconsistent copies of the same samples: the weighted fit lands at the weighted mean.
  const Scene scene = SphereScene({DirectionalLight(0, 0, 1)}, {0.0, 0.0, 0.0});
  FitData data;
  data.model = ShadingModel::kBlinnPhong;
  data.lighting.push_back(LightingOf(scene, 0));
  data.light_directional.push_back(1);
  SampleGeometry g;
  g.directional = true;
  for (int i = 0; i < 50; ++i) {
    g.n_dot_l = 0.2 + 0.015 * i;
    g.spec_base = 0.0;  // no highlight: ks and s are fixed
    data.Add(g, 0, {0.5 * g.n_dot_l, 0.5 * g.n_dot_l, 0.5 * g.n_dot_l}, 3.0);
    data.Add(g, 0, {0.3 * g.n_dot_l, 0.3 * g.n_dot_l, 0.3 * g.n_dot_l}, 1.0);
  }
  const FitResult result = FitMaterial(data, FitOptions());
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(result.material.kd[c], 0.45, 1e-12);
}

TEST(FitTest, ResultsDoNotDependOnThreadCount) {
  const Scene scene = SphereScene({PointLight(2, 3, 4), PointLight(-4, 1, 6)});
  const FitData data = Synth(scene, MakeMaterial(100.0), 60000, 0.02, 5);
  FitOptions one, two;
  one.num_threads = 1;
  two.num_threads = 2;
  const FitResult a = FitMaterial(data, one);
  const FitResult b = FitMaterial(data, two);
  const auto ta = MaterialToTheta(a.material), tb = MaterialToTheta(b.material);
  for (int i = 0; i < kNumParameters; ++i) EXPECT_EQ(ta[i], tb[i]) << ParameterName(i);
  EXPECT_EQ(a.cost, b.cost);
  EXPECT_EQ(a.iterations, b.iterations);
}

TEST(FitTest, RobustLossResistsOutliers) {
  // Directional lights: every parameter is well determined, so a shift is the outliers' doing.
  const Scene scene = SphereScene({DirectionalLight(2, 3, 4), DirectionalLight(-1, 0.5, 2)});
  const Material truth = MakeMaterial(40.0, {1.0, 0.0, 0.0});
  SynthOptions synth;
  synth.num_samples = 5000;
  synth.noise = 0.005;
  SampleSet samples = Synthesize(scene, truth, synth);
  // 2% of the rows become gross outliers (ten times too bright).
  for (size_t i = 0; i < samples.size(); i += 50) {
    for (double& v : samples.value[i]) v *= 10.0;
  }
  const FitData data = BuildFitData(scene, samples, truth.model);
  const FitResult least_squares = FitMaterial(data, FitOptions());
  // Least squares is pulled far off (the outliers add ~18% to the mean brightness).
  EXPECT_GT(RelativeError(least_squares.material.kd[0], truth.kd[0]), 0.05);
  for (LossType loss : {LossType::kHuber, LossType::kCauchy}) {
    FitOptions options;
    options.loss = loss;
    const FitResult robust = FitMaterial(data, options);
    ASSERT_TRUE(robust.converged) << robust.termination;
    // The automatic scale settles near k·σ of the inliers (σ ≈ 0.005·value ~ 1e-3).
    EXPECT_GT(robust.loss_scale, 0.0);
    EXPECT_LT(robust.loss_scale, 0.01);
    // The robust fits stay within 1% (Huber still gives outliers a linear pull; Cauchy hardly).
    for (int c = 0; c < 3; ++c) {
      EXPECT_LT(RelativeError(robust.material.kd[c], truth.kd[c]), 0.01) << ToString(loss);
      EXPECT_LT(RelativeError(robust.material.ks[c], truth.ks[c]), 0.01) << ToString(loss);
    }
    EXPECT_LT(RelativeError(robust.material.shininess, truth.shininess), 0.01) << ToString(loss);
  }
}

TEST(FitTest, RobustLossOnGreyDataScalesFromTheFittedChannel) {
  // Grey values are fitted as one channel (identifiability.h); the robust scale must come from
  // that channel's residuals, not from the two others', which are exactly 0 (measured: the scale
  // at its 1e-12 floor, every residual down-weighted, Cauchy's kd 4.7× off).
  const Scene scene =
      SphereScene({PointLight(1.2, 1.6, 2.0), PointLight(-4, 1, 6)}, {0.3, 0.3, 0.3});
  Material truth = MakeMaterial(20.0, {1.0, 0.3, 0.2});
  truth.ka = {0.2, 0.2, 0.2};
  truth.kd = {0.5, 0.5, 0.5};
  truth.ks = {0.4, 0.4, 0.4};
  FitData data = Synth(scene, truth, 2000, 0.005, 1);
  for (Rgb& value : data.observed) value[1] = value[2] = value[0];
  for (LossType loss : {LossType::kHuber, LossType::kCauchy}) {
    FitOptions options;
    options.loss = loss;
    const FitResult result = FitMaterial(data, options);
    ASSERT_EQ(result.skipped.size(), 1u) << ToString(loss) << ": the channels are not tied";
    EXPECT_TRUE(result.usable) << ToString(loss) << ": " << result.UnusableReason();
    // σ ≈ 0.005 × the median value (~0.2).
    EXPECT_GT(result.loss_scale, 1e-4) << ToString(loss);
    EXPECT_LT(result.loss_scale, 1e-2) << ToString(loss);
    EXPECT_LT(result.uncertainty.downweighted_fraction, 0.2) << ToString(loss);
    EXPECT_LT(RelativeError(result.material.kd[0], truth.kd[0]), 0.05) << ToString(loss);
    EXPECT_LT(RelativeError(result.material.attenuation.linear, truth.attenuation.linear), 0.2)
        << ToString(loss);
  }
}

TEST(FitTest, RobustLossesConvergeInFewIterations) {
  // Blinn-Phong data fitted with Phong: a misfit, so many residuals lie beyond the loss's scale.
  // There Huber's curvature ρ' + 2sρ'' is 0 and Cauchy's negative; weighting JᵀJ by ρ' alone
  // overstates it, and Levenberg-Marquardt's steps fall short (measured with ρ'-weighting: 30
  // iterations for Huber, 44 for Cauchy; with the Gauss-Newton curvature: 7 and 15).
  const Scene scene =
      SphereScene({PointLight(2, 3, 4), DirectionalLight(-1, 2, 3), DirectionalLight(3, -1, 2)});
  SynthOptions synth;
  synth.num_samples = 50000;
  synth.noise = 0.02;
  synth.seed = 3;
  const FitData data =
      BuildFitData(scene, Synthesize(scene, MakeMaterial(40.0), synth), ShadingModel::kPhong);
  for (const auto& [loss, most] : {std::pair{LossType::kHuber, 12}, {LossType::kCauchy, 22}}) {
    FitOptions options;
    options.loss = loss;
    const FitResult result = FitMaterial(data, options);
    ASSERT_TRUE(result.converged) << ToString(loss) << ": " << result.termination;
    EXPECT_LE(result.iterations, most) << ToString(loss);
  }
}

TEST(FitTest, OptionsCheckReportsEveryProblem) {
  FitOptions options;
  options.max_iterations = 0;
  options.loss_scale = -1.0;
  options.fixed[kAttConstant] = 0.0;
  options.fixed[kAttLinear] = 0.0;
  options.fixed[kAttQuadratic] = 0.0;
  options.fixed[kKd] = -1.0;
  std::vector<std::string> errors;
  EXPECT_FALSE(options.Check(&errors));
  ASSERT_EQ(errors.size(), 4u);
  // The library names its fields; the command line maps them to flags (cli/cli_flags.h).
  EXPECT_EQ(errors[0], "FitOptions::fixed[kd.r] = -1: must be >= 0");
  EXPECT_NE(errors[1].find("FitOptions::fixed: a = b = c = 0"), std::string::npos) << errors[1];
  EXPECT_EQ(errors[2], "FitOptions::loss_scale: must be >= 0 (0 = automatic), got -1");
  EXPECT_EQ(errors[3], "FitOptions::max_iterations: must be at least 1, got 0");
}

TEST(FitTest, NoSamplesIsAnError) {
  FitData data;
  data.lighting.push_back(SampleLighting{});
  data.light_directional.push_back(1);
  EXPECT_THROW(FitMaterial(data, FitOptions()), InputError);
}

}  // namespace
}  // namespace phongfit

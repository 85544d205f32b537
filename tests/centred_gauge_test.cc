// The fit runs in the centred attenuation gauge (solve.cc, CentredGauge) and must reach the same
// minimum as a fit in the user's gauge: with the truth inside the bounds, on a bound, and where
// the data's best attenuation has no valid counterpart (a, b, c ≥ 0), where the fit finishes in
// the user's gauge.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "identifiability.h"
#include "parameter_plan.h"
#include "phong_kernel.h"
#include "phongfit/core/synth.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_data.h"
#include "test_util.h"

namespace phongfit {
namespace {

using testing::MakeMaterial;
using testing::PointLight;
using testing::SphereScene;

// The benchmark's scene: one light, distances 4.4 … 6.4, where kd, ks, b and c trade off along a
// long valley of the cost.
Scene NarrowScene() { return SphereScene({PointLight(2, 3, 4)}); }

FitData Synth(const Material& truth, size_t n, double noise, uint64_t seed) {
  return testing::SynthFitData(NarrowScene(), truth, n, noise, seed);
}

// Samples whose values follow θ (any attenuation, also one no material can have) with relative
// Gaussian noise.
FitData SynthTheta(const std::array<double, kNumParameters>& theta, size_t n, double noise) {
  FitData data = Synth(MakeMaterial(std::exp(theta[kLogShininess])), n, 0.0, 1);
  std::mt19937_64 random(11);
  std::normal_distribution<double> gauss(0.0, 1.0);
  for (size_t i = 0; i < data.size(); ++i) {
    double rgb[3];
    ShadeRgbWithPartials(theta.data(), std::exp(theta[kLogShininess]), data.n_dot_l[i],
                         data.spec_base[i], data.log_spec[i], data.distance[i], data.Directional(i),
                         data.lighting[data.light[i]], rgb, nullptr);
    for (int c = 0; c < 3; ++c) data.observed[i][c] = rgb[c] * (1.0 + noise * gauss(random));
  }
  return data;
}

FitResult FitInGauge(const FitData& data, bool centred) {
  FitOptions options;
  options.centred_attenuation = centred;
  return FitMaterial(data, options);
}

// The constrained minimum found without the centred gauge: the better of the fit in the user's
// gauge and the fit on the bound b = 0 (a = 1, b = 0 held: no valley left, so no crawl). In the
// user's gauge alone Levenberg-Marquardt with bounds can stop short of a minimum on the bound
// b = 0, where every step is cut by the bound (measured: 76 iterations, cost 7.8e-9 relative above
// the minimum); both are feasible points, so the constrained minimum is at most the lower.
FitResult Reference(const FitData& data) {
  FitResult user = FitInGauge(data, false);
  FitOptions options;
  options.centred_attenuation = false;
  options.fixed = {{kAttConstant, 1.0}, {kAttLinear, 0.0}};
  FitResult on_bound = FitMaterial(data, options);
  if (!(on_bound.converged && on_bound.cost < user.cost)) return user;
  // The standard errors of the user's gauge (b's too), the values of the bound's fit.
  on_bound.uncertainty = user.uncertainty;
  return on_bound;
}

// Same cost (1e-9 relative) and the same parameters to 1% of their standard errors: the two fits
// found one minimum.
void ExpectSameMinimum(const FitResult& centred, const FitResult& user) {
  ASSERT_TRUE(centred.converged) << centred.termination;
  ASSERT_TRUE(user.converged) << user.termination;
  EXPECT_NEAR(centred.cost, user.cost, 1e-9 * user.cost);
  const auto a = MaterialToTheta(centred.material), b = MaterialToTheta(user.material);
  ASSERT_FALSE(user.uncertainty.standard_error.empty());
  for (const auto& [index, se] : user.uncertainty.standard_error) {
    EXPECT_NEAR(a[index], b[index], 0.01 * se) << ParameterName(index);
  }
  EXPECT_GE(centred.material.attenuation.linear, 0.0);
  EXPECT_GE(centred.material.attenuation.quadratic, 0.0);
}

struct GaugeCase {
  std::string name;
  Attenuation attenuation;
};

class CentredGaugeTest : public ::testing::TestWithParam<GaugeCase> {};

TEST_P(CentredGaugeTest, SameMinimumAsTheUserGauge) {
  const FitData data = Synth(MakeMaterial(40.0, GetParam().attenuation), 20000, 0.01, 3);
  ExpectSameMinimum(FitInGauge(data, true), Reference(data));
}

INSTANTIATE_TEST_SUITE_P(Attenuations, CentredGaugeTest,
                         ::testing::Values(GaugeCase{"Interior", {1.0, 0.1, 0.05}},
                                           GaugeCase{"LinearAtZero", {1.0, 0.0, 0.05}},
                                           GaugeCase{"QuadraticAtZero", {1.0, 0.3, 0.0}},
                                           GaugeCase{"Steep", {1.0, 2.0, 0.5}}),
                         [](const ::testing::TestParamInfo<GaugeCase>& info) {
                           return info.param.name;
                         });

TEST(CentredGaugeTest, DirectionalLightsBesidePointLights) {
  // A directional light's samples see kd and ks unattenuated: the centred gauge, which folds A
  // into kd and ks, must not be used, and the fit is the user's gauge's.
  const Scene scene = SphereScene({PointLight(2, 3, 4), testing::DirectionalLight(-1, 2, 3),
                                   testing::DirectionalLight(3, -1, 2)});
  const FitData data = testing::SynthFitData(scene, MakeMaterial(40.0), 20000, 0.02, 3);
  ExpectSameMinimum(FitInGauge(data, true), Reference(data));
}

// Random scenes of 1–3 point lights (with and without ambient light), attenuation with b or c
// often 0, random shininess, noise and model: the fit's cost is no worse than the best of the
// feasible fits without the centred gauge (free, b = 0, c = 0, both held), beyond what the rule
// that holds an indistinguishable coefficient at 0 allows (kHoldRejected). Among these, with a
// fixed Huber scale, is a scene (trial 12) where the unconstrained optimum has c < 0 but the
// constrained one b = 0 and c > 0, and where holding c by its standard error alone gave 27× the
// cost.
TEST(CentredGaugeTest, RandomScenesReachTheBestConstrainedMinimum) {
  std::mt19937_64 random(17);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 16; ++trial) {
    std::vector<Light> lights;
    for (int l = 0; l < 1 + trial % 3; ++l) {
      const double r = 2.0 + 20.0 * u(random), polar = 1.2 * u(random), azimuth = 6.28 * u(random);
      const Rgb colour = {0.5 + u(random), 0.5 + u(random), 0.5 + u(random)};
      lights.push_back(PointLight(r * std::sin(polar) * std::cos(azimuth),
                                  r * std::sin(polar) * std::sin(azimuth), r * std::cos(polar),
                                  colour));
    }
    const Scene scene = SphereScene(lights, trial % 4 == 0 ? Rgb{0, 0, 0} : Rgb{0.1, 0.1, 0.1});
    const Attenuation attenuation{1.0, trial % 5 == 0 ? 0.0 : 0.5 * u(random),
                                  trial % 7 == 0 ? 0.0 : 0.1 * u(random)};
    const ShadingModel model = trial % 2 ? ShadingModel::kPhong : ShadingModel::kBlinnPhong;
    const Material truth = MakeMaterial(std::exp(7.0 * u(random)), attenuation, model);
    const double noise = 0.002 + 0.03 * u(random);
    if (trial < 8) continue;  // the draws above keep the sequence; the fits take time
    const FitData data =
        testing::SynthFitData(scene, truth, 5000 + 2000 * (trial % 5), noise, trial);
    for (const LossType loss : {LossType::kNone, LossType::kHuber}) {
      FitOptions options;
      options.loss = loss;
      options.loss_scale = loss == LossType::kNone ? 0.0 : 0.01;  // one objective for all fits
      const FitResult centred = FitMaterial(data, options);
      ASSERT_TRUE(centred.converged) << "trial " << trial << ": " << centred.termination;
      double best = INFINITY;
      options.centred_attenuation = false;
      for (const auto& held : std::vector<std::map<int, double>>{
               {},
               {{kAttConstant, 1.0}, {kAttLinear, 0.0}},
               {{kAttConstant, 1.0}, {kAttQuadratic, 0.0}},
               {{kAttConstant, 1.0}, {kAttLinear, 0.0}, {kAttQuadratic, 0.0}}}) {
        options.fixed = held;
        best = std::min(best, FitMaterial(data, options).cost);
      }
      const double sigma = centred.uncertainty.residual_sigma;
      // Two holds at most, each raising the cost by at most kHoldRejected·σ̂²/2.
      EXPECT_LE(centred.cost, best * (1.0 + 1e-9) + kHoldRejected * sigma * sigma)
          << "trial " << trial << ", loss " << ToString(loss);
    }
  }
}

TEST(CentredGaugeTest, FewerIterationsAlongTheValley) {
  // What the gauge is for: in the user's gauge Levenberg-Marquardt crawls along the valley. Both
  // from the search's start: the multi-start's local solves would take either most of the way.
  const FitData data = Synth(MakeMaterial(40.0), 100000, 0.01, 1);
  FitOptions options;
  options.multi_start = false;
  options.centred_attenuation = true;
  const FitResult centred = FitMaterial(data, options);
  options.centred_attenuation = false;
  const FitResult user = FitMaterial(data, options);
  ExpectSameMinimum(centred, user);
  EXPECT_LE(2 * centred.iterations, user.iterations)
      << "centred " << centred.iterations << ", user's gauge " << user.iterations;
}

TEST(CentredGaugeTest, NegativeLinearCoefficientEndsOnTheBound) {
  // 1/(1 − 0.05·d + 0.05·d²) is positive at every d but has b < 0: the centred fit's optimum
  // maps to b < 0, and the fit finishes in the user's gauge, with b on its bound.
  auto theta = MaterialToTheta(MakeMaterial(40.0, {1.0, -0.05, 0.05}));
  const FitData data = SynthTheta(theta, 20000, 0.01);
  const FitResult centred = FitInGauge(data, true);
  ExpectSameMinimum(centred, Reference(data));
  EXPECT_EQ(centred.material.attenuation.linear, 0.0);
  // Each active set is solved from two starts (the entry and its own search, SolveOnBounds),
  // at most 10 iterations each: the crawl along a bound took 100.
  EXPECT_LE(centred.iterations, 20);
}

TEST(CentredGaugeTest, NegativeConstantIsReportedWithAWayOut) {
  // 1/(−1 + 0.5·d) is positive over the distances (4.4 … 6.4) but needs a < 0, which no material
  // has; in the gauge a = 1 the best fit runs off to b, c → ∞. The fit says so, and following its
  // advice (a = 0, c = 1) gives a better fit.
  auto theta = MaterialToTheta(MakeMaterial(40.0, {-1.0, 0.5, 0.0}));
  const FitData data = SynthTheta(theta, 20000, 0.01);
  const FitResult centred = FitInGauge(data, true);
  EXPECT_FALSE(centred.usable);
  bool warned = false;
  for (const std::string& w : centred.warnings) {
    warned = warned || w.find(
                           "FitOptions::fixed[attenuation.constant] = 0 and "
                           "FitOptions::fixed[attenuation.quadratic] = 1") != std::string::npos;
  }
  EXPECT_TRUE(warned);
  for (double x : MaterialToTheta(centred.material)) EXPECT_TRUE(std::isfinite(x));
  FitOptions advice;
  advice.fixed = {{kAttConstant, 0.0}, {kAttQuadratic, 1.0}};
  const FitResult advised = FitMaterial(data, advice);
  ASSERT_TRUE(advised.converged) << advised.termination;
  EXPECT_LT(advised.cost, centred.cost);
}

}  // namespace
}  // namespace phongfit

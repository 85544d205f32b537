#include "generic_fit.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "phongfit/core/error.h"
#include "phongfit/core/synth.h"
#include "phongfit/fit/fit_data.h"
#include "test_util.h"

namespace phongfit {
namespace {

using testing::DirectionalLight;
using testing::MakeMaterial;
using testing::PointLight;
using testing::SphereScene;
using testing::SynthFitData;

double RelativeError(double fitted, double truth) {
  return truth == 0.0 ? std::abs(fitted) : std::abs(fitted - truth) / std::abs(truth);
}

void ExpectRecovered(const Material& fitted, const Material& truth, double tolerance) {
  const auto f = MaterialToTheta(fitted), t = MaterialToTheta(truth);
  for (int i = 0; i < kNumParameters; ++i) {
    const double a = i == kLogShininess ? std::exp(f[i]) : f[i];
    const double b = i == kLogShininess ? std::exp(t[i]) : t[i];
    EXPECT_LE(RelativeError(a, b), tolerance) << ParameterName(i) << ": " << a << " vs " << b;
  }
}

struct GenericCase {
  std::string name;
  double shininess;
  int num_lights;
  size_t samples;
};

class NormalizedRoundTrip : public ::testing::TestWithParam<GenericCase> {};

// Synthesised without noise, fitted through FitMaterial (which sends the model here): every
// parameter back to 1e-6, only the gauge held.
TEST_P(NormalizedRoundTrip, RecoversEveryParameter) {
  const GenericCase& param = GetParam();
  std::vector<Light> lights = {PointLight(2, 3, 4)};
  if (param.num_lights == 3) {
    lights.push_back(PointLight(-4, 1, 6, {0.9, 0.7, 0.5}));
    lights.push_back(PointLight(1, -3, 2.5, {0.4, 0.6, 1.0}));
  }
  const Scene scene = SphereScene(lights, {0.1, 0.12, 0.08});
  const Material truth =
      MakeMaterial(param.shininess, {1.0, 0.1, 0.05}, ShadingModel::kNormalizedBlinnPhong);
  const FitData data = SynthFitData(scene, truth, param.samples);
  const FitResult result = FitMaterial(data, FitOptions());
  ASSERT_TRUE(result.converged) << result.termination;
  EXPECT_TRUE(result.IsUsable()) << result.UnusableReason();
  EXPECT_EQ(result.material.model, ShadingModel::kNormalizedBlinnPhong);
  ExpectRecovered(result.material, truth, 1e-6);
  EXPECT_LT(result.rmse, 1e-9);
  ASSERT_EQ(result.fixed.size(), 1u);
  EXPECT_EQ(result.fixed[0].first, kAttConstant);
  EXPECT_TRUE(result.uncertainty.available);
  EXPECT_TRUE(result.unconstrained.empty());
}

INSTANTIATE_TEST_SUITE_P(Materials, NormalizedRoundTrip,
                         ::testing::Values(GenericCase{"s1_one_light", 1.0, 1, 4000},
                                           GenericCase{"s40_one_light", 40.0, 1, 4000},
                                           GenericCase{"s40_three_lights", 40.0, 3, 6000},
                                           GenericCase{"s1e3_three_lights", 1e3, 3, 20000}),
                         [](const ::testing::TestParamInfo<GenericCase>& info) {
                           return info.param.name;
                         });

// The generic path fits Blinn-Phong to the same minimum as its analytic kernel.
TEST(GenericFitTest, BlinnPhongAgreesWithTheFastKernel) {
  // Three lights at distances from 1.5 to 8: every parameter well inside its bounds.
  const Scene scene =
      SphereScene({PointLight(2, 3, 4), PointLight(-4, 1, 6), PointLight(1, -3, 2.5)});
  const Material truth = MakeMaterial(40.0);
  // Absolute noise: both then use σ̂²(JᵀJ)⁻¹ (the kernel's path would test for relative noise).
  const FitData data = SynthFitData(scene, truth, 6000, 0.002, 7, NoiseMode::kAbsolute);
  const FitResult fast = FitMaterial(data, FitOptions());
  const FitResult generic = FitGeneric(data, FitOptions());
  ASSERT_TRUE(fast.converged && generic.converged) << generic.termination;
  EXPECT_NEAR(generic.cost, fast.cost, 1e-9 * fast.cost);
  ExpectRecovered(generic.material, fast.material, 1e-4);
  // Standard errors by the same formula, to the precision of the two minima.
  for (const auto& [index, se] : fast.uncertainty.standard_error) {
    for (const auto& [other, generic_se] : generic.uncertainty.standard_error) {
      if (other == index) EXPECT_NEAR(generic_se, se, 0.05 * se) << ParameterName(index);
    }
  }
}

// What no sample shows is held with its reason: ka without ambient light, the attenuation under
// a directional light.
TEST(GenericFitTest, HoldsWhatNoSampleDependsOn) {
  const Scene scene = SphereScene({DirectionalLight(1, 1, 2)}, {0.0, 0.0, 0.0});
  Material truth = MakeMaterial(20.0, {1.0, 0.0, 0.0}, ShadingModel::kNormalizedBlinnPhong);
  truth.ka = {0.0, 0.0, 0.0};
  const FitResult result = FitMaterial(SynthFitData(scene, truth, 3000), FitOptions());
  ASSERT_TRUE(result.IsUsable()) << result.UnusableReason();
  ExpectRecovered(result.material, truth, 1e-6);
  std::vector<int> held;
  for (const auto& [index, why] : result.fixed) held.push_back(index);
  for (int k : {int{kKa}, kKa + 1, kKa + 2, int{kAttLinear}, int{kAttQuadratic}}) {
    EXPECT_NE(std::find(held.begin(), held.end(), k), held.end()) << ParameterName(k);
  }
}

// --fix a=0 alone pins no scale: the fit says so and is not usable.
TEST(GenericFitTest, UnpinnedScaleIsNotUsable) {
  const Scene scene = SphereScene({PointLight(2, 3, 4)});
  const Material truth = MakeMaterial(40.0, {1.0, 0.1, 0.05}, ShadingModel::kNormalizedBlinnPhong);
  FitOptions options;
  options.fixed[kAttConstant] = 0.0;
  const FitResult result = FitMaterial(SynthFitData(scene, truth, 3000), options);
  EXPECT_FALSE(result.IsUsable());
  EXPECT_NE(result.UnusableReason().find("no scale is pinned"), std::string::npos)
      << result.UnusableReason();
}

// Noisy data: each parameter within 5 of its reported standard errors of the truth.
TEST(GenericFitTest, NoisyFitWithinItsStandardErrors) {
  const Scene scene = SphereScene({PointLight(2, 3, 4), PointLight(-4, 1, 6, {0.9, 0.7, 0.5})});
  const Material truth = MakeMaterial(40.0, {1.0, 0.1, 0.05}, ShadingModel::kNormalizedBlinnPhong);
  const FitResult result =
      FitMaterial(SynthFitData(scene, truth, 20000, 0.01, 11, NoiseMode::kAbsolute), FitOptions());
  ASSERT_TRUE(result.IsUsable()) << result.UnusableReason();
  const auto fitted = MaterialToTheta(result.material), expected = MaterialToTheta(truth);
  ASSERT_EQ(result.uncertainty.standard_error.size(), 12u);
  for (const auto& [index, se] : result.uncertainty.standard_error) {
    EXPECT_LE(std::abs(fitted[index] - expected[index]), 5.0 * se) << ParameterName(index);
  }
}

TEST(GenericFitTest, NoSamplesIsAnInputError) {
  FitData data = testing::DirectionalLightData({0.1, 0.1, 0.1});
  data.model = ShadingModel::kNormalizedBlinnPhong;
  EXPECT_THROW(FitMaterial(data, FitOptions()), InputError);
}

}  // namespace
}  // namespace phongfit

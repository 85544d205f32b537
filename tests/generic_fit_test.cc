#include "generic_fit.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "phongfit/core/error.h"
#include "phongfit/core/synth.h"
#include "phongfit/fit/fit_data.h"
#include "random_trial.h"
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

// Issue 28, items 6 to 8: the generic path fits in the data's units (identifiability.h), so that
// its answer does not depend on the input's. Each case multiplies the values, the lights'
// colours, the weights and the distances of one data set by its factors; the fit of the scaled
// data must be the fit of the original with ka, kd, ks × values/lights, b ÷ distances and c ÷
// distances² (s and a unchanged), within 1e-9 relative, and no number in its JSON null.
struct UnitCase {
  std::string name;
  double values = 1.0, lights = 1.0, weights = 1.0, distances = 1.0;
};

FitData Scaled(FitData data, const UnitCase& f) {
  for (Rgb& v : data.observed) {
    for (double& x : v) x *= f.values;
  }
  for (SampleLighting& l : data.lighting) {
    for (Rgb* rgb : {&l.ambient, &l.diffuse, &l.specular}) {
      for (double& x : *rgb) x *= f.lights;
    }
  }
  for (double& w : data.weight) w *= f.weights;
  for (double& d : data.distance) d *= f.distances;
  return data;
}

// θ of the original's fit as the scaled data's fit should give it.
std::array<double, kNumParameters> ScaledTheta(const Material& m, const UnitCase& f) {
  std::array<double, kNumParameters> theta = MaterialToTheta(m);
  for (int k = 0; k < kLogShininess; ++k) theta[k] *= f.values / f.lights;
  theta[kAttLinear] /= f.distances;
  theta[kAttQuadratic] /= f.distances * f.distances;
  return theta;
}

// Three point lights, normalised Blinn-Phong, noise-free, weights from 0.5 to 2 (so that their
// scale is not 1 by construction).
const FitData& UnitBase() {
  static const FitData data = [] {
    const Scene scene = SphereScene({PointLight(2, 3, 4), PointLight(-4, 1, 6, {0.9, 0.7, 0.5}),
                                     PointLight(1, -3, 2.5, {0.4, 0.6, 1.0})});
    const Material truth =
        MakeMaterial(40.0, {1.0, 0.1, 0.05}, ShadingModel::kNormalizedBlinnPhong);
    FitData d = SynthFitData(scene, truth, 4000);
    d.weight.resize(d.size());
    for (size_t i = 0; i < d.size(); ++i) d.weight[i] = 0.5 + 1.5 * ((i * 7919) % 101) / 100.0;
    return d;
  }();
  return data;
}

FitResult FitOneThread(const FitData& data) {
  FitOptions options;
  options.num_threads = 1;  // one order of summation: the same bits every run
  return FitMaterial(data, options);
}

class GenericUnits : public ::testing::TestWithParam<UnitCase> {};

// The fit of the base data scaled by `f` against the base's fit, scaled.
void ExpectFitScales(const UnitCase& f) {
  static const FitResult base = FitOneThread(UnitBase());
  ASSERT_TRUE(base.IsUsable()) << base.UnusableReason();
  const FitResult scaled = FitOneThread(Scaled(UnitBase(), f));
  EXPECT_EQ(scaled.IsUsable(), base.IsUsable()) << scaled.UnusableReason();
  EXPECT_TRUE(scaled.converged) << scaled.termination;
  const auto expected = ScaledTheta(base.material, f);
  const auto got = MaterialToTheta(scaled.material);
  for (int k = 0; k < kNumParameters; ++k) {
    EXPECT_LE(RelativeError(got[k], expected[k]), 1e-9)
        << ParameterName(k) << ": " << got[k] << " vs " << expected[k];
  }
  EXPECT_EQ(scaled.fixed.size(), base.fixed.size());
  EXPECT_EQ(scaled.unconstrained.size(), base.unconstrained.size());
  // Noise-free values of about 0.3 (× f.values): an rmse of their rounding.
  EXPECT_LE(scaled.rmse, 1e-9 * f.values);
  testing::ExpectNoNull(FitResultToJson(scaled));
}

TEST_P(GenericUnits, FitScalesWithTheData) { ExpectFitScales(GetParam()); }

// Random factors, fresh each run (the seed is printed): values and lights 10^U(−150, 150) (so
// that the reflectances stay within the doubles), weights 10^U(−300, 300), distances
// 10^U(−50, 50).
TEST(GenericUnitsRandom, FitScalesWithRandomFactors) {
  const uint64_t base = testing::BaseSeed("GenericUnitsRandom");
  for (uint64_t seed = base; seed < base + 4; ++seed) {
    Random random(seed);
    const auto decades = [&](double range) {
      return std::pow(10.0, range * (2.0 * random.Uniform() - 1.0));
    };
    UnitCase f{"seed " + std::to_string(seed)};
    f.values = decades(150.0);
    f.lights = decades(150.0);
    f.weights = decades(300.0);
    f.distances = decades(50.0);
    SCOPED_TRACE(f.name + ": values ×" + std::to_string(f.values) + ", lights ×" +
                 std::to_string(f.lights) + ", weights ×" + std::to_string(f.weights) +
                 ", distances ×" + std::to_string(f.distances));
    ExpectFitScales(f);
  }
}

// Factors that are powers of 2 change nothing but the exponents: two of them, both beyond
// identifiability.h's kRescaleBeyond from 1, are fitted in the same data units, to the same
// bits.
class GenericUnitsPowersOfTwo : public ::testing::TestWithParam<UnitCase> {};

TEST_P(GenericUnitsPowersOfTwo, TwoToThe64ApartGiveTheSameBits) {
  const UnitCase& f = GetParam();
  // 2^64 further from 1 in every factor that is not 1.
  UnitCase g = f;
  for (double* x : {&g.values, &g.lights, &g.weights, &g.distances}) {
    if (*x != 1.0) *x = *x < 1.0 ? std::ldexp(*x, -64) : std::ldexp(*x, 64);
  }
  const FitResult a = FitOneThread(Scaled(UnitBase(), f));
  const FitResult b = FitOneThread(Scaled(UnitBase(), g));
  const auto theta_a = MaterialToTheta(a.material);
  const auto theta_b = MaterialToTheta(b.material);
  UnitCase ratio;
  ratio.values = g.values / f.values;
  ratio.lights = g.lights / f.lights;
  ratio.distances = g.distances / f.distances;
  const auto expected = ScaledTheta(a.material, ratio);
  for (int k = 0; k < kNumParameters; ++k) {
    EXPECT_EQ(theta_b[k], expected[k]) << ParameterName(k) << " (" << theta_a[k] << ")";
  }
  EXPECT_EQ(a.iterations, b.iterations);
}

void PrintTo(const UnitCase& f, std::ostream* out) { *out << f.name; }

INSTANTIATE_TEST_SUITE_P(
    Scales, GenericUnitsPowersOfTwo,
    ::testing::Values(UnitCase{"values_2_m40", 0x1p-40}, UnitCase{"values_2_900", 0x1p900},
                      UnitCase{"lights_2_30", 1.0, 0x1p30},
                      UnitCase{"weights_2_50", 1.0, 1.0, 0x1p50},
                      UnitCase{"distances_2_m20", 1.0, 1.0, 1.0, 0x1p-20},
                      UnitCase{"all_2_m30", 0x1p-30, 0x1p-30, 0x1p-30, 0x1p-30}),
    [](const ::testing::TestParamInfo<UnitCase>& info) { return info.param.name; });

INSTANTIATE_TEST_SUITE_P(
    Scales, GenericUnits,
    ::testing::Values(UnitCase{"unchanged"}, UnitCase{"values_1e_12", 1e-12},
                      UnitCase{"values_2_m40", std::ldexp(1.0, -40)},
                      UnitCase{"values_1e_100", 1e-100}, UnitCase{"values_1e_300", 1e-300},
                      UnitCase{"values_1e160", 1e160}, UnitCase{"values_1e300", 1e300},
                      UnitCase{"lights_1e_8", 1.0, 1e-8}, UnitCase{"lights_2_30", 1.0, 0x1p30},
                      UnitCase{"lights_1e_300", 1.0, 1e-300}, UnitCase{"lights_1e160", 1.0, 1e160},
                      UnitCase{"weights_1e_300", 1.0, 1.0, 1e-300},
                      UnitCase{"weights_2_50", 1.0, 1.0, 0x1p50},
                      UnitCase{"weights_1e160", 1.0, 1.0, 1e160},
                      UnitCase{"distances_1e_6", 1.0, 1.0, 1.0, 1e-6},
                      UnitCase{"distances_2_20", 1.0, 1.0, 1.0, 0x1p20},
                      UnitCase{"distances_1e6", 1.0, 1.0, 1.0, 1e6},
                      UnitCase{"values_and_lights_1e_300", 1e-300, 1e-300},
                      UnitCase{"values_1e160_weights_1e140", 1e160, 1.0, 1e140},
                      UnitCase{"all_1e_8", 1e-8, 1e-8, 1e-8, 1e-8}),
    [](const ::testing::TestParamInfo<UnitCase>& info) { return info.param.name; });

TEST(GenericFitTest, NoSamplesIsAnInputError) {
  FitData data = testing::DirectionalLightData({0.1, 0.1, 0.1});
  data.model = ShadingModel::kNormalizedBlinnPhong;
  EXPECT_THROW(FitMaterial(data, FitOptions()), InputError);
}

}  // namespace
}  // namespace phongfit

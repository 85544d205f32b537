// Stress cases: extreme shininess, scales, geometry, precision, noise, outliers and degenerate
// sample sets. Each asserts a specific outcome: a fit within a stated tolerance, or a specific
// report of what cannot be determined; never NaN, Inf, a crash or a hang.
#include <gtest/gtest.h>

#include <cmath>
#include <glm/geometric.hpp>
#include <string>

#include "phongfit/core/error.h"
#include "phongfit/core/shading.h"
#include "phongfit/core/synth.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_data.h"
#include "test_util.h"

namespace phongfit {
namespace {

using testing::DirectionalLight;
using testing::MakeMaterial;
using testing::PointLight;
using testing::SphereScene;

// No null (what NaN or Inf would become) anywhere in the JSON.
void ExpectNoNull(const nlohmann::json& j, const std::string& path) {
  EXPECT_FALSE(j.is_null()) << path;
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) ExpectNoNull(it.value(), path + "." + it.key());
  } else if (j.is_array()) {
    for (size_t k = 0; k < j.size(); ++k) ExpectNoNull(j[k], path + "[" + std::to_string(k) + "]");
  }
}

// Every number in the JSON output and the material is finite.
void ExpectFinite(const FitResult& result) {
  ExpectNoNull(FitResultToJson(result), "");
  for (double x : MaterialToTheta(result.material)) EXPECT_TRUE(std::isfinite(x));
  EXPECT_TRUE(std::isfinite(result.cost));
  EXPECT_TRUE(std::isfinite(result.rmse));
}

bool IsUnconstrained(const FitResult& result, int index) {
  for (const auto& [i, why] : result.unconstrained) {
    if (i == index) return true;
  }
  return false;
}

double StandardError(const FitResult& result, int index) {
  for (const auto& [i, se] : result.uncertainty.standard_error) {
    if (i == index) return se;
  }
  return NAN;
}

// Every free, constrained parameter within k standard errors of the truth (a correct fit misses
// by 5 SE with probability 6e-7 per parameter; a biased or wrong one is far outside).
void ExpectWithinStandardErrors(const FitResult& result, const Material& truth, double k) {
  ASSERT_TRUE(result.uncertainty.available) << result.uncertainty.note;
  const auto fitted = MaterialToTheta(result.material);
  const auto expected = MaterialToTheta(truth);
  for (const auto& [index, se] : result.uncertainty.standard_error) {
    EXPECT_LE(std::abs(fitted[index] - expected[index]), k * se)
        << ParameterName(index) << ": fitted " << fitted[index] << ", truth " << expected[index]
        << ", SE " << se;
  }
}

void ExpectRelative(const FitResult& result, const Material& truth, double tolerance) {
  const auto fitted = MaterialToTheta(result.material);
  const auto expected = MaterialToTheta(truth);
  for (int i = 0; i < kNumParameters; ++i) {
    double f = fitted[i], t = expected[i];
    if (i == kLogShininess) f = std::exp(f), t = std::exp(t);
    const double error = t == 0.0 ? std::abs(f) : std::abs(f - t) / std::abs(t);
    EXPECT_LE(error, tolerance) << ParameterName(i) << ": fitted " << f << ", truth " << t;
  }
}

// --- Shininess 1 … 1e5 ---------------------------------------------------------------------------

// Directional light and viewer 30° either side of the z axis (H = z); normals at angle α from H,
// uniform azimuth. `dense`: half the normals within 3 lobe widths (α_w = √(2/s), where
// spec^s = cos^s α ≈ exp(−sα²/2) falls to 1/e), half spread over α ≤ 50°; sparse: all spread
// uniformly in solid angle over α ≤ 50°.
FitData HighlightSamples(const Material& truth, bool dense, size_t n, double sigma, uint64_t seed) {
  const double tilt = M_PI / 6.0;
  const glm::dvec3 l(std::sin(tilt), 0.0, std::cos(tilt)), v(-std::sin(tilt), 0.0, std::cos(tilt));
  FitData data;
  data.model = truth.model;
  SampleLighting lighting;
  lighting.ambient = {0.2, 0.2, 0.2};
  data.lighting.push_back(lighting);
  data.light_directional.push_back(1);
  Random random(seed);
  const double lobe = std::sqrt(2.0 / truth.shininess);
  const double max_angle = 50.0 * M_PI / 180.0;
  for (size_t i = 0; i < n; ++i) {
    double alpha;
    if (dense && i % 2 == 0) {
      alpha = std::min(3.0 * lobe, max_angle) * random.Uniform();
    } else {
      // Uniform in solid angle: cos α uniform over [cos max, 1].
      alpha = std::acos(1.0 - (1.0 - std::cos(max_angle)) * random.Uniform());
    }
    const double phi = 2.0 * M_PI * random.Uniform();
    const glm::dvec3 normal(std::sin(alpha) * std::cos(phi), std::sin(alpha) * std::sin(phi),
                            std::cos(alpha));
    const SampleGeometry g = ComputeGeometry(truth.model, normal, l, v, 0.0, true);
    Rgb value = Shade(truth, g, lighting);
    for (double& x : value) x += sigma * random.Normal();
    data.Add(g, 0, value, 1.0);
  }
  return data;
}

class ShininessRange : public ::testing::TestWithParam<double> {};

TEST_P(ShininessRange, DenseHighlightIsRecovered) {
  const double s = GetParam();
  const Material truth = MakeMaterial(s, {1.0, 0.0, 0.0});
  // Noise-free: every parameter to 1e-6 (the fit's rmse is at rounding level).
  const FitResult exact = FitMaterial(HighlightSamples(truth, true, 4000, 0.0, 3), FitOptions());
  ASSERT_TRUE(exact.usable) << exact.UnusableReason();
  ExpectRelative(exact, truth, 1e-6);
  ExpectFinite(exact);
  // Noise σ = 1e-3: within 5 reported standard errors.
  const FitResult noisy = FitMaterial(HighlightSamples(truth, true, 4000, 1e-3, 4), FitOptions());
  ASSERT_TRUE(noisy.usable) << noisy.UnusableReason();
  ExpectWithinStandardErrors(noisy, truth, 5.0);
  ExpectFinite(noisy);
}

TEST_P(ShininessRange, SparseHighlightIsRecoveredOrReported) {
  // 2000 normals uniform in solid angle: the lobe (solid angle ~2π/s) holds ~2000·2/(s·0.71)
  // samples: thousands for s = 1, a few for s = 1e3, none for s ≥ 1e4. With noise σ = 1e-3:
  // where samples see the peak the fit recovers s within 5 SE; where no sample sees more than
  // the noise of the highlight, shininess is reported as not determined.
  const double s = GetParam();
  const Material truth = MakeMaterial(s, {1.0, 0.0, 0.0});
  const FitData data = HighlightSamples(truth, false, 2000, 1e-3, 5);
  double peak = 0.0;  // the largest spec^s a sample sees
  for (size_t i = 0; i < data.size(); ++i) {
    peak = std::max(peak, std::pow(data.spec_base[i], s));
  }
  const FitResult result = FitMaterial(data, FitOptions());
  ExpectFinite(result);
  const double highlight = truth.ks[0] * peak;  // the brightest highlight a sample sees
  constexpr double kSigma = 1e-3;
  if (highlight >= 10.0 * kSigma) {
    // Seen at 10σ: determined.
    ASSERT_TRUE(result.usable) << "peak " << peak << ": " << result.UnusableReason();
    ExpectWithinStandardErrors(result, truth, 5.0);
  } else if (highlight < 3.0 * kSigma) {
    // Nowhere above 3σ: not determined, and said so.
    EXPECT_TRUE(IsUnconstrained(result, kLogShininess)) << "peak " << peak;
    for (int c = 0; c < 3; ++c) {  // kd is still measured
      EXPECT_LE(std::abs(result.material.kd[c] - truth.kd[c]),
                5.0 * StandardError(result, kKd + c));
    }
  } else {
    // In between: determined within its errors, or reported.
    if (!IsUnconstrained(result, kLogShininess)) ExpectWithinStandardErrors(result, truth, 5.0);
  }
  std::printf(
      "s = %g: peak spec^s %.3g, %s\n", s, peak,
      IsUnconstrained(result, kLogShininess) ? "shininess reported unconstrained" : "recovered");
}

INSTANTIATE_TEST_SUITE_P(LogSpaced, ShininessRange,
                         ::testing::Values(1.0, 10.0, 100.0, 1e3, 1e4, 1e5),
                         [](const ::testing::TestParamInfo<double>& info) {
                           return "s" + std::to_string(static_cast<int>(info.param));
                         });

// --- Scales --------------------------------------------------------------------------------------

// Two point lights at different distances so that b and c are both measured.
Scene ScaledScene(double length) {
  Scene scene = SphereScene({PointLight(1.2 * length, 1.6 * length, 2.0 * length),
                             PointLight(-4.0 * length, 1.0 * length, 6.0 * length)},
                            {0.1, 0.12, 0.08});
  scene.viewer.position = {0.0, 0.0, 5.0 * length, 1.0};
  scene.sphere->radius = length;
  return scene;
}

FitData SynthExact(const Scene& scene, const Material& truth, size_t n) {
  return testing::SynthFitData(scene, truth, n);
}

TEST(StressTest, ValueScaleScalesReflectancesExactly) {
  // I is linear in (ka, kd, ks): values ×k give reflectances ×k, the same s and attenuation.
  const Material base = MakeMaterial(40.0, {1.0, 0.3, 0.2});
  const Scene scene = ScaledScene(1.0);
  const FitResult reference = FitMaterial(SynthExact(scene, base, 4000), FitOptions());
  ASSERT_TRUE(reference.usable) << reference.UnusableReason();
  for (double k : {1e-6, 1e-3, 1e3, 1e6}) {
    Material truth = base;
    for (int c = 0; c < 3; ++c) truth.ka[c] *= k, truth.kd[c] *= k, truth.ks[c] *= k;
    const FitResult result = FitMaterial(SynthExact(scene, truth, 4000), FitOptions());
    ASSERT_TRUE(result.usable) << "k = " << k << ": " << result.UnusableReason();
    ExpectRelative(result, truth, 1e-6);
    ExpectFinite(result);
    // The decisions do not depend on the scale of the values.
    EXPECT_EQ(result.fixed.size(), reference.fixed.size()) << "k = " << k;
    EXPECT_NEAR(result.uncertainty.condition_number / reference.uncertainty.condition_number, 1.0,
                1e-3)
        << "k = " << k;
  }
}

TEST(StressTest, DistanceScaleScalesAttenuationExactly) {
  // Geometry ×L with a = 1: f_att is unchanged when b ∝ 1/L and c ∝ 1/L².
  const double b0 = 0.3, c0 = 0.2;
  for (double length : {1e-3, 1e-1, 1e1, 1e3}) {
    const Material truth = MakeMaterial(40.0, {1.0, b0 / length, c0 / (length * length)});
    const FitResult result =
        FitMaterial(SynthExact(ScaledScene(length), truth, 4000), FitOptions());
    ASSERT_TRUE(result.usable) << "L = " << length << ": " << result.UnusableReason();
    ExpectRelative(result, truth, 1e-6);
    EXPECT_NEAR(result.material.attenuation.linear * length, b0, 1e-6 * b0);
    EXPECT_NEAR(result.material.attenuation.quadratic * length * length, c0, 1e-6 * c0);
    ASSERT_EQ(result.fixed.size(), 1u) << "L = " << length;  // only the gauge
    ExpectFinite(result);
  }
}

// --- Geometry ------------------------------------------------------------------------------------

// A far light beside a near one (issue 28, item 2: with the far one 1e4 or 1e6 away the start's
// attenuation search, in units of the median distance alone, began in a wrong basin: kd 19% low
// at z = −860, converged, on exact data). Each light as bright as its fall-off makes it at the
// sphere, both lighting the cap; noise-free, so the fit is exact or not usable.
class FarAndNearLights : public ::testing::TestWithParam<double> {};

TEST_P(FarAndNearLights, AreFittedExactlyOrNotUsable) {
  const Material truth = MakeMaterial(30.0);
  const double far = GetParam();
  const Attenuation& a = truth.attenuation;
  const double far_intensity = a.constant + a.linear * far + a.quadratic * far * far;
  const glm::dvec3 direction = glm::normalize(glm::dvec3(-1.0, 2.0, 3.0));
  const Scene scene =
      SphereScene({PointLight(2.0, 1.0, 2.2),
                   PointLight(far * direction.x, far * direction.y, far * direction.z,
                              {0.8 * far_intensity, 0.9 * far_intensity, far_intensity})});
  const FitData data = testing::SynthFitData(scene, truth, 4000);
  const FitResult fit = FitMaterial(data, FitOptions());
  ExpectFinite(fit);
  if (!fit.usable) return;
  const auto fitted = MaterialToTheta(fit.material);
  const auto expected = MaterialToTheta(truth);
  for (int k = 0; k < kNumParameters; ++k) {
    if (IsUnconstrained(fit, k)) continue;
    EXPECT_LE(std::abs(fitted[k] - expected[k]), 1e-6 * std::max(1.0, std::abs(expected[k])))
        << ParameterName(k) << " at a far light of " << far << ": " << fitted[k] << " against "
        << expected[k];
  }
}

INSTANTIATE_TEST_SUITE_P(Distances, FarAndNearLights, ::testing::Values(1e2, 1e3, 1e4, 1e6));

TEST(StressTest, GrazingLightAndViewAreFitted) {
  // N = z; light and viewer from elevations down to 1e-9 rad (N·L, N·V → 0), mixed with ordinary
  // samples: the grazing ones have tiny but exact terms; the fit stays exact.
  const Material truth = MakeMaterial(40.0, {1.0, 0.0, 0.0});
  FitData data;
  SampleLighting lighting;
  lighting.ambient = {0.1, 0.1, 0.1};
  data.lighting.push_back(lighting);
  data.light_directional.push_back(1);
  const glm::dvec3 n(0.0, 0.0, 1.0);
  Random random(9);
  for (int i = 0; i < 3000; ++i) {
    const bool grazing = i % 3 == 0;
    const double light_elevation =
        grazing ? std::pow(10.0, -9.0 + 8.0 * random.Uniform()) : 0.2 + 1.3 * random.Uniform();
    const double view_elevation =
        grazing ? std::pow(10.0, -9.0 + 8.0 * random.Uniform()) : 0.2 + 1.3 * random.Uniform();
    const double light_azimuth = 2.0 * M_PI * random.Uniform();
    const double view_azimuth = 2.0 * M_PI * random.Uniform();
    auto dir = [](double elevation, double azimuth) {
      return glm::dvec3(std::cos(elevation) * std::cos(azimuth),
                        std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
    };
    const SampleGeometry g = ComputeGeometry(truth.model, n, dir(light_elevation, light_azimuth),
                                             dir(view_elevation, view_azimuth), 0.0, true);
    ASSERT_TRUE(std::isfinite(g.n_dot_l) && std::isfinite(g.spec_base));
    data.Add(g, 0, Shade(truth, g, lighting), 1.0);
  }
  const FitResult result = FitMaterial(data, FitOptions());
  ASSERT_TRUE(result.usable) << result.UnusableReason();
  ExpectRelative(result, truth, 1e-6);
  ExpectFinite(result);
}

TEST(StressTest, LightBehindAndUndefinedHalfVector) {
  // Samples lit exactly from behind (N·L = 0 and < 0) and with L = −V (H undefined) among
  // ordinary ones. Without ambient light the ones from behind carry nothing and are dropped
  // (reported in fit.skipped); L = −V with N·L > 0 gives no highlight (the viewer is behind the
  // surface) and a finite, exact diffuse term.
  const Material base = MakeMaterial(40.0, {1.0, 0.0, 0.0});
  Material truth = base;
  truth.ka = {0.0, 0.0, 0.0};
  const Scene scene = SphereScene({DirectionalLight(1, 1, 2)}, {0.0, 0.0, 0.0});
  FitData data = SynthExact(scene, truth, 3000);
  const glm::dvec3 n(0.0, 0.0, 1.0);
  const SampleLighting& lighting = data.lighting[0];
  for (int i = 0; i < 100; ++i) {
    const double angle = M_PI / 2.0 + 0.01 * i;  // exactly 90° first, then behind
    const glm::dvec3 l(std::cos(angle), 0.0, std::sin(angle) * (i == 0 ? 0.0 : 1.0));
    const glm::dvec3 l_behind(std::sin(0.01 * i), 0.0, -std::cos(0.01 * i));
    SampleGeometry g = ComputeGeometry(truth.model, n, i == 0 ? glm::dvec3(1, 0, 0) : l_behind,
                                       glm::dvec3(0, 0, 1), 0.0, true);
    EXPECT_EQ(g.n_dot_l, 0.0);
    data.Add(g, 0, {0.0, 0.0, 0.0}, 1.0);
    const glm::dvec3 l_front = glm::normalize(glm::dvec3(0.3, 0.1 * i / 100.0, 1.0));
    g = ComputeGeometry(truth.model, n, l_front, -l_front, 0.0, true);
    EXPECT_EQ(g.spec_base, 0.0);
    EXPECT_GT(g.n_dot_l, 0.0);
    data.Add(g, 0, Shade(truth, g, lighting), 1.0);
  }
  const FitResult result = FitMaterial(data, FitOptions());
  ASSERT_TRUE(result.usable) << result.UnusableReason();
  ASSERT_EQ(result.skipped.size(), 1u);
  EXPECT_NE(result.skipped[0].second.find("100 lit from behind"), std::string::npos)
      << result.skipped[0].second;
  EXPECT_EQ(result.samples, 3100u);
  ExpectRelative(result, truth, 1e-6);
  ExpectFinite(result);
}

// --- Precision, noise, outliers ------------------------------------------------------------------

// Rounds to `bits` significant bits (11 for half float, 24 for float32).
double RoundToBits(double x, int bits) {
  if (x == 0.0 || !std::isfinite(x)) return x;
  int exponent;
  const double mantissa = std::frexp(x, &exponent);
  return std::ldexp(std::round(std::ldexp(mantissa, bits)), exponent - bits);
}

FitData Quantised(int mode, const Material& truth) {
  // Values below 1 (8-bit codes cover [0, 1]): a dim directional light.
  const Scene scene = SphereScene(
      {DirectionalLight(2, 3, 4, {0.8, 0.8, 0.8}), DirectionalLight(-1, 0.5, 2, {0.5, 0.5, 0.5})},
      {0.3, 0.3, 0.3});
  SynthOptions options;
  options.num_samples = 5000;
  SampleSet samples = Synthesize(scene, truth, options);
  for (Rgb& v : samples.value) {
    for (double& x : v) {
      if (mode == 8) {
        x = std::round(std::clamp(x, 0.0, 1.0) * 255.0) / 255.0;
      } else {
        x = RoundToBits(x, mode);
      }
    }
  }
  return BuildFitData(scene, samples, truth.model);
}

TEST(StressTest, Float32InputIsFittedToItsPrecision) {
  // float32 rounding is 6e-8 of a value; the fit's parameters move by ~κ^½ times that at most
  // (κ ~ 1e4 here): 1e-5 relative holds with margin.
  const Material truth = MakeMaterial(20.0, {1.0, 0.0, 0.0});
  const FitResult result = FitMaterial(Quantised(24, truth), FitOptions());
  ASSERT_TRUE(result.usable) << result.UnusableReason();
  ExpectRelative(result, truth, 1e-5);
  ExpectFinite(result);
}

TEST(StressTest, HalfAndEightBitInputsAreWithinTheirStandardErrors) {
  // Quantisation acts as noise of σ = step/√12 (half: 2^-11 of a value; 8-bit: 1/255): the
  // residual σ̂ measures it and the truth is within 5 reported standard errors.
  const Material truth = MakeMaterial(20.0, {1.0, 0.0, 0.0});
  for (int mode : {11, 8}) {
    const FitResult result = FitMaterial(Quantised(mode, truth), FitOptions());
    ASSERT_TRUE(result.usable) << mode << ": " << result.UnusableReason();
    ExpectWithinStandardErrors(result, truth, 5.0);
    ExpectFinite(result);
    if (mode == 8)
      EXPECT_NEAR(result.uncertainty.residual_sigma, 1.0 / 255.0 / std::sqrt(12.0),
                  0.2 / 255.0 / std::sqrt(12.0));
  }
}

FitData Noisy(const Material& truth, size_t n, double sigma, uint64_t seed) {
  const Scene scene =
      SphereScene({DirectionalLight(2, 3, 4), DirectionalLight(-1, 0.5, 2)}, {0.3, 0.3, 0.3});
  SynthOptions options;
  options.num_samples = n;
  options.noise = sigma;
  options.noise_mode = NoiseMode::kAbsolute;
  options.seed = seed;
  return BuildFitData(scene, Synthesize(scene, truth, options), truth.model);
}

TEST(StressTest, HeavyNoiseGivesHonestErrors) {
  // σ = 0.1, comparable to the darkest values: the fit converges, each parameter it reports as
  // determined is within 5 SE, and those it cannot determine are named.
  const Material truth = MakeMaterial(20.0, {1.0, 0.0, 0.0});
  const FitResult result = FitMaterial(Noisy(truth, 2000, 0.1, 21), FitOptions());
  ASSERT_TRUE(result.converged) << result.termination;
  ExpectWithinStandardErrors(result, truth, 5.0);
  EXPECT_NEAR(result.uncertainty.residual_sigma, 0.1, 0.01);
  ExpectFinite(result);
}

TEST(StressTest, OnePercentOutliers) {
  // 1% of the samples 10× too bright. Least squares is pulled beyond its own error bars; Cauchy
  // (and Huber) stay within 5 sandwich standard errors.
  const Material truth = MakeMaterial(20.0, {1.0, 0.0, 0.0});
  FitData data = Noisy(truth, 5000, 0.005, 31);
  for (size_t i = 0; i < data.size(); i += 100) {
    for (double& v : data.observed[i]) v *= 10.0;
  }
  const FitResult least_squares = FitMaterial(data, FitOptions());
  ASSERT_TRUE(least_squares.converged);
  ExpectFinite(least_squares);
  for (LossType loss : {LossType::kCauchy, LossType::kHuber}) {
    FitOptions options;
    options.loss = loss;
    const FitResult robust = FitMaterial(data, options);
    ASSERT_TRUE(robust.usable) << ToString(loss) << ": " << robust.UnusableReason();
    EXPECT_NE(robust.uncertainty.method.find("sandwich"), std::string::npos);
    ExpectWithinStandardErrors(robust, truth, 5.0);
    ExpectFinite(robust);
    // Least squares misses by far more than what the data determine (its own σ̂ is inflated by
    // the outliers, so the robust fit's error bars are the yardstick).
    EXPECT_GT(std::abs(least_squares.material.kd[0] - truth.kd[0]),
              10.0 * StandardError(robust, kKd))
        << ToString(loss);
  }
}

// --- Degenerate sample sets ----------------------------------------------------------------------

TEST(StressTest, AllNormalsEqualIsReportedNotFitted) {
  // One normal, one directional light, one viewer: every sample has the same geometry, so each
  // channel is one equation in ka, kd, ks (s free too): reported, not returned as known.
  const Material truth = MakeMaterial(20.0, {1.0, 0.0, 0.0});
  FitData data;
  SampleLighting lighting;
  lighting.ambient = {0.2, 0.2, 0.2};
  data.lighting.push_back(lighting);
  data.light_directional.push_back(1);
  const SampleGeometry g =
      ComputeGeometry(truth.model, glm::dvec3(0, 0, 1), glm::normalize(glm::dvec3(0.3, 0, 1)),
                      glm::normalize(glm::dvec3(-0.2, 0.1, 1)), 0.0, true);
  Random random(3);
  for (int i = 0; i < 500; ++i) {
    Rgb value = Shade(truth, g, lighting);
    for (double& x : value) x += 1e-3 * random.Normal();
    data.Add(g, 0, value, 1.0);
  }
  const FitResult result = FitMaterial(data, FitOptions());
  EXPECT_FALSE(result.usable);
  EXPECT_TRUE(IsUnconstrained(result, kKd) || IsUnconstrained(result, kKa) ||
              IsUnconstrained(result, kKs));
  EXPECT_NE(result.UnusableReason().find("do not determine"), std::string::npos);
  // The prediction itself is determined: the rmse is the noise's.
  EXPECT_LT(result.rmse, 2e-3);
  ExpectFinite(result);
}

TEST(StressTest, OneLightPositionWithNoise) {
  // A single point light over a unit sphere at distance ~5.4 (d spans ±10%) with 0.5% noise: the
  // distances cannot separate b and c at that noise; the fit holds what it cannot tell from 0,
  // says so, and the rest is within 5 SE of the truth's equivalent.
  const Scene scene = SphereScene({PointLight(2, 3, 4)}, {0.1, 0.1, 0.1});
  const Material truth = MakeMaterial(40.0, {1.0, 0.1, 0.05});
  SynthOptions options;
  options.num_samples = 3000;
  options.noise = 0.005;
  options.noise_mode = NoiseMode::kAbsolute;
  const FitData data = BuildFitData(scene, Synthesize(scene, truth, options), truth.model);
  const FitResult result = FitMaterial(data, FitOptions());
  ASSERT_TRUE(result.usable) << result.UnusableReason();
  bool attenuation_held = false;
  for (const auto& [index, why] : result.fixed) {
    if (index == kAttLinear || index == kAttQuadratic) {
      attenuation_held = true;
      EXPECT_NE(why.find("cannot"), std::string::npos) << why;
    }
  }
  EXPECT_TRUE(attenuation_held);
  // The shininess does not depend on the attenuation's form.
  const double se = StandardError(result, kLogShininess);
  EXPECT_LE(std::abs(std::log(result.material.shininess) - std::log(40.0)), 5.0 * se);
  ExpectFinite(result);
}

TEST(StressTest, TwoSamplesAreReported) {
  const Scene scene = SphereScene({PointLight(2, 3, 4)}, {0.1, 0.1, 0.1});
  SynthOptions options;
  options.num_samples = 2;
  const Material truth = MakeMaterial(40.0, {1.0, 0.1, 0.05});
  const FitData data = BuildFitData(scene, Synthesize(scene, truth, options), truth.model);
  const FitResult result = FitMaterial(data, FitOptions());
  EXPECT_FALSE(result.usable);
  EXPECT_FALSE(result.unconstrained.empty());
  EXPECT_FALSE(result.uncertainty.available);
  EXPECT_NE(result.uncertainty.note.find("no residual degrees of freedom"), std::string::npos);
  ExpectFinite(result);
}

TEST(StressTest, ZeroSamplesIsAClearError) {
  FitData data;
  data.lighting.push_back(SampleLighting{});
  data.light_directional.push_back(1);
  data.dropped = 5;
  try {
    FitMaterial(data, FitOptions());
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no usable samples"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace phongfit

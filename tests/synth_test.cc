#include "phongfit/core/synth.h"

#include <gtest/gtest.h>

#include <cmath>
#include <glm/geometric.hpp>

#include "phongfit/core/error.h"
#include "phongfit/core/shading.h"
#include "test_util.h"

namespace phongfit {
namespace {

using testing::MakeMaterial;
using testing::PointLight;
using testing::SphereScene;

TEST(SynthTest, SameSeedSameSamplesOtherSeedOthers) {
  const Scene scene = SphereScene({PointLight(2, 3, 4), PointLight(-3, 0, 4)});
  SynthOptions options;
  options.num_samples = 500;
  options.noise = 0.01;
  const SampleSet a = Synthesize(scene, MakeMaterial(40), options);
  const SampleSet b = Synthesize(scene, MakeMaterial(40), options);
  options.seed = 2;
  const SampleSet c = Synthesize(scene, MakeMaterial(40), options);
  ASSERT_EQ(a.size(), 500u);
  EXPECT_EQ(a.position, b.position);
  EXPECT_EQ(a.value, b.value);
  EXPECT_NE(a.position, c.position);
}

TEST(SynthTest, DrawsAreFixedByTheStandard) {
  // The generator is std::mt19937_64 with our own transforms. The standard fixes its 10000th
  // output for the default seed 5489 ([rand.predef]: 9981545732273789042), so our 10000th uniform
  // is fixed on every platform too.
  Random random(5489);
  for (int i = 0; i < 9999; ++i) random.Uniform();
  EXPECT_EQ(random.Uniform(), static_cast<double>(9981545732273789042ull >> 11) * 0x1.0p-53);
}

TEST(SynthTest, SamplesAreOnTheSphereVisibleAndLit) {
  Scene scene = SphereScene({PointLight(2, 3, 4), PointLight(-3, 0, 1.5)});
  scene.sphere->center = {0.5, -0.2, 0.1};
  scene.sphere->radius = 0.7;
  SynthOptions options;
  options.num_samples = 2000;
  const SampleSet s = Synthesize(scene, MakeMaterial(40), options);
  size_t per_light[2] = {0, 0};
  for (size_t i = 0; i < s.size(); ++i) {
    EXPECT_NEAR(glm::length(s.position[i] - scene.sphere->center), 0.7, 1e-12);
    EXPECT_NEAR(glm::length(s.normal[i]), 1.0, 1e-12);
    const glm::dvec3 v = glm::dvec3(scene.viewer.position) - s.position[i];
    const glm::dvec3 l = glm::dvec3(scene.lights[s.light[i]].position) - s.position[i];
    EXPECT_GT(glm::dot(s.normal[i], v), 0.0);
    EXPECT_GT(glm::dot(s.normal[i], l), 0.0);
    ++per_light[s.light[i]];
  }
  // Lights are drawn uniformly; rejection favours neither by more than chance (~±3σ).
  EXPECT_GT(per_light[0], 300u);
  EXPECT_GT(per_light[1], 300u);
}

TEST(SynthTest, RelativeNoiseHasTheRequestedSpread) {
  const Scene scene = SphereScene({PointLight(2, 3, 4)});
  SynthOptions options;
  options.num_samples = 20000;
  const SampleSet clean = Synthesize(scene, MakeMaterial(40), options);
  options.noise = 0.05;
  const SampleSet noisy = Synthesize(scene, MakeMaterial(40), options);
  // Same seed: same points; the noise draws follow the geometry's.
  double sum = 0.0, sum_sq = 0.0;
  size_t n = 0;
  for (size_t i = 0; i < clean.size(); ++i) {
    ASSERT_EQ(clean.position[i], noisy.position[i]);
    for (int c = 0; c < 3; ++c) {
      const double z = (noisy.value[i][c] / clean.value[i][c] - 1.0) / 0.05;
      sum += z;
      sum_sq += z * z;
      ++n;
    }
  }
  const double mean = sum / n, sd = std::sqrt(sum_sq / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 4.0 / std::sqrt(n));  // 4 standard errors
  EXPECT_NEAR(sd, 1.0, 0.02);
}

TEST(SynthTest, AbsoluteNoise) {
  const Scene scene = SphereScene({PointLight(2, 3, 4)});
  SynthOptions options;
  options.num_samples = 20000;
  const SampleSet clean = Synthesize(scene, MakeMaterial(40), options);
  options.noise = 0.01;
  options.noise_mode = NoiseMode::kAbsolute;
  const SampleSet noisy = Synthesize(scene, MakeMaterial(40), options);
  double sum_sq = 0.0;
  for (size_t i = 0; i < clean.size(); ++i) {
    const double d = noisy.value[i][0] - clean.value[i][0];
    sum_sq += d * d;
  }
  EXPECT_NEAR(std::sqrt(sum_sq / clean.size()), 0.01, 0.0003);
}

TEST(SynthTest, RenderedValuesMatchTheModel) {
  const Scene scene = SphereScene({PointLight(2, 3, 4)});
  SynthOptions options;
  options.num_samples = 100;
  const Material m = MakeMaterial(40);
  const SampleSet s = Synthesize(scene, m, options);
  for (size_t i = 0; i < s.size(); ++i) {
    SampleGeometry g;
    ASSERT_TRUE(ComputeSampleGeometry(scene, s, i, m.model, &g));
    EXPECT_EQ(s.value[i], Shade(m, g, LightingOf(scene, 0)));
  }
}

TEST(SynthTest, Errors) {
  Scene scene = SphereScene({PointLight(2, 3, 4)});
  SynthOptions options;
  std::vector<std::string> errors;
  options.num_samples = 0;
  options.noise = -1;
  EXPECT_FALSE(options.Check(&errors));
  EXPECT_EQ(errors.size(), 2u);
  options = SynthOptions();
  // A light inside the sphere lights nothing the viewer sees.
  Scene inside = SphereScene({PointLight(0, 0, 0)});
  EXPECT_THROW(Synthesize(inside, MakeMaterial(40), options), InputError);
  scene.sphere.reset();
  EXPECT_THROW(Synthesize(scene, MakeMaterial(40), options), InputError);
}

}  // namespace
}  // namespace phongfit

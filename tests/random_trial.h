// Random valid scenes for property tests: 1–8 point and directional lights with their own
// specular colours, light intensities 10^U(−8, 8) with the material scaled inversely, distance
// units 1e-3 / 1 / 1e3, ambient light or none, Phong and Blinn-Phong, shininess log-uniform in
// 1…1e5, ks channels and whole ks exactly 0, b and c 0 or not, point or directional viewer,
// weights of any scale. A seed gives the same trial on every platform (synth.h Random).
#ifndef PHONGFIT_TESTS_RANDOM_TRIAL_H_
#define PHONGFIT_TESTS_RANDOM_TRIAL_H_

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <glm/geometric.hpp>
#include <sstream>
#include <string>
#include <utility>

#include "phongfit/core/error.h"
#include "phongfit/core/scene.h"
#include "phongfit/core/synth.h"

namespace phongfit::testing {

struct Trial {
  Scene scene;
  Material truth;
  SampleSet samples;
  double light_scale = 1.0;    // K: lights × K, material × 1/K
  double distance_unit = 1.0;  // L: positions × L, b × 1/L, c × 1/L²
  double weight_scale = 0.0;   // 0: no weights
  std::string description;
};

inline glm::dvec3 RandomDirection(Random* random) {
  const double z = 2.0 * random->Uniform() - 1.0;
  const double phi = 2.0 * M_PI * random->Uniform();
  const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
  return {r * std::cos(phi), r * std::sin(phi), z};
}

inline double LogUniform(Random* random, double lo, double hi) {
  return std::exp(std::log(lo) + (std::log(hi) - std::log(lo)) * random->Uniform());
}

inline Rgb RandomColour(Random* random, double lo, double hi) {
  return {lo + (hi - lo) * random->Uniform(), lo + (hi - lo) * random->Uniform(),
          lo + (hi - lo) * random->Uniform()};
}

inline uint64_t EnvOr(const char* name, uint64_t fallback) {
  const char* text = std::getenv(name);
  return text != nullptr ? std::strtoull(text, nullptr, 10) : fallback;
}

// The first seed of a run of trials: from the clock, or PHONGFIT_RANDOM_SEED where set; printed
// with `what`, so that a failure can be replayed.
inline uint64_t BaseSeed(const char* what) {
  const uint64_t clock = static_cast<uint64_t>(
      std::chrono::system_clock::now().time_since_epoch().count() / 1000 % 1000000000);
  const uint64_t base = EnvOr("PHONGFIT_RANDOM_SEED", clock * 1000);
  std::printf("%s: seeds from %llu (replay with PHONGFIT_RANDOM_SEED=%llu)\n", what,
              static_cast<unsigned long long>(base), static_cast<unsigned long long>(base));
  return base;
}

// The first seed of a randomized test that CI runs on fixed seeds: `fixed` by default (CI must not
// fail on a draw), PHONGFIT_RANDOM_SEED=S for S, and PHONGFIT_RANDOM_SEED=clock for a base drawn
// from the clock (fresh scenes each run).
inline uint64_t FixedOrChosenSeed(uint64_t fixed) {
  const char* text = std::getenv("PHONGFIT_RANDOM_SEED");
  if (text != nullptr && std::string(text) == "clock") {
    return static_cast<uint64_t>(std::chrono::system_clock::now().time_since_epoch().count() /
                                 1000 % 1000000000) *
           1000;
  }
  return EnvOr("PHONGFIT_RANDOM_SEED", fixed);
}

// One random valid scene, material and `num_samples` noise-free samples. Returns false where the
// scene turned out invalid (a light that lights no point the viewer sees): the caller draws
// another.
inline bool MakeTrial(uint64_t seed, size_t num_samples, Trial* trial) {
  Random random(seed);
  const double light_scale = std::pow(10.0, -8.0 + 16.0 * random.Uniform());
  const double units[] = {1e-3, 1.0, 1e3};
  const double unit = units[std::min(2, static_cast<int>(3.0 * random.Uniform()))];
  Scene& scene = trial->scene;
  scene = Scene{};
  scene.sphere = SphereGeometry{{0.0, 0.0, 0.0}, unit};
  const glm::dvec3 view_direction = RandomDirection(&random);
  const bool directional_viewer = random.Uniform() < 0.25;
  if (directional_viewer) {
    scene.viewer.position = glm::dvec4(view_direction, 0.0);
  } else {
    scene.viewer.position =
        glm::dvec4(view_direction * (unit * (2.5 + 17.5 * random.Uniform())), 1.0);
  }
  const bool ambient = random.Uniform() < 0.5;
  scene.ambient = ambient ? RandomColour(&random, 0.05, 0.5) : Rgb{0.0, 0.0, 0.0};
  const int num_lights = 1 + std::min(7, static_cast<int>(8.0 * random.Uniform()));
  int point_lights = 0;
  for (int i = 0; i < num_lights; ++i) {
    // Towards the viewer's side, so that the light lights some of what the viewer sees.
    glm::dvec3 direction = RandomDirection(&random);
    if (glm::dot(direction, view_direction) < 0.0)
      direction -= 1.2 * glm::dot(direction, view_direction) * view_direction;
    direction = glm::normalize(direction);
    Light light;
    const bool directional = random.Uniform() < 0.3;
    if (directional) {
      light.position = glm::dvec4(direction, 0.0);
    } else {
      light.position = glm::dvec4(direction * (unit * (1.5 + 18.5 * random.Uniform())), 1.0);
      ++point_lights;
    }
    light.diffuse = RandomColour(&random, 0.2, 1.0);
    light.specular = random.Uniform() < 0.5 ? light.diffuse : RandomColour(&random, 0.2, 1.0);
    scene.lights.push_back(light);
  }
  for (Light& light : scene.lights) {
    for (double& x : light.diffuse) x *= light_scale;
    for (double& x : light.specular) x *= light_scale;
  }
  for (double& x : scene.ambient) x *= light_scale;

  Material& m = trial->truth;
  m = Material{};
  m.model = random.Uniform() < 0.5 ? ShadingModel::kBlinnPhong : ShadingModel::kPhong;
  m.ka = RandomColour(&random, 0.05, 0.5);
  m.kd = RandomColour(&random, 0.05, 1.0);
  m.ks = RandomColour(&random, 0.05, 1.0);
  const double ks_zero = random.Uniform();
  if (ks_zero < 0.1) {
    m.ks = {0.0, 0.0, 0.0};
  } else if (ks_zero < 0.3) {
    m.ks[std::min(2, static_cast<int>(3.0 * random.Uniform()))] = 0.0;
  }
  m.shininess = LogUniform(&random, 1.0, 1e5);
  m.attenuation.constant = 1.0;
  m.attenuation.linear = random.Uniform() < 0.3 ? 0.0 : LogUniform(&random, 1e-2, 1.0) / unit;
  m.attenuation.quadratic =
      random.Uniform() < 0.3 ? 0.0 : LogUniform(&random, 1e-3, 0.3) / (unit * unit);
  for (Rgb* k : {&m.ka, &m.kd, &m.ks}) {
    for (double& x : *k) x /= light_scale;
  }
  if (!ambient) m.ka = {0.0, 0.0, 0.0};

  SynthOptions options;
  options.num_samples = num_samples;
  options.seed = seed;
  try {
    trial->samples = Synthesize(scene, m, options);
  } catch (const InputError&) {
    return false;
  }
  trial->weight_scale = 0.0;
  if (random.Uniform() < 0.5) {
    trial->weight_scale = std::pow(10.0, -30.0 + 60.0 * random.Uniform());
    trial->samples.weight.resize(trial->samples.size());
    for (double& w : trial->samples.weight)
      w = trial->weight_scale * (0.5 + 1.5 * random.Uniform());
  }
  trial->light_scale = light_scale;
  trial->distance_unit = unit;
  std::ostringstream d;
  d << num_lights << " lights (" << point_lights << " point), K = " << light_scale
    << ", L = " << unit << (ambient ? ", ambient" : ", no ambient")
    << (directional_viewer ? ", directional viewer" : ", point viewer") << ", "
    << (m.model == ShadingModel::kPhong ? "Phong" : "Blinn-Phong") << ", s = " << m.shininess
    << ", ks = (" << m.ks[0] << ", " << m.ks[1] << ", " << m.ks[2]
    << "), b = " << m.attenuation.linear << ", c = " << m.attenuation.quadratic << ", weights ×"
    << trial->weight_scale;
  trial->description = d.str();
  return true;
}

// Runs `run(seed, &valid)` (which returns "" on success, else what is wrong) on the seeds base,
// base + 1, … until `count` of them draw a valid trial (at most 10·count seeds), each failure a
// test failure; prints and returns how many were fitted and how many wrong.
template <typename Run>
std::pair<uint64_t, uint64_t> RunTrials(const char* what, uint64_t base, uint64_t count,
                                        const Run& run) {
  std::printf("%s: seeds from %llu (replay with PHONGFIT_RANDOM_SEED=%llu)\n", what,
              static_cast<unsigned long long>(base), static_cast<unsigned long long>(base));
  uint64_t fitted = 0, failed = 0;
  for (uint64_t seed = base; fitted < count && seed < base + 10 * count; ++seed) {
    bool valid = false;
    const std::string failure = run(seed, &valid);
    if (!valid) continue;
    ++fitted;
    if (!failure.empty()) {
      ++failed;
      ADD_FAILURE() << failure;
    }
  }
  EXPECT_EQ(fitted, count) << "too few valid scenes drawn";
  std::printf("%s: %llu fitted, %llu wrong\n", what, static_cast<unsigned long long>(fitted),
              static_cast<unsigned long long>(failed));
  return {fitted, failed};
}

}  // namespace phongfit::testing

#endif  // PHONGFIT_TESTS_RANDOM_TRIAL_H_

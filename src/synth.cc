#include "phongfit/core/synth.h"

#include <cmath>
#include <glm/geometric.hpp>

#include "phongfit/core/error.h"
#include "phongfit/core/shading.h"

namespace phongfit {

Random::Random(uint64_t seed) : engine_(seed) {}

double Random::Uniform() {
  // The top 53 bits as a fraction: exact, and the same everywhere (std::uniform_real_distribution
  // is not specified bit for bit).
  return static_cast<double>(engine_() >> 11) * 0x1.0p-53;
}

double Random::Normal() {
  // 1 − U lies in (0, 1], so the logarithm is finite.
  const double u1 = 1.0 - Uniform();
  const double u2 = Uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

bool SynthOptions::Check(std::vector<std::string>* errors) const {
  const size_t before = errors->size();
  if (num_samples == 0)
    errors->push_back("SynthOptions::num_samples: the number of samples must be positive");
  if (!(noise >= 0.0) || !std::isfinite(noise)) {
    errors->push_back("SynthOptions::noise: must be a finite number >= 0, got " +
                      std::to_string(noise));
  }
  return errors->size() == before;
}

SampleSet Synthesize(const Scene& scene, const Material& material, const SynthOptions& options) {
  if (!scene.sphere) {
    throw InputError(scene.file.string() +
                     ": geometry: synth needs \"geometry\": {\"sphere\": ...}");
  }
  const SphereGeometry& sphere = *scene.sphere;
  Random random(options.seed);
  SampleSet samples;
  samples.Reserve(options.num_samples);
  std::vector<size_t> drawn(scene.lights.size(), 0), kept(scene.lights.size(), 0);
  // Rejection sampling must end even where a light lights nothing the viewer sees.
  constexpr size_t kMinDrawsPerLight = 100000;
  while (samples.size() < options.num_samples) {
    const size_t light = std::min(static_cast<size_t>(random.Uniform() * scene.lights.size()),
                                  scene.lights.size() - 1);
    // A uniform point on the sphere: z uniform in [−1, 1], azimuth uniform.
    const double z = 2.0 * random.Uniform() - 1.0;
    const double phi = 2.0 * M_PI * random.Uniform();
    const double r_xy = std::sqrt(std::max(0.0, 1.0 - z * z));
    const glm::dvec3 n(r_xy * std::cos(phi), r_xy * std::sin(phi), z);
    const glm::dvec3 p = sphere.center + sphere.radius * n;
    ++drawn[light];
    if (drawn[light] >= kMinDrawsPerLight && kept[light] * 1000000 < drawn[light]) {
      throw InputError(scene.file.string() + ": lights[" + std::to_string(light) +
                       "]: lights (almost) no point of the sphere that the viewer sees");
    }
    glm::dvec3 l, v;
    double distance;
    if (!DirectionToLight(scene.lights[light], p, &l, &distance)) continue;
    if (!DirectionToViewer(scene.viewer, p, &v)) continue;
    // Keep points the viewer sees (a sphere does not occlude itself) and the light lights.
    if (!(glm::dot(n, v) > 0.0) || !(glm::dot(n, l) > 0.0)) continue;
    ++kept[light];
    if (options.progress && samples.size() % 65536 == 0) {
      options.progress(samples.size(), options.num_samples);
    }
    samples.light.push_back(static_cast<int32_t>(light));
    samples.position.push_back(p);
    samples.normal.push_back(n);
    samples.value.push_back({0.0, 0.0, 0.0});
  }
  if (options.progress) options.progress(samples.size(), options.num_samples);
  RenderSamples(scene, material, &samples);
  if (options.noise > 0.0) {
    for (Rgb& value : samples.value) {
      for (double& x : value) {
        const double sigma =
            options.noise_mode == NoiseMode::kRelative ? options.noise * x : options.noise;
        x += sigma * random.Normal();
      }
    }
  }
  return samples;
}

}  // namespace phongfit

// Synthetic data for the benchmarks, built straight into FitData in slices so that no full
// SampleSet is ever held (the fit's memory is then what is measured, not the generator's).
#ifndef PHONGFIT_BENCH_BENCH_DATA_H_
#define PHONGFIT_BENCH_BENCH_DATA_H_

#include <algorithm>
#include <cstdint>

#include "phongfit/core/scene.h"
#include "phongfit/core/synth.h"
#include "phongfit/fit/fit_data.h"

namespace phongfit::bench {

// One point light, a dim ambient light, a unit sphere seen from (0, 0, 5).
inline Scene BenchScene() {
  Scene scene;
  scene.ambient = {0.1, 0.1, 0.1};
  Light light;
  light.position = {2.0, 3.0, 4.0, 1.0};
  scene.lights = {light};
  scene.viewer.position = {0.0, 0.0, 5.0, 1.0};
  scene.sphere = SphereGeometry{};
  return scene;
}

inline Material BenchMaterial() {
  Material m;
  m.ka = {0.2, 0.15, 0.1};
  m.kd = {0.6, 0.4, 0.3};
  m.ks = {0.5, 0.5, 0.45};
  m.shininess = 40.0;
  m.attenuation = {1.0, 0.1, 0.05};
  return m;
}

// n samples with relative Gaussian noise, synthesised in slices of 1e5 (slice k uses seed·1e6+k).
inline FitData MakeBenchData(const Scene& scene, const Material& truth, size_t n, double noise,
                             uint64_t seed) {
  FitData data;
  data.model = truth.model;
  constexpr size_t kSlice = 100000;
  for (size_t begin = 0, k = 0; begin < n; begin += kSlice, ++k) {
    SynthOptions options;
    options.num_samples = std::min(kSlice, n - begin);
    options.noise = noise;
    options.seed = seed * 1000000 + k;
    FitData slice = BuildFitData(scene, Synthesize(scene, truth, options), truth.model);
    if (data.lighting.empty()) {
      data.lighting = slice.lighting;
      data.light_directional = slice.light_directional;
      data.n_dot_l.reserve(n), data.spec_base.reserve(n), data.log_spec.reserve(n);
      data.distance.reserve(n), data.light.reserve(n), data.observed.reserve(n);
    }
    auto append = [](auto& to, const auto& from) { to.insert(to.end(), from.begin(), from.end()); };
    append(data.n_dot_l, slice.n_dot_l);
    append(data.spec_base, slice.spec_base);
    append(data.log_spec, slice.log_spec);
    append(data.distance, slice.distance);
    append(data.light, slice.light);
    append(data.observed, slice.observed);
  }
  return data;
}

}  // namespace phongfit::bench

#endif  // PHONGFIT_BENCH_BENCH_DATA_H_

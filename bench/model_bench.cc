// The forward model's throughput: samples shaded per second from geometry (normal, point, light,
// viewer) to RGB, and from precomputed colour-free terms (the fit's inner loop), for Blinn-Phong
// and Phong, with 1 and 8 lights (a sample sees one light; more lights spread the lookups).
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "bench_data.h"
#include "phong_kernel.h"
#include "phongfit/core/model.h"
#include "phongfit/core/samples.h"
#include "phongfit/core/scene.h"
#include "phongfit/core/shading.h"
#include "phongfit/core/synth.h"

namespace phongfit {
namespace {

Scene SceneWithLights(int num_lights) {
  Scene scene;
  scene.ambient = {0.1, 0.1, 0.1};
  for (int k = 0; k < num_lights; ++k) {
    Light light;
    const double angle = 2.0 * M_PI * k / num_lights;
    light.position = {3.0 * std::cos(angle), 3.0 * std::sin(angle), 4.0, 1.0};
    light.diffuse = {1.0, 0.9 - 0.05 * k, 0.8};
    scene.lights.push_back(light);
  }
  scene.viewer.position = {0.0, 0.0, 5.0, 1.0};
  scene.sphere = SphereGeometry{};
  return scene;
}

Material BenchMaterial(ShadingModel model) {
  Material m = bench::BenchMaterial();
  m.model = model;
  return m;
}

constexpr size_t kSamples = 1 << 16;

// From geometry: the colour-free terms and the shading, per sample.
void BM_ShadeFromGeometry(benchmark::State& state) {
  const ShadingModel model = state.range(0) == 0 ? ShadingModel::kBlinnPhong : ShadingModel::kPhong;
  const Scene scene = SceneWithLights(static_cast<int>(state.range(1)));
  SynthOptions options;
  options.num_samples = kSamples;
  const Material m = BenchMaterial(model);
  const SampleSet samples = Synthesize(scene, m, options);
  std::vector<SampleLighting> lighting;
  for (size_t l = 0; l < scene.lights.size(); ++l) lighting.push_back(LightingOf(scene, l));
  const auto theta = MaterialToTheta(m);
  double sink = 0.0;
  for (auto _ : state) {
    for (size_t i = 0; i < samples.size(); ++i) {
      SampleGeometry g;
      ComputeSampleGeometry(scene, samples, i, model, &g);
      double rgb[3];
      ShadeRgb(theta.data(), g, lighting[samples.light[i]], rgb);
      sink += rgb[0] + rgb[1] + rgb[2];
    }
    benchmark::DoNotOptimize(sink);
  }
  state.SetItemsProcessed(state.iterations() * samples.size());
}

// From precomputed terms, with the analytic derivatives (what one fit iteration does a sample).
void BM_ShadeWithPartials(benchmark::State& state) {
  const ShadingModel model = state.range(0) == 0 ? ShadingModel::kBlinnPhong : ShadingModel::kPhong;
  const Scene scene = SceneWithLights(static_cast<int>(state.range(1)));
  SynthOptions options;
  options.num_samples = kSamples;
  const Material m = BenchMaterial(model);
  const SampleSet samples = Synthesize(scene, m, options);
  std::vector<SampleGeometry> geometry(samples.size());
  std::vector<double> log_spec(samples.size());
  for (size_t i = 0; i < samples.size(); ++i) {
    ComputeSampleGeometry(scene, samples, i, model, &geometry[i]);
    log_spec[i] = geometry[i].spec_base > 0 ? std::log(geometry[i].spec_base) : 0.0;
  }
  std::vector<SampleLighting> lighting;
  for (size_t l = 0; l < scene.lights.size(); ++l) lighting.push_back(LightingOf(scene, l));
  const auto theta = MaterialToTheta(m);
  double sink = 0.0;
  for (auto _ : state) {
    for (size_t i = 0; i < samples.size(); ++i) {
      const SampleGeometry& g = geometry[i];
      double rgb[3];
      ChannelPartials partials[3];
      ShadeRgbWithPartials(theta.data(), m.shininess, g.n_dot_l, g.spec_base, log_spec[i],
                           g.distance, g.directional, lighting[samples.light[i]], rgb, partials);
      sink += rgb[0] + partials[1].d[3];
    }
    benchmark::DoNotOptimize(sink);
  }
  state.SetItemsProcessed(state.iterations() * samples.size());
}

BENCHMARK(BM_ShadeFromGeometry)->ArgNames({"phong", "lights"})->ArgsProduct({{0, 1}, {1, 8}});
BENCHMARK(BM_ShadeWithPartials)->ArgNames({"phong", "lights"})->ArgsProduct({{0, 1}, {1, 8}});

}  // namespace
}  // namespace phongfit

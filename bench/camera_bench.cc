// The cost of a camera's pixel geometry: ComputePixelGeometry of a sphere filling a 1024×768
// pinhole view, without and with lens distortion (Newton's undistortion per pixel), so that the
// price of a distorted camera per view is known.
//   build/bench/camera_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "phongfit/image/image_scene.h"

namespace phongfit {
namespace {

ImageSetSpec SphereSpec(bool distorted) {
  ImageSetSpec spec;
  spec.views.resize(1);
  Camera& c = spec.camera;
  c.type = Camera::Type::kPinhole;
  c.fx = c.fy = 900.0;
  c.cx = 511.5;
  c.cy = 383.5;
  c.center = {0.0, 0.0, 3.0};  // axes: right +x, down −y, forward −z (the defaults)
  if (distorted) {
    // A typical wide-angle calibration: barrel distortion with small tangential terms.
    c.distortion.k1 = -0.28;
    c.distortion.k2 = 0.09;
    c.distortion.p1 = 0.0008;
    c.distortion.p2 = -0.0005;
    c.distortion.k3 = -0.012;
  }
  spec.geometry.type = ImageGeometry::Type::kSphere;
  spec.geometry.radius = 1.0;
  return spec;
}

void BM_PixelGeometry(benchmark::State& state) {
  const ImageSetSpec spec = SphereSpec(state.range(0) != 0);
  size_t pixels = 0;
  for (auto _ : state) {
    const PixelGeometry g = ComputePixelGeometry(spec, 1024, 768);
    pixels = g.size();
    benchmark::DoNotOptimize(g.position.data());
  }
  state.counters["geometry_pixels"] = static_cast<double>(pixels);
  state.SetItemsProcessed(state.iterations() * 1024 * 768);
}
BENCHMARK(BM_PixelGeometry)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace phongfit

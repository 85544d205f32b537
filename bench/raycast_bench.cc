// Ray casting a mesh scene's view (image_scene.h's mesh geometry, on the Embree ray tracer):
//   raycast_bench [--subdivisions 8] [--size 1024] [--repeats 5]
// A tessellated sphere of 20·4^s triangles (8: 1,310,720) filling most of a pinhole view of
// size × size pixels (1024: 1 megapixel); times, as medians of --repeats runs, the acceleration
// structure's build, the primary rays (ComputePixelGeometry: the pixels' points, normals, face
// normals) and one light's shadow rays (FindShadows), on every core.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "bench_timing.h"
#include "phongfit/image/image_scene.h"
#include "phongfit/image/mesh.h"
#include "phongfit/image/ray_tracer.h"

namespace phongfit {
namespace {

using bench::CpuSeconds;
using bench::Median;

struct Time {
  double wall = 0.0, cpu = 0.0;
};

template <typename Fn>
Time Seconds(const Fn& fn) {
  const double cpu = CpuSeconds();
  const double wall = bench::Seconds(fn);
  return {wall, CpuSeconds() - cpu};
}

// Medians of the wall and CPU times, as "wall s (cpu s CPU)".
std::string MedianText(const std::vector<Time>& times) {
  std::vector<double> wall, cpu;
  for (const Time& t : times) {
    wall.push_back(t.wall);
    cpu.push_back(t.cpu);
  }
  char text[64];
  std::snprintf(text, sizeof(text), "%.3f s (%.3f s CPU)", Median(wall), Median(cpu));
  return text;
}

int Run(int subdivisions, int size, int repeats) {
  const TriangleMesh mesh = TessellatedSphere({0.0, 0.0, 0.0}, 1.0, subdivisions, true);
  ImageSetSpec spec;
  spec.views.push_back({});
  spec.geometry.type = ImageGeometry::Type::kMesh;
  spec.camera.type = Camera::Type::kPinhole;
  // From (0, 0, 3) looking down −z (the default axes): the sphere's disc covers 2/3 of the view.
  spec.camera.center = {0.0, 0.0, 3.0};
  spec.camera.fx = spec.camera.fy = 1.3 * size;
  spec.camera.cx = spec.camera.cy = 0.5 * (size - 1);
  Light light;
  light.position = {2.0, 3.0, 4.0, 1.0};

  std::vector<Time> build, primary, shadow;
  size_t hits = 0, shadowed = 0;
  for (int r = 0; r < repeats; ++r) {
    std::shared_ptr<const RayTracer> tracer;
    TriangleMesh copy = mesh;  // not timed
    build.push_back(Seconds([&] { tracer = std::make_shared<const RayTracer>(std::move(copy)); }));
    PixelGeometry geometry;
    primary.push_back(
        Seconds([&] { geometry = ComputePixelGeometry(spec, spec.camera, size, size, tracer); }));
    geometry.shadows = true;
    std::vector<uint8_t> blocked;
    shadow.push_back(Seconds([&] { blocked = FindShadows(geometry, light); }));
    hits = geometry.size();
    shadowed = static_cast<size_t>(std::count(blocked.begin(), blocked.end(), 1));
  }
  std::printf(
      "%zu triangles, %dx%d pixels (%zu hit the mesh), %u hardware threads; medians of %d runs:\n"
      "  build %s\n  primary rays %s\n  shadow rays %s (%zu shadowed)\n",
      mesh.NumTriangles(), size, size, hits, std::thread::hardware_concurrency(), repeats,
      MedianText(build).c_str(), MedianText(primary).c_str(), MedianText(shadow).c_str(), shadowed);
  return 0;
}

}  // namespace
}  // namespace phongfit

int main(int argc, char** argv) {
  CLI::App app("Times ray casting a mesh scene's view");
  int subdivisions = 8, size = 1024, repeats = 5;
  app.add_option("--subdivisions", subdivisions, "of the icosahedron: 20·4^s triangles")
      ->check(CLI::Range(0, 9))
      ->capture_default_str();
  app.add_option("--size", size, "view width and height in pixels")
      ->check(CLI::Range(1, 8192))
      ->capture_default_str();
  app.add_option("--repeats", repeats, "runs; the medians are printed")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  return phongfit::Run(subdivisions, size, repeats);
}

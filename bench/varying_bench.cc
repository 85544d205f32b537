// The per-pixel fit's time (fit/varying_fit.h) beside the uniform fit's, in one run:
//   varying_bench --scene ball.json            an image scene: its samples loaded once, then
//                                              FitMaterial and FitVaryingMaterial alternately
//   varying_bench --make-scene DIR --size 1024 --views 50
//                                              an image scene to time the tool on, end to end
//   varying_bench --grid --csv times.csv       synthetic sets of N×N pixels under V lights, every
//                                              size fitted both ways; the table (and a CSV to plot)
// Medians of --repeats runs; the ratio is of the medians measured side by side.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "bench_timing.h"
#include "phongfit/core/material_io.h"
#include "phongfit/core/shading.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_data.h"
#include "phongfit/fit/varying_fit.h"
#include "phongfit/image/image_io.h"
#include "phongfit/image/image_render.h"
#include "phongfit/image/image_scene.h"

namespace phongfit {
namespace {

using bench::Median;
using bench::Seconds;

struct Timing {
  double uniform = 0.0;  // median seconds
  double varying = 0.0;
  int varying_iterations = 0;
  double varying_rmse = 0.0, uniform_rmse = 0.0;
};

Timing TimeBoth(const PixelFitData& pixels, int repeats, int threads) {
  FitOptions options;
  options.num_threads = threads;
  VaryingParameters vary;
  vary.kd = true;
  std::vector<double> uniform, varying;
  Timing t;
  for (int r = 0; r < repeats; ++r) {
    uniform.push_back(Seconds([&] { t.uniform_rmse = FitMaterial(pixels.data, options).rmse; }));
    varying.push_back(Seconds([&] {
      const VaryingFitResult fit = FitVaryingMaterial(pixels, options, vary);
      t.varying_iterations = fit.iterations;
      t.varying_rmse = fit.rmse;
    }));
  }
  t.uniform = Median(uniform);
  t.varying = Median(varying);
  return t;
}

// N×N pixels over a unit sphere's cap seen orthographically from +z, under `views` point lights
// at random directions above the horizon and distances 3 to 9, kd a checker with a ramp, 1%
// relative noise. Built straight into the fit's arrays.
PixelFitData GridData(int n, int views, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.01);
  Scene scene;
  scene.ambient = {0.05, 0.05, 0.05};
  scene.viewer.position = {0.0, 0.0, 1.0, 0.0};
  for (int v = 0; v < views; ++v) {
    const double phi = 2.0 * M_PI * unit(rng), z = 0.3 + 0.7 * unit(rng);
    const double r = std::sqrt(1.0 - z * z), d = 3.0 + 6.0 * unit(rng);
    Light light;
    light.position = {d * r * std::cos(phi), d * r * std::sin(phi), d * z, 1.0};
    scene.lights.push_back(light);
  }
  Material truth;
  truth.ka = {0.2, 0.15, 0.1};
  truth.ks = {0.5, 0.5, 0.45};
  truth.shininess = 30.0;
  truth.attenuation = {1.0, 0.1, 0.05};
  PixelFitData out;
  out.width = out.height = n;
  out.data = BuildFitData(scene, SampleSet(), truth.model);
  const glm::dvec3 view_dir(0.0, 0.0, 1.0);
  for (int l = 0; l < views; ++l) {
    const Light& light = scene.lights[l];
    const SampleLighting lighting = LightingOf(scene, l);
    for (int y = 0; y < n; ++y) {
      for (int x = 0; x < n; ++x) {
        const double u = 2.0 * (x + 0.5) / n - 1.0, v = 2.0 * (y + 0.5) / n - 1.0;
        if (u * u + v * v > 0.95 * 0.95) continue;
        const glm::dvec3 p(u, v, std::sqrt(1.0 - u * u - v * v));
        glm::dvec3 to_light;
        double distance = 0.0;
        DirectionToLight(light, p, &to_light, &distance);
        const SampleGeometry g =
            ComputeGeometry(truth.model, p, to_light, view_dir, distance, false);
        Material m = truth;
        const bool odd = ((x * 16 / n) + (y * 16 / n)) % 2 == 1;
        m.kd = odd ? Rgb{0.7, 0.3, 0.1} : Rgb{0.2, 0.5, 0.2 + 0.6 * x / n};
        Rgb value = Shade(m, g, lighting);
        for (double& c : value) c *= 1.0 + noise(rng);
        out.data.Add(g, l, value, 1.0);
        out.pixel.push_back(y * n + x);
      }
    }
  }
  return out;
}

// An image scene of size × size pixels under `views` directional lights, its views rendered as
// OpenEXR from a material whose kd is a checker map: written to `dir` (scene.json, truth.json,
// truth.kd.exr, view_NNN.exr), for timing `phongfit fit dir/scene.json --vary kd` end to end.
void MakeScene(const std::string& dir, int size, int views, uint64_t seed) {
  namespace fs = std::filesystem;
  fs::create_directories(dir);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  nlohmann::json scene;
  scene["ambient"] = {0.0, 0.0, 0.0};
  scene["lights"] = nlohmann::json::array();
  scene["images"]["views"] = nlohmann::json::array();
  for (int v = 0; v < views; ++v) {
    const double phi = 2.0 * M_PI * unit(rng), z = 0.3 + 0.7 * unit(rng);
    const double r = std::sqrt(1.0 - z * z);
    scene["lights"].push_back({{"position", {r * std::cos(phi), r * std::sin(phi), z, 0.0}}});
    char name[32];
    std::snprintf(name, sizeof(name), "view_%03d.exr", v);
    scene["images"]["views"].push_back({{"file", name}, {"light", v}});
  }
  scene["images"]["camera"] = {{"orthographic", {{"direction", {0, 0, 1}}, {"up", {0, 1, 0}}}}};
  scene["images"]["encoding"] = "linear";
  // A sphere larger than the views (radius 0.75·size: the corners at 0.71·size are on it), so
  // that every pixel has geometry.
  const double centre = 0.5 * size - 0.5;
  scene["images"]["geometry"] = {
      {"sphere", {{"center_px", {centre, centre}}, {"radius_px", 0.75 * size}}}};
  scene["images"]["size"] = {size, size};
  std::ofstream(fs::path(dir) / "scene.json") << scene.dump(2);
  nlohmann::json truth = {{"model", "blinn-phong"}, {"ka", {0, 0, 0}},
                          {"kd", {0.5, 0.5, 0.5}},  {"ks", {0.3, 0.3, 0.3}},
                          {"shininess", 30.0},      {"maps", {{"kd", "truth.kd.exr"}}}};
  std::ofstream(fs::path(dir) / "truth.json") << truth.dump(2);
  MaterialMaps maps;
  maps.width = maps.height = size;
  maps.kd.resize(maps.NumPixels());
  ImageRgb kd;
  kd.Resize(size, size);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      const bool odd = ((x * 16 / size) + (y * 16 / size)) % 2 == 1;
      const Rgb value = odd ? Rgb{0.7, 0.3, 0.1} : Rgb{0.2, 0.5, 0.2 + 0.6 * x / size};
      const size_t p = static_cast<size_t>(y) * size + x;
      for (int c = 0; c < 3; ++c) kd.Pixel(p)[c] = static_cast<float>(value[c]);
      // The fit sees the map as stored (float): render from the same values.
      for (int c = 0; c < 3; ++c) maps.kd[p][c] = kd.Pixel(p)[c];
    }
  }
  WriteExr(fs::path(dir) / "truth.kd.exr", kd);
  const Scene loaded = ReadScene(fs::path(dir) / "scene.json");
  const ImageSetSpec& spec = *loaded.images;
  const PixelGeometry geometry = ComputePixelGeometry(spec, size, size);
  const Material material = MaterialFromJson(truth, "truth.json");
  const std::vector<ImageRgb> rendered = PredictViews(loaded, geometry, material, maps);
  for (size_t v = 0; v < rendered.size(); ++v) {
    WriteViewImage(spec.views[v].file, rendered[v], spec, spec.views[v], 0);
  }
  std::printf("wrote %s: %d views of %d×%d pixels (%zu samples)\n", dir.c_str(), views, size, size,
              geometry.size() * static_cast<size_t>(views));
}

}  // namespace
}  // namespace phongfit

int main(int argc, char** argv) {
  using namespace phongfit;
  CLI::App app("per-pixel fit against the uniform fit");
  std::string scene_path, csv;
  bool grid = false;
  int repeats = 3, threads = 0;
  app.add_option("--scene", scene_path, "an image scene (e.g. the DiLiGenT ball)");
  app.add_flag("--grid", grid, "synthetic N×N pixels × V views, N 64…512, V 12…48");
  app.add_option("--csv", csv, "with --grid: the table as CSV");
  app.add_option("--repeats", repeats, "runs of each fit (the median is reported)");
  app.add_option("--threads", threads, "threads (0: all cores)");
  std::string make_scene;
  int size = 1024, views = 50;
  app.add_option("--make-scene", make_scene,
                 "write an image scene of --size² pixels × --views views to this folder");
  app.add_option("--size", size, "with --make-scene: pixels per side");
  app.add_option("--views", views, "with --make-scene: views");
  CLI11_PARSE(app, argc, argv);
  if (!make_scene.empty()) MakeScene(make_scene, size, views, 7);
  if (!scene_path.empty()) {
    const Scene scene = ReadScene(scene_path);
    const ImageSamples images = LoadImageSamples(scene);
    const PixelFitData pixels =
        BuildPixelFitData(images.scene, images.samples, images.pixel, images.stats.width,
                          images.stats.height, ShadingModel::kBlinnPhong);
    const Timing t = TimeBoth(pixels, repeats, threads);
    std::printf(
        "%s: %zu samples, %zu views: uniform %.3f s (rmse %.6g), per-pixel kd %.3f s "
        "(rmse %.6g, %d iterations): ratio %.2f (medians of %d)\n",
        scene_path.c_str(), pixels.data.size(), images.stats.views, t.uniform, t.uniform_rmse,
        t.varying, t.varying_rmse, t.varying_iterations, t.varying / t.uniform, repeats);
  }
  if (grid) {
    std::FILE* out = csv.empty() ? nullptr : std::fopen(csv.c_str(), "w");
    if (out) std::fprintf(out, "pixels_side,views,samples,uniform_s,varying_s,iterations\n");
    std::printf("%8s %6s %10s %10s %10s %6s %8s\n", "pixels", "views", "samples", "uniform s",
                "varying s", "ratio", "ns/row");
    for (int n : {64, 128, 256, 512}) {
      for (int views : {12, 24, 48}) {
        const PixelFitData data = GridData(n, views, 1000 * n + views);
        const Timing t = TimeBoth(data, repeats, threads);
        std::printf("%8d %6d %10zu %10.3f %10.3f %6.2f %8.1f\n", n * n, views, data.data.size(),
                    t.uniform, t.varying, t.varying / t.uniform,
                    1e9 * t.varying / static_cast<double>(data.data.size()));
        std::fflush(stdout);
        if (out) {
          std::fprintf(out, "%d,%d,%zu,%.6f,%.6f,%d\n", n, views, data.data.size(), t.uniform,
                       t.varying, t.varying_iterations);
        }
      }
    }
    if (out) std::fclose(out);
  }
  return 0;
}

// Tests of image scenes whose geometry is a mesh (src/image_scene.cc's mesh branch, with
// src/image_render.cc and fit/fit_scene.cc): a tessellated sphere gives the analytic sphere's
// samples to within its tessellation and the same fitted material; cast shadows make a round
// trip exact only when they are tested; the command line refuses bad meshes naming the file.
// (image_scene_test.cc holds the loader's tests on analytic geometry and maps.)
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>
#include <string>

#include "mesh_files.h"
#include "phongfit/core/error.h"
#include "phongfit/core/material_io.h"
#include "phongfit/core/scene.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_data.h"
#include "phongfit/image/image_render.h"
#include "phongfit/image/image_scene.h"
#include "phongfit/image/mesh.h"
#include "process_util.h"
#include "test_util.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("phongfit_mesh_scene_test_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// The samples are compared on 81,920 triangles (faces within 0.35/4^6 = 8.5e-5 radii of the
// sphere), the fits on 327,680 (2.1e-5): the fitted parameters move by about 3 times the depth
// (measured: 2.9e-4 at 6 subdivisions, 6.9e-5 at 7).
constexpr int kSampleSubdivisions = 6;
constexpr int kFitSubdivisions = 7;
constexpr int kSize = 128;

// A unit sphere at the origin seen by a pinhole camera at `eye`, 128×128, lit by the point lights
// of `lights` (one view each), its geometry `geometry` (a "sphere" or a "mesh" entry).
json SphereSceneJson(const glm::dvec3& eye, const json& geometry, const json& lights) {
  json j = json::parse(R"({
    "ambient": [0.1, 0.1, 0.12],
    "images": {
      "size": [128, 128],
      "views": [],
      "camera": {"pinhole": {"fx": 300, "fy": 300, "cx": 63.5, "cy": 63.5, "look_at": [0, 0, 0]}},
      "encoding": "linear"
    }
  })");
  j["lights"] = lights;
  j["images"]["camera"]["pinhole"]["position"] = {eye.x, eye.y, eye.z};
  j["images"]["camera"]["pinhole"]["up"] =
      std::abs(eye.y) > 0.9 * glm::length(eye) ? json::array({0, 0, 1}) : json::array({0, 1, 0});
  j["images"]["geometry"] = geometry;
  for (size_t i = 0; i < lights.size(); ++i) {
    j["images"]["views"].push_back({{"file", "view_" + std::to_string(i) + ".exr"}, {"light", i}});
  }
  return j;
}

TEST(MeshSceneTest, TessellatedSphereGivesTheSphereSamples) {
  const fs::path dir = TempDir("sphere_geometry");
  const TriangleMesh mesh = TessellatedSphere({0, 0, 0}, 1.0, kSampleSubdivisions, true);
  testing::WritePly(dir / "sphere.ply", mesh, true);
  const json sphere = {{"sphere", {{"center", {0, 0, 0}}, {"radius", 1}}}};
  const json lights = json::array({{{"position", {2, 3, 4, 1}}}});
  const double depth = 0.35 / std::pow(4.0, kSampleSubdivisions);
  const std::shared_ptr<const RayTracer> tracer =
      std::make_shared<const RayTracer>(ReadMesh(dir / "sphere.ply"));
  // Several poses: along the axes, from below, and from far (fewer, larger pixels on the sphere).
  for (const glm::dvec3& eye :
       {glm::dvec3(0, 0, 5), glm::dvec3(4, 1, 3), glm::dvec3(0, -5, 0.5), glm::dvec3(-3, 2, -6)}) {
    const Scene analytic = SceneFromJson(SphereSceneJson(eye, sphere, lights), dir / "a.json");
    const Scene meshed =
        SceneFromJson(SphereSceneJson(eye, {{"mesh", "sphere.ply"}}, lights), dir / "m.json");
    const PixelGeometry a = ComputePixelGeometry(*analytic.images, kSize, kSize);
    const PixelGeometry m =
        ComputePixelGeometry(*meshed.images, meshed.images->camera, kSize, kSize, tracer);
    ASSERT_GT(m.size(), 1000u);
    // The polyhedron lies inside the sphere: its pixels are the sphere's but for a rim one
    // pixel wide at most (the rim's pixels are those whose rays pass within `depth` of it).
    ASSERT_LE(m.size(), a.size());
    EXPECT_LT(a.size() - m.size(), 2 * M_PI * std::sqrt(static_cast<double>(a.size())));
    EXPECT_EQ(m.no_geometry, kSize * kSize - m.size());
    EXPECT_TRUE(m.uv.empty());
    EXPECT_EQ(m.face_normal.size(), m.size());
    double worst_position = 0.0, worst_normal = 0.0;
    size_t k = 0;
    for (size_t i = 0; i < m.size(); ++i) {
      while (a.pixel[k] < m.pixel[i]) ++k;
      ASSERT_EQ(a.pixel[k], m.pixel[i]);
      // Along the pixel's ray: farther than the sphere by at most depth / cos(incidence).
      const double cos_incidence =
          glm::dot(a.normal[k], glm::normalize(analytic.images->camera.center - a.position[k]));
      const double offset = glm::length(m.position[i] - a.position[k]);
      if (cos_incidence > 0.2) {
        EXPECT_LT(offset, depth / cos_incidence) << "eye " << eye.x << " " << eye.y;
        worst_position = std::max(worst_position, offset);
        // The point's own sphere normal is within the edges' angle squared, (1.1/2^s)², of the
        // interpolation of the exact vertex normals; the analytic pixel's point is `offset` away.
        const double normal_error = glm::length(m.normal[i] - a.normal[k]);
        EXPECT_LT(normal_error, std::pow(1.1 / std::pow(2.0, kSampleSubdivisions), 2) + offset);
        worst_normal = std::max(worst_normal, normal_error);
      }
    }
    std::printf("eye (%g, %g, %g): %zu pixels (sphere %zu), worst position %.3g, normal %.3g\n",
                eye.x, eye.y, eye.z, m.size(), a.size(), worst_position, worst_normal);
  }
}

TEST(MeshSceneTest, OrthographicViewOfAMeshWithUvs) {
  const fs::path dir = TempDir("uv");
  // A 10 × 10 square in z = −50 (behind the camera's origin plane: an orthographic camera sees
  // the whole line), UV = (x, y) / 10, wound clockwise as seen from the camera.
  TriangleMesh mesh;
  mesh.position = {{0, 0, -50}, {10, 0, -50}, {10, 10, -50}, {0, 10, -50}};
  for (const glm::dvec3& p : mesh.position) mesh.uv.emplace_back(p.x / 10, p.y / 10);
  mesh.triangle = {{0, 2, 1}, {0, 3, 2}};
  testing::WriteObj(dir / "square.obj", mesh);
  ImageSetSpec spec;
  spec.views.push_back({});
  spec.camera.type = Camera::Type::kOrthographic;
  spec.camera.origin = {0.25, 9.75, 0};  // pixel (u, v) sees x = 0.25 + u/2, y = 9.75 − v/2
  spec.camera.pixel_size = 0.5;
  spec.geometry.type = ImageGeometry::Type::kMesh;
  spec.geometry.mesh = dir / "square.obj";
  const PixelGeometry g = ComputePixelGeometry(spec, 24, 20);
  ASSERT_EQ(g.size(), 20u * 20u);  // columns 20–23 lie beyond x = 10
  EXPECT_EQ(g.no_geometry, 4u * 20u);
  ASSERT_EQ(g.uv.size(), g.size());
  for (size_t k = 0; k < g.size(); ++k) {
    const int u = g.pixel[k] % 24, v = g.pixel[k] / 24;
    const glm::dvec3 p(0.25 + 0.5 * u, 9.75 - 0.5 * v, -50.0);
    EXPECT_NEAR(glm::length(g.position[k] - p), 0.0, 1e-12);
    EXPECT_EQ(g.normal[k], glm::dvec3(0, 0, 1));  // turned to the camera
    EXPECT_NEAR(g.uv[k].x, p.x / 10, 1e-6);       // assimp reads UVs as float
    EXPECT_NEAR(g.uv[k].y, p.y / 10, 1e-6);
  }
}

// The views rendered from `render` with `truth`, written as OpenEXR, loaded with `load` (the same
// views) and fitted.
FitResult RenderLoadFit(const Scene& render, const Scene& load, const Material& truth,
                        ImageLoadStats* stats = nullptr) {
  const PixelGeometry geometry =
      ComputePixelGeometry(*render.images, render.images->width, render.images->height);
  const std::vector<ImageRgb> views = PredictViews(render, geometry, truth);
  for (size_t v = 0; v < views.size(); ++v) {
    WriteViewImage(render.images->views[v].file, views[v], *render.images, render.images->views[v],
                   0);
  }
  const ImageSamples images = LoadImageSamples(load);
  if (stats != nullptr) *stats = images.stats;
  return FitMaterial(BuildFitData(images.scene, images.samples, truth.model), FitOptions());
}

// The largest relative error of a fitted parameter.
double WorstRelativeError(const Material& truth, const Material& fitted) {
  double worst = 0.0;
  auto relative = [&](double t, double f) { worst = std::max(worst, std::abs(f - t) / t); };
  for (int c = 0; c < 3; ++c) {
    relative(truth.ka[c], fitted.ka[c]);
    relative(truth.kd[c], fitted.kd[c]);
    relative(truth.ks[c], fitted.ks[c]);
  }
  relative(truth.shininess, fitted.shininess);
  relative(truth.attenuation.linear, fitted.attenuation.linear);
  relative(truth.attenuation.quadratic, fitted.attenuation.quadratic);
  return worst;
}

TEST(MeshSceneTest, TessellatedSphereFitsTheSphereMaterial) {
  const fs::path dir = TempDir("sphere_fit");
  testing::WritePly(dir / "sphere.ply", TessellatedSphere({0, 0, 0}, 1.0, kFitSubdivisions, true),
                    true);
  // Point lights at distances 3.4 to 8.9, so that f_att is observable (image_scene_test's).
  const json lights = json::parse(R"([{"position": [2, 3, 4, 1]}, {"position": [-4, 1, 6, 1]},
                      {"position": [1, -2, 2.5, 1]}, {"position": [-1.5, -1, 3, 1]},
                      {"position": [3, 0, 2, 1]}, {"position": [0, 4, 8, 1]}])");
  const glm::dvec3 eye(0.5, 1.0, 5.0);
  const json sphere = {{"sphere", {{"center", {0, 0, 0}}, {"radius", 1}}}};
  const Scene analytic = SceneFromJson(SphereSceneJson(eye, sphere, lights), dir / "a.json");
  const Scene meshed =
      SceneFromJson(SphereSceneJson(eye, {{"mesh", "sphere.ply"}}, lights), dir / "m.json");
  const Material truth = testing::MakeMaterial(40.0, {1.0, 0.1, 0.05});
  // Views of the analytic sphere fitted through the mesh's geometry. Through the sphere's own
  // they give the truth to 1e-6 (image_scene_test's round trip; measured here 1e-8), so the
  // difference from the truth is the difference from the analytic sphere's fit, to 1e-6.
  const FitResult fit = RenderLoadFit(analytic, meshed, truth);
  ASSERT_TRUE(fit.IsUsable()) << fit.termination;
  const double worst = WorstRelativeError(truth, fit.material);
  std::printf("tessellated vs analytic sphere: worst relative parameter difference %.3g\n", worst);
  EXPECT_LT(worst, 1e-4 - 1e-6);
}

// An object on the ground: a unit sphere resting on a 10 × 10 square at z = 0 (both with vertex
// normals), seen from above and aside, lit by lights at low angles that cast long shadows.
Scene ShadowScene(const fs::path& dir, bool shadows) {
  TriangleMesh mesh = TessellatedSphere({0, 0, 1}, 1.0, 4, true);
  const auto base = static_cast<uint32_t>(mesh.position.size());
  for (const glm::dvec3& p :
       {glm::dvec3(-5, -5, 0), glm::dvec3(5, -5, 0), glm::dvec3(5, 5, 0), glm::dvec3(-5, 5, 0)}) {
    mesh.position.push_back(p);
    mesh.normal.emplace_back(0, 0, 1);
  }
  mesh.triangle.push_back({base, base + 1, base + 2});
  mesh.triangle.push_back({base, base + 2, base + 3});
  testing::WriteObj(dir / "scene.obj", mesh);
  json j = json::parse(R"({
    "ambient": [0.1, 0.1, 0.12],
    "lights": [{"position": [4, 1, 1.5, 1]}, {"position": [-3, 3, 2, 1]},
               {"position": [1, -4, 1.2, 1]}, {"position": [1, 1, 0.5, 0]},
               {"position": [0, 0, 6, 1]}],
    "images": {
      "size": [128, 128],
      "views": [],
      "camera": {"pinhole": {"fx": 110, "fy": 110, "cx": 63.5, "cy": 63.5,
                             "position": [0, -6, 6], "look_at": [0, 0, 0.5]}},
      "geometry": {"mesh": "scene.obj"},
      "encoding": "linear"
    }
  })");
  j["images"]["shadows"] = shadows;
  for (int i = 0; i < 5; ++i) {
    j["images"]["views"].push_back({{"file", "view_" + std::to_string(i) + ".exr"}, {"light", i}});
  }
  return SceneFromJson(j, dir / "scene.json");
}

TEST(MeshSceneTest, CastShadowsRoundTripExactlyOnlyWhenTested) {
  const fs::path dir = TempDir("shadows");
  const Scene with = ShadowScene(dir, true), without = ShadowScene(dir, false);
  const Material truth = testing::MakeMaterial(30.0, {1.0, 0.1, 0.05});
  ImageLoadStats stats;
  const FitResult exact = RenderLoadFit(with, with, truth, &stats);
  ASSERT_TRUE(exact.IsUsable()) << exact.termination;
  // OpenEXR float pixels: as image_scene_test's round trip.
  EXPECT_LT(WorstRelativeError(truth, exact.material), 1e-6);
  EXPECT_GT(stats.total.shadowed, stats.total.samples / 20);
  size_t shadowed = 0;
  for (const ImageViewStats& view : stats.per_view) shadowed += view.shadowed;
  EXPECT_EQ(shadowed, stats.total.shadowed);
  const json counts = ImageLoadStatsToJson(stats, *with.images);
  EXPECT_EQ(counts["shadowed"], stats.total.shadowed);
  EXPECT_EQ(counts["per_view"][0]["shadowed"], stats.per_view[0].shadowed);
  EXPECT_EQ(counts["shadows"], true);

  // The same views taken as if nothing cast a shadow: the shadowed ground is dark where the model
  // lights it, and no material explains that.
  ImageLoadStats unshadowed;
  const FitResult biased = RenderLoadFit(with, without, truth, &unshadowed);
  EXPECT_EQ(unshadowed.total.shadowed, 0u);
  EXPECT_EQ(unshadowed.total.samples, stats.total.samples);
  const double worst = WorstRelativeError(truth, biased.material);
  std::printf("shadows tested: worst relative error %.3g, rmse %.3g; not tested: %.3g, rmse %.3g\n",
              WorstRelativeError(truth, exact.material), exact.rmse, worst, biased.rmse);
  EXPECT_GT(worst, 1e-2);
  EXPECT_GT(biased.rmse, 1000.0 * exact.rmse);
}

TEST(MeshSceneTest, RenderFitAndCompareThroughTheCommandLine) {
  const fs::path dir = TempDir("cli");
  // The scene file itself (ShadowScene writes the mesh and reads the JSON from memory).
  const Scene scene = ShadowScene(dir, true);
  {
    std::ofstream out(dir / "scene.json");
    json j = SceneToJson(scene);
    out << j.dump(2);
  }
  const Material truth = testing::MakeMaterial(30.0, {1.0, 0.1, 0.05});
  {
    std::ofstream out(dir / "material.json");
    out << MaterialToJson(truth).dump(2);
  }
  const std::string scene_file = (dir / "scene.json").string();
  testing::RunResult run = testing::RunPhongfit(
      {"render", "--scene", scene_file, "-m", (dir / "material.json").string(), "--into-scene"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  run = testing::RunPhongfit({"fit", scene_file, "-q", "-o", (dir / "fit.json").string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  std::ifstream in(dir / "fit.json");
  const json fit = json::parse(in);
  EXPECT_GT(fit["fit"]["images"]["shadowed"].get<size_t>(), 0u);
  EXPECT_GT(fit["fit"]["images"]["no_geometry"].get<size_t>(), 0u);  // the background
  EXPECT_NEAR(fit["shininess"].get<double>(), 30.0, 30.0 * 1e-6);
  run = testing::RunPhongfit({"compare", "--scene", scene_file, "-m", (dir / "fit.json").string(),
                              "--metrics", (dir / "metrics.json").string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  std::ifstream metrics_in(dir / "metrics.json");
  const json metrics = json::parse(metrics_in);
  EXPECT_LT(metrics["all"]["relative_rms"].get<double>(), 1e-6);
}

TEST(MeshSceneTest, BadMeshesAreRefusedNamingTheFile) {
  const fs::path dir = TempDir("bad");
  std::ofstream(dir / "empty.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  std::ofstream(dir / "nan.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 nan\nf 1 2 3\nf 1 2 4\n";
  std::ofstream(dir / "far.obj") << "v 100 100 100\nv 101 100 100\nv 100 101 100\nf 1 2 3\n";
  ImageRgb view;
  view.Resize(16, 16);
  WriteExr(dir / "view.exr", view);
  struct Case {
    std::string mesh, message;
  };
  for (const Case& c : {Case{"empty.obj", "empty.obj: the mesh has no faces"},
                        Case{"nan.obj", "nan.obj:4: a vertex has a non-finite position"},
                        Case{"far.obj", "far.obj: the camera sees none of the mesh"}}) {
    json j = json::parse(R"({
      "lights": [{"position": [0, 0, 1, 0]}],
      "images": {
        "views": [{"file": "view.exr", "light": 0}],
        "camera": {"pinhole": {"fx": 20, "fy": 20, "cx": 7.5, "cy": 7.5,
                               "position": [0.3, 0.3, 3], "look_at": [0.3, 0.3, 0]}}
      }
    })");
    j["images"]["geometry"]["mesh"] = c.mesh;
    std::ofstream(dir / "scene.json") << j.dump(2);
    const testing::RunResult run =
        testing::RunPhongfit({"fit", (dir / "scene.json").string(), "-q"});
    EXPECT_EQ(run.exit_code, 2) << c.mesh << ": " << run.err;
    EXPECT_NE(run.err.find(c.message), std::string::npos) << run.err;
  }
}

}  // namespace
}  // namespace phongfit

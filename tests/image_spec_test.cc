// Tests of src/image_spec: the "images" block of scene.json, the camera's rays and V, lens
// distortion (PixelRay against the forward projection) and views with cameras of their own.
#include "phongfit/core/image_spec.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <glm/geometric.hpp>
#include <string>

#include "phongfit/core/error.h"
#include "phongfit/core/scene.h"
#include "phongfit/core/synth.h"
#include "random_trial.h"

namespace phongfit {
namespace {

using nlohmann::json;

json BaseScene() {
  return json::parse(R"({
    "lights": [{"position": [0, 0, 1, 0]}],
    "images": {
      "views": [{"file": "a.png", "light": 0}],
      "camera": {"orthographic": {"direction": [0, 0, 2]}},
      "geometry": {"sphere": {"center_px": [10, 20], "radius_px": 5}}
    }
  })");
}

std::string ErrorOf(const json& j) {
  try {
    SceneFromJson(j, "dir/scene.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

void ExpectVecNear(const glm::dvec3& a, const glm::dvec3& b, double tolerance) {
  EXPECT_NEAR(a.x, b.x, tolerance);
  EXPECT_NEAR(a.y, b.y, tolerance);
  EXPECT_NEAR(a.z, b.z, tolerance);
}

TEST(ImageSpecTest, ParsesDefaultsAndResolvesPaths) {
  const Scene scene = SceneFromJson(BaseScene(), "dir/scene.json");
  ASSERT_TRUE(scene.images);
  const ImageSetSpec& spec = *scene.images;
  ASSERT_EQ(spec.views.size(), 1u);
  EXPECT_EQ(spec.views[0].file, std::filesystem::path("dir/a.png"));
  EXPECT_EQ(spec.views[0].scale, (Rgb{1.0, 1.0, 1.0}));
  EXPECT_EQ(spec.encoding, ImageEncoding::kSrgb);
  EXPECT_FALSE(spec.saturation);
  EXPECT_FALSE(spec.dark);
  ExpectVecNear(spec.camera.direction, {0, 0, 1}, 0.0);
  // A sphere in pixels is placed in the plane through the camera's origin: x = u, y = −v.
  ExpectVecNear(spec.geometry.center, {10, -20, 0}, 0.0);
  EXPECT_EQ(spec.geometry.radius, 5.0);
}

TEST(ImageSpecTest, InlineLightsAreAppended) {
  json j = BaseScene();
  j["images"]["views"].push_back(
      {{"file", "b.exr"}, {"light", {{"position", {1, 2, 3, 1}}}}, {"scale", {2, 3, 4}}});
  j["images"]["views"].push_back({{"file", "c.exr"}, {"light", 1}, {"scale", 0.5}});
  const Scene scene = SceneFromJson(j, "scene.json");
  ASSERT_EQ(scene.lights.size(), 2u);
  EXPECT_EQ(scene.lights[1].position, glm::dvec4(1, 2, 3, 1));
  EXPECT_EQ(scene.images->views[1].light, 1);
  EXPECT_EQ(scene.images->views[1].scale, (Rgb{2, 3, 4}));
  EXPECT_EQ(scene.images->views[2].light, 1);
  EXPECT_EQ(scene.images->views[2].scale, (Rgb{0.5, 0.5, 0.5}));
  // Written back, a scene reads the same (inline lights become indices).
  const Scene again = SceneFromJson(SceneToJson(scene), "scene.json");
  EXPECT_EQ(again.lights.size(), 2u);
  EXPECT_EQ(again.images->views[1].light, 1);
}

TEST(ImageSpecTest, RejectsBadFieldsNamingThem) {
  json j = BaseScene();
  j["images"]["bogus"] = 1;
  EXPECT_NE(ErrorOf(j).find("images.bogus: unknown field"), std::string::npos) << ErrorOf(j);

  j = BaseScene();
  j["images"]["views"][0]["light"] = 3;
  EXPECT_NE(ErrorOf(j).find("images.views[0].light: no such light"), std::string::npos)
      << ErrorOf(j);

  j = BaseScene();
  j["images"]["camera"] = {{"pinhole",
                            {{"fx", 1},
                             {"fy", 1},
                             {"cx", 0},
                             {"cy", 0},
                             {"position", {0, 0, 1}},
                             {"look_at", {0, 0, 0}}}}};
  EXPECT_NE(ErrorOf(j).find("needs an orthographic camera"), std::string::npos) << ErrorOf(j);

  j = BaseScene();
  j["images"]["encoding"] = "srgb";
  j["images"]["gamma"] = 2.2;
  EXPECT_NE(ErrorOf(j).find("images.gamma"), std::string::npos) << ErrorOf(j);

  j = BaseScene();
  j["images"]["views"][0]["scale"] = {1, 0, 1};
  EXPECT_NE(ErrorOf(j).find("images.views[0].scale[1]: expected a positive number"),
            std::string::npos)
      << ErrorOf(j);

  j = BaseScene();
  j["images"]["saturation"] = 0.5;
  j["images"]["dark"] = 0.6;
  EXPECT_NE(ErrorOf(j).find("images.dark"), std::string::npos) << ErrorOf(j);

  j = BaseScene();
  j["images"]["geometry"] = {{"maps", {{"normal", "n.exr"}}}, {"plane", {}}};
  EXPECT_NE(ErrorOf(j).find("exactly one of maps, sphere, plane"), std::string::npos);
}

TEST(ImageSpecTest, MeshGeometryAndItsShadows) {
  json j = BaseScene();
  j["images"]["geometry"] = {{"mesh", "scan/object.ply"}};
  Scene scene = SceneFromJson(j, "dir/scene.json");
  EXPECT_EQ(scene.images->geometry.type, ImageGeometry::Type::kMesh);
  EXPECT_EQ(scene.images->geometry.mesh, std::filesystem::path("dir/scan/object.ply"));
  EXPECT_TRUE(scene.images->shadows);  // the default
  j["images"]["shadows"] = false;
  scene = SceneFromJson(j, "dir/scene.json");
  EXPECT_FALSE(scene.images->shadows);
  // Written back relative to the scene, and read back the same.
  const json written = SceneToJson(scene);
  EXPECT_EQ(written["images"]["geometry"]["mesh"], "scan/object.ply");
  const Scene again = SceneFromJson(written, "dir/scene.json");
  EXPECT_EQ(again.images->geometry.mesh, scene.images->geometry.mesh);
  EXPECT_FALSE(again.images->shadows);

  j["images"]["shadows"] = "no";
  EXPECT_NE(ErrorOf(j).find("images.shadows"), std::string::npos) << ErrorOf(j);
  j["images"]["geometry"] = {{"mesh", ""}};
  j["images"]["shadows"] = true;
  EXPECT_NE(ErrorOf(j).find("images.geometry.mesh: expected a file name"), std::string::npos)
      << ErrorOf(j);
  // Only a mesh casts shadows.
  j = BaseScene();
  j["images"]["shadows"] = true;
  EXPECT_NE(ErrorOf(j).find("images.shadows: shadows are cast by a mesh"), std::string::npos)
      << ErrorOf(j);
}

TEST(CameraTest, OrthographicViewIsTheDirectionEverywhere) {
  json j = BaseScene();
  j["images"]["camera"] = {
      {"orthographic",
       {{"direction", {1, 0, 0}}, {"up", {0, 0, 1}}, {"origin", {0, 1, 2}}, {"pixel_size", 0.5}}}};
  const Camera camera = SceneFromJson(j, "s.json").images->camera;
  const Viewer viewer = camera.AsViewer();
  EXPECT_TRUE(viewer.IsDirectional());
  ExpectVecNear(glm::dvec3(viewer.position), {1, 0, 0}, 0.0);
  glm::dvec3 o, d;
  camera.PixelRay(4, 2, &o, &d);
  ExpectVecNear(d, {-1, 0, 0}, 0.0);
  // right = up × direction = z × x = y; up = z.
  ExpectVecNear(o,
                glm::dvec3(0, 1, 2) + 0.5 * (4.0 * glm::dvec3(0, 1, 0) - 2.0 * glm::dvec3(0, 0, 1)),
                1e-15);
}

TEST(CameraTest, PinholeRaysProjectBackToTheirPixels) {
  json j = BaseScene();
  j["images"]["geometry"] = {{"sphere", {{"center", {0, 0, 0}}, {"radius", 1}}}};
  j["images"]["camera"] = {{"pinhole",
                            {{"fx", 100},
                             {"fy", 120},
                             {"cx", 31.5},
                             {"cy", 20},
                             {"position", {1, 2, 5}},
                             {"look_at", {0, 0, 0}}}}};
  const Camera camera = SceneFromJson(j, "s.json").images->camera;
  ExpectVecNear(glm::dvec3(camera.AsViewer().position), {1, 2, 5}, 0.0);
  EXPECT_EQ(camera.AsViewer().position.w, 1.0);
  // The principal point looks at the target.
  glm::dvec3 o, d;
  camera.PixelRay(31.5, 20, &o, &d);
  ExpectVecNear(d, -glm::normalize(glm::dvec3(1, 2, 5)), 1e-15);
  // A point on pixel (u, v)'s ray projects to (u, v); V there points back to the centre.
  for (double u : {0.0, 10.0, 63.0}) {
    for (double v : {0.0, 33.0}) {
      camera.PixelRay(u, v, &o, &d);
      EXPECT_NEAR(glm::length(d), 1.0, 1e-15);
      const glm::dvec3 x = o + 3.7 * d - camera.center;
      const glm::dvec3 c(glm::dot(camera.axis_right, x), glm::dot(camera.axis_down, x),
                         glm::dot(camera.axis_forward, x));
      EXPECT_NEAR(camera.fx * c.x / c.z + camera.cx, u, 1e-12);
      EXPECT_NEAR(camera.fy * c.y / c.z + camera.cy, v, 1e-12);
    }
  }
  // Image rows run downwards: the top row's rays point higher (world +y) than the bottom row's.
  glm::dvec3 top, bottom;
  camera.PixelRay(31.5, 0, &o, &top);
  camera.PixelRay(31.5, 40, &o, &bottom);
  EXPECT_GT(top.y, bottom.y);

  // The same pose as rotation + translation reads back identically.
  const Scene scene = SceneFromJson(j, "s.json");
  const Camera again = SceneFromJson(SceneToJson(scene), "s.json").images->camera;
  ExpectVecNear(again.center, camera.center, 1e-12);
  ExpectVecNear(again.axis_forward, camera.axis_forward, 1e-12);
}

// A pinhole camera 640×480 at (0.3, −0.2, 6) looking at the origin, with `distortion`.
Camera DistortedCamera(double fx, const Distortion& distortion) {
  json j = BaseScene();
  j["images"]["geometry"] = {{"sphere", {{"center", {0, 0, 0}}, {"radius", 1}}}};
  j["images"]["camera"] = {{"pinhole",
                            {{"fx", fx},
                             {"fy", fx * 1.02},
                             {"cx", 319.5 + 3.0},
                             {"cy", 239.5 - 2.0},
                             {"position", {0.3, -0.2, 6}},
                             {"look_at", {0, 0, 0}},
                             {"distortion",
                              {{"k1", distortion.k1},
                               {"k2", distortion.k2},
                               {"p1", distortion.p1},
                               {"p2", distortion.p2},
                               {"k3", distortion.k3}}}}}};
  return SceneFromJson(j, "s.json").images->camera;
}

// PixelRay undoes Project: a point on pixel (u, v)'s ray projects, through the distortion, back to
// (u, v) within 1e-9 px, on random pixels of random lenses (barrel and pincushion, with tangential
// terms, as calibrations of real lenses give: |k1| ≤ 0.4, |k2| ≤ 0.2, |k3| ≤ 0.1, |p| ≤ 0.01).
TEST(DistortionTest, PixelRayInvertsTheProjectionOnRandomLenses) {
  // A new seed each run (PHONGFIT_DISTORTION_SEED repeats one), printed and named in failures.
  const uint64_t seed = testing::EnvOr(
      "PHONGFIT_DISTORTION_SEED",
      static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()));
  SCOPED_TRACE("seed " + std::to_string(seed) + " (PHONGFIT_DISTORTION_SEED repeats it)");
  std::printf("DistortionTest seed %llu\n", static_cast<unsigned long long>(seed));
  Random random(seed);
  auto uniform = [&](double lo, double hi) { return lo + (hi - lo) * random.Uniform(); };
  size_t rays = 0, no_ray = 0;
  for (int lens = 0; lens < 40; ++lens) {
    Distortion d;
    d.k1 = uniform(-0.4, 0.4);
    d.k2 = uniform(-0.2, 0.2);
    d.k3 = uniform(-0.1, 0.1);
    d.p1 = uniform(-0.01, 0.01);
    d.p2 = uniform(-0.01, 0.01);
    const double fx = uniform(300.0, 3000.0);
    const Camera camera = DistortedCamera(fx, d);
    ASSERT_EQ(camera.distortion, d);
    for (int k = 0; k < 200; ++k) {
      const double u = uniform(-0.5, 639.5), v = uniform(-0.5, 479.5);
      glm::dvec3 o, dir;
      if (!camera.PixelRay(u, v, &o, &dir)) {
        ++no_ray;
        continue;
      }
      ++rays;
      EXPECT_NEAR(glm::length(dir), 1.0, 1e-15);
      double pu = 0.0, pv = 0.0;
      ASSERT_TRUE(camera.Project(o + uniform(0.5, 20.0) * dir, &pu, &pv));
      EXPECT_NEAR(pu, u, 1e-9) << "lens " << lens << " fx " << fx;
      EXPECT_NEAR(pv, v, 1e-9) << "lens " << lens << " fx " << fx;
    }
  }
  // Short focal lengths with strong barrel distortion fold the corners (NoRayBeyondTheFold):
  // those pixels have no ray; most have one.
  EXPECT_GT(rays, no_ray);
  std::printf("%zu rays, %zu pixels without a ray\n", rays, no_ray);
}

// Beyond the fold of strong barrel distortion no ray reaches the pixel, and just inside it the
// ray found is the one inside the fold. k1 = −0.5 alone: ρ(r) = r − 0.5·r³ rises to its maximum
// ρ = 0.544 at r = 0.816 (ρ' = 1 − 1.5·r² = 0), then falls.
TEST(DistortionTest, NoRayBeyondTheFold) {
  Distortion d;
  d.k1 = -0.5;
  const double fx = 400.0;
  const Camera camera = DistortedCamera(fx, d);
  glm::dvec3 o, dir;
  // A distorted radius of 0.6 (normalised) is beyond every ρ: no ray.
  EXPECT_FALSE(camera.PixelRay(camera.cx + 0.6 * camera.fx, camera.cy, &o, &dir));
  // 0.5 is reached twice, at r = (√5 − 1)/2 = 0.618 (inside, kept) and r = 1 (beyond the fold).
  ASSERT_TRUE(camera.PixelRay(camera.cx + 0.5 * camera.fx, camera.cy, &o, &dir));
  const glm::dvec3 x = dir / glm::dot(dir, camera.axis_forward);
  EXPECT_NEAR(glm::dot(x, camera.axis_right), (std::sqrt(5.0) - 1.0) / 2.0, 1e-12);
  // A point beyond the fold projects (the forward model is defined), but its pixel's ray is the
  // inner one: PixelRay never returns a ray from past the fold.
  double u = 0.0, v = 0.0;
  ASSERT_TRUE(
      camera.Project(camera.center + camera.axis_forward + 0.9 * camera.axis_right, &u, &v));
  ASSERT_TRUE(camera.PixelRay(u, v, &o, &dir));
  EXPECT_LT(glm::dot(dir, camera.axis_right) / glm::dot(dir, camera.axis_forward), 0.816);
}

TEST(DistortionTest, JacobianIsTheDerivative) {
  Distortion d;
  d.k1 = -0.21;
  d.k2 = 0.07;
  d.k3 = -0.013;
  d.p1 = 0.004;
  d.p2 = -0.006;
  for (double x : {-0.7, 0.0, 0.35}) {
    for (double y : {-0.4, 0.1, 0.6}) {
      double xd, yd, j[4];
      d.Apply(x, y, &xd, &yd, j);
      // Central differences: error h² times the third derivative, ~1e-12 at h = 1e-6.
      const double h = 1e-6;
      double xp, yp, xm, ym;
      d.Apply(x + h, y, &xp, &yp);
      d.Apply(x - h, y, &xm, &ym);
      EXPECT_NEAR(j[0], (xp - xm) / (2 * h), 1e-8);
      EXPECT_NEAR(j[2], (yp - ym) / (2 * h), 1e-8);
      d.Apply(x, y + h, &xp, &yp);
      d.Apply(x, y - h, &xm, &ym);
      EXPECT_NEAR(j[1], (xp - xm) / (2 * h), 1e-8);
      EXPECT_NEAR(j[3], (yp - ym) / (2 * h), 1e-8);
    }
  }
}

json ViewCameraScene() {
  return json::parse(R"({
    "lights": [{"position": [0, 0, 1, 0]}],
    "images": {
      "views": [
        {"file": "a.png", "light": 0,
         "camera": {"pinhole": {"fx": 50, "fy": 50, "cx": 10, "cy": 10,
                                "position": [0, 0, 5], "look_at": [0, 0, 0],
                                "distortion": {"k1": -0.1, "p2": 0.001}}}},
        {"file": "b.png", "light": 0,
         "camera": {"pinhole": {"fx": 50, "fy": 50, "cx": 10, "cy": 10,
                                "position": [5, 0, 0], "look_at": [0, 0, 0]}}}
      ],
      "geometry": {"sphere": {"center": [0, 0, 0], "radius": 1}}
    }
  })");
}

TEST(ViewCameraTest, ViewsCarryTheirOwnCameras) {
  const Scene scene = SceneFromJson(ViewCameraScene(), "dir/scene.json");
  const ImageSetSpec& spec = *scene.images;
  ASSERT_TRUE(spec.views[0].camera && spec.views[1].camera);
  // Without "camera", the set's is the first view's.
  EXPECT_EQ(spec.camera, *spec.views[0].camera);
  EXPECT_TRUE(spec.HasViewCameras());
  ExpectVecNear(spec.ViewCamera(1).center, {5, 0, 0}, 0.0);
  EXPECT_EQ(spec.ViewCamera(0).distortion.k1, -0.1);
  EXPECT_EQ(spec.ViewCamera(0).distortion.p2, 0.001);
  EXPECT_EQ(spec.ViewCamera(0).distortion.k2, 0.0);
  // Written and read again: the same cameras.
  const Scene again = SceneFromJson(SceneToJson(scene), "dir/scene.json");
  for (size_t v = 0; v < 2; ++v) {
    const Camera& a = spec.ViewCamera(v);
    const Camera& b = again.images->ViewCamera(v);
    ExpectVecNear(b.center, a.center, 1e-15);
    ExpectVecNear(b.axis_right, a.axis_right, 0.0);
    EXPECT_EQ(b.distortion, a.distortion);
    EXPECT_EQ(b.fx, a.fx);
  }
  // Views whose cameras all equal the set's have none of their own in effect.
  json j = ViewCameraScene();
  j["images"]["camera"] = j["images"]["views"][0]["camera"];
  j["images"]["views"][1]["camera"] = j["images"]["views"][0]["camera"];
  EXPECT_FALSE(SceneFromJson(j, "s.json").images->HasViewCameras());
}

TEST(ViewCameraTest, RefusesWhatTheyCannotDo) {
  json j = ViewCameraScene();
  j["images"]["views"][1].erase("camera");
  EXPECT_NE(ErrorOf(j).find("images: expected a \"camera\": views[1] has none of its own"),
            std::string::npos)
      << ErrorOf(j);
  j = ViewCameraScene();
  j["images"]["views"][1]["camera"] = {{"orthographic", {{"direction", {1, 0, 0}}}}};
  EXPECT_NE(ErrorOf(j).find("images.views[1].camera: an orthographic camera among views whose "
                            "cameras differ"),
            std::string::npos)
      << ErrorOf(j);
  j = ViewCameraScene();
  j["images"]["views"][1]["camera"] = {
      {"orthographic", {{"direction", {1, 0, 0}}, {"distortion", {{"k1", 0.1}}}}}};
  EXPECT_NE(ErrorOf(j).find("images.views[1].camera.orthographic"), std::string::npos)
      << ErrorOf(j);
  j = ViewCameraScene();
  j["images"]["geometry"] = {{"maps", {{"normal", "n.exr"}, {"position", "p.exr"}}}};
  EXPECT_NE(ErrorOf(j).find("images.geometry.maps: maps hold one point per pixel, for one camera"),
            std::string::npos)
      << ErrorOf(j);
  j = ViewCameraScene();
  j["images"]["views"][0]["camera"]["pinhole"]["distortion"]["k4"] = 0.1;
  EXPECT_NE(ErrorOf(j).find("images.views[0].camera.pinhole.distortion"), std::string::npos)
      << ErrorOf(j);
  // Orthographic cameras that differ only where V does not (origin, pixel size) are allowed.
  j = BaseScene();
  j["images"]["geometry"] = {{"plane", {{"point", {0, 0, 0}}, {"normal", {0, 0, 1}}}}};
  j["images"]["views"][0]["camera"] = {
      {"orthographic", {{"direction", {0, 0, 1}}, {"origin", {1, 0, 0}}}}};
  EXPECT_EQ(ErrorOf(j), "");
}

}  // namespace
}  // namespace phongfit

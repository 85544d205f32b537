// Tests of src/image_spec: the "images" block of scene.json, and the camera's rays and V.
#include "phongfit/core/image_spec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <glm/geometric.hpp>
#include <string>

#include "phongfit/core/error.h"
#include "phongfit/core/scene.h"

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

}  // namespace
}  // namespace phongfit

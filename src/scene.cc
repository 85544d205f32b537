#include "phongfit/core/scene.h"

#include <glm/geometric.hpp>

#include "phongfit/core/error.h"
#include "phongfit/core/json_util.h"
#include "util/normalize.h"

namespace phongfit {

namespace fs = std::filesystem;
using nlohmann::json;

bool Scene::HasPointLight() const {
  for (const Light& light : lights) {
    if (!light.IsDirectional()) return true;
  }
  return false;
}

namespace {

// An OpenGL position: w must be exactly 0 (direction) or 1 (point).
glm::dvec4 ReadHomogeneous(const JsonNode& node, bool is_viewer) {
  const glm::dvec4 p = node.Vec4();
  if (p.w != 0.0 && p.w != 1.0) {
    node.Fail("w (the 4th number) must be 0 (directional) or 1 (point)");
  }
  if (p.w == 0.0 && glm::length(glm::dvec3(p)) == 0.0) {
    node.Fail(is_viewer ? "a directional viewer needs a non-zero direction"
                        : "a directional light needs a non-zero direction");
  }
  if (p.w == 0.0 && !LengthSquaredIsNormal(p.x, p.y, p.z)) {
    // (1e308, 0, 0) normalises to (0, 0, 0): a light that lights nothing, its samples dropped.
    node.Fail(
        "the direction cannot be normalised in doubles (its squared length overflows or "
        "underflows): give it as a unit vector");
  }
  if (p.w == 1.0 && !IsWithinCoordinateRange(p.x, p.y, p.z)) {
    node.Fail("a point's " + std::string(kCoordinateRange));
  }
  return p;
}

}  // namespace

Light LightFromJson(const JsonNode& node) {
  node.CheckObject({"position", "diffuse", "specular"});
  Light light;
  light.position = ReadHomogeneous(node["position"], /*is_viewer=*/false);
  if (node.Has("diffuse")) light.diffuse = node["diffuse"].NonNegativeRgb();
  // OpenGL sets Is separately; here it defaults to Id.
  light.specular = node.Has("specular") ? node["specular"].NonNegativeRgb() : light.diffuse;
  return light;
}

Scene SceneFromJson(const json& value, const fs::path& file) {
  const JsonNode root(value, file.string(), "");
  root.CheckObject({"ambient", "lights", "viewer", "geometry", "samples", "description", "images"});
  Scene scene;
  scene.file = file;
  if (root.Has("ambient")) scene.ambient = root["ambient"].NonNegativeRgb();

  // An image scene may define all its lights inline, in its views.
  if (root.Has("lights") || !root.Has("images")) {
    const JsonNode lights = root["lights"];
    lights.CheckArray();
    if (lights.size() == 0 && !root.Has("images")) lights.Fail("a scene needs at least one light");
    for (size_t i = 0; i < lights.size(); ++i) scene.lights.push_back(LightFromJson(lights[i]));
  }

  if (root.Has("viewer")) scene.viewer.position = ReadHomogeneous(root["viewer"], true);

  if (root.Has("geometry")) {
    const JsonNode geometry = root["geometry"];
    geometry.CheckObject({"sphere"});
    if (geometry.Has("sphere")) {
      const JsonNode sphere = geometry["sphere"];
      sphere.CheckObject({"center", "radius"});
      SphereGeometry s;
      if (sphere.Has("center")) s.center = sphere["center"].Vec3();
      s.radius = sphere["radius"].PositiveNumber();
      scene.sphere = s;
    }
  }

  if (root.Has("samples")) {
    const JsonNode samples = root["samples"];
    const std::string name = samples.String();
    if (name.empty()) samples.Fail("expected a file name");
    fs::path path(name);
    if (path.is_relative()) path = file.parent_path() / path;
    scene.samples = path;
  }
  if (root.Has("images")) scene.images = ImageSetSpecFromJson(root["images"], file, &scene.lights);
  return scene;
}

Scene ReadScene(const fs::path& path) { return SceneFromJson(ParseJsonFile(path), path); }

json SceneToJson(const Scene& scene) {
  json out;
  out["ambient"] = scene.ambient;
  out["lights"] = json::array();
  for (const Light& light : scene.lights) {
    const glm::dvec4& p = light.position;
    out["lights"].push_back({{"position", {p.x, p.y, p.z, p.w}},
                             {"diffuse", light.diffuse},
                             {"specular", light.specular}});
  }
  const glm::dvec4& v = scene.viewer.position;
  out["viewer"] = {v.x, v.y, v.z, v.w};
  if (scene.sphere) {
    const glm::dvec3& c = scene.sphere->center;
    out["geometry"]["sphere"] = {{"center", {c.x, c.y, c.z}}, {"radius", scene.sphere->radius}};
  }
  if (scene.samples) {
    fs::path rel = scene.samples->lexically_relative(scene.file.parent_path());
    out["samples"] = (rel.empty() ? *scene.samples : rel).generic_string();
  }
  if (scene.images) out["images"] = ImageSetSpecToJson(*scene.images, scene.file);
  return out;
}

}  // namespace phongfit

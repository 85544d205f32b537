#include "phongfit/core/image_spec.h"

#include <cmath>
#include <glm/geometric.hpp>
#include <string>

#include "phongfit/core/error.h"
#include "phongfit/core/scene.h"

namespace phongfit {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// Directions given by the user need not be unit length, but must have one.
glm::dvec3 UnitVector(const JsonNode& node) {
  const glm::dvec3 v = node.Vec3();
  const double length = glm::length(v);
  if (!(length > 0.0)) node.Fail("expected a non-zero vector");
  return v / length;
}

fs::path ResolvePath(const JsonNode& node, const fs::path& file) {
  const std::string name = node.String();
  if (name.empty()) node.Fail("expected a file name");
  fs::path path(name);
  if (path.is_relative()) path = file.parent_path() / path;
  return path;
}

std::string RelativeName(const fs::path& path, const fs::path& file) {
  const fs::path rel = path.lexically_relative(file.parent_path());
  return (rel.empty() ? path : rel).generic_string();
}

// The unit component of `hint` orthogonal to `axis`; false where they are parallel.
bool Orthogonalise(const glm::dvec3& hint, const glm::dvec3& axis, glm::dvec3* out) {
  const glm::dvec3 v = hint - glm::dot(hint, axis) * axis;
  const double length = glm::length(v);
  // Below this the hint is parallel to the axis to rounding: no direction is defined.
  if (!(length > 1e-9)) return false;
  *out = v / length;
  return true;
}

Camera OrthographicFromJson(const JsonNode& node) {
  node.CheckObject({"direction", "up", "origin", "pixel_size"});
  Camera camera;
  camera.type = Camera::Type::kOrthographic;
  camera.direction = UnitVector(node["direction"]);
  const bool has_up = node.Has("up");
  const glm::dvec3 up_hint = has_up ? UnitVector(node["up"]) : glm::dvec3(0.0, 1.0, 0.0);
  if (!Orthogonalise(up_hint, camera.direction, &camera.up)) {
    if (has_up) node["up"].Fail("up must not be parallel to direction");
    // The default hint is parallel to a vertical view: then the image's up is world +z.
    Orthogonalise(glm::dvec3(0.0, 0.0, 1.0), camera.direction, &camera.up);
  }
  camera.right = glm::cross(camera.up, camera.direction);
  if (node.Has("origin")) camera.origin = node["origin"].Vec3();
  if (node.Has("pixel_size")) camera.pixel_size = node["pixel_size"].PositiveNumber();
  return camera;
}

Camera PinholeFromJson(const JsonNode& node) {
  node.CheckObject(
      {"fx", "fy", "cx", "cy", "position", "look_at", "up", "rotation", "translation"});
  Camera camera;
  camera.type = Camera::Type::kPinhole;
  camera.fx = node["fx"].PositiveNumber();
  camera.fy = node["fy"].PositiveNumber();
  camera.cx = node["cx"].Number();
  camera.cy = node["cy"].Number();
  const bool look_at = node.Has("position") || node.Has("look_at");
  const bool extrinsics = node.Has("rotation") || node.Has("translation");
  if (look_at == extrinsics) {
    node.Fail(
        "give the pose either as position + look_at (+ up) or as rotation + translation "
        "(OpenCV's world-to-camera x = R·X + t)");
  }
  if (look_at) {
    camera.center = node["position"].Vec3();
    const glm::dvec3 to_target = node["look_at"].Vec3() - camera.center;
    if (!(glm::length(to_target) > 0.0)) node["look_at"].Fail("look_at must differ from position");
    camera.axis_forward = glm::normalize(to_target);
    const glm::dvec3 up_hint = node.Has("up") ? UnitVector(node["up"]) : glm::dvec3(0, 1, 0);
    glm::dvec3 up;
    if (!Orthogonalise(up_hint, camera.axis_forward, &up)) {
      (node.Has("up") ? node["up"] : node["look_at"]).Fail("up must not be parallel to the view");
    }
    camera.axis_right = glm::cross(camera.axis_forward, up);
    camera.axis_down = glm::cross(camera.axis_forward, camera.axis_right);
  } else {
    const JsonNode rotation = node["rotation"];
    rotation.CheckArray();
    if (rotation.size() != 3) rotation.Fail("expected 3 rows of 3 numbers");
    const glm::dvec3 r0 = rotation[0].Vec3(), r1 = rotation[1].Vec3(), r2 = rotation[2].Vec3();
    // A rotation read from a text file is orthonormal to its printed precision; 1e-6 admits
    // 7 significant digits and rejects anything that is not a rotation.
    const double tolerance = 1e-6;
    const bool orthonormal =
        std::abs(glm::dot(r0, r0) - 1.0) < tolerance &&
        std::abs(glm::dot(r1, r1) - 1.0) < tolerance &&
        std::abs(glm::dot(r2, r2) - 1.0) < tolerance && std::abs(glm::dot(r0, r1)) < tolerance &&
        std::abs(glm::dot(r0, r2)) < tolerance && std::abs(glm::dot(r1, r2)) < tolerance &&
        glm::dot(glm::cross(r0, r1), r2) > 0.0;
    if (!orthonormal) rotation.Fail("expected a rotation matrix (orthonormal, determinant +1)");
    camera.axis_right = glm::normalize(r0);
    camera.axis_down = glm::normalize(r1);
    camera.axis_forward = glm::normalize(r2);
    const glm::dvec3 t = node["translation"].Vec3();
    // C = −Rᵀ·t.
    camera.center = -(t.x * camera.axis_right + t.y * camera.axis_down + t.z * camera.axis_forward);
  }
  return camera;
}

Camera CameraFromJson(const JsonNode& node) {
  node.CheckObject({"orthographic", "pinhole"});
  if (node.Has("orthographic") == node.Has("pinhole")) {
    node.Fail("expected exactly one of orthographic, pinhole");
  }
  return node.Has("orthographic") ? OrthographicFromJson(node["orthographic"])
                                  : PinholeFromJson(node["pinhole"]);
}

ImageGeometry GeometryFromJson(const JsonNode& node, const fs::path& file, const Camera& camera) {
  node.CheckObject({"maps", "sphere", "plane", "mesh"});
  const int count = node.Has("maps") + node.Has("sphere") + node.Has("plane") + node.Has("mesh");
  if (count != 1) node.Fail("expected exactly one of maps, sphere, plane, mesh");
  ImageGeometry geometry;
  if (node.Has("mesh")) {
    geometry.type = ImageGeometry::Type::kMesh;
    geometry.mesh = ResolvePath(node["mesh"], file);
  } else if (node.Has("maps")) {
    const JsonNode maps = node["maps"];
    maps.CheckObject({"normal", "position"});
    geometry.type = ImageGeometry::Type::kMaps;
    geometry.normal_map = ResolvePath(maps["normal"], file);
    if (maps.Has("position")) {
      geometry.position_map = ResolvePath(maps["position"], file);
    } else if (camera.type != Camera::Type::kOrthographic) {
      maps.Fail("a pinhole camera needs a position map (V depends on each pixel's point)");
    }
  } else if (node.Has("sphere")) {
    const JsonNode sphere = node["sphere"];
    sphere.CheckObject({"center", "radius", "center_px", "radius_px"});
    geometry.type = ImageGeometry::Type::kSphere;
    const bool world = sphere.Has("center") || sphere.Has("radius");
    const bool pixels = sphere.Has("center_px") || sphere.Has("radius_px");
    if (world == pixels) {
      sphere.Fail("give center + radius (world units) or center_px + radius_px (pixels)");
    }
    if (world) {
      geometry.center = sphere["center"].Vec3();
      geometry.radius = sphere["radius"].PositiveNumber();
    } else {
      if (camera.type != Camera::Type::kOrthographic) {
        sphere.Fail("a sphere in pixels needs an orthographic camera (give it in world units)");
      }
      const JsonNode center_px = sphere["center_px"];
      center_px.CheckArray();
      if (center_px.size() != 2) center_px.Fail("expected [u, v] (column, row)");
      const double u = center_px[0].Number(), v = center_px[1].Number();
      // The centre lies in the plane through the camera's origin.
      geometry.center = camera.origin + camera.pixel_size * (u * camera.right - v * camera.up);
      geometry.radius = sphere["radius_px"].PositiveNumber() * camera.pixel_size;
    }
  } else {
    const JsonNode plane = node["plane"];
    plane.CheckObject({"point", "normal"});
    geometry.type = ImageGeometry::Type::kPlane;
    geometry.point = plane["point"].Vec3();
    geometry.normal = UnitVector(plane["normal"]);
  }
  return geometry;
}

ImageView ViewFromJson(const JsonNode& node, const fs::path& file, std::vector<Light>* lights) {
  node.CheckObject({"file", "light", "scale"});
  ImageView view;
  view.file = ResolvePath(node["file"], file);
  const JsonNode light = node["light"];
  if (light.value().is_object()) {
    lights->push_back(LightFromJson(light));
    view.light = static_cast<int32_t>(lights->size() - 1);
  } else {
    if (!light.value().is_number_integer() && !light.value().is_number_unsigned()) {
      light.Fail("expected a light index or a light object");
    }
    const int64_t index = light.value().get<int64_t>();
    if (index < 0 || static_cast<size_t>(index) >= lights->size()) {
      light.Fail("no such light (the scene has " + std::to_string(lights->size()) + " so far)");
    }
    view.light = static_cast<int32_t>(index);
  }
  if (node.Has("scale")) {
    const JsonNode scale = node["scale"];
    if (scale.value().is_number()) {
      const double s = scale.PositiveNumber();
      view.scale = {s, s, s};
    } else {
      view.scale = scale.NonNegativeRgb();
      for (int c = 0; c < 3; ++c) scale[c].PositiveNumber();
    }
  }
  return view;
}

}  // namespace

void Camera::PixelRay(double u, double v, glm::dvec3* ray_origin, glm::dvec3* ray_direction) const {
  if (type == Type::kOrthographic) {
    *ray_origin = origin + pixel_size * (u * right - v * up);
    *ray_direction = -direction;
    return;
  }
  *ray_origin = center;
  *ray_direction =
      glm::normalize((u - cx) / fx * axis_right + (v - cy) / fy * axis_down + axis_forward);
}

Viewer Camera::AsViewer() const {
  if (type == Type::kOrthographic) return Viewer{glm::dvec4(direction, 0.0)};
  return Viewer{glm::dvec4(center, 1.0)};
}

ImageSetSpec ImageSetSpecFromJson(const JsonNode& node, const fs::path& file,
                                  std::vector<Light>* lights) {
  node.CheckObject({"views", "size", "camera", "geometry", "mask", "encoding", "gamma",
                    "saturation", "dark", "shadows"});
  ImageSetSpec spec;
  if (node.Has("size")) {
    const JsonNode size = node["size"];
    size.CheckArray();
    if (size.size() != 2) size.Fail("expected [width, height] in pixels");
    for (size_t i = 0; i < 2; ++i) {
      const nlohmann::json& v = size[i].value();
      // 2^15 pixels a side bounds a view at 3·2^30 floats: more is a typo, not a photograph.
      if (!v.is_number_integer() || v.get<int64_t>() < 1 || v.get<int64_t>() > 32768) {
        size[i].Fail("expected a whole number of pixels in [1, 32768]");
      }
    }
    spec.width = size[0].value().get<int>();
    spec.height = size[1].value().get<int>();
  }
  spec.camera = CameraFromJson(node["camera"]);
  spec.geometry = GeometryFromJson(node["geometry"], file, spec.camera);
  const JsonNode views = node["views"];
  views.CheckArray();
  if (views.size() == 0) views.Fail("expected at least one view");
  for (size_t i = 0; i < views.size(); ++i) {
    spec.views.push_back(ViewFromJson(views[i], file, lights));
  }
  if (node.Has("mask")) spec.mask = ResolvePath(node["mask"], file);
  if (node.Has("encoding")) {
    const JsonNode encoding = node["encoding"];
    const std::string name = encoding.String();
    if (name == "srgb") {
      spec.encoding = ImageEncoding::kSrgb;
    } else if (name == "linear") {
      spec.encoding = ImageEncoding::kLinear;
    } else if (name == "gamma") {
      spec.encoding = ImageEncoding::kGamma;
    } else {
      encoding.Fail("expected srgb, linear or gamma");
    }
    if (spec.encoding != ImageEncoding::kGamma && node.Has("gamma")) {
      node["gamma"].Fail("a gamma needs \"encoding\": \"gamma\" (or no encoding)");
    }
  } else if (node.Has("gamma")) {
    spec.encoding = ImageEncoding::kGamma;
  }
  if (spec.encoding == ImageEncoding::kGamma) {
    if (!node.Has("gamma")) node.Fail("\"encoding\": \"gamma\" needs a \"gamma\"");
    spec.gamma = node["gamma"].PositiveNumber();
  }
  if (node.Has("saturation")) spec.saturation = node["saturation"].PositiveNumber();
  if (node.Has("dark")) spec.dark = node["dark"].NonNegativeNumber();
  if (spec.saturation && spec.dark && !(*spec.dark < *spec.saturation)) {
    node["dark"].Fail("dark must be below saturation (" + std::to_string(*spec.saturation) + ")");
  }
  if (node.Has("shadows")) {
    const JsonNode shadows = node["shadows"];
    if (spec.geometry.type != ImageGeometry::Type::kMesh) {
      shadows.Fail("shadows are cast by a mesh: give images.geometry.mesh, or no \"shadows\"");
    }
    spec.shadows = shadows.Bool();
  }
  if (lights->empty()) node.Fail("the scene has no light: give \"lights\" or inline view lights");
  return spec;
}

json ImageSetSpecToJson(const ImageSetSpec& spec, const fs::path& file) {
  auto vec = [](const glm::dvec3& v) { return json::array({v.x, v.y, v.z}); };
  json out = json::object();
  out["views"] = json::array();
  for (const ImageView& view : spec.views) {
    json v = {{"file", RelativeName(view.file, file)}, {"light", view.light}};
    if (view.scale != Rgb{1.0, 1.0, 1.0}) v["scale"] = view.scale;
    out["views"].push_back(v);
  }
  const Camera& c = spec.camera;
  if (c.type == Camera::Type::kOrthographic) {
    out["camera"]["orthographic"] = {{"direction", vec(c.direction)},
                                     {"up", vec(c.up)},
                                     {"origin", vec(c.origin)},
                                     {"pixel_size", c.pixel_size}};
  } else {
    // As R and t, which say the pose exactly (a look-at form loses nothing but is not unique).
    const glm::dvec3 t(-glm::dot(c.axis_right, c.center), -glm::dot(c.axis_down, c.center),
                       -glm::dot(c.axis_forward, c.center));
    out["camera"]["pinhole"] = {
        {"fx", c.fx},
        {"fy", c.fy},
        {"cx", c.cx},
        {"cy", c.cy},
        {"rotation", {vec(c.axis_right), vec(c.axis_down), vec(c.axis_forward)}},
        {"translation", vec(t)}};
  }
  const ImageGeometry& g = spec.geometry;
  switch (g.type) {
    case ImageGeometry::Type::kMaps:
      out["geometry"]["maps"]["normal"] = RelativeName(g.normal_map, file);
      if (g.position_map) out["geometry"]["maps"]["position"] = RelativeName(*g.position_map, file);
      break;
    case ImageGeometry::Type::kSphere:
      out["geometry"]["sphere"] = {{"center", vec(g.center)}, {"radius", g.radius}};
      break;
    case ImageGeometry::Type::kPlane:
      out["geometry"]["plane"] = {{"point", vec(g.point)}, {"normal", vec(g.normal)}};
      break;
    case ImageGeometry::Type::kMesh:
      out["geometry"]["mesh"] = RelativeName(g.mesh, file);
      out["shadows"] = spec.shadows;
      break;
  }
  if (spec.width > 0) out["size"] = {spec.width, spec.height};
  if (spec.mask) out["mask"] = RelativeName(*spec.mask, file);
  switch (spec.encoding) {
    case ImageEncoding::kSrgb:
      out["encoding"] = "srgb";
      break;
    case ImageEncoding::kLinear:
      out["encoding"] = "linear";
      break;
    case ImageEncoding::kGamma:
      out["encoding"] = "gamma";
      out["gamma"] = spec.gamma;
      break;
  }
  if (spec.saturation) out["saturation"] = *spec.saturation;
  if (spec.dark) out["dark"] = *spec.dark;
  return out;
}

}  // namespace phongfit

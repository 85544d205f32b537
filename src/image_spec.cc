#include "phongfit/core/image_spec.h"

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <string>
#include <utility>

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
  node.CheckObject({"fx", "fy", "cx", "cy", "position", "look_at", "up", "rotation", "translation",
                    "distortion"});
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
  if (node.Has("distortion")) {
    const JsonNode distortion = node["distortion"];
    distortion.CheckObject({"k1", "k2", "p1", "p2", "k3"});
    Distortion& d = camera.distortion;
    for (auto [name, value] : {std::pair<const char*, double*>{"k1", &d.k1},
                               {"k2", &d.k2},
                               {"p1", &d.p1},
                               {"p2", &d.p2},
                               {"k3", &d.k3}}) {
      if (distortion.Has(name)) *value = distortion[name].Number();
    }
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

// `view_cameras`: some view has a camera of its own (ImageSetSpec::HasViewCameras), so that a
// pixel sees another point in each view.
ImageGeometry GeometryFromJson(const JsonNode& node, const fs::path& file, const Camera& camera,
                               bool view_cameras) {
  node.CheckObject({"maps", "sphere", "plane", "mesh"});
  const int count = node.Has("maps") + node.Has("sphere") + node.Has("plane") + node.Has("mesh");
  if (count != 1) node.Fail("expected exactly one of maps, sphere, plane, mesh");
  ImageGeometry geometry;
  if (node.Has("mesh")) {
    geometry.type = ImageGeometry::Type::kMesh;
    geometry.mesh = ResolvePath(node["mesh"], file);
  } else if (node.Has("maps")) {
    const JsonNode maps = node["maps"];
    maps.CheckObject({"normal", "position", "uv"});
    if (view_cameras) {
      maps.Fail(
          "maps hold one point per pixel, for one camera; the views have cameras of their "
          "own (give the geometry as a mesh, a sphere or a plane)");
    }
    geometry.type = ImageGeometry::Type::kMaps;
    geometry.normal_map = ResolvePath(maps["normal"], file);
    if (maps.Has("uv")) geometry.uv_map = ResolvePath(maps["uv"], file);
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
      if (view_cameras) {
        sphere.Fail("a sphere in pixels needs one camera for all views (give it in world units)");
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
  node.CheckObject({"file", "light", "scale", "camera"});
  ImageView view;
  view.file = ResolvePath(node["file"], file);
  if (node.Has("camera")) view.camera = CameraFromJson(node["camera"]);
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

// Views with cameras of their own see the model's V from each camera: a per-row viewer, which is
// a point (SampleSet::viewer). Orthographic cameras have no point; they may differ from the
// others only where their direction, the viewer they give, is everybody's.
void CheckViewCameras(const JsonNode& node, const ImageSetSpec& spec) {
  if (!spec.HasViewCameras()) return;
  const Viewer first = spec.ViewCamera(0).AsViewer();
  bool one_viewer = true;
  for (size_t v = 1; v < spec.views.size(); ++v) {
    one_viewer = one_viewer && spec.ViewCamera(v).AsViewer().position == first.position;
  }
  if (one_viewer) return;
  for (size_t v = 0; v < spec.views.size(); ++v) {
    if (spec.ViewCamera(v).type != Camera::Type::kOrthographic) continue;
    const std::string message =
        "an orthographic camera among views whose cameras differ: V would differ by view, and a "
        "per-view viewer must be a point (use pinhole cameras, or orthographic ones that all look "
        "along one direction)";
    if (spec.views[v].camera) node["views"][v]["camera"].Fail(message);
    node["camera"].Fail(message);
  }
}

glm::dvec3 Translation(const Camera& c) {
  return {-glm::dot(c.axis_right, c.center), -glm::dot(c.axis_down, c.center),
          -glm::dot(c.axis_forward, c.center)};
}

}  // namespace

json CameraToJson(const Camera& c) {
  auto vec = [](const glm::dvec3& v) { return json::array({v.x, v.y, v.z}); };
  json out;
  if (c.type == Camera::Type::kOrthographic) {
    out["orthographic"] = {{"direction", vec(c.direction)},
                           {"up", vec(c.up)},
                           {"origin", vec(c.origin)},
                           {"pixel_size", c.pixel_size}};
    return out;
  }
  // As R and t, which say the pose exactly (a look-at form loses nothing but is not unique).
  out["pinhole"] = {{"fx", c.fx},
                    {"fy", c.fy},
                    {"cx", c.cx},
                    {"cy", c.cy},
                    {"rotation", {vec(c.axis_right), vec(c.axis_down), vec(c.axis_forward)}},
                    {"translation", vec(Translation(c))}};
  if (!c.distortion.IsZero()) {
    const Distortion& d = c.distortion;
    out["pinhole"]["distortion"] = {
        {"k1", d.k1}, {"k2", d.k2}, {"p1", d.p1}, {"p2", d.p2}, {"k3", d.k3}};
  }
  return out;
}

namespace {

// Whether the radial part of the distortion, ρ(r) = r·(1 + k1·r² + k2·r⁴ + k3·r⁶), increases on
// [0, √s]: where ρ' = 1 + 3k1·s + 5k2·s² + 7k3·s³ (a cubic in s = r²) is positive from 0 to s.
// Beyond the first zero of ρ' the lens folds the image back (strong barrel distortion at the
// corners of a wide lens): two rays reach one pixel and the model says nothing about which.
bool RadialIncreasing(const Distortion& d, double s) {
  auto slope = [&](double t) { return 1.0 + t * (3.0 * d.k1 + t * (5.0 * d.k2 + t * 7.0 * d.k3)); };
  if (!(slope(s) > 0.0)) return false;
  // ρ' is positive at 0 and at s; between them its minima are where ρ'' = 3k1 + 10k2·t + 21k3·t²
  // vanishes.
  double roots[2];
  int count = 0;
  const double a = 21.0 * d.k3, b = 10.0 * d.k2, c = 3.0 * d.k1;
  if (a != 0.0) {
    const double disc = b * b - 4.0 * a * c;
    if (disc >= 0.0) {
      roots[count++] = (-b - std::sqrt(disc)) / (2.0 * a);
      roots[count++] = (-b + std::sqrt(disc)) / (2.0 * a);
    }
  } else if (b != 0.0) {
    roots[count++] = -c / b;
  }
  for (int i = 0; i < count; ++i) {
    if (roots[i] > 0.0 && roots[i] < s && !(slope(roots[i]) > 0.0)) return false;
  }
  return true;
}

// The undistortion's tolerance: 1e-10 px, far below any calibration's accuracy (0.1 px is good)
// and above the rounding of the distortion polynomial at 1000 px focal lengths (~1e-12 px). At
// longer focal lengths the residual's own rounding (~1e-16 in normalised units) is the floor:
// 1e-14 normalised leaves it a factor of 100.
constexpr double kUndistortTolerancePx = 1e-10;
constexpr double kUndistortToleranceNormalised = 1e-14;
// Newton converges quadratically from the distorted point for every calibrated lens seen in
// practice (within 10 steps); 50 leaves room for the halved steps near a fold.
constexpr int kUndistortMaxIterations = 50;

}  // namespace

void Distortion::Apply(double x, double y, double* xd, double* yd, double* jacobian) const {
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  *xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
  *yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
  if (jacobian == nullptr) return;
  // ∂radial/∂r², then the chain through ∂r²/∂x = 2x, ∂r²/∂y = 2y.
  const double dradial = k1 + r2 * (2.0 * k2 + r2 * 3.0 * k3);
  jacobian[0] = radial + 2.0 * x * x * dradial + 2.0 * p1 * y + 6.0 * p2 * x;
  jacobian[1] = 2.0 * x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y;
  jacobian[2] = 2.0 * x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y;
  jacobian[3] = radial + 2.0 * y * y * dradial + 6.0 * p1 * y + 2.0 * p2 * x;
}

bool Distortion::Remove(double xd, double yd, double tolerance, double* x, double* y) const {
  double ux = xd, uy = yd;  // the distorted point is the start: distortion is a perturbation
  double ex = 0.0, ey = 0.0, jacobian[4];
  auto residual = [&](double px, double py, double* rx, double* ry, double* j) {
    Apply(px, py, rx, ry, j);
    *rx -= xd;
    *ry -= yd;
  };
  residual(ux, uy, &ex, &ey, jacobian);
  for (int iteration = 0; iteration < kUndistortMaxIterations; ++iteration) {
    if (std::abs(ex) <= tolerance && std::abs(ey) <= tolerance) {
      // Converged: kept only inside the region the lens maps one to one (RadialIncreasing),
      // where the Jacobian is also positive (tangential terms could fold it on their own).
      const double det = jacobian[0] * jacobian[3] - jacobian[1] * jacobian[2];
      if (!RadialIncreasing(*this, ux * ux + uy * uy) || !(det > 0.0)) return false;
      *x = ux;
      *y = uy;
      return true;
    }
    const double det = jacobian[0] * jacobian[3] - jacobian[1] * jacobian[2];
    if (!(det > 0.0)) return false;  // at or past a fold: no step towards the inner solution
    const double dx = (jacobian[3] * ex - jacobian[1] * ey) / det;
    const double dy = (jacobian[0] * ey - jacobian[2] * ex) / det;
    // Newton's step, halved until the residual falls (near a fold the full step overshoots).
    const double norm = ex * ex + ey * ey;
    double step = 1.0;
    for (int halving = 0; halving < 30; ++halving, step *= 0.5) {
      double nx, ny, j[4];
      residual(ux - step * dx, uy - step * dy, &nx, &ny, j);
      if (nx * nx + ny * ny < norm) {
        ux -= step * dx;
        uy -= step * dy;
        ex = nx;
        ey = ny;
        std::copy(j, j + 4, jacobian);
        break;
      }
    }
    if (step < 1e-9 || !std::isfinite(ux) || !std::isfinite(uy)) return false;  // no progress
  }
  return false;
}

bool Camera::PixelRay(double u, double v, glm::dvec3* ray_origin, glm::dvec3* ray_direction) const {
  if (type == Type::kOrthographic) {
    *ray_origin = origin + pixel_size * (u * right - v * up);
    *ray_direction = -direction;
    return true;
  }
  *ray_origin = center;
  if (distortion.IsZero()) {
    *ray_direction =
        glm::normalize((u - cx) / fx * axis_right + (v - cy) / fy * axis_down + axis_forward);
    return true;
  }
  const double tolerance =
      std::max(kUndistortTolerancePx / std::max(fx, fy), kUndistortToleranceNormalised);
  double x = 0.0, y = 0.0;
  if (!distortion.Remove((u - cx) / fx, (v - cy) / fy, tolerance, &x, &y)) return false;
  *ray_direction = glm::normalize(x * axis_right + y * axis_down + axis_forward);
  return true;
}

bool Camera::Project(const glm::dvec3& x, double* u, double* v) const {
  if (type == Type::kOrthographic) {
    const glm::dvec3 d = x - origin;
    *u = glm::dot(d, right) / pixel_size;
    *v = -glm::dot(d, up) / pixel_size;
    return true;
  }
  const glm::dvec3 d = x - center;
  const double z = glm::dot(d, axis_forward);
  if (!(z > 0.0)) return false;
  double xd = 0.0, yd = 0.0;
  distortion.Apply(glm::dot(d, axis_right) / z, glm::dot(d, axis_down) / z, &xd, &yd);
  *u = fx * xd + cx;
  *v = fy * yd + cy;
  return true;
}

bool Camera::operator==(const Camera& o) const {
  if (type != o.type) return false;
  if (type == Type::kOrthographic) {
    return direction == o.direction && up == o.up && right == o.right && origin == o.origin &&
           pixel_size == o.pixel_size;
  }
  return fx == o.fx && fy == o.fy && cx == o.cx && cy == o.cy && axis_right == o.axis_right &&
         axis_down == o.axis_down && axis_forward == o.axis_forward && center == o.center &&
         distortion == o.distortion;
}

bool ImageSetSpec::HasViewCameras() const {
  for (const ImageView& view : views) {
    if (view.camera && *view.camera != camera) return true;
  }
  return false;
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
  const JsonNode views = node["views"];
  views.CheckArray();
  if (views.size() == 0) views.Fail("expected at least one view");
  for (size_t i = 0; i < views.size(); ++i) {
    spec.views.push_back(ViewFromJson(views[i], file, lights));
  }
  if (node.Has("camera")) {
    spec.camera = CameraFromJson(node["camera"]);
  } else {
    for (size_t i = 0; i < spec.views.size(); ++i) {
      if (!spec.views[i].camera) {
        node.Fail("expected a \"camera\": views[" + std::to_string(i) + "] has none of its own");
      }
    }
    spec.camera = *spec.views.front().camera;
  }
  CheckViewCameras(node, spec);
  spec.geometry = GeometryFromJson(node["geometry"], file, spec.camera, spec.HasViewCameras());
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
    if (view.camera) v["camera"] = CameraToJson(*view.camera);
    out["views"].push_back(v);
  }
  out["camera"] = CameraToJson(spec.camera);
  const ImageGeometry& g = spec.geometry;
  switch (g.type) {
    case ImageGeometry::Type::kMaps:
      out["geometry"]["maps"]["normal"] = RelativeName(g.normal_map, file);
      if (g.position_map) out["geometry"]["maps"]["position"] = RelativeName(*g.position_map, file);
      if (g.uv_map) out["geometry"]["maps"]["uv"] = RelativeName(*g.uv_map, file);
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

// The "images" block of scene.json: the photographs to fit from, which light lit each, how their
// pixel values map to linear reflectance, the camera that took them and the geometry each pixel
// sees. Plain data, parsed and checked here; image_scene.h turns it into samples. The README
// documents every field.
//
// Pixel coordinates: column u to the right, row v down, the centre of the top-left pixel at
// (0, 0) (OpenCV's convention).
#ifndef PHONGFIT_CORE_IMAGE_SPEC_H_
#define PHONGFIT_CORE_IMAGE_SPEC_H_

#include <cstdint>
#include <filesystem>
#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

#include "phongfit/core/json_util.h"
#include "phongfit/core/model.h"

namespace phongfit {

// One photograph: the light that lit it and the factor turning its linear pixel values into the
// observed values the model predicts (exposure, light-intensity normalisation).

// How the integer codes of PNG / JPEG / TIFF files map to linear values (OpenEXR is linear).
enum class ImageEncoding { kSrgb, kLinear, kGamma };

// OpenCV's lens distortion, its first five coefficients (cv::calibrateCamera's distCoeffs
// k1, k2, p1, p2, k3): an undistorted normalised point (x, y) = (X/Z, Y/Z), r² = x² + y², is seen
// at the distorted point
//   x_d = x·(1 + k1·r² + k2·r⁴ + k3·r⁶) + 2·p1·x·y + p2·(r² + 2x²)
//   y_d = y·(1 + k1·r² + k2·r⁴ + k3·r⁶) + p1·(r² + 2y²) + 2·p2·x·y
// and at pixel (fx·x_d + cx, fy·y_d + cy).
struct Distortion {
  double k1 = 0.0, k2 = 0.0, p1 = 0.0, p2 = 0.0, k3 = 0.0;

  bool IsZero() const { return k1 == 0.0 && k2 == 0.0 && p1 == 0.0 && p2 == 0.0 && k3 == 0.0; }
  bool operator==(const Distortion& o) const {
    return k1 == o.k1 && k2 == o.k2 && p1 == o.p1 && p2 == o.p2 && k3 == o.k3;
  }
  // The distorted point of (x, y), and the Jacobian ∂(x_d, y_d)/∂(x, y) where `jacobian` is not
  // null (row-major 2×2).
  void Apply(double x, double y, double* xd, double* yd, double* jacobian = nullptr) const;
  // The undistorted point seen at (xd, yd), by Newton's method: true where it converged, within
  // `tolerance` in distorted normalised units, to a point inside the region the lens maps one to
  // one (see kUndistortTolerancePx in image_spec.cc for what is refused and why).
  bool Remove(double xd, double yd, double tolerance, double* x, double* y) const;
};

struct Camera {
  enum class Type { kOrthographic, kPinhole };
  Type type = Type::kOrthographic;

  // Orthographic: V = `direction` at every pixel; pixel (u, v) sees the line through
  // origin + u·pixel_size·right − v·pixel_size·up along −direction, where right and up span the
  // image plane (up is the `up` hint made orthogonal to direction).
  glm::dvec3 direction{0.0, 0.0, 1.0};  // unit, towards the viewer
  glm::dvec3 up{0.0, 1.0, 0.0};         // unit, orthogonal to direction: the image's −v axis
  glm::dvec3 right{1.0, 0.0, 0.0};      // unit, up × direction: the image's +u axis
  glm::dvec3 origin{0.0, 0.0, 0.0};     // world point at the centre of pixel (0, 0)
  double pixel_size = 1.0;              // world units per pixel

  // Pinhole (OpenCV's model without distortion): a world point X is at camera coordinates
  // x = R·(X − C) (x right, y down, z forward) and pixel (fx·x/z + cx, fy·y/z + cy).
  double fx = 1.0, fy = 1.0, cx = 0.0, cy = 0.0;
  // The rows of R: the camera's axes in world coordinates (orthonormal, right-handed).
  glm::dvec3 axis_right{1.0, 0.0, 0.0};
  glm::dvec3 axis_down{0.0, -1.0, 0.0};
  glm::dvec3 axis_forward{0.0, 0.0, -1.0};
  glm::dvec3 center{0.0, 0.0, 0.0};  // C, the camera centre in the world
  // Pinhole only: the lens's distortion (zero: none); pixel (fx·x_d + cx, fy·y_d + cy).
  Distortion distortion;

  // The ray through the centre of pixel (u, v): origin and unit direction (away from the camera).
  // False where the pixel has no ray: a distorted pixel whose undistortion does not converge or
  // lies beyond where the lens folds the image (Distortion::Remove); never without distortion.
  bool PixelRay(double u, double v, glm::dvec3* ray_origin, glm::dvec3* ray_direction) const;
  // The pixel (u, v) that sees world point X, distortion included: the inverse of PixelRay. False
  // where X is behind (or in the plane of) a pinhole camera.
  bool Project(const glm::dvec3& x, double* u, double* v) const;
  // The viewer as the model takes it: a direction (orthographic) or the centre (pinhole).
  Viewer AsViewer() const;

  // Every field equal: views with equal cameras share their pixel geometry.
  bool operator==(const Camera& o) const;
  bool operator!=(const Camera& o) const { return !(*this == o); }
};

// One photograph: the light that lit it, the factor turning its linear pixel values into the
// observed values the model predicts (exposure, light-intensity normalisation) and, where the
// camera moved between views, the camera that took it.
struct ImageView {
  std::filesystem::path file;    // resolved against the scene file
  int32_t light = 0;             // index into Scene::lights (inline lights are appended there)
  Rgb scale{1.0, 1.0, 1.0};      // observed = linear pixel value · scale, per channel
  std::optional<Camera> camera;  // unset: the set's camera (ImageSetSpec::camera)
};

// What each pixel sees.
struct ImageGeometry {
  enum class Type { kMaps, kSphere, kPlane, kMesh };
  Type type = Type::kSphere;
  // kMaps: per-pixel world-space normals (OpenEXR float, or 8/16-bit encoded as n·0.5 + 0.5)
  // and, optionally, positions (OpenEXR float). Without positions, a pixel's point is where its
  // ray meets the plane through the camera's origin (orthographic cameras only).
  std::filesystem::path normal_map;
  std::optional<std::filesystem::path> position_map;
  // kMaps, optional: per-pixel texture coordinates (OpenEXR float, u in R and v in G, as a DCC
  // tool renders them), for maps in texture space (material_maps.h: MapSpace::kTexels).
  std::optional<std::filesystem::path> uv_map;
  // kSphere: in world units; a sphere given in pixels is converted on reading (orthographic).
  glm::dvec3 center{0.0, 0.0, 0.0};
  double radius = 1.0;
  // kPlane: a point on it and its unit normal (the side that faces the camera is lit).
  glm::dvec3 point{0.0, 0.0, 0.0};
  glm::dvec3 normal{0.0, 0.0, 1.0};
  // kMesh: an OBJ or PLY file in world units (image/mesh.h); each pixel's ray is cast against it
  // (image/ray_tracer.h says which normal a pixel gets).
  std::filesystem::path mesh;
};

struct ImageSetSpec {
  std::vector<ImageView> views;
  // The views' size in pixels (width, height); 0: taken from the mask, the normal map or the
  // first view. Needed to render views that do not exist yet.
  int width = 0;
  int height = 0;
  Camera camera;  // every view's that gives none of its own (given none, the first view's)
  ImageGeometry geometry;
  std::optional<std::filesystem::path> mask;  // non-zero in any channel: use the pixel
  ImageEncoding encoding = ImageEncoding::kSrgb;
  double gamma = 2.2;  // kGamma: linear = code^gamma
  // A pixel is excluded where any channel's stored value (code / (2^bits − 1), or the OpenEXR
  // value) is ≥ saturation, or where every channel is < dark. Unset: saturation is 1 (the code
  // maximum) for integer files and off for OpenEXR; dark is off.
  std::optional<double> saturation;
  std::optional<double> dark;
  // kMesh: a (pixel, view) whose light the mesh blocks (a cast shadow) is lit by the ambient light
  // alone. false: every light reaches every point (to see what ignoring shadows costs).
  bool shadows = true;

  // The camera view v was taken with.
  const Camera& ViewCamera(size_t v) const { return views[v].camera ? *views[v].camera : camera; }
  // Whether some view's camera differs from the set's (then the pixels' geometry differs by view).
  bool HasViewCameras() const;
};

// Parses the "images" block. Inline lights of views are appended to `lights` (which holds the
// scene's "lights" already) and the view refers to them by index. Paths resolve against `file`'s
// directory. Throws InputError naming the file, JSON path and value.
ImageSetSpec ImageSetSpecFromJson(const JsonNode& node, const std::filesystem::path& file,
                                  std::vector<Light>* lights);
nlohmann::json ImageSetSpecToJson(const ImageSetSpec& spec, const std::filesystem::path& file);
// A camera as "images.camera" and "views[i].camera" take it (a pinhole's pose as R and t).
nlohmann::json CameraToJson(const Camera& camera);

}  // namespace phongfit

#endif  // PHONGFIT_CORE_IMAGE_SPEC_H_

// Samples from photographs: the loader behind scene.json's "images" block (image_spec.h).
//
// First, once per camera (once per scene where every view has the set's camera; views whose
// cameras are equal share one), the geometry of every pixel the mask keeps: the camera's ray
// through the pixel's centre meets the geometry (an analytic sphere or plane, a triangle mesh
// through the ray tracer, or the normal and position maps) at point p with unit normal n. Then,
// for every view in parallel, the pixels' stored values are classified (non-finite, saturated,
// dark: excluded and counted) and the usable ones decoded to linear (sRGB, gamma or linear codes;
// OpenEXR is linear) and multiplied by the view's scale. The rows go straight into the flat arrays
// of a SampleSet; nothing excluded gets that far, and no shading term is computed here
// (BuildFitData computes each once per row).
//
// Cast shadows (a mesh, images.shadows on): for each view, a row whose light the mesh blocks
// (FindShadows) gets the index of a blocked copy of its light, one with the same position and no
// diffuse or specular colour (BlockedLightIndex): the model then predicts ka·La for it, and the
// fit takes it as it is, an ambient-only sample, with no change to the fit.
#ifndef PHONGFIT_IMAGE_IMAGE_SCENE_H_
#define PHONGFIT_IMAGE_IMAGE_SCENE_H_

#include <cstdint>
#include <filesystem>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <memory>
#include <nlohmann/json.hpp>
#include <vector>

#include "phongfit/core/image_spec.h"
#include "phongfit/core/samples.h"
#include "phongfit/core/scene.h"
#include "phongfit/image/image_io.h"
#include "phongfit/image/ray_tracer.h"

namespace phongfit {

// What loading kept and what it excluded. Pixel counts are per pixel (once, whatever the number
// of views, where the views share one camera; summed over the views where they have cameras of
// their own); value counts are per (pixel, view) among the pixels with geometry.
struct ImageViewStats {
  size_t samples = 0;    // rows kept
  size_t nan = 0;        // a channel is NaN or infinite
  size_t saturated = 0;  // a channel at or above the saturation level
  size_t dark = 0;       // every channel below the dark level
  size_t shadowed = 0;   // rows kept whose light the mesh blocks (lit by the ambient light alone)
  // The view's candidates (samples + nan + saturated + dark) and the pixels in the mask whose ray
  // misses the geometry, as its camera sees it.
  size_t geometry_pixels = 0;
  size_t no_geometry = 0;
};

struct ImageLoadStats {
  int width = 0;
  int height = 0;
  size_t views = 0;
  size_t cameras = 1;  // distinct cameras among the views
  size_t masked = 0;   // pixels the mask excludes
  // Pixels in the mask whose ray misses the geometry (the background, for a mesh), or whose map
  // entry is bad.
  size_t no_geometry = 0;
  size_t geometry_pixels = 0;  // pixels with geometry: the candidates in each view
  ImageViewStats total;        // summed over the views
  std::vector<ImageViewStats> per_view;
  double seconds = 0.0;  // reading, decoding and building the rows
};

// {"views", "width", "height", "masked", "no_geometry", "geometry_pixels", "samples", "nan",
// "saturated", "dark", "seconds", "per_view": [{"file", "samples", "nan", "saturated", "dark"}]},
// for a mesh "shadows" (whether they were tested) and "shadowed", in total and per view; where the
// views have cameras of their own, also "cameras" and, per view, "geometry_pixels" and
// "no_geometry" (the top-level ones are then their sums).
nlohmann::json ImageLoadStatsToJson(const ImageLoadStats& stats, const ImageSetSpec& spec);

// The pixels that see the geometry, in flat arrays.
struct PixelGeometry {
  int width = 0;
  int height = 0;
  std::vector<int32_t> pixel;  // row·width + column
  std::vector<glm::dvec3> position;
  std::vector<glm::dvec3> normal;
  // A mesh's: per pixel, the hit triangle's face normal (turned to the camera, ray_tracer.h);
  // empty for other geometry.
  std::vector<glm::dvec3> face_normal;
  // Per pixel, the texture coordinate: a mesh's interpolated UV where the mesh has UVs, or the
  // UV map's (images.geometry.maps.uv); empty for other geometry.
  std::vector<glm::dvec2> uv;
  // The mesh the rays were cast against, for the shadow rays (null for other geometry), and
  // whether shadows are tested (images.shadows).
  std::shared_ptr<const RayTracer> mesh;
  bool shadows = false;
  size_t masked = 0;
  size_t no_geometry = 0;
  size_t no_ray = 0;  // of no_geometry: distorted pixels without a ray (Camera::PixelRay)
  size_t size() const { return pixel.size(); }
};

// The views' size: the spec's "size", else the mask's, the normal map's or the first view's.
void ResolveImageSize(const ImageSetSpec& spec, int* width, int* height);

// The scene's mesh (images.geometry.mesh) read and ready for rays; null for other geometry. Read
// once and shared by every camera's ComputePixelGeometry. Throws InputError naming the file
// (mesh.h's ReadMesh).
std::shared_ptr<const RayTracer> LoadGeometryMesh(const ImageSetSpec& spec);

// Reads the mask and maps (if any) and intersects the ray of every pixel of `camera` with the
// geometry; a mesh's is `mesh` (LoadGeometryMesh's; null: read here). Throws InputError for a
// missing or unreadable file, a size that differs from width × height, or a camera that sees none
// of a mesh.
PixelGeometry ComputePixelGeometry(const ImageSetSpec& spec, const Camera& camera, int width,
                                   int height, std::shared_ptr<const RayTracer> mesh = nullptr);
// The same for the scene's camera.
PixelGeometry ComputePixelGeometry(const ImageSetSpec& spec, int width, int height);

// The pixel geometry of every view: one PixelGeometry per distinct camera, shared by the views
// whose cameras are equal (one for the whole set where no view has a camera of its own).
struct ViewGeometry {
  std::vector<PixelGeometry> cameras;
  std::vector<int32_t> view_camera;  // per view: its index into `cameras`
  const PixelGeometry& ForView(size_t v) const { return cameras[view_camera[v]]; }
};

// ComputePixelGeometry for each distinct camera of the scene's views (`num_threads` at once; 0:
// as many as the machine has), the mesh read once. Where the views have cameras of their own, a
// camera that sees none of the geometry (every ray in the mask misses it) is an InputError naming
// the scene file and the first view that has it: that pose or those intrinsics are wrong.
ViewGeometry ComputeViewGeometry(const Scene& scene, int width, int height, int num_threads = 0);

// Per pixel of `geometry`: 1 where the mesh blocks `light` from the pixel's point and the light
// would light it (n·l > 0 with the pixel's normal: a point facing away is unlit whether or not
// anything is in the way, and is not counted); all 0 without a mesh or with shadows off. The
// shadow ray is RayTracer::ShadowBlocked's. On up to `num_threads` threads (0: every core).
std::vector<uint8_t> FindShadows(const PixelGeometry& geometry, const Light& light,
                                 int num_threads = 0);

// Where the geometry casts shadows, ImageSamples::scene's lights are the scene's n lights
// followed by a blocked copy of each: light i's is n + i.
int32_t BlockedLightIndex(size_t num_scene_lights, int32_t light);

struct ImageLoadOptions {
  int num_threads = 0;  // views decoded at once; 0: as many as the machine has
  // > 0: ImageSamples::texel gives each row its texel of a texel_width × texel_height texture
  // (TexelIndex of its pixel's UV); the geometry must have UVs (InputError otherwise).
  int texel_width = 0;
  int texel_height = 0;
  // Called with (views decoded, views in all) as views are decoded, from one thread at a time
  // (not necessarily the caller's); `view_offset` is added to the first and `view_total` (if not
  // 0) replaces the second, for a caller that loads a scene's views in parts.
  ProgressCallback progress;
  size_t view_offset = 0;
  size_t view_total = 0;
  // Where no view has a camera of its own: the set camera's pixel geometry (ComputePixelGeometry
  // of the scene's images, its mesh shared), computed once by a caller that loads a scene's views
  // in parts; null: computed here.
  std::shared_ptr<const PixelGeometry> geometry;
};

struct ImageSamples {
  // The input scene with the camera as its viewer, and, where shadows are tested, the blocked
  // copies of its lights (BlockedLightIndex); where the views' cameras differ, each row's viewer
  // is its view's camera centre (SampleSet::viewer).
  Scene scene;
  SampleSet samples;           // one row per usable (pixel, view), views in order
  std::vector<int32_t> view;   // per row: the view it came from
  std::vector<int32_t> pixel;  // per row: row·width + column
  std::vector<int32_t> texel;  // per row, with ImageLoadOptions::texel_width: its texel
  ImageLoadStats stats;
};

// Loads the scene's images (it must have an "images" block). Throws InputError naming the file
// for an unreadable image or a view whose size differs from the others, and (as
// ComputeViewGeometry) for a camera of a view's own that sees nothing. Where views have cameras
// of their own, each distinct camera's geometry is computed where its views are read and then
// dropped: memory holds one per thread, not one per view.
ImageSamples LoadImageSamples(const Scene& scene, const ImageLoadOptions& options = {});
// The same into `into`, whose arrays keep their memory where it is large enough: a caller that
// loads a scene's views in parts passes one ImageSamples for every part, so the parts reuse one
// part's pages (fresh pages for each part of the DiLiGenT ball's 96 views cost 0.1 s in faults).
void LoadImageSamples(const Scene& scene, const ImageLoadOptions& options, ImageSamples* into);

// A stored value (code / (2^bits − 1) for integer files) as linear, and back. bits 0 (OpenEXR,
// float TIFF) is linear whatever the encoding.
double DecodeStoredValue(double stored, int bits, const ImageSetSpec& spec);
double EncodeLinearValue(double linear, int bits, const ImageSetSpec& spec);

// The observed value of every pixel of a view (decoded and scaled as the loader does, excluded or
// not; non-finite stored values stay non-finite), for display.
ImageRgb ReadViewObserved(const ImageSetSpec& spec, size_t view);

}  // namespace phongfit

#endif  // PHONGFIT_IMAGE_IMAGE_SCENE_H_

#include "phongfit/image/image_scene.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <glm/geometric.hpp>
#include <limits>
#include <mutex>
#include <string>

#include "phongfit/core/error.h"
#include "phongfit/core/material_maps.h"
#include "phongfit/image/mesh.h"
#include "util/huge_pages.h"
#include "util/parallel.h"

namespace phongfit {

namespace fs = std::filesystem;

namespace {

std::string SizeText(int width, int height) {
  return std::to_string(width) + "x" + std::to_string(height);
}

void CheckSize(const fs::path& path, const ImageRgb& image, int width, int height) {
  if (image.width != width || image.height != height) {
    throw InputError(path.string() + ": the image is " + SizeText(image.width, image.height) +
                     ", the scene's views are " + SizeText(width, height));
  }
}

// Where the ray o + t·d first meets the geometry (t > 0 unless `any_t`, which an orthographic
// camera allows: it sees the whole line); false where it misses.
bool IntersectAnalytic(const ImageGeometry& g, const glm::dvec3& o, const glm::dvec3& d, bool any_t,
                       glm::dvec3* p, glm::dvec3* n) {
  if (g.type == ImageGeometry::Type::kSphere) {
    const glm::dvec3 oc = o - g.center;
    const double b = glm::dot(oc, d);
    const double disc = b * b - (glm::dot(oc, oc) - g.radius * g.radius);
    if (disc < 0.0) return false;
    const double t = -b - std::sqrt(disc);  // the near side, the one the camera sees
    if (!any_t && !(t > 0.0)) return false;
    *p = o + t * d;
    *n = glm::normalize(*p - g.center);
    return true;
  }
  const double denom = glm::dot(g.normal, d);
  // A ray within 1e-12 rad of the plane meets it at an unresolvable distance, if at all.
  if (std::abs(denom) < 1e-12) return false;
  const double t = glm::dot(g.normal, g.point - o) / denom;
  if (!any_t && !(t > 0.0)) return false;
  *p = o + t * d;
  *n = g.normal;
  return true;
}

// A map's normal: encoded as n·0.5 + 0.5 in integer files. Entries far from unit length are
// background or corrupt (an 8-bit code has error ≤ 1/255 per channel, so a real normal decodes
// within 1% of unit length); 0.5 and 1.5 accept every real one and reject zero and (−1, −1, −1).
bool MapNormal(const float* stored, int bits, glm::dvec3* n) {
  glm::dvec3 v(stored[0], stored[1], stored[2]);
  if (bits != 0) v = 2.0 * v - glm::dvec3(1.0);
  const double length = glm::length(v);
  if (!std::isfinite(length) || length < 0.5 || length > 1.5) return false;
  *n = v / length;
  return true;
}

// Decodes integer codes by table (one power per code, not per pixel).
class Decoder {
 public:
  explicit Decoder(const ImageSetSpec& spec) {
    for (int bits : {8, 16}) {
      std::vector<double>& table = bits == 8 ? table8_ : table16_;
      const int max_code = (1 << bits) - 1;
      table.resize(max_code + 1);
      for (int code = 0; code <= max_code; ++code) {
        table[code] = DecodeStoredValue(static_cast<double>(code) / max_code, bits, spec);
      }
    }
  }
  double operator()(float stored, int bits) const {
    if (bits == 8) return table8_[std::lround(stored * 255.0f)];
    if (bits == 16) return table16_[std::lround(stored * 65535.0f)];
    return stored;
  }

 private:
  std::vector<double> table8_, table16_;
};

// One view's usable pixels, before they are copied into the sample set.
struct ViewRows {
  std::vector<int32_t> geometry_index;  // into the set's geometry, or into `own`
  std::vector<Rgb> value;
  std::vector<uint8_t> shadowed;  // per row: the mesh blocks the view's light
  ImageViewStats stats;
  // Where the views have cameras of their own: the geometry of the kept rows alone (the camera's
  // is dropped once its views are read, so memory holds one per thread, not one per view).
  PixelGeometry own;
};

}  // namespace

double DecodeStoredValue(double stored, int bits, const ImageSetSpec& spec) {
  if (bits == 0) return stored;
  switch (spec.encoding) {
    case ImageEncoding::kSrgb:
      return SrgbToLinear(stored);
    case ImageEncoding::kGamma:
      return std::pow(stored, spec.gamma);
    case ImageEncoding::kLinear:
      break;
  }
  return stored;
}

double EncodeLinearValue(double linear, int bits, const ImageSetSpec& spec) {
  if (bits == 0) return linear;
  // Codes cover [0, 1]; the writer clamps too, but the curves must not see a negative base.
  const double v = std::clamp(linear, 0.0, 1.0);
  switch (spec.encoding) {
    case ImageEncoding::kSrgb:
      return LinearToSrgb(v);
    case ImageEncoding::kGamma:
      return std::pow(v, 1.0 / spec.gamma);
    case ImageEncoding::kLinear:
      break;
  }
  return v;
}

nlohmann::json ImageLoadStatsToJson(const ImageLoadStats& stats, const ImageSetSpec& spec) {
  auto counts = [](const ImageViewStats& s) {
    return nlohmann::json{
        {"samples", s.samples}, {"nan", s.nan}, {"saturated", s.saturated}, {"dark", s.dark}};
  };
  const bool mesh = spec.geometry.type == ImageGeometry::Type::kMesh;
  nlohmann::json out = counts(stats.total);
  if (mesh) {
    out["shadows"] = spec.shadows;
    out["shadowed"] = stats.total.shadowed;
  }
  out["views"] = stats.views;
  out["width"] = stats.width;
  out["height"] = stats.height;
  out["masked"] = stats.masked;
  out["no_geometry"] = stats.no_geometry;
  out["geometry_pixels"] = stats.geometry_pixels;
  out["seconds"] = stats.seconds;
  if (stats.cameras > 1) out["cameras"] = stats.cameras;
  out["per_view"] = nlohmann::json::array();
  for (size_t i = 0; i < stats.per_view.size(); ++i) {
    nlohmann::json v = counts(stats.per_view[i]);
    if (stats.cameras > 1) {
      v["geometry_pixels"] = stats.per_view[i].geometry_pixels;
      v["no_geometry"] = stats.per_view[i].no_geometry;
    }
    if (i < spec.views.size()) v["file"] = spec.views[i].file.generic_string();
    if (mesh) v["shadowed"] = stats.per_view[i].shadowed;
    out["per_view"].push_back(v);
  }
  return out;
}

void ResolveImageSize(const ImageSetSpec& spec, int* width, int* height) {
  if (spec.width > 0) {
    *width = spec.width;
    *height = spec.height;
    return;
  }
  fs::path source = spec.views.front().file;
  if (spec.mask) {
    source = *spec.mask;
  } else if (spec.geometry.type == ImageGeometry::Type::kMaps) {
    source = spec.geometry.normal_map;
  }
  const ImageSize size = ReadImageSize(source);  // the header: no need to decode it
  *width = size.width;
  *height = size.height;
}

std::shared_ptr<const RayTracer> LoadGeometryMesh(const ImageSetSpec& spec) {
  if (spec.geometry.type != ImageGeometry::Type::kMesh) return nullptr;
  return std::make_shared<const RayTracer>(ReadMesh(spec.geometry.mesh));
}

namespace {

// The mask's verdict per pixel (1: use it), all 1 without a mask; counts the excluded ones.
std::vector<uint8_t> ReadKeepMask(const ImageSetSpec& spec, int width, int height, size_t* masked) {
  const size_t num_pixels = static_cast<size_t>(width) * static_cast<size_t>(height);
  std::vector<uint8_t> keep(num_pixels, 1);
  if (spec.mask) {
    const ImageRgb mask = ReadImage(*spec.mask);
    CheckSize(*spec.mask, mask, width, height);
    for (size_t i = 0; i < num_pixels; ++i) {
      const float* m = mask.Pixel(i);
      // NaN compares false: a NaN mask entry excludes the pixel.
      keep[i] = (m[0] > 0.0f || m[1] > 0.0f || m[2] > 0.0f) ? 1 : 0;
      *masked += 1 - keep[i];
    }
  }
  return keep;
}

// Every kept pixel's ray cast against the mesh, blocks of rows in parallel (the ray tracer is
// thread-safe), each row's rays together (RayTracer::IntersectMany). The hits are written in
// place, each row at the offset of its first kept pixel, then closed up in pixel order: no
// per-row arrays to allocate and gather (they cost a quarter of the time at a megapixel, mostly
// in page faults: 0.61 → 0.45 CPU s in bench/raycast_bench).
void CastMeshRays(const RayTracer& tracer, const Camera& camera, const std::vector<uint8_t>& keep,
                  PixelGeometry* out) {
  const size_t width = static_cast<size_t>(out->width), height = static_cast<size_t>(out->height);
  const bool with_uv = tracer.mesh().HasUvs();
  std::vector<size_t> row_start(height + 1, 0), row_hits(height, 0);
  for (size_t row = 0; row < height; ++row) {
    row_start[row + 1] = row_start[row];
    for (size_t col = 0; col < width; ++col) row_start[row + 1] += keep[row * width + col];
  }
  const size_t kept = row_start[height];
  out->pixel.resize(kept);
  out->position.resize(kept);
  out->normal.resize(kept);
  out->face_normal.resize(kept);
  if (with_uv) out->uv.resize(kept);
  // 16 rows a job: enough work for the scratch arrays' allocation not to count.
  const size_t rows_per_job = 16;
  ParallelFor((height + rows_per_job - 1) / rows_per_job, 0, [&](size_t job) {
    std::vector<int32_t> pixel(width);
    std::vector<glm::dvec3> origin(width), direction(width);
    std::vector<RayHit> hits(width);
    std::vector<uint8_t> met(width);
    for (size_t row = job * rows_per_job; row < std::min(height, (job + 1) * rows_per_job); ++row) {
      size_t n = 0;
      for (size_t col = 0; col < width; ++col) {
        const size_t i = row * width + col;
        if (!keep[i]) continue;
        // A pixel without a ray (beyond a lens's fold: Camera::PixelRay) sees nothing: it is
        // counted with the pixels whose rays miss (no_geometry) below.
        if (!camera.PixelRay(static_cast<double>(col), static_cast<double>(row), &origin[n],
                             &direction[n])) {
          continue;
        }
        // An orthographic camera sees the whole line (as it does an analytic sphere): the ray
        // starts behind every point of the mesh (any vertex's distance plus the mesh's diagonal).
        if (camera.type == Camera::Type::kOrthographic) {
          origin[n] -=
              (glm::length(origin[n] - tracer.mesh().position.front()) + tracer.Diagonal()) *
              direction[n];
        }
        pixel[n++] = static_cast<int32_t>(i);
      }
      tracer.IntersectMany(n, origin.data(), direction.data(), hits.data(), met.data());
      size_t k = row_start[row];
      for (size_t j = 0; j < n; ++j) {
        if (!met[j]) continue;
        out->pixel[k] = pixel[j];
        out->position[k] = hits[j].point;
        out->normal[k] = hits[j].normal;
        out->face_normal[k] = hits[j].face_normal;
        if (with_uv) out->uv[k] = hits[j].uv;
        ++k;
      }
      row_hits[row] = k - row_start[row];
    }
  });
  // Closing up: each row's hits move down to follow the previous row's (never past their own
  // place, so in one pass).
  size_t end = 0;
  for (size_t row = 0; row < height; ++row) {
    const size_t from = row_start[row], count = row_hits[row];
    out->no_geometry += (row_start[row + 1] - from) - count;
    if (from != end) {
      std::copy(out->pixel.begin() + from, out->pixel.begin() + from + count,
                out->pixel.begin() + end);
      std::copy(out->position.begin() + from, out->position.begin() + from + count,
                out->position.begin() + end);
      std::copy(out->normal.begin() + from, out->normal.begin() + from + count,
                out->normal.begin() + end);
      std::copy(out->face_normal.begin() + from, out->face_normal.begin() + from + count,
                out->face_normal.begin() + end);
      if (with_uv) {
        std::copy(out->uv.begin() + from, out->uv.begin() + from + count, out->uv.begin() + end);
      }
    }
    end += count;
  }
  out->pixel.resize(end);
  out->position.resize(end);
  out->normal.resize(end);
  out->face_normal.resize(end);
  if (with_uv) out->uv.resize(end);
}

}  // namespace

PixelGeometry ComputePixelGeometry(const ImageSetSpec& spec, int width, int height) {
  return ComputePixelGeometry(spec, spec.camera, width, height);
}

PixelGeometry ComputePixelGeometry(const ImageSetSpec& spec, const Camera& camera, int width,
                                   int height, std::shared_ptr<const RayTracer> mesh) {
  PixelGeometry out;
  out.width = width;
  out.height = height;
  const size_t num_pixels = static_cast<size_t>(width) * static_cast<size_t>(height);
  const std::vector<uint8_t> keep = ReadKeepMask(spec, width, height, &out.masked);
  const ImageGeometry& g = spec.geometry;
  if (g.type == ImageGeometry::Type::kMesh) {
    out.mesh = mesh ? std::move(mesh) : LoadGeometryMesh(spec);
    out.shadows = spec.shadows;
    CastMeshRays(*out.mesh, camera, keep, &out);
    if (out.size() == 0) {
      throw InputError(g.mesh.string() + ": the camera sees none of the mesh (" +
                       std::to_string(num_pixels - out.masked) +
                       " pixels' rays miss it): check images.camera's pose and the mesh's units");
    }
    return out;
  }
  const bool orthographic = camera.type == Camera::Type::kOrthographic;
  ImageRgb normals, positions, uvs;
  if (g.type == ImageGeometry::Type::kMaps) {
    if (g.uv_map) {
      uvs = ReadImage(*g.uv_map);
      CheckSize(*g.uv_map, uvs, width, height);
      // Texture coordinates from 8-bit codes would put every point within 1/255 of a texel
      // boundary of a 256 texture, no finer: float only.
      if (uvs.bits != 0) {
        throw InputError(g.uv_map->string() +
                         ": a UV map must store floating-point values (OpenEXR: u in R, v in G)");
      }
      if (uvs.channels != 3) {
        throw InputError(g.uv_map->string() +
                         ": a UV map needs u in R and v in G, and the file has one channel (grey)");
      }
    }
    normals = ReadImage(g.normal_map);
    CheckSize(g.normal_map, normals, width, height);
    // A grey file's one value would be x, y and z alike.
    if (normals.channels != 3) {
      throw InputError(g.normal_map.string() +
                       ": a normal map needs three channels (x, y, z in R, G, B), and the file "
                       "has one (grey)");
    }
    if (g.position_map) {
      positions = ReadImage(*g.position_map);
      CheckSize(*g.position_map, positions, width, height);
      if (positions.bits != 0) {
        throw InputError(g.position_map->string() +
                         ": a position map must store floating-point values (OpenEXR)");
      }
    }
  }
  out.pixel.reserve(num_pixels - out.masked);
  out.position.reserve(num_pixels - out.masked);
  out.normal.reserve(num_pixels - out.masked);
  for (int row = 0; row < height; ++row) {
    for (int col = 0; col < width; ++col) {
      const size_t i = static_cast<size_t>(row) * width + col;
      if (!keep[i]) continue;
      glm::dvec3 origin, direction, p, n;
      // A pixel without a ray (beyond the lens's fold: Camera::PixelRay) sees nothing.
      if (!camera.PixelRay(col, row, &origin, &direction)) {
        ++out.no_ray;
        ++out.no_geometry;
        continue;
      }
      bool ok = false;
      if (g.type == ImageGeometry::Type::kMaps) {
        ok = MapNormal(normals.Pixel(i), normals.bits, &n);
        if (positions.width > 0) {
          const float* q = positions.Pixel(i);
          p = glm::dvec3(q[0], q[1], q[2]);
          ok = ok && std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
        } else {
          p = origin;  // orthographic only (image_spec.cc): the plane through the camera origin
        }
        // A pixel without a texture coordinate has no texel: it sees no surface of the maps.
        if (uvs.width > 0) {
          const float* q = uvs.Pixel(i);
          ok = ok && std::isfinite(q[0]) && std::isfinite(q[1]);
          if (ok) out.uv.emplace_back(q[0], q[1]);
        }
      } else {
        ok = IntersectAnalytic(g, origin, direction, orthographic, &p, &n);
      }
      if (!ok) {
        ++out.no_geometry;
        continue;
      }
      out.pixel.push_back(static_cast<int32_t>(i));
      out.position.push_back(p);
      out.normal.push_back(n);
    }
  }
  return out;
}

std::vector<uint8_t> FindShadows(const PixelGeometry& geometry, const Light& light,
                                 int num_threads) {
  std::vector<uint8_t> shadowed(geometry.size(), 0);
  if (!geometry.mesh || !geometry.shadows) return shadowed;
  const RayTracer& tracer = *geometry.mesh;
  ForEachChunk(geometry.size(), kSampleChunkSize, ResolveThreadCount(num_threads),
               [&](size_t, size_t begin, size_t end) {
                 for (size_t k = begin; k < end; ++k) {
                   glm::dvec3 l;
                   double distance = 0.0;
                   const glm::dvec3& p = geometry.position[k];
                   // A point at its light is refused by the shading, not here; a point facing
                   // away from the light is unlit anyway.
                   if (!DirectionToLight(light, p, &l, &distance)) continue;
                   if (!(glm::dot(geometry.normal[k], l) > 0.0)) continue;
                   if (light.IsDirectional()) distance = std::numeric_limits<double>::infinity();
                   shadowed[k] = tracer.ShadowBlocked(p, geometry.face_normal[k], l, distance);
                 }
               });
  return shadowed;
}

int32_t BlockedLightIndex(size_t num_scene_lights, int32_t light) {
  return static_cast<int32_t>(num_scene_lights) + light;
}

namespace {

// The scene's distinct cameras, the first view that has each (for messages) and each view's.
struct DistinctCameras {
  std::vector<const Camera*> cameras;
  std::vector<size_t> first_view;
  std::vector<int32_t> view_camera;

  explicit DistinctCameras(const ImageSetSpec& spec) {
    for (size_t v = 0; v < spec.views.size(); ++v) {
      const Camera& camera = spec.ViewCamera(v);
      size_t k = 0;
      while (k < cameras.size() && *cameras[k] != camera) ++k;
      if (k == cameras.size()) {
        cameras.push_back(&camera);
        first_view.push_back(v);
      }
      view_camera.push_back(static_cast<int32_t>(k));
    }
  }
};

// Where views have cameras of their own, one that sees none of the geometry is a wrong pose or
// wrong intrinsics, not a view to skip in silence. (With one camera, nothing changes: an empty
// view set is reported by the fit.)
void CheckSeesSomething(const Scene& scene, const PixelGeometry& g, size_t v) {
  const ImageSetSpec& spec = *scene.images;
  if (!spec.HasViewCameras()) return;
  if (g.size() > 0 || g.no_geometry == 0) return;  // sees something, or the mask keeps nothing
  throw InputError(
      scene.file.string() + ": images." +
      (spec.views[v].camera ? "views[" + std::to_string(v) + "].camera" : std::string("camera")) +
      " (the camera of " + spec.views[v].file.generic_string() +
      "): sees none of the geometry (the rays of all " + std::to_string(g.no_geometry) +
      " pixels in the mask miss it): check its pose and intrinsics");
}

}  // namespace

ViewGeometry ComputeViewGeometry(const Scene& scene, int width, int height, int num_threads) {
  const ImageSetSpec& spec = *scene.images;
  const DistinctCameras distinct(spec);
  ViewGeometry out;
  out.view_camera = distinct.view_camera;
  out.cameras.resize(distinct.cameras.size());
  const std::shared_ptr<const RayTracer> mesh = LoadGeometryMesh(spec);
  ParallelFor(distinct.cameras.size(), num_threads, [&](size_t k) {
    out.cameras[k] = ComputePixelGeometry(spec, *distinct.cameras[k], width, height, mesh);
    CheckSeesSomething(scene, out.cameras[k], distinct.first_view[k]);
  });
  return out;
}

namespace {

// One view's rows: its pixels with geometry whose values are finite, below saturation and not all
// dark, decoded to linear values.
ViewRows ReadViewRows(const ImageSetSpec& spec, const ImageView& view, const Decoder& decode,
                      const PixelGeometry& geometry, const std::vector<uint8_t>& shadowed) {
  const ImageRgb image = ReadImage(view.file);
  CheckSize(view.file, image, geometry.width, geometry.height);
  const double saturation =
      spec.saturation.value_or(image.bits != 0 ? 1.0 : std::numeric_limits<double>::infinity());
  const double dark = spec.dark.value_or(-std::numeric_limits<double>::infinity());
  ViewRows r;
  r.stats.geometry_pixels = geometry.size();
  r.stats.no_geometry = geometry.no_geometry;
  r.geometry_index.reserve(geometry.size());
  r.value.reserve(geometry.size());
  for (size_t k = 0; k < geometry.size(); ++k) {
    const float* stored = image.Pixel(geometry.pixel[k]);
    if (!std::isfinite(stored[0]) || !std::isfinite(stored[1]) || !std::isfinite(stored[2])) {
      ++r.stats.nan;
      continue;
    }
    if (stored[0] >= saturation || stored[1] >= saturation || stored[2] >= saturation) {
      ++r.stats.saturated;
      continue;
    }
    if (stored[0] < dark && stored[1] < dark && stored[2] < dark) {
      ++r.stats.dark;
      continue;
    }
    Rgb value;
    for (int c = 0; c < 3; ++c) value[c] = decode(stored[c], image.bits) * view.scale[c];
    r.geometry_index.push_back(static_cast<int32_t>(k));
    r.value.push_back(value);
    r.shadowed.push_back(shadowed[k]);
    ++r.stats.samples;
    r.stats.shadowed += shadowed[k];
  }
  return r;
}

// Keeps of `geometry` only the entries r's rows use, in r.own, and points the rows there.
void KeepOwnGeometry(const PixelGeometry& geometry, ViewRows* r) {
  PixelGeometry& own = r->own;
  own.width = geometry.width;
  own.height = geometry.height;
  own.pixel.reserve(r->geometry_index.size());
  own.position.reserve(r->geometry_index.size());
  own.normal.reserve(r->geometry_index.size());
  const bool with_uv = !geometry.uv.empty();
  if (with_uv) own.uv.reserve(r->geometry_index.size());
  for (int32_t& k : r->geometry_index) {
    own.pixel.push_back(geometry.pixel[k]);
    own.position.push_back(geometry.position[k]);
    own.normal.push_back(geometry.normal[k]);
    if (with_uv) own.uv.push_back(geometry.uv[k]);
    k = static_cast<int32_t>(own.pixel.size() - 1);
  }
}

// The views' rows as samples, in view order, each view's block at a fixed offset, so the result
// does not depend on the number of threads. `per_row_viewer`: each row's viewer is its view's
// camera centre (the views' cameras differ; image_spec.cc holds them to pinhole cameras then).
// `geometry_of_set`: the set's, where the views' rows point into it; null: each view's own.
// With options.texel_width, each row's texel too (the geometry has UVs: CheckHasUvs).
void GatherSamples(const ImageSetSpec& spec, const PixelGeometry* geometry_of_set,
                   const std::vector<ViewRows>& rows, size_t num_scene_lights, bool per_row_viewer,
                   const ImageLoadOptions& options, ImageSamples* out) {
  const size_t num_views = rows.size();
  std::vector<size_t> offset(num_views + 1, 0);
  for (size_t v = 0; v < num_views; ++v) offset[v + 1] = offset[v] + rows[v].value.size();
  const size_t n = offset[num_views];
  // Each array advised for huge pages before its first write: a caller that loads a scene's
  // views in parts into fresh memory for every part, 84 bytes a row, would otherwise fault it in
  // 4 KiB at a time. Arrays that `out` already holds keep their memory (a caller that loads in
  // parts passes the same ImageSamples for every part): every row below is written, so their old
  // rows need no clearing, and the arrays not written are emptied.
  auto size_advised = [n](auto& v) {
    if (v.capacity() < n) {
      v = {};
      v.reserve(n);
      AdviseHugePages(v);
    }
    v.resize(n);
  };
  SampleSet& samples = out->samples;
  size_advised(samples.light);
  size_advised(samples.position);
  size_advised(samples.normal);
  size_advised(samples.value);
  samples.weight.clear();  // every image row has weight 1
  samples.viewer.clear();
  if (per_row_viewer) size_advised(samples.viewer);
  size_advised(out->view);
  size_advised(out->pixel);
  const bool texels = options.texel_width > 0;
  out->texel.clear();
  if (texels) size_advised(out->texel);
  ParallelFor(num_views, options.num_threads, [&](size_t v) {
    const ViewRows& r = rows[v];
    const PixelGeometry& geometry = geometry_of_set ? *geometry_of_set : r.own;
    if (per_row_viewer) {
      std::fill_n(samples.viewer.begin() + offset[v], r.value.size(), spec.ViewCamera(v).center);
    }
    for (size_t j = 0; j < r.value.size(); ++j) {
      const size_t row = offset[v] + j;
      const int32_t k = r.geometry_index[j];
      const int32_t light = spec.views[v].light;
      samples.light[row] = r.shadowed[j] ? BlockedLightIndex(num_scene_lights, light) : light;
      samples.position[row] = geometry.position[k];
      samples.normal[row] = geometry.normal[k];
      samples.value[row] = r.value[j];
      out->view[row] = static_cast<int32_t>(v);
      out->pixel[row] = geometry.pixel[k];
      if (texels) {
        out->texel[row] = TexelIndex(geometry.uv[k].x, geometry.uv[k].y, options.texel_width,
                                     options.texel_height);
      }
    }
  });
}

// InputError unless the scene's geometry gives each pixel a texture coordinate: a mesh (`mesh`)
// with UVs, or maps with a UV map.
void CheckHasUvs(const Scene& scene, const RayTracer* mesh) {
  const ImageGeometry& g = scene.images->geometry;
  const std::string why = ": texture-space maps (--map-size) need each pixel's texture coordinate";
  if (g.type == ImageGeometry::Type::kMesh) {
    const TriangleMesh& m = mesh->mesh();
    if (!m.HasUvs() && !m.uvs_missing.empty()) throw InputError(m.uvs_missing + why);
    if (!m.HasUvs()) throw InputError(g.mesh.string() + why + ", and the mesh has no UVs");
  } else if (g.type == ImageGeometry::Type::kMaps) {
    if (!g.uv_map) {
      throw InputError(scene.file.string() + ": images.geometry.maps" + why +
                       ": give a \"uv\" map (OpenEXR, u in R, v in G)");
    }
  } else {
    throw InputError(scene.file.string() + ": images.geometry" + why +
                     ", which a sphere or a plane does not give: use a mesh with UVs, or maps "
                     "with a \"uv\" map");
  }
}

ImageLoadStats CountStats(int width, int height, size_t masked, size_t cameras,
                          const std::vector<ViewRows>& rows) {
  ImageLoadStats stats;
  stats.width = width;
  stats.height = height;
  stats.views = rows.size();
  stats.cameras = cameras;
  stats.masked = masked;  // one mask for every camera
  if (cameras == 1) {
    // Per pixel, once: every view has the same.
    stats.no_geometry = rows.front().stats.no_geometry;
    stats.geometry_pixels = rows.front().stats.geometry_pixels;
  } else {
    for (const ViewRows& r : rows) {
      stats.no_geometry += r.stats.no_geometry;
      stats.geometry_pixels += r.stats.geometry_pixels;
    }
  }
  for (const ViewRows& r : rows) {
    stats.per_view.push_back(r.stats);
    stats.total.samples += r.stats.samples;
    stats.total.nan += r.stats.nan;
    stats.total.saturated += r.stats.saturated;
    stats.total.dark += r.stats.dark;
    stats.total.shadowed += r.stats.shadowed;
  }
  return stats;
}

}  // namespace

ImageSamples LoadImageSamples(const Scene& scene, const ImageLoadOptions& options) {
  ImageSamples out;
  LoadImageSamples(scene, options, &out);
  return out;
}

void LoadImageSamples(const Scene& scene, const ImageLoadOptions& options, ImageSamples* into) {
  if (!scene.images) {
    throw InputError(scene.file.string() + ": images: the scene lists no images");
  }
  const auto start = std::chrono::steady_clock::now();
  const ImageSetSpec& spec = *scene.images;
  ImageSamples& out = *into;
  out.scene = scene;
  out.scene.viewer = spec.camera.AsViewer();
  // One viewer for all rows where every view's camera gives the same (always, without cameras
  // of their own); else each row's (GatherSamples).
  bool per_row_viewer = false;
  for (size_t v = 0; v < spec.views.size(); ++v) {
    per_row_viewer =
        per_row_viewer || spec.ViewCamera(v).AsViewer().position != out.scene.viewer.position;
  }

  int width = 0, height = 0;
  ResolveImageSize(spec, &width, &height);
  // The mesh, read once for every camera (the given geometry's, where there is one); null for
  // other geometry.
  const bool one_camera = !spec.HasViewCameras();
  const std::shared_ptr<const RayTracer> mesh =
      one_camera && options.geometry ? options.geometry->mesh : LoadGeometryMesh(spec);
  const size_t num_scene_lights = scene.lights.size();
  if (mesh && spec.shadows) {
    for (size_t i = 0; i < num_scene_lights; ++i) {
      Light blocked = scene.lights[i];
      blocked.diffuse = Rgb{0.0, 0.0, 0.0};
      blocked.specular = Rgb{0.0, 0.0, 0.0};
      out.scene.lights.push_back(blocked);
    }
  }
  if (options.texel_width > 0) CheckHasUvs(scene, mesh.get());
  const Decoder decode(spec);
  std::vector<ViewRows> rows(spec.views.size());
  std::mutex progress_mutex;
  size_t decoded = 0;
  const size_t view_total = options.view_total != 0 ? options.view_total : spec.views.size();
  auto read_view = [&](size_t v, const PixelGeometry& geometry) {
    try {
      // One thread per view: the views are the parallel loop.
      const std::vector<uint8_t> shadowed =
          FindShadows(geometry, scene.lights[spec.views[v].light], 1);
      rows[v] = ReadViewRows(spec, spec.views[v], decode, geometry, shadowed);
    } catch (const InputError& e) {
      // Which entry of which scene named the file, before what is wrong with it.
      // A caller that loads the views in parts (view_offset) names the scene's index.
      throw InputError(scene.file.string() + ": images.views[" +
                       std::to_string(options.view_offset + v) + "].file: " + e.what());
    }
    if (options.progress) {
      const std::lock_guard<std::mutex> lock(progress_mutex);
      options.progress(options.view_offset + ++decoded, view_total);
    }
  };
  if (one_camera) {
    // One camera: its geometry once (or the caller's), the views decoded in parallel against it.
    std::shared_ptr<const PixelGeometry> shared = options.geometry;
    if (!shared) {
      shared = std::make_shared<const PixelGeometry>(
          ComputePixelGeometry(spec, spec.camera, width, height, mesh));
    }
    const PixelGeometry& geometry = *shared;
    ParallelFor(rows.size(), options.num_threads, [&](size_t v) { read_view(v, geometry); });
    GatherSamples(spec, &geometry, rows, num_scene_lights, per_row_viewer, options, &out);
    out.stats = CountStats(width, height, geometry.masked, 1, rows);
  } else {
    // A geometry per distinct camera, computed where its views are read and dropped after them.
    const DistinctCameras distinct(spec);
    std::vector<size_t> masked(distinct.cameras.size(), 0);
    ParallelFor(distinct.cameras.size(), options.num_threads, [&](size_t k) {
      const PixelGeometry geometry =
          ComputePixelGeometry(spec, *distinct.cameras[k], width, height, mesh);
      CheckSeesSomething(scene, geometry, distinct.first_view[k]);
      masked[k] = geometry.masked;
      for (size_t v = 0; v < rows.size(); ++v) {
        if (distinct.view_camera[v] != static_cast<int32_t>(k)) continue;
        read_view(v, geometry);
        KeepOwnGeometry(geometry, &rows[v]);
      }
    });
    GatherSamples(spec, nullptr, rows, num_scene_lights, per_row_viewer, options, &out);
    out.stats = CountStats(width, height, masked.front(), distinct.cameras.size(), rows);
  }
  out.stats.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

ImageRgb ReadViewObserved(const ImageSetSpec& spec, size_t view) {
  const ImageView& v = spec.views.at(view);
  ImageRgb image = ReadImage(v.file);
  for (size_t i = 0; i < image.NumPixels(); ++i) {
    float* p = image.Pixel(i);
    for (int c = 0; c < 3; ++c) {
      if (!std::isfinite(p[c])) continue;
      p[c] = static_cast<float>(DecodeStoredValue(p[c], image.bits, spec) * v.scale[c]);
    }
  }
  image.bits = 0;
  return image;
}

}  // namespace phongfit

#include "phongfit/image/image_render.h"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "phongfit/core/error.h"
#include "util/format.h"

namespace phongfit {

namespace {

// A float image holds the values: one past a float's range would become inf, which no file may
// hold (OpenEXR's writer puts 0 there, integer files clip it). The message is made only here.
bool FitsAFloat(double value) { return std::abs(value) <= std::numeric_limits<float>::max(); }

[[noreturn]] void FailBeyondAFloat(double value, const std::filesystem::path& file, size_t pixel,
                                   int width, int channel, const std::string& what) {
  throw InputError(file.string() + ": pixel (" + std::to_string(pixel % width) + ", " +
                   std::to_string(pixel / width) + "): the " + what + " " + "rgb"[channel] +
                   " is " + FormatShort(value) + ", beyond the range of a float (" +
                   FormatShort(std::numeric_limits<float>::max()) +
                   "): are the material's or the light's values too large?");
}

// PredictViews, each view v seeing geometry_of(v) from its own camera.
template <typename GeometryOf>
std::vector<ImageRgb> PredictViewsFrom(const Scene& scene, const GeometryOf& geometry_of,
                                       const Material& material, const MaterialMaps& maps) {
  const ImageSetSpec& spec = *scene.images;
  std::vector<ImageRgb> views(spec.views.size());
  for (size_t v = 0; v < spec.views.size(); ++v) {
    const PixelGeometry& geometry = geometry_of(v);
    const Viewer viewer = spec.ViewCamera(v).AsViewer();
    ImageRgb& image = views[v];
    image.Resize(geometry.width, geometry.height);
    const int32_t light_index = spec.views[v].light;
    const Light& light = scene.lights[light_index];
    const SampleLighting lighting{scene.ambient, light.diffuse, light.specular};
    // What the loader gives a row in the mesh's shadow (its light's blocked copy): the ambient.
    const SampleLighting blocked{scene.ambient, Rgb{0.0, 0.0, 0.0}, Rgb{0.0, 0.0, 0.0}};
    const std::vector<uint8_t> shadowed = FindShadows(geometry, light);
    const bool texels = !maps.empty() && maps.space == MapSpace::kTexels;
    if (texels && geometry.uv.size() != geometry.size()) {
      throw InputError(scene.file.string() +
                       ": images.geometry: the material's maps are in texture space, and the "
                       "geometry gives no texture coordinates (a mesh with UVs, or maps with a "
                       "\"uv\" map)");
    }
    for (size_t k = 0; k < geometry.size(); ++k) {
      glm::dvec3 l, view_dir;
      double distance = 0.0;
      const glm::dvec3& p = geometry.position[k];
      if (!DirectionToLight(light, p, &l, &distance) || !DirectionToViewer(viewer, p, &view_dir)) {
        throw InputError(spec.views[v].file.string() + ": pixel " +
                         std::to_string(geometry.pixel[k] % geometry.width) + ", " +
                         std::to_string(geometry.pixel[k] / geometry.width) +
                         ": its point coincides with its light or the camera");
      }
      const SampleGeometry g = ComputeGeometry(material.model, geometry.normal[k], l, view_dir,
                                               distance, light.IsDirectional());
      const size_t map_index =
          texels ? TexelIndex(geometry.uv[k].x, geometry.uv[k].y, maps.width, maps.height)
                 : geometry.pixel[k];
      const Rgb rgb = Shade(maps.empty() ? material : maps.At(material, map_index), g,
                            shadowed[k] ? blocked : lighting);
      float* out = image.Pixel(geometry.pixel[k]);
      for (int c = 0; c < 3; ++c) {
        if (!FitsAFloat(rgb[c])) {
          FailBeyondAFloat(rgb[c], spec.views[v].file, geometry.pixel[k], geometry.width, c,
                           "predicted");
        }
        out[c] = static_cast<float>(rgb[c]);
      }
    }
  }
  return views;
}

}  // namespace

std::vector<ImageRgb> PredictViews(const Scene& scene, const ViewGeometry& geometry,
                                   const Material& material, const MaterialMaps& maps) {
  return PredictViewsFrom(
      scene, [&](size_t v) -> const PixelGeometry& { return geometry.ForView(v); }, material, maps);
}

std::vector<ImageRgb> PredictViews(const Scene& scene, const PixelGeometry& geometry,
                                   const Material& material, const MaterialMaps& maps) {
  // One geometry is one camera's: views with cameras of their own need theirs (a programmer's
  // error, not the user's).
  if (scene.images->HasViewCameras()) {
    throw std::invalid_argument(
        "PredictViews: the views have cameras of their own: pass a "
        "ViewGeometry (ComputeViewGeometry)");
  }
  return PredictViewsFrom(
      scene, [&](size_t) -> const PixelGeometry& { return geometry; }, material, maps);
}

void WriteViewImage(const std::filesystem::path& path, const ImageRgb& predicted,
                    const ImageSetSpec& spec, const ImageView& view, int bits) {
  ImageRgb recorded = predicted;
  const int stored_bits = IsExrPath(path) ? 0 : bits;
  for (size_t i = 0; i < recorded.NumPixels(); ++i) {
    float* p = recorded.Pixel(i);
    for (int c = 0; c < 3; ++c) {
      // The scale is positive (image_spec.cc), so the division is defined.
      const double stored = EncodeLinearValue(p[c] / view.scale[c], stored_bits, spec);
      // A small scale can take a value past a float's range.
      if (!FitsAFloat(stored)) {
        FailBeyondAFloat(stored, path, i, recorded.width, c,
                         "stored value (the predicted over the view's scale) of");
      }
      p[c] = static_cast<float>(stored);
    }
  }
  if (stored_bits == 0) {
    WriteExr(path, recorded);
  } else {
    WriteIntegerImage(path, recorded, bits);
  }
}

}  // namespace phongfit

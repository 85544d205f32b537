// A material that varies over the surface: the shared parameters of a Material plus maps of the
// ones that vary (the diffuse colour kd, the specular colour ks, the shininess s), either in the
// pixel coordinates of an image scene's views (all views share one camera) or in the surface's
// texture space (its UVs: a texture of any size, filled by every view that sees the surface,
// whatever its camera). Which pixel or texel the data determined is recorded: one no sample lit
// keeps the shared value, and its `fitted` flag says so.
//
// On disk (image/material_maps_io.h) each map is a float OpenEXR file beside material.json, named
// in its "maps" object.
#ifndef PHONGFIT_CORE_MATERIAL_MAPS_H_
#define PHONGFIT_CORE_MATERIAL_MAPS_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "phongfit/core/model.h"

namespace phongfit {

// The parameters that can vary per pixel (`phongfit fit --vary`).
struct VaryingParameters {
  bool kd = false;
  bool ks = false;         // only with kd
  bool shininess = false;  // only with kd and ks
  // The shrinkage of each pixel's kd (and own ks) towards the shared material's, as a number of
  // pseudo-samples (fit/varying_fit.h, `phongfit fit --shrink`): ≥ 0 and finite; 0 is off.
  double shrink = 0.0;
  bool Any() const { return kd || ks || shininess; }
  // Appends every problem with these parameters to `errors`, each naming `vary_field` or
  // `shrink_field` (kd must vary; ks only with kd; the shininess only with kd and ks; shrink
  // finite, ≥ 0 and 0 with a varying shininess); false if there was any. The one check: the fit,
  // the command line and Python call it.
  bool Check(std::vector<std::string>* errors, const std::string& vary_field = "vary",
             const std::string& shrink_field = "shrink") const;
};

// Parses a comma-separated list of parameter names ("kd", "kd,ks", "kd,ks,shininess"). Throws
// InputError naming `field` and the unknown or unsupported name (ks without kd, shininess
// without kd and ks; ka, which cannot vary yet).
VaryingParameters ParseVaryingParameters(const std::string& list, const std::string& field);

// Where a map's pixels are.
enum class MapSpace {
  kPixels,  // the views' pixels: index row·width + column of the view
  kTexels,  // texture space: the texel TexelIndex gives a point's UV
};

// The texel of a `width` × `height` texture that texture coordinate (u, v) falls in, as index
// row·width + column: (u, v) wrapped into [0, 1) (repeat: glTF's default sampler, and what OBJ
// files expect), column ⌊u·width⌋, row ⌊(1 − v)·height⌋ (v = 1 is the image's top row, as in OBJ
// and OpenGL). The nearest texel, not a filtered lookup: the fit gives each texel the samples
// whose point falls in it, and every renderer of the maps here reads them back the same way, so
// a round trip is exact. −1 for a non-finite coordinate.
int32_t TexelIndex(double u, double v, int width, int height);

struct MaterialMaps {
  MapSpace space = MapSpace::kPixels;
  int width = 0;
  int height = 0;
  // The bits of `fitted`: what the data determined at a pixel.
  static constexpr uint8_t kFittedKd = 1;  // some sample lit it
  static constexpr uint8_t kFittedKs = 2;  // enough samples showed its highlight to fit its ks
  // ... and showed its lobe enough to fit its own shininess
  static constexpr uint8_t kFittedShininess = 4;
  static constexpr uint8_t kFittedAll = kFittedKd | kFittedKs | kFittedShininess;

  // Per pixel (or texel), row-major from the top row (index row·width + column); empty where kd
  // is shared.
  std::vector<Rgb> kd;
  // Per pixel likewise; empty where ks is shared. A pixel whose ks was not fitted holds the
  // shared ks.
  std::vector<Rgb> ks;
  // Per pixel: kFittedKd | kFittedKs (| kFittedShininess) where the data determined the pixel's
  // kd and ks (and s), 0 where it
  // keeps the shared values.
  std::vector<uint8_t> fitted;
  // Per pixel: the standard error of each channel of kd and ks (0 where not fitted); empty where
  // unknown (a map read from a file without one).
  std::vector<Rgb> kd_standard_error;
  std::vector<Rgb> ks_standard_error;
  // Per pixel likewise: the shininess s (the shared s where not fitted; empty where s is shared)
  // and its standard error (0 where not fitted).
  std::vector<double> shininess;
  std::vector<double> shininess_standard_error;

  bool empty() const { return kd.empty() && ks.empty() && shininess.empty(); }
  size_t NumPixels() const { return static_cast<size_t>(width) * static_cast<size_t>(height); }
  // `shared` with the maps' values at `pixel` (row·width + column) where it has them.
  Material At(const Material& shared, size_t pixel) const {
    Material m = shared;
    if (!kd.empty()) m.kd = kd[pixel];
    if (!ks.empty()) m.ks = ks[pixel];
    if (!shininess.empty()) m.shininess = shininess[pixel];
    return m;
  }
};

}  // namespace phongfit

#endif  // PHONGFIT_CORE_MATERIAL_MAPS_H_

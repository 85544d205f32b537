// A material that varies over the surface: the shared parameters of a Material plus per-pixel
// maps of the ones that vary (the diffuse colour kd, and the specular colour ks), in the pixel
// coordinates of an image scene's views (all views share one camera). Which pixel the data
// determined is recorded: a pixel no sample lit keeps the shared value, and its `fitted` flag says
// so.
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
  bool ks = false;  // only with kd
  bool Any() const { return kd || ks; }
};

// Parses a comma-separated list of parameter names ("kd", "kd,ks"). Throws InputError naming
// `field` and the unknown or unsupported name (ks without kd; shininess and ka, which cannot
// vary yet).
VaryingParameters ParseVaryingParameters(const std::string& list, const std::string& field);

struct MaterialMaps {
  int width = 0;
  int height = 0;
  // The bits of `fitted`: what the data determined at a pixel.
  static constexpr uint8_t kFittedKd = 1;  // some sample lit it
  static constexpr uint8_t kFittedKs = 2;  // enough samples showed its highlight to fit its ks

  // Per pixel, row-major from the top row (index row·width + column); empty where kd is shared.
  std::vector<Rgb> kd;
  // Per pixel likewise; empty where ks is shared. A pixel whose ks was not fitted holds the
  // shared ks.
  std::vector<Rgb> ks;
  // Per pixel: kFittedKd | kFittedKs where the data determined the pixel's kd and ks, 0 where it
  // keeps the shared values.
  std::vector<uint8_t> fitted;
  // Per pixel: the standard error of each channel of kd and ks (0 where not fitted); empty where
  // unknown (a map read from a file without one).
  std::vector<Rgb> kd_standard_error;
  std::vector<Rgb> ks_standard_error;

  bool empty() const { return kd.empty() && ks.empty(); }
  size_t NumPixels() const { return static_cast<size_t>(width) * static_cast<size_t>(height); }
  // `shared` with the maps' values at `pixel` (row·width + column) where it has them.
  Material At(const Material& shared, size_t pixel) const {
    Material m = shared;
    if (!kd.empty()) m.kd = kd[pixel];
    if (!ks.empty()) m.ks = ks[pixel];
    return m;
  }
};

}  // namespace phongfit

#endif  // PHONGFIT_CORE_MATERIAL_MAPS_H_

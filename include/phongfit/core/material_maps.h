// A material that varies over the surface: the shared parameters of a Material plus per-pixel
// maps of the ones that vary (so far the diffuse colour kd), in the pixel coordinates of an image
// scene's views (all views share one camera). Which pixel the data determined is recorded: a
// pixel no sample lit keeps the shared value, and its `fitted` flag says so.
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
  bool Any() const { return kd; }
};

// Parses a comma-separated list of parameter names ("kd"). Throws InputError naming `field`
// and the unknown or unsupported name.
VaryingParameters ParseVaryingParameters(const std::string& list, const std::string& field);

struct MaterialMaps {
  int width = 0;
  int height = 0;
  // Per pixel, row-major from the top row (index row·width + column); empty where kd is shared.
  std::vector<Rgb> kd;
  // Per pixel: non-zero where the data determined the pixel's kd (some sample lit it), 0 where it
  // keeps the shared value.
  std::vector<uint8_t> fitted;
  // Per pixel: the standard error of each channel of kd (0 where not fitted); empty where unknown
  // (a map read from a file without one).
  std::vector<Rgb> kd_standard_error;

  bool empty() const { return kd.empty(); }
  size_t NumPixels() const { return static_cast<size_t>(width) * static_cast<size_t>(height); }
  // `shared` with the maps' values at `pixel` (row·width + column) where it has them.
  Material At(const Material& shared, size_t pixel) const {
    Material m = shared;
    if (!kd.empty()) m.kd = kd[pixel];
    return m;
  }
};

}  // namespace phongfit

#endif  // PHONGFIT_CORE_MATERIAL_MAPS_H_

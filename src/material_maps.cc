#include "phongfit/core/material_maps.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "phongfit/core/error.h"

namespace phongfit {

int32_t TexelIndex(double u, double v, int width, int height) {
  if (!std::isfinite(u) || !std::isfinite(v)) return -1;
  u -= std::floor(u);
  v -= std::floor(v);
  // u − ⌊u⌋ is in [0, 1] (1 where u is a tiny negative number and the subtraction rounds up),
  // so the products are in [0, width] and [0, height]: the far edge is clamped into the last
  // texel.
  const int column = std::min(static_cast<int>(u * width), width - 1);
  const int row = std::min(static_cast<int>((1.0 - v) * height), height - 1);
  return row * width + column;
}

VaryingParameters ParseVaryingParameters(const std::string& list, const std::string& field) {
  VaryingParameters out;
  std::stringstream stream(list);
  std::string name;
  bool any = false;
  while (std::getline(stream, name, ',')) {
    any = true;
    if (name == "kd") {
      out.kd = true;
    } else if (name == "ks") {
      out.ks = true;
    } else if (name == "shininess") {
      out.shininess = true;
    } else if (name == "ka") {
      throw InputError(
          field + ": 'ka' cannot vary over the surface yet: vary kd, kd,ks or kd,ks,shininess");
    } else {
      throw InputError(field + ": unknown parameter '" + name +
                       "' (expected kd, kd,ks or kd,ks,shininess)");
    }
  }
  if (!any) {
    throw InputError(field + ": expected a parameter name (kd, kd,ks or kd,ks,shininess), got \"" +
                     list + "\"");
  }
  if (out.shininess && !(out.kd && out.ks)) {
    throw InputError(field +
                     ": shininess varies only with kd and ks (--vary kd,ks,shininess): a pixel "
                     "fits its own lobe only where it fits its own ks");
  }
  if (out.ks && !out.kd) {
    throw InputError(field +
                     ": ks varies only with kd (--vary kd,ks): a pixel's ks is fitted "
                     "together with its kd");
  }
  return out;
}

}  // namespace phongfit

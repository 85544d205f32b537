#include "phongfit/core/material_maps.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "phongfit/core/error.h"
#include "util/format.h"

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

bool VaryingParameters::Check(std::vector<std::string>* errors, const std::string& vary_field,
                              const std::string& shrink_field) const {
  const size_t before = errors->size();
  if (ks && !kd) {
    errors->push_back(vary_field +
                      ": ks varies only with kd (kd,ks): a pixel's ks is fitted together with its "
                      "kd");
  }
  if (shininess && !(kd && ks)) {
    errors->push_back(vary_field +
                      ": shininess varies only with kd and ks (kd,ks,shininess): a pixel fits its "
                      "own lobe only where it fits its own ks");
  }
  if (!kd && !ks && !shininess) {
    errors->push_back(vary_field + ": a per-pixel fit varies kd; nothing to vary was given");
  }
  if (!(shrink >= 0.0) || !std::isfinite(shrink)) {
    errors->push_back(shrink_field + ": expected a number of pseudo-samples >= 0, got " +
                      FormatShort(shrink));
  } else if (shininess && shrink > 0.0) {
    errors->push_back(shrink_field + ": " + FormatShort(shrink) +
                      " with a varying shininess; shrinkage pulls kd and ks only (not built for "
                      "log s): vary kd,ks to shrink, or shrink 0");
  }
  return errors->size() == before;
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
  std::vector<std::string> errors;
  if (!out.Check(&errors, field, "shrink")) {
    std::string message = errors.front();
    for (size_t k = 1; k < errors.size(); ++k) message += "; " + errors[k];
    throw InputError(message);
  }
  return out;
}

}  // namespace phongfit

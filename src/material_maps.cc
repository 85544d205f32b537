#include "phongfit/core/material_maps.h"

#include <sstream>

#include "phongfit/core/error.h"

namespace phongfit {

VaryingParameters ParseVaryingParameters(const std::string& list, const std::string& field) {
  VaryingParameters out;
  std::stringstream stream(list);
  std::string name;
  bool any = false;
  while (std::getline(stream, name, ',')) {
    any = true;
    if (name == "kd") {
      out.kd = true;
    } else if (name == "ks" || name == "shininess" || name == "ka") {
      throw InputError(field + ": '" + name +
                       "' cannot vary over the surface yet: only kd can (e.g. --vary kd)");
    } else {
      throw InputError(field + ": unknown parameter '" + name + "' (expected kd)");
    }
  }
  if (!any) throw InputError(field + ": expected a parameter name (kd), got \"" + list + "\"");
  return out;
}

}  // namespace phongfit

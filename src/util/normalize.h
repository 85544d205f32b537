// Whether a vector can be normalised in doubles: v/√(v·v) is a finite unit vector only where v·v
// neither overflows (a component near 1e154 or above) nor falls below the smallest normal double
// (every component below about 1e-154), where the scale is infinite or the quotient 0/0.
#ifndef PHONGFIT_SRC_UTIL_NORMALIZE_H_
#define PHONGFIT_SRC_UTIL_NORMALIZE_H_

#include <cmath>
#include <limits>

namespace phongfit {

inline bool LengthSquaredIsNormal(double x, double y, double z) {
  const double length_squared = x * x + y * y + z * z;
  return std::isfinite(length_squared) && length_squared >= std::numeric_limits<double>::min();
}

}  // namespace phongfit

#endif  // PHONGFIT_SRC_UTIL_NORMALIZE_H_

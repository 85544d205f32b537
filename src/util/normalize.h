// Whether a vector can be normalised in doubles: v/√(v·v) is a finite unit vector only where v·v
// neither overflows (a component near 1e154 or above) nor falls below the smallest normal double
// (every component below about 1e-154), where the scale is infinite or the quotient 0/0. And the
// range of a point's coordinates, for the distances between points.
#ifndef PHONGFIT_SRC_UTIL_NORMALIZE_H_
#define PHONGFIT_SRC_UTIL_NORMALIZE_H_

#include <cmath>
#include <limits>
#include <string_view>

namespace phongfit {

// The largest coordinate of a point (a sample's position or viewer, a point light, the viewer):
// the distance d between two points within it is below 2·√3·1e150 ≈ 3.5e150, so d and the
// attenuation's d² (below 1.2e301) are finite numbers (beyond it the fit's cost can be NaN). No
// unit of a real scene comes near 1e150.
constexpr double kMaxCoordinate = 1e150;
// What a point beyond it is told, after "its " or "a point's ".
constexpr std::string_view kCoordinateRange =
    "coordinates must lie within ±1e150, for the distances between points and their squares to "
    "be finite numbers";

inline bool IsWithinCoordinateRange(double x, double y, double z) {
  return std::abs(x) <= kMaxCoordinate && std::abs(y) <= kMaxCoordinate &&
         std::abs(z) <= kMaxCoordinate;
}

inline bool LengthSquaredIsNormal(double x, double y, double z) {
  const double length_squared = x * x + y * y + z * z;
  return std::isfinite(length_squared) && length_squared >= std::numeric_limits<double>::min();
}

}  // namespace phongfit

#endif  // PHONGFIT_SRC_UTIL_NORMALIZE_H_

// A picture for judging a fit: input | fit | signed error, side by side, with the error's colour
// scale. Input and fit are shown with one exposure (so equal values look equal), sRGB-encoded.
// The error e = fit − input (mean over R, G, B; or divided by the input's mean when relative) is
// shown on a diverging scale, blue (fit too dark, −range) through white (0) to red (fit too
// bright, +range); grey marks pixels excluded from the fit (saturated, dark, NaN) and black the
// pixels without geometry or outside the mask.
#ifndef PHONGFIT_IMAGE_ERROR_MAP_H_
#define PHONGFIT_IMAGE_ERROR_MAP_H_

#include <cstdint>
#include <vector>

#include "phongfit/image/image_io.h"

namespace phongfit {

enum PixelStatus : uint8_t {
  kPixelUnused = 0,    // outside the mask or without geometry
  kPixelExcluded = 1,  // saturated, dark or NaN
  kPixelUsed = 2,
};

struct ComparisonOptions {
  // ± the colour scale's end, in value units (relative units when `relative`); 0: the 99th
  // percentile of |e| over the used pixels.
  double error_range = 0.0;
  // e relative to the input: (fit − input) / mean(input), per pixel.
  bool relative = false;
  // The value shown as white in input and fit; 0: the 99.5th percentile of the used pixels'
  // brightest channel.
  double exposure = 0.0;
};

struct Comparison {
  ImageRgb image;            // display values in [0, 1], sRGB-encoded: write as an 8-bit PNG
  double error_range = 0.0;  // the scale used
  double exposure = 0.0;
};

// `observed` and `predicted` in observed units, `status` one PixelStatus per pixel.
Comparison ComposeComparison(const ImageRgb& observed, const ImageRgb& predicted,
                             const std::vector<uint8_t>& status, const ComparisonOptions& options);

}  // namespace phongfit

#endif  // PHONGFIT_IMAGE_ERROR_MAP_H_

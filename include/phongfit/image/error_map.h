// A picture for judging a fit: input | fit | signed error, side by side, with the error's colour
// scale. Input and fit are shown with one exposure (so equal values look equal), sRGB-encoded.
// The error e = fit − input (mean over R, G, B; or divided by the input's mean when relative) is
// shown on a diverging scale, blue (fit too dark, −range) through white (0) to red (fit too
// bright, +range); grey marks pixels excluded from the fit (saturated, dark, NaN) and black the
// pixels without geometry or outside the mask. The picture names its panels, the view (a title),
// the scale's ends and, in a caption, what the error is and in which units.
#ifndef PHONGFIT_IMAGE_ERROR_MAP_H_
#define PHONGFIT_IMAGE_ERROR_MAP_H_

#include <cstdint>
#include <string>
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
  // Drawn above the panels: what the picture shows (compare: the view's file and its light).
  std::string title;
};

struct Comparison {
  ImageRgb image;            // display values in [0, 1], sRGB-encoded: write as an 8-bit PNG
  double error_range = 0.0;  // the scale used
  double exposure = 0.0;
};

// `observed` and `predicted` in observed units, `status` one PixelStatus per pixel.
Comparison ComposeComparison(const ImageRgb& observed, const ImageRgb& predicted,
                             const std::vector<uint8_t>& status, const ComparisonOptions& options);

// Text on a picture, as the comparison's labels are drawn (OpenCV's Hershey simplex, ASCII):
// `text` in white with its baseline at row `baseline`, from column x. LabelWidth is its width in
// pixels.
void DrawLabel(const std::string& text, int x, int baseline, ImageRgb* image);
int LabelWidth(const std::string& text);

}  // namespace phongfit

#endif  // PHONGFIT_IMAGE_ERROR_MAP_H_

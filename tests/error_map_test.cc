// Tests of src/error_map: the layout, the colours of zero, positive and negative errors, and the
// marking of excluded and unused pixels.
#include "phongfit/image/error_map.h"

#include <gtest/gtest.h>

namespace phongfit {
namespace {

TEST(ErrorMapTest, SignedColoursAndMarks) {
  const int w = 4, h = 64;  // zoom 4: panels 16×256
  ImageRgb observed, predicted;
  observed.Resize(w, h);
  predicted.Resize(w, h);
  std::vector<uint8_t> status(w * h, kPixelUsed);
  for (size_t i = 0; i < observed.NumPixels(); ++i) {
    for (int c = 0; c < 3; ++c) observed.Pixel(i)[c] = predicted.Pixel(i)[c] = 0.5f;
  }
  // Row 0: fit too bright; row 1: too dark; row 2: excluded; row 3: unused; the rest exact.
  for (int col = 0; col < w; ++col) {
    for (int c = 0; c < 3; ++c) {
      predicted.Pixel(col)[c] = 0.6f;
      predicted.Pixel(w + col)[c] = 0.4f;
    }
    status[2 * w + col] = kPixelExcluded;
    status[3 * w + col] = kPixelUnused;
  }
  ComparisonOptions options;
  options.error_range = 0.1;
  const Comparison cmp = ComposeComparison(observed, predicted, status, options);
  EXPECT_EQ(cmp.error_range, 0.1);
  const int zoom = 4, pw = w * zoom, gap = 4, header = 18;
  EXPECT_EQ(cmp.image.height, header + h * zoom);
  auto pixel = [&](int x, int y) {
    return cmp.image.Pixel(static_cast<size_t>(y) * cmp.image.width + x);
  };
  const int x_error = 2 * (pw + gap) + 1;
  auto row_y = [&](int row) { return header + row * zoom + 1; };
  const float* red = pixel(x_error, row_y(0));
  EXPECT_GT(red[0], red[2] + 0.3f);  // +range: red
  const float* blue = pixel(x_error, row_y(1));
  EXPECT_GT(blue[2], blue[0] + 0.3f);  // −range: blue
  const float* grey = pixel(x_error, row_y(2));
  EXPECT_NEAR(grey[0], 128.0f / 255.0f, 1e-6);
  EXPECT_EQ(grey[0], grey[2]);
  const float* black = pixel(x_error, row_y(3));
  EXPECT_EQ(black[0] + black[1] + black[2], 0.0f);
  const float* white = pixel(x_error, row_y(10));
  EXPECT_EQ(white[0] + white[1] + white[2], 3.0f);  // zero error: white
  // The fit panel leaves unused pixels black, the input panel shows them.
  EXPECT_EQ(pixel(pw + gap + 1, row_y(3))[0], 0.0f);
  EXPECT_GT(pixel(1, row_y(3))[0], 0.0f);
}

TEST(ErrorMapTest, DefaultRangeIsTheErrorsNinetyNinthPercentile) {
  ImageRgb observed, predicted;
  observed.Resize(10, 10);
  predicted.Resize(10, 10);
  for (size_t i = 0; i < 100; ++i) {
    for (int c = 0; c < 3; ++c) {
      observed.Pixel(i)[c] = 1.0f;
      predicted.Pixel(i)[c] = 1.0f + 0.001f * i;
    }
  }
  const Comparison cmp =
      ComposeComparison(observed, predicted, std::vector<uint8_t>(100, kPixelUsed), {});
  EXPECT_NEAR(cmp.error_range, 0.001 * 98, 1e-6);  // index ⌊0.99·99⌋ = 98 of the sorted |e|
}

}  // namespace
}  // namespace phongfit

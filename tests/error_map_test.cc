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
  const int zoom = 4, pw = w * zoom, gap = 4, header = 32, caption = 18;
  EXPECT_EQ(cmp.image.height, header + h * zoom + caption);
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

// Every label is inside the picture: the title, the panels' names, the scale's ends (long
// numbers: "-0.00144" was cut off at the right and bottom edges) and the caption saying what the
// error is, in which units. The border rows and columns stay black, and each text row has ink.
TEST(ErrorMapTest, TextStaysInsideThePicture) {
  for (bool relative : {false, true}) {
    const int w = 4, h = 64;
    ImageRgb observed, predicted;
    observed.Resize(w, h);
    predicted.Resize(w, h);
    const std::vector<uint8_t> status(w * h, kPixelUnused);
    ComparisonOptions options;
    options.error_range = 0.00144;
    options.relative = relative;
    options.title = "view 89 of 96: 090.png, light 89";
    const Comparison cmp = ComposeComparison(observed, predicted, status, options);
    const ImageRgb& image = cmp.image;
    auto ink = [&](int x0, int x1, int y0, int y1) {
      float sum = 0.0f;
      for (int y = y0; y < y1; ++y) {
        for (int x = x0; x < x1; ++x) {
          const float* p = image.Pixel(static_cast<size_t>(y) * image.width + x);
          sum += p[0] + p[1] + p[2];
        }
      }
      return sum;
    };
    EXPECT_EQ(ink(image.width - 1, image.width, 0, image.height), 0.0f) << "right edge";
    EXPECT_EQ(ink(0, image.width, image.height - 1, image.height), 0.0f) << "bottom edge";
    EXPECT_EQ(ink(0, image.width, 0, 1), 0.0f) << "top edge";
    EXPECT_GT(ink(0, image.width, 0, 16), 0.0f) << "the title";
    EXPECT_GT(ink(0, image.width, 16, 32), 0.0f) << "the panels' names";
    EXPECT_GT(ink(0, image.width, image.height - 18, image.height), 0.0f) << "the caption";
    // The caption is the widest text: the picture widens to hold it.
    EXPECT_GT(image.width, 3 * (w * 4 + 4) + 14 + 64);
  }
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

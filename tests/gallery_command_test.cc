// phongfit gallery through the real binary: the tiled picture has the right size, its rows and
// columns are labelled in it, and ambient light brightens the shadowed side while shininess
// narrows the highlight.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "phongfit/image/image_io.h"
#include "process_util.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;

TEST(GalleryCommandTest, RowsOfAmbientColumnsOfShininess) {
  const fs::path out = fs::temp_directory_path() / "phongfit_gallery_test.png";
  fs::remove(out);
  const testing::RunResult run =
      testing::RunPhongfit({"gallery", "--size", "32", "-o", out.string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const ImageRgb image = ReadImage(out);
  // 6 × 3 spheres of 32 pixels, after a margin at the left and the top for the labels.
  ASSERT_GT(image.width, 6 * 32);
  ASSERT_GT(image.height, 3 * 32);
  const int left = image.width - 6 * 32, top = image.height - 3 * 32;
  auto at = [&](int x, int y) { return image.Pixel(static_cast<size_t>(y) * image.width + x); };
  auto luminance = [&](int row, int column, int x, int y) {
    const float* p = at(left + column * 32 + x, top + row * 32 + y);
    return p[0] + p[1] + p[2];
  };
  // The labels: ink in the top margin above each column and in the left margin beside each row.
  for (int column = 0; column < 6; ++column) {
    float ink = 0.0f;
    for (int y = 0; y < top; ++y) {
      for (int x = 0; x < 32; ++x) ink += at(left + column * 32 + x, y)[0];
    }
    EXPECT_GT(ink, 0.0f) << "column " << column;
  }
  for (int row = 0; row < 3; ++row) {
    float ink = 0.0f;
    for (int y = 0; y < 32; ++y) {
      for (int x = 0; x < left; ++x) ink += at(x, top + row * 32 + y)[0];
    }
    EXPECT_GT(ink, 0.0f) << "row " << row;
  }
  // The lower-left of a sphere faces away from the light: black without ambient light, lit by
  // it in the rows below; the coloured ambient row is warmer (red above blue) there.
  EXPECT_LT(luminance(0, 3, 9, 24), 0.05);
  EXPECT_GT(luminance(1, 3, 9, 24), 0.5);
  const float* warm = at(left + 3 * 32 + 9, top + 2 * 32 + 24);
  EXPECT_GT(warm[0], 1.5f * warm[2]);
  // Outside the sphere nothing is drawn.
  EXPECT_EQ(luminance(1, 0, 0, 0), 0.0);
  // The broad s = 1 lobe lights more of the sphere than the s = 1024 one.
  double sum_broad = 0.0, sum_narrow = 0.0;
  for (int y = 0; y < 32; ++y) {
    for (int x = 0; x < 32; ++x)
      sum_broad += luminance(0, 0, x, y), sum_narrow += luminance(0, 5, x, y);
  }
  EXPECT_GT(sum_broad, 1.2 * sum_narrow);
  fs::remove(out);
}

}  // namespace
}  // namespace phongfit

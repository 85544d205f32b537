// Tests of src/image_io: the sRGB curve against the standard's values, channel order and exact
// round trips through OpenEXR and 8/16-bit PNG.
#include "phongfit/image/image_io.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "phongfit/core/error.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("phongfit_image_io_test_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(SrgbTest, KnownValues) {
  // IEC 61966-2-1: the linear segment below 0.04045, the 2.4 power above, continuous at the knee.
  EXPECT_DOUBLE_EQ(SrgbToLinear(0.0), 0.0);
  EXPECT_DOUBLE_EQ(SrgbToLinear(1.0), 1.0);
  EXPECT_NEAR(SrgbToLinear(0.04045), 0.0031308, 1e-7);
  EXPECT_NEAR(SrgbToLinear(0.5), 0.21404114, 1e-8);
  EXPECT_NEAR(SrgbToLinear(128.0 / 255.0), 0.21586050, 1e-8);  // 8-bit code 128
  EXPECT_NEAR(SrgbToLinear(10.0 / 255.0), 10.0 / 255.0 / 12.92, 1e-15);
  for (double x = 0.0; x <= 1.0; x += 0.01) EXPECT_NEAR(LinearToSrgb(SrgbToLinear(x)), x, 1e-12);
}

TEST(ImageIoTest, ExrRoundTripIsExact) {
  const fs::path dir = TempDir("exr");
  ImageRgb image;
  image.Resize(5, 3);
  for (size_t i = 0; i < image.rgb.size(); ++i) image.rgb[i] = 0.1f * i - 0.7f;
  image.rgb[4] = std::numeric_limits<float>::quiet_NaN();  // written as 0
  WriteExr(dir / "a.exr", image);
  const ImageRgb back = ReadImage(dir / "a.exr");
  ASSERT_EQ(back.width, 5);
  ASSERT_EQ(back.height, 3);
  EXPECT_EQ(back.bits, 0);
  for (size_t i = 0; i < image.rgb.size(); ++i) {
    EXPECT_EQ(back.rgb[i], i == 4 ? 0.0f : image.rgb[i]) << i;
  }
  for (const auto& entry : fs::directory_iterator(dir)) {
    EXPECT_EQ(entry.path().string().find(".tmp."), std::string::npos) << entry.path();
  }
}

TEST(ImageIoTest, IntegerRoundTripKeepsCodes) {
  const fs::path dir = TempDir("png");
  for (int bits : {8, 16}) {
    const double max_code = bits == 8 ? 255.0 : 65535.0;
    ImageRgb image;
    image.Resize(4, 2);
    for (size_t i = 0; i < image.rgb.size(); ++i)
      image.rgb[i] = static_cast<float>(i * 37 % 256 / 255.0);
    image.rgb[0] = 1.5f;   // clamped to the maximum code
    image.rgb[1] = -0.5f;  // clamped to 0
    const fs::path path = dir / ("a" + std::to_string(bits) + ".png");
    WriteIntegerImage(path, image, bits);
    const ImageRgb back = ReadImage(path);
    EXPECT_EQ(back.bits, bits);
    for (size_t i = 0; i < image.rgb.size(); ++i) {
      const double expected = std::round(std::clamp<double>(image.rgb[i], 0.0, 1.0) * max_code);
      EXPECT_EQ(std::lround(back.rgb[i] * max_code), expected) << bits << " " << i;
    }
  }
}

TEST(ImageIoTest, ReadsRgbFromOpenCvsBgr) {
  const fs::path dir = TempDir("bgr");
  cv::Mat mat(1, 2, CV_16UC3);
  mat.at<cv::Vec3w>(0, 0) = cv::Vec3w(65535, 0, 1000);  // B, G, R
  mat.at<cv::Vec3w>(0, 1) = cv::Vec3w(0, 7, 65535);
  ASSERT_TRUE(cv::imwrite((dir / "bgr.png").string(), mat));
  const ImageRgb image = ReadImage(dir / "bgr.png");
  EXPECT_EQ(image.bits, 16);
  EXPECT_FLOAT_EQ(image.Pixel(0)[0], 1000.0f / 65535.0f);  // R
  EXPECT_FLOAT_EQ(image.Pixel(0)[2], 1.0f);                // B
  EXPECT_FLOAT_EQ(image.Pixel(1)[0], 1.0f);
  EXPECT_FLOAT_EQ(image.Pixel(1)[1], 7.0f / 65535.0f);

  cv::Mat grey(1, 1, CV_8UC1, cv::Scalar(51));
  ASSERT_TRUE(cv::imwrite((dir / "grey.png").string(), grey));
  const ImageRgb g = ReadImage(dir / "grey.png");
  for (int c = 0; c < 3; ++c) EXPECT_FLOAT_EQ(g.Pixel(0)[c], 0.2f);
}

TEST(ImageIoTest, ErrorsNameTheFile) {
  const fs::path dir = TempDir("errors");
  try {
    ReadImage(dir / "missing.png");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.png"), std::string::npos) << e.what();
  }
  { std::ofstream(dir / "junk.exr") << "not an image"; }
  EXPECT_THROW(ReadImage(dir / "junk.exr"), InputError);
  EXPECT_THROW(WriteIntegerImage(dir / "a.bmp", ImageRgb{}, 8), InputError);
}

}  // namespace
}  // namespace phongfit

// Tests of src/image_header and of ImageLimits in ReadImage: the size read from each format's
// header alone, on tiny files written here whose headers claim huge images (no pixel data), and
// their refusal before anything is allocated for them.
#include "image_header.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "image_bombs.h"
#include "phongfit/core/error.h"
#include "phongfit/image/image_io.h"
#include "process_util.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;

class ImageHeaderTest : public ::testing::Test {
 protected:
  testing::ScratchDir dir_;
};

TEST_F(ImageHeaderTest, ReadsEachFormatsSizeFromItsHeader) {
  testing::WriteBytes(dir_ / "a.png", testing::PngHeader(20000, 10000));
  testing::WriteBytes(dir_ / "a.jpg", testing::JpegHeader(30000, 20000));
  testing::WriteBytes(dir_ / "a.tif", testing::TiffHeader(40000, 50000));
  testing::WriteExrHeader(dir_ / "a.exr", 15000, 12000);
  const struct {
    const char* name;
    uint64_t width, height;
  } expected[] = {{"a.png", 20000, 10000},
                  {"a.jpg", 30000, 20000},
                  {"a.tif", 40000, 50000},
                  {"a.exr", 15000, 12000}};
  for (const auto& e : expected) {
    const std::optional<HeaderSize> size = ReadHeaderSize(dir_ / e.name);
    ASSERT_TRUE(size) << e.name;
    EXPECT_EQ(size->width, e.width) << e.name;
    EXPECT_EQ(size->height, e.height) << e.name;
  }
  // A real file of each kind the tool writes.
  ImageRgb image;
  image.Resize(7, 5);
  WriteIntegerImage(dir_ / "b.png", image, 8);
  WriteIntegerImage(dir_ / "b.jpg", image, 8);
  WriteIntegerImage(dir_ / "b.tif", image, 16);
  WriteExr(dir_ / "b.exr", image);
  for (const char* name : {"b.png", "b.jpg", "b.tif", "b.exr"}) {
    const std::optional<HeaderSize> size = ReadHeaderSize(dir_ / name);
    ASSERT_TRUE(size) << name;
    EXPECT_EQ(size->width, 7u) << name;
    EXPECT_EQ(size->height, 5u) << name;
    const ImageSize read = ReadImageSize(dir_ / name);
    EXPECT_EQ(read.width, 7) << name;
  }
}

TEST_F(ImageHeaderTest, UnknownOrCutShortHeadersAreLeftToTheDecoder) {
  testing::WriteBytes(dir_ / "text.png", "not an image");
  testing::WriteBytes(dir_ / "short.png", testing::PngHeader(1, 1).substr(0, 20));
  testing::WriteBytes(dir_ / "short.jpg", testing::JpegHeader(1, 1).substr(0, 12));
  for (const char* name : {"text.png", "short.png", "short.jpg", "missing.png"}) {
    EXPECT_FALSE(ReadHeaderSize(dir_ / name)) << name;
  }
}

TEST_F(ImageHeaderTest, ReadImageRefusesAnImageAboveTheLimitNamingItsSize) {
  testing::WriteBytes(dir_ / "bomb.png", testing::PngHeader(20000, 20000));
  testing::WriteBytes(dir_ / "bomb.jpg", testing::JpegHeader(10000, 10000));
  testing::WriteBytes(dir_ / "bomb.tif", testing::TiffHeader(65535, 65535));
  testing::WriteExrHeader(dir_ / "bomb.exr", 15000, 15000);
  const struct {
    const char* name;
    const char* size;
  } bombs[] = {{"bomb.png", "20000x20000"},
               {"bomb.jpg", "10000x10000"},
               {"bomb.tif", "65535x65535"},
               {"bomb.exr", "15000x15000"}};
  for (const auto& b : bombs) {
    const std::string path = (dir_ / b.name).string();
    try {
      ReadImage(path);
      ADD_FAILURE() << b.name << " was read";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(path + ": the image is " + b.size +
                                           " pixels, more than the 67108864"),
                std::string::npos)
          << e.what();
      EXPECT_NE(std::string(e.what()).find("ImageLimits::max_pixels"), std::string::npos);
    }
    EXPECT_THROW(ReadImageSize(path), InputError) << b.name;
  }
  // A smaller limit refuses a small image too; the default reads it.
  ImageRgb image;
  image.Resize(100, 100);
  WriteIntegerImage(dir_ / "small.png", image, 8);
  ImageLimits limits;
  limits.max_pixels = 9999;
  SetImageLimits(limits);
  EXPECT_THROW(ReadImage(dir_ / "small.png"), InputError);
  SetImageLimits(ImageLimits());
  EXPECT_EQ(ReadImage(dir_ / "small.png").width, 100);
}

}  // namespace
}  // namespace phongfit

// Reading and writing images as float RGB: OpenEXR files through the OpenEXR library, PNG, JPEG
// and TIFF through OpenCV. Integer-coded pixels are returned as code / (2^bits − 1), still in the
// file's encoding (decoding sRGB or a gamma is the caller's business, see image_scene.h); OpenEXR
// values are returned as stored (linear). The sRGB transfer functions of IEC 61966-2-1 are here
// too, so that reading and writing use the same curve.
#ifndef PHONGFIT_IMAGE_IMAGE_IO_H_
#define PHONGFIT_IMAGE_IMAGE_IO_H_

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace phongfit {

struct ImageRgb {
  int width = 0;
  int height = 0;
  // 8 or 16: the file stores integer codes and `rgb` holds code / (2^bits − 1). 0: the file stores
  // floating-point values (OpenEXR, float TIFF) and `rgb` holds them unchanged.
  int bits = 0;
  std::vector<float> rgb;  // 3 per pixel (R, G, B), row-major from the top row
  // The file's colour channels: 3, or 1 for a grey file (its value in R, G and B alike).
  int channels = 3;

  size_t NumPixels() const { return static_cast<size_t>(width) * static_cast<size_t>(height); }
  const float* Pixel(size_t index) const { return rgb.data() + 3 * index; }
  float* Pixel(size_t index) { return rgb.data() + 3 * index; }
  void Resize(int w, int h);  // zero-filled
};

// What an image file may make the reader allocate: a file's header states its size, and a 32 KB
// file can claim 15000×15000 pixels (2.7 GB of float RGB). ReadImage reads the header first and
// refuses an image above the limit before allocating for it.
struct ImageLimits {
  // Pixels (width × height) an image may have. 2^26 = 67,108,864 (8192×8192): above the largest
  // common camera sensors (61 MP, 9504×6336) and 200 times the DiLiGenT views (612×512). Decoding
  // takes about 30 bytes a pixel at its peak (the codec's buffer, the RGB conversion and the
  // float image), so an image at the limit needs about 2 GB, and a bomb is refused at its header.
  uint64_t max_pixels = uint64_t{1} << 26;
};
// The limits of every later ReadImage in the process (the command line sets them from
// --max-pixels before reading anything). Call before the first image is read: OpenCV takes its own
// limit, which backs this one for formats whose header is not read here, once.
void SetImageLimits(const ImageLimits& limits);
const ImageLimits& GetImageLimits();

struct ImageSize {
  int width = 0;
  int height = 0;
};
// An image's size from its header alone (OpenEXR, PNG, JPEG, TIFF; other formats are decoded).
// Throws InputError naming the file where it cannot be read or is above the limits.
ImageSize ReadImageSize(const std::filesystem::path& path);

// True for a path ending in .exr (any case).
bool IsExrPath(const std::filesystem::path& path);

// Reads an image. A grey image (OpenEXR channel Y, or one channel) is replicated into R, G, B; an
// alpha channel is dropped. Throws InputError naming the file if it cannot be read, has a pixel
// type other than 8/16-bit unsigned or floating point, has more pixels than ImageLimits allow
// (naming its size), or does not fit in memory.
ImageRgb ReadImage(const std::filesystem::path& path);

// Writes 32-bit float R, G, B as OpenEXR (ZIP compressed), atomically (file_util.h). Non-finite
// values are written as 0: no NaN or Inf leaves the tool.
void WriteExr(const std::filesystem::path& path, const ImageRgb& image);

// The bytes WriteExr writes, for writers that commit several files together; `path` names the
// file in messages.
std::string EncodeExr(const ImageRgb& image, const std::filesystem::path& path);
// The bytes WriteIntegerImage writes; the format is `path`'s extension's.
std::string EncodeIntegerImage(const ImageRgb& image, int bits, const std::filesystem::path& path);

// Writes an 8- or 16-bit image (PNG or TIFF by the extension; JPEG for 8 bits only) from values
// clamped to [0, 1], code = round(value · (2^bits − 1)), atomically. The values are written as
// given: encode them first (LinearToSrgb) for an sRGB file. Non-finite values are written as 0.
void WriteIntegerImage(const std::filesystem::path& path, const ImageRgb& image, int bits);

// The sRGB transfer functions (IEC 61966-2-1), on [0, 1].
double SrgbToLinear(double encoded);
double LinearToSrgb(double linear);

}  // namespace phongfit

#endif  // PHONGFIT_IMAGE_IMAGE_IO_H_

#include "phongfit/image/image_io.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfStdIO.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <limits>
#include <new>
#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <sstream>
#include <string>

#include "file_util.h"
#include "image_codecs.h"
#include "image_header.h"
#include "phongfit/core/error.h"

namespace phongfit {

namespace fs = std::filesystem;

namespace {

std::string LowerExtension(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

ImageLimits& Limits() {
  static ImageLimits limits;
  return limits;
}

// Throws where a width × height image is above the limits, before anything is allocated for it.
void CheckPixelCount(const fs::path& path, uint64_t width, uint64_t height) {
  const uint64_t limit = Limits().max_pixels;
  // Each side ≤ the limit first, so that the product cannot wrap around; ≤ INT_MAX for ImageRgb.
  const uint64_t side = std::min<uint64_t>(limit, std::numeric_limits<int>::max());
  if (width <= side && height <= side && (height == 0 || width <= limit / height)) return;
  throw InputError(path.string() + ": the image is " + std::to_string(width) + "x" +
                   std::to_string(height) + " pixels, more than the " + std::to_string(limit) +
                   " an image may have (raise ImageLimits::max_pixels if it is meant to be this "
                   "large)");
}

std::string OutOfMemory(const fs::path& path) {
  return path.string() + ": out of memory decoding the image";
}

ImageRgb ReadExr(const fs::path& path) {
  ImageRgb image;
  try {
    Imf::InputFile file(path.c_str());
    const Imath::Box2i data_window = file.header().dataWindow();
    CheckPixelCount(path, int64_t{data_window.max.x} - data_window.min.x + 1,
                    int64_t{data_window.max.y} - data_window.min.y + 1);
    image.Resize(data_window.max.x - data_window.min.x + 1,
                 data_window.max.y - data_window.min.y + 1);
    const Imf::ChannelList& channels = file.header().channels();
    const bool rgb = channels.findChannel("R") != nullptr && channels.findChannel("G") != nullptr &&
                     channels.findChannel("B") != nullptr;
    const bool grey = !rgb && channels.findChannel("Y") != nullptr;
    if (!rgb && !grey) {
      // The first few names and how many there are: a header may list thousands (one of
      // 10,000 channels made a 69 KB message).
      constexpr size_t kNamesShown = 8;
      size_t count = 0;
      std::string names;
      for (auto it = channels.begin(); it != channels.end(); ++it, ++count) {
        if (count < kNamesShown) names += (names.empty() ? "" : ", ") + std::string(it.name());
      }
      if (count > kNamesShown) {
        names = std::to_string(count) + ": " + names + ", … and " +
                std::to_string(count - kNamesShown) + " more";
      }
      throw InputError(path.string() + ": an OpenEXR image needs channels R, G, B or Y (has " +
                       (names.empty() ? "none" : names) + ")");
    }
    const size_t x_stride = 3 * sizeof(float);
    const size_t y_stride = x_stride * static_cast<size_t>(image.width);
    Imf::FrameBuffer frame_buffer;
    const char* names[] = {"R", "G", "B"};
    for (int c = 0; c < (rgb ? 3 : 1); ++c) {
      frame_buffer.insert(rgb ? names[c] : "Y", Imf::Slice::Make(Imf::FLOAT, image.rgb.data() + c,
                                                                 data_window, x_stride, y_stride));
    }
    file.setFrameBuffer(frame_buffer);
    file.readPixels(data_window.min.y, data_window.max.y);
    if (grey) {
      image.channels = 1;
      for (size_t i = 0; i < image.NumPixels(); ++i) {
        float* p = image.Pixel(i);
        p[1] = p[2] = p[0];
      }
    }
  } catch (const InputError&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw InputError(OutOfMemory(path));
  } catch (const std::exception& e) {
    throw InputError(path.string() + ": cannot read the OpenEXR image: " + e.what());
  }
  image.bits = 0;
  return image;
}

// Once, before the first call into the codecs:
// - OpenCV's own log ("[ WARN:0@0.011] global ./modules/imgcodecs/src/loadsave.cpp …
//   findDecoder") would print before, and beside, the message phongfit gives for the same
//   failure: silenced;
// - OpenCV's own pixel limit (2^30 unless OPENCV_IO_MAX_IMAGE_PIXELS says otherwise, read once)
//   is set to ours, for the formats whose header image_header.h does not read.
void PrepareOpenCv() {
  static const bool prepared = [] {
    cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
    ::setenv("OPENCV_IO_MAX_IMAGE_PIXELS", std::to_string(Limits().max_pixels).c_str(), 1);
    return true;
  }();
  (void)prepared;
}

ImageRgb ReadWithOpenCv(const fs::path& path) {
  PrepareOpenCv();
  cv::Mat mat;
  std::string error;
  bool out_of_memory = false;
  if (!LoadImageCodecs().read(path.string(), &mat, &error, &out_of_memory)) {
    if (out_of_memory) throw InputError(OutOfMemory(path));
    throw InputError(path.string() + ": cannot read the image: " + error);
  }
  if (mat.empty()) {
    throw InputError(path.string() + (fs::exists(path)
                                          ? ": cannot decode the image (unknown or corrupt format)"
                                          : ": no such file"));
  }
  const int channels = mat.channels();
  if (channels != 1 && channels != 3 && channels != 4) {
    throw InputError(path.string() + ": expected 1, 3 or 4 channels, got " +
                     std::to_string(channels));
  }
  ImageRgb image;
  image.channels = channels == 1 ? 1 : 3;
  double scale = 1.0;
  switch (mat.depth()) {
    case CV_8U:
      image.bits = 8;
      scale = 1.0 / 255.0;
      break;
    case CV_16U:
      image.bits = 16;
      scale = 1.0 / 65535.0;
      break;
    case CV_32F:
      image.bits = 0;
      break;
    default:
      throw InputError(path.string() +
                       ": unsupported pixel type (expected 8- or 16-bit unsigned, or float)");
  }
  try {
    cv::Mat rgb;
    if (channels == 1) {
      cv::cvtColor(mat, rgb, cv::COLOR_GRAY2RGB);
    } else if (channels == 3) {
      cv::cvtColor(mat, rgb, cv::COLOR_BGR2RGB);  // OpenCV stores BGR
    } else {
      cv::cvtColor(mat, rgb, cv::COLOR_BGRA2RGB);
    }
    mat.release();
    cv::Mat values;
    rgb.convertTo(values, CV_32FC3, scale);
    rgb.release();
    image.Resize(values.cols, values.rows);
    for (int row = 0; row < values.rows; ++row) {
      const float* src = values.ptr<float>(row);
      std::copy(src, src + 3 * values.cols, image.Pixel(static_cast<size_t>(row) * values.cols));
    }
  } catch (const std::bad_alloc&) {
    throw InputError(OutOfMemory(path));
  } catch (const cv::Exception& e) {
    if (e.code == cv::Error::StsNoMem) throw InputError(OutOfMemory(path));
    throw;
  }
  return image;
}

// A finite value clamped to [0, 1]; anything else (NaN, ±Inf) is 0, so no NaN reaches a file.
double ClampUnit(double v) { return std::isfinite(v) ? std::clamp(v, 0.0, 1.0) : 0.0; }

}  // namespace

void ImageRgb::Resize(int w, int h) {
  width = w;
  height = h;
  rgb.assign(3 * NumPixels(), 0.0f);
}

bool IsExrPath(const fs::path& path) { return LowerExtension(path) == ".exr"; }

void SetImageLimits(const ImageLimits& limits) { Limits() = limits; }

const ImageLimits& GetImageLimits() { return Limits(); }

// Not noted as an input (file_util.h): render --into-scene takes the size from the first view,
// which it then replaces as asked.
ImageSize ReadImageSize(const fs::path& path) {
  if (const std::optional<HeaderSize> size = ReadHeaderSize(path)) {
    CheckPixelCount(path, size->width, size->height);
    return {static_cast<int>(size->width), static_cast<int>(size->height)};
  }
  const ImageRgb image = ReadImage(path);  // a format whose header is not read here
  return {image.width, image.height};
}

ImageRgb ReadImage(const fs::path& path) {
  NoteInput(path);
  if (IsExrPath(path) && !fs::exists(path)) throw InputError(path.string() + ": no such file");
  // The header's size first: a file that claims more pixels than allowed allocates nothing.
  if (const std::optional<HeaderSize> size = ReadHeaderSize(path)) {
    CheckPixelCount(path, size->width, size->height);
  }
  return IsExrPath(path) ? ReadExr(path) : ReadWithOpenCv(path);
}

std::string EncodeExr(const ImageRgb& image, const fs::path& path) {
  ImageRgb finite = image;
  for (float& v : finite.rgb) {
    if (!std::isfinite(v)) v = 0.0f;
  }
  try {
    Imf::Header header(image.width, image.height);
    header.compression() = Imf::ZIP_COMPRESSION;
    const char* names[] = {"R", "G", "B"};
    for (const char* name : names) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
    Imf::StdOSStream stream;
    Imf::OutputFile file(stream, header);
    const size_t x_stride = 3 * sizeof(float);
    const size_t y_stride = x_stride * static_cast<size_t>(image.width);
    Imf::FrameBuffer frame_buffer;
    for (int c = 0; c < 3; ++c) {
      frame_buffer.insert(
          names[c], Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(finite.rgb.data() + c), x_stride,
                               y_stride));
    }
    file.setFrameBuffer(frame_buffer);
    file.writePixels(image.height);
    return stream.str();
  } catch (const std::exception& e) {
    throw InputError(path.string() + ": cannot write the OpenEXR image: " + e.what());
  }
}

void WriteExr(const fs::path& path, const ImageRgb& image) {
  const std::string bytes = EncodeExr(image, path);
  WriteFileAtomically(path, [&](std::ostream& stream) { stream << bytes; });
}

std::string EncodeIntegerImage(const ImageRgb& image, int bits, const fs::path& path) {
  const std::string ext = LowerExtension(path);
  const bool jpeg = ext == ".jpg" || ext == ".jpeg";
  if (ext != ".png" && ext != ".tif" && ext != ".tiff" && !jpeg) {
    throw InputError(path.string() + ": cannot write an image of this type (use .png, .tif, .jpg)");
  }
  if ((bits != 8 && bits != 16) || (jpeg && bits != 8)) {
    throw InputError(path.string() + ": cannot write " + std::to_string(bits) + "-bit " + ext);
  }
  const double max_code = bits == 8 ? 255.0 : 65535.0;
  cv::Mat mat(image.height, image.width, bits == 8 ? CV_8UC3 : CV_16UC3);
  for (int row = 0; row < image.height; ++row) {
    for (int col = 0; col < image.width; ++col) {
      const float* p = image.Pixel(static_cast<size_t>(row) * image.width + col);
      for (int c = 0; c < 3; ++c) {
        const double code = std::round(ClampUnit(p[c]) * max_code);
        // OpenCV stores BGR.
        if (bits == 8) {
          mat.at<cv::Vec3b>(row, col)[2 - c] = static_cast<uint8_t>(code);
        } else {
          mat.at<cv::Vec3w>(row, col)[2 - c] = static_cast<uint16_t>(code);
        }
      }
    }
  }
  std::vector<uint8_t> encoded;
  std::string error;
  PrepareOpenCv();
  if (!LoadImageCodecs().encode(ext, mat, &encoded, &error)) {
    throw InputError(path.string() + ": cannot encode the image: " + error);
  }
  return std::string(encoded.begin(), encoded.end());
}

void WriteIntegerImage(const fs::path& path, const ImageRgb& image, int bits) {
  const std::string bytes = EncodeIntegerImage(image, bits, path);
  WriteFileAtomically(path, [&](std::ostream& stream) { stream << bytes; });
}

double SrgbToLinear(double encoded) {
  if (encoded <= 0.04045) return encoded / 12.92;
  return std::pow((encoded + 0.055) / 1.055, 2.4);
}

double LinearToSrgb(double linear) {
  if (linear <= 0.0031308) return 12.92 * linear;
  return 1.055 * std::pow(linear, 1.0 / 2.4) - 0.055;
}

}  // namespace phongfit

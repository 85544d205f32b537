#include "phongfit/image/image_io.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <exception>
#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "file_util.h"
#include "image_codecs.h"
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

ImageRgb ReadExr(const fs::path& path) {
  ImageRgb image;
  try {
    Imf::InputFile file(path.c_str());
    const Imath::Box2i data_window = file.header().dataWindow();
    image.Resize(data_window.max.x - data_window.min.x + 1,
                 data_window.max.y - data_window.min.y + 1);
    const Imf::ChannelList& channels = file.header().channels();
    const bool rgb = channels.findChannel("R") != nullptr && channels.findChannel("G") != nullptr &&
                     channels.findChannel("B") != nullptr;
    const bool grey = !rgb && channels.findChannel("Y") != nullptr;
    if (!rgb && !grey) {
      std::string names;
      for (auto it = channels.begin(); it != channels.end(); ++it) {
        names += (names.empty() ? "" : ", ") + std::string(it.name());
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
      for (size_t i = 0; i < image.NumPixels(); ++i) {
        float* p = image.Pixel(i);
        p[1] = p[2] = p[0];
      }
    }
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(path.string() + ": cannot read the OpenEXR image: " + e.what());
  }
  image.bits = 0;
  return image;
}

// OpenCV's own log ("[ WARN:0@0.011] global ./modules/imgcodecs/src/loadsave.cpp … findDecoder")
// would print before, and beside, the message phongfit gives for the same failure: silenced, once,
// before the first call into the codecs.
void SilenceOpenCv() {
  static const bool silenced = [] {
    cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
    return true;
  }();
  (void)silenced;
}

ImageRgb ReadWithOpenCv(const fs::path& path) {
  SilenceOpenCv();
  cv::Mat mat;
  std::string error;
  if (!LoadImageCodecs().read(path.string(), &mat, &error)) {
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
  cv::Mat rgb;
  if (channels == 1) {
    cv::cvtColor(mat, rgb, cv::COLOR_GRAY2RGB);
  } else if (channels == 3) {
    cv::cvtColor(mat, rgb, cv::COLOR_BGR2RGB);  // OpenCV stores BGR
  } else {
    cv::cvtColor(mat, rgb, cv::COLOR_BGRA2RGB);
  }
  cv::Mat values;
  rgb.convertTo(values, CV_32FC3, scale);
  image.Resize(values.cols, values.rows);
  for (int row = 0; row < values.rows; ++row) {
    const float* src = values.ptr<float>(row);
    std::copy(src, src + 3 * values.cols, image.Pixel(static_cast<size_t>(row) * values.cols));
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

ImageRgb ReadImage(const fs::path& path) {
  if (IsExrPath(path)) {
    if (!fs::exists(path)) throw InputError(path.string() + ": no such file");
    return ReadExr(path);
  }
  return ReadWithOpenCv(path);
}

void WriteExr(const fs::path& path, const ImageRgb& image) {
  AtomicOutputPath out(path);
  ImageRgb finite = image;
  for (float& v : finite.rgb) {
    if (!std::isfinite(v)) v = 0.0f;
  }
  try {
    Imf::Header header(image.width, image.height);
    header.compression() = Imf::ZIP_COMPRESSION;
    const char* names[] = {"R", "G", "B"};
    for (const char* name : names) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
    Imf::OutputFile file(out.temporary().c_str(), header);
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
  } catch (const std::exception& e) {
    throw InputError(path.string() + ": cannot write the OpenEXR image: " + e.what());
  }
  out.Commit();
}

void WriteIntegerImage(const fs::path& path, const ImageRgb& image, int bits) {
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
  SilenceOpenCv();
  if (!LoadImageCodecs().encode(ext, mat, &encoded, &error)) {
    throw InputError(path.string() + ": cannot encode the image: " + error);
  }
  WriteFileAtomically(path, [&](std::ostream& stream) {
    stream.write(reinterpret_cast<const char*>(encoded.data()),
                 static_cast<std::streamsize>(encoded.size()));
  });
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

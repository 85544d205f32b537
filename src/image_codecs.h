// OpenCV's image codecs (imgcodecs: PNG, JPEG, TIFF, …) in a module of their own, loaded the first
// time an image other than OpenEXR is read or written. Linked into the tool, imgcodecs and the
// ~120 shared libraries it pulls in (GDAL, DICOM, HEIF, …) cost every run ~0.15 s of start-up,
// `phongfit --version` and a CSV fit included; as a module, only runs that touch such an image
// pay it. OpenCV's core and imgproc (cv::Mat, cvtColor, putText) stay linked: they are light.
#ifndef PHONGFIT_SRC_IMAGE_CODECS_H_
#define PHONGFIT_SRC_IMAGE_CODECS_H_

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace phongfit {

// What the module exports (image_codecs_module.cc), one C symbol: the codecs' entry points.
struct ImageCodecs {
  // cv::imread(path, IMREAD_UNCHANGED); false with *error set where OpenCV threw, and
  // *out_of_memory where it threw for want of memory (OpenCV's StsNoMem or std::bad_alloc).
  bool (*read)(const std::string& path, cv::Mat* out, std::string* error, bool* out_of_memory);
  // cv::imencode(ext, mat); false with *error set where OpenCV threw or could not encode.
  bool (*encode)(const std::string& ext, const cv::Mat& mat, std::vector<uint8_t>* out,
                 std::string* error);
};
constexpr const char* kImageCodecsSymbol = "phongfit_image_codecs";

// The module's entry points, loaded on first use: from $PHONGFIT_CODECS if set, else beside the
// executable, else where the build put it, else where `cmake --install` puts it. Throws
// std::runtime_error (an installation fault, exit 3) naming every place tried where none loads.
const ImageCodecs& LoadImageCodecs();

}  // namespace phongfit

#endif  // PHONGFIT_SRC_IMAGE_CODECS_H_

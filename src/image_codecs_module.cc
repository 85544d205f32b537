// The module of OpenCV's image codecs (image_codecs.h): built as a shared module, dlopen'ed by
// LoadImageCodecs, never linked.
#include <new>
#include <opencv2/imgcodecs.hpp>

#include "image_codecs.h"

namespace {

bool Read(const std::string& path, cv::Mat* out, std::string* error, bool* out_of_memory) {
  *out_of_memory = false;
  try {
    *out = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    *error = e.what();
    *out_of_memory = e.code == cv::Error::StsNoMem;
    return false;
  } catch (const std::bad_alloc&) {
    *error = "out of memory";
    *out_of_memory = true;
    return false;
  }
  return true;
}

bool Encode(const std::string& ext, const cv::Mat& mat, std::vector<uint8_t>* out,
            std::string* error) {
  try {
    if (!cv::imencode(ext, mat, *out)) {
      *error = "encoding failed";
      return false;
    }
  } catch (const cv::Exception& e) {
    *error = e.what();
    return false;
  }
  return true;
}

const phongfit::ImageCodecs kCodecs = {&Read, &Encode};

}  // namespace

extern "C" __attribute__((visibility("default"))) const phongfit::ImageCodecs*
phongfit_image_codecs() {
  return &kCodecs;
}

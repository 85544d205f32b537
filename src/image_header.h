// An image's width and height from its file's header, without decoding it: so that a file whose
// header claims a size that would exhaust memory is refused before anything is allocated for it
// (image_io.h: ImageLimits). OpenEXR through OpenEXR's core library (the header alone); PNG (IHDR),
// JPEG (the start-of-frame marker) and TIFF (the first image directory) read here, as OpenCV 4.6
// offers no header-only read.
#ifndef PHONGFIT_SRC_IMAGE_HEADER_H_
#define PHONGFIT_SRC_IMAGE_HEADER_H_

#include <cstdint>
#include <filesystem>
#include <optional>

namespace phongfit {

struct HeaderSize {
  uint64_t width = 0;  // as the header states them: not yet checked against anything
  uint64_t height = 0;
};

// The size the header of `path` states, or nullopt where the file is none of the formats above,
// is cut short inside its header or cannot be opened (the decoder then says why).
std::optional<HeaderSize> ReadHeaderSize(const std::filesystem::path& path);

}  // namespace phongfit

#endif  // PHONGFIT_SRC_IMAGE_HEADER_H_

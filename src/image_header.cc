#include "image_header.h"

#include <openexr.h>

#include <array>
#include <cstring>
#include <fstream>

namespace phongfit {
namespace {

namespace fs = std::filesystem;

// Big- or little-endian unsigned integers of `bytes` bytes from a stream; false at its end.
class Reader {
 public:
  explicit Reader(const fs::path& path) : in_(path, std::ios::binary) {}
  bool ok() const { return static_cast<bool>(in_); }
  bool Read(void* out, size_t n) {
    in_.read(static_cast<char*>(out), static_cast<std::streamsize>(n));
    return static_cast<size_t>(in_.gcount()) == n;
  }
  bool Uint(int bytes, bool big_endian, uint64_t* value) {
    std::array<unsigned char, 8> b{};
    if (!Read(b.data(), bytes)) return false;
    *value = 0;
    for (int i = 0; i < bytes; ++i) {
      *value |= uint64_t{b[big_endian ? i : bytes - 1 - i]} << (8 * (bytes - 1 - i));
    }
    return true;
  }
  bool Seek(uint64_t offset) {
    in_.seekg(static_cast<std::streamoff>(offset));
    return static_cast<bool>(in_);
  }
  bool Skip(uint64_t n) {
    in_.seekg(static_cast<std::streamoff>(n), std::ios::cur);
    return static_cast<bool>(in_);
  }

 private:
  std::ifstream in_;
};

// PNG: the 8-byte signature, then the IHDR chunk (length, "IHDR", width, height, big-endian).
std::optional<HeaderSize> PngSize(Reader& in) {
  unsigned char chunk[8];
  uint64_t width = 0, height = 0;
  if (!in.Read(chunk, 8) || std::memcmp(chunk + 4, "IHDR", 4) != 0) return std::nullopt;
  if (!in.Uint(4, true, &width) || !in.Uint(4, true, &height)) return std::nullopt;
  return HeaderSize{width, height};
}

// JPEG: markers from SOI on, each FF xx with a 2-byte length (but RSTn, SOI, TEM), up to the
// first start of frame (SOF0…SOF15 less DHT C4, JPG C8 and DAC CC): precision, height, width.
std::optional<HeaderSize> JpegSize(Reader& in) {
  while (true) {
    unsigned char byte = 0;
    if (!in.Read(&byte, 1)) return std::nullopt;
    if (byte != 0xFF) return std::nullopt;  // markers follow each other in the header
    unsigned char marker = 0xFF;
    while (marker == 0xFF) {  // fill bytes
      if (!in.Read(&marker, 1)) return std::nullopt;
    }
    if (marker == 0xD8 || marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) continue;
    uint64_t length = 0;
    if (!in.Uint(2, true, &length) || length < 2) return std::nullopt;
    const bool frame =
        marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (frame) {
      unsigned char precision = 0;
      uint64_t width = 0, height = 0;
      if (!in.Read(&precision, 1) || !in.Uint(2, true, &height) || !in.Uint(2, true, &width)) {
        return std::nullopt;
      }
      return HeaderSize{width, height};
    }
    if (marker == 0xDA || marker == 0xD9) return std::nullopt;  // scan or end before a frame
    if (!in.Skip(length - 2)) return std::nullopt;
  }
}

// TIFF: byte order, 42, the first directory's offset; in it ImageWidth (256) and ImageLength
// (257), SHORT or LONG. BigTIFF (43) is left to the decoder.
std::optional<HeaderSize> TiffSize(Reader& in, bool big_endian) {
  uint64_t offset = 0, count = 0;
  if (!in.Uint(4, big_endian, &offset) || !in.Seek(offset) || !in.Uint(2, big_endian, &count)) {
    return std::nullopt;
  }
  std::optional<uint64_t> width, height;
  for (uint64_t i = 0; i < count && !(width && height); ++i) {
    uint64_t tag = 0, type = 0, values = 0, value = 0;
    unsigned char field[4];
    if (!in.Uint(2, big_endian, &tag) || !in.Uint(2, big_endian, &type) ||
        !in.Uint(4, big_endian, &values) || !in.Read(field, 4)) {
      return std::nullopt;
    }
    if (tag != 256 && tag != 257) continue;
    const int bytes = type == 3 ? 2 : type == 4 ? 4 : 0;  // SHORT, LONG
    if (bytes == 0 || values != 1) return std::nullopt;
    for (int k = 0; k < bytes; ++k) {
      const int shift = big_endian ? 8 * (bytes - 1 - k) : 8 * k;
      value |= uint64_t{field[k]} << shift;
    }
    (tag == 256 ? width : height) = value;
  }
  if (!width || !height) return std::nullopt;
  return HeaderSize{*width, *height};
}

// OpenEXR's core library parses the header alone (the C++ InputFile also sizes its line-offset
// table from the data window). Its error messages stay quiet: the decoder's are the ones given.
void IgnoreExrError(exr_const_context_t, exr_result_t, const char*) {}

std::optional<HeaderSize> ExrSize(const fs::path& path) {
  exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
  init.error_handler_fn = &IgnoreExrError;
  exr_context_t context = nullptr;
  if (exr_start_read(&context, path.c_str(), &init) != EXR_ERR_SUCCESS) {
    exr_finish(&context);
    return std::nullopt;
  }
  exr_attr_box2i_t window{};
  const bool read = exr_get_data_window(context, 0, &window) == EXR_ERR_SUCCESS;
  exr_finish(&context);
  if (!read || window.max.x < window.min.x || window.max.y < window.min.y) return std::nullopt;
  // int64: a window from INT_MIN to INT_MAX is 2^32 wide.
  return HeaderSize{static_cast<uint64_t>(int64_t{window.max.x} - window.min.x + 1),
                    static_cast<uint64_t>(int64_t{window.max.y} - window.min.y + 1)};
}

}  // namespace

std::optional<HeaderSize> ReadHeaderSize(const fs::path& path) {
  Reader in(path);
  unsigned char magic[8] = {};
  if (!in.ok() || !in.Read(magic, 4)) return std::nullopt;
  if (std::memcmp(magic, "\x76\x2f\x31\x01", 4) == 0) return ExrSize(path);
  if (std::memcmp(magic, "\x89PNG", 4) == 0) {
    return in.Read(magic + 4, 4) && std::memcmp(magic + 4, "\r\n\x1a\n", 4) == 0 ? PngSize(in)
                                                                                 : std::nullopt;
  }
  if (magic[0] == 0xFF && magic[1] == 0xD8) {
    Reader jpeg(path);
    return JpegSize(jpeg);
  }
  if (std::memcmp(magic, "II*\0", 4) == 0) return TiffSize(in, false);
  if (std::memcmp(magic, "MM\0*", 4) == 0) return TiffSize(in, true);
  return std::nullopt;
}

}  // namespace phongfit

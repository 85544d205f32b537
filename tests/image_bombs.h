// Tiny image files whose headers claim huge images and that hold no pixels (image_header_test.cc,
// image_commands_test.cc): written by the tests, never committed. Link OpenEXR::OpenEXR.
#ifndef PHONGFIT_TESTS_IMAGE_BOMBS_H_
#define PHONGFIT_TESTS_IMAGE_BOMBS_H_

#include <ImfChannelList.h>
#include <ImfHeader.h>
#include <ImfOutputFile.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

namespace phongfit::testing {

namespace fs = std::filesystem;

inline std::string Big16(uint32_t v) { return {char(v >> 8), char(v & 0xFF)}; }
inline std::string Big32(uint32_t v) { return Big16(v >> 16) + Big16(v & 0xFFFF); }
inline std::string Little16(uint32_t v) { return {char(v & 0xFF), char(v >> 8)}; }
inline std::string Little32(uint32_t v) { return Little16(v & 0xFFFF) + Little16(v >> 16); }

inline void WriteBytes(const fs::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

// PNG's CRC-32 (ISO 3309) of a chunk's type and data.
inline uint32_t PngCrc(const std::string& bytes) {
  uint32_t crc = 0xFFFFFFFFu;
  for (unsigned char byte : bytes) {
    crc ^= byte;
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return crc ^ 0xFFFFFFFFu;
}

inline std::string PngChunk(const std::string& type, const std::string& data) {
  return Big32(static_cast<uint32_t>(data.size())) + type + data + Big32(PngCrc(type + data));
}

// A valid PNG claiming width × height, 8-bit RGB, whose one IDAT chunk holds the zlib stream of
// 1000 zero bytes (17 bytes): a decoder reads the header, allocates the whole image, then finds
// the data short. 74 bytes in all.
inline std::string PngHeader(uint32_t width, uint32_t height) {
  const std::string zeros("\x78\x9c\x63\x60\x18\x05\xa3\x60\x14\x0c\x77\x00\x00\x03\xe8\x00\x01",
                          17);
  return std::string("\x89PNG\r\n\x1a\n", 8) +
         PngChunk("IHDR", Big32(width) + Big32(height) + std::string("\x08\x02\x00\x00\x00", 5)) +
         PngChunk("IDAT", zeros) + PngChunk("IEND", "");
}

// SOI, an APP0 segment to skip, then SOF0 claiming width × height.
inline std::string JpegHeader(uint32_t width, uint32_t height) {
  return std::string("\xFF\xD8\xFF\xE0", 4) + Big16(16) +
         std::string("JFIF\0\1\1\0\0\1\0\1\0\0", 14) + std::string("\xFF\xC0", 2) + Big16(17) +
         std::string("\x08", 1) + Big16(height) + Big16(width) +
         std::string("\x03\x01\x22\x00\x02\x11\x01\x03\x11\x01", 10);
}

// A little-endian TIFF whose first directory holds ImageWidth (LONG) and ImageLength (SHORT).
inline std::string TiffHeader(uint32_t width, uint16_t height) {
  return std::string("II*\0", 4) + Little32(8) + Little16(2) + Little16(256) + Little16(4) +
         Little32(1) + Little32(width) + Little16(257) + Little16(3) + Little32(1) +
         Little16(height) + Little16(0) + Little32(0);
}

// An OpenEXR file whose header claims width × height and that holds no pixels: a few hundred
// kilobytes (the line-offset table) for 15000 × 15000.
inline void WriteExrHeader(const fs::path& path, int width, int height) {
  Imf::Header header(width, height);
  header.channels().insert("R", Imf::Channel(Imf::FLOAT));
  Imf::OutputFile file(path.c_str(), header);  // closed without writing a line
}

}  // namespace phongfit::testing

#endif  // PHONGFIT_TESTS_IMAGE_BOMBS_H_

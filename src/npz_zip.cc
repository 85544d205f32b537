// The central directory of a zip file (a NumPy .npz archive): its end record (or zip64 end
// record), then one ZipEntry a member, its sizes and offset taken from the zip64 extra field where
// the 32-bit fields hold 0xFFFFFFFF.
#include "npz_zip.h"

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

namespace phongfit::npz {

// The members listed in the central directory (zip64 where a size or offset needs it).
std::vector<ZipEntry> ReadCentralDirectory(const ArchiveFile& file) {
  // The end record is 22 bytes plus a comment of up to 65535.
  const uint64_t tail = std::min<uint64_t>(file.size(), 22 + 65535);
  if (file.size() < 22) file.Fail("not a NumPy .npz archive (too short for a zip file)");
  std::vector<unsigned char> end(tail);
  file.ReadAt(file.size() - tail, end.data(), tail, "the zip end record");
  size_t at = tail - 22 + 1;
  do {
    --at;
    if (Le(&end[at], 4) == kEndSignature) break;
  } while (at > 0);
  if (Le(&end[at], 4) != kEndSignature) {
    file.Fail("not a NumPy .npz archive: no zip end record (a truncated or a different file?)");
  }
  uint64_t entries = Le(&end[at + 10], 2);
  uint64_t directory_size = Le(&end[at + 12], 4);
  uint64_t directory_offset = Le(&end[at + 16], 4);
  if (entries == 0xFFFF || directory_offset == kSize32Max || directory_size == kSize32Max) {
    const uint64_t end_offset = file.size() - tail + at;
    if (end_offset < 20) file.Fail("zip64 end locator missing");
    unsigned char locator[20];
    file.ReadAt(end_offset - 20, locator, 20, "the zip64 end locator");
    if (Le(locator, 4) != kEnd64LocatorSignature) file.Fail("zip64 end locator missing");
    unsigned char end64[56];
    file.ReadAt(Le(locator + 8, 8), end64, 56, "the zip64 end record");
    if (Le(end64, 4) != kEnd64Signature) file.Fail("zip64 end record missing");
    entries = Le(end64 + 32, 8);
    directory_size = Le(end64 + 40, 8);
    directory_offset = Le(end64 + 48, 8);
  }
  if (directory_size > file.size()) file.Fail("zip central directory: the file ends inside it");
  std::vector<unsigned char> directory(directory_size);
  file.ReadAt(directory_offset, directory.data(), directory_size, "zip central directory");
  std::vector<ZipEntry> out;
  size_t p = 0;
  for (uint64_t k = 0; k < entries; ++k) {
    if (p + 46 > directory.size() || Le(&directory[p], 4) != kCentralSignature) {
      file.Fail("zip central directory is damaged (entry " + std::to_string(k) + ")");
    }
    ZipEntry e;
    e.flags = static_cast<uint16_t>(Le(&directory[p + 8], 2));
    e.method = static_cast<uint16_t>(Le(&directory[p + 10], 2));
    e.crc = static_cast<uint32_t>(Le(&directory[p + 16], 4));
    e.compressed = Le(&directory[p + 20], 4);
    e.uncompressed = Le(&directory[p + 24], 4);
    const size_t name_length = Le(&directory[p + 28], 2), extra_length = Le(&directory[p + 30], 2),
                 comment_length = Le(&directory[p + 32], 2);
    e.local_offset = Le(&directory[p + 42], 4);
    if (p + 46 + name_length + extra_length + comment_length > directory.size()) {
      file.Fail("zip central directory is damaged (entry " + std::to_string(k) + ")");
    }
    e.name.assign(reinterpret_cast<const char*>(&directory[p + 46]), name_length);
    // The zip64 extra field holds, in this order, whichever of the three are 0xFFFFFFFF above.
    // Every read stays inside the extra field (which the check above keeps inside the record and
    // the directory): a field that claims more than the extra field holds is a damaged entry.
    const size_t extra_end = p + 46 + name_length + extra_length;
    for (size_t x = p + 46 + name_length; x + 4 <= extra_end;) {
      const uint64_t id = Le(&directory[x], 2), size = Le(&directory[x + 2], 2);
      const size_t field_end = x + 4 + size;
      if (id == 0x0001) {
        if (field_end > extra_end) {
          file.Fail("zip central directory is damaged (entry " + std::to_string(k) +
                    "): its zip64 field claims " + std::to_string(size) +
                    " bytes, and the extra field holds " + std::to_string(extra_end - x - 4) +
                    " after its header");
        }
        size_t field = x + 4;
        for (uint64_t* value : {&e.uncompressed, &e.compressed, &e.local_offset}) {
          if (*value != kSize32Max || field + 8 > field_end) continue;
          *value = Le(&directory[field], 8);
          field += 8;
        }
      }
      x = field_end;
    }
    out.push_back(e);
    p += 46 + name_length + extra_length + comment_length;
  }
  return out;
}

}  // namespace phongfit::npz

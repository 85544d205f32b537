// Samples as a NumPy archive (.npz), written the way np.savez writes them (stored members, .npy
// format 1.0 headers; WriteSamplesNpz), and the choice between the .npz and the CSV formats by a
// file's first bytes or its name (ReadSamples, WriteSamples). The reader is samples_npz_read.cc.
#include <zlib.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include "file_util.h"
#include "npz_zip.h"
#include "phongfit/core/error.h"
#include "phongfit/core/samples.h"
#include "sample_columns.h"

namespace phongfit {

namespace fs = std::filesystem;

using npz::kCentralSignature;
using npz::kEndSignature;
using npz::kLittleEndianHost;
using npz::kLocalSignature;
using npz::kSize32Max;

namespace {

// Writes members the way np.savez does (stored, .npy format 1.0 headers padded to 64 bytes),
// counting offsets for the central directory. Sizes beyond 4 GiB would need zip64: refused
// before anything is written (WriteSamplesNpz).
class NpzWriter {
 public:
  explicit NpzWriter(std::ostream& out) : out_(out) {}

  // An array of `n` 8-byte elements of dtype `descr`, its bytes from fill(begin, end, out).
  template <typename Fill>
  void Add(const std::string& array, const std::string& descr, size_t n, const Fill& fill) {
    const std::string header = NpyHeader(descr, n);
    const std::string name = array + ".npy";
    // The CRC first (the local header precedes the data), then the same bytes again.
    uint32_t crc = crc32_z(0, reinterpret_cast<const Bytef*>(header.data()), header.size());
    ForEachChunk(n, fill, [&](const char* p, size_t bytes) {
      crc = crc32_z(crc, reinterpret_cast<const Bytef*>(p), bytes);
    });
    Entry e{name, crc, header.size() + 8 * static_cast<uint64_t>(n), offset_};
    WriteHeader(kLocalSignature, e, /*central=*/false);
    Write(header.data(), header.size());
    ForEachChunk(n, fill, [&](const char* p, size_t bytes) { Write(p, bytes); });
    entries_.push_back(e);
  }

  void Finish() {
    const uint64_t directory_offset = offset_;
    for (const Entry& e : entries_) WriteHeader(kCentralSignature, e, /*central=*/true);
    const uint64_t directory_size = offset_ - directory_offset;
    Put(kEndSignature, 4), Put(0, 2), Put(0, 2), Put(entries_.size(), 2);
    Put(entries_.size(), 2), Put(directory_size, 4), Put(directory_offset, 4), Put(0, 2);
  }

  // The archive's size for these arrays (to refuse one that needs zip64 before writing).
  static uint64_t Size(const std::vector<std::pair<std::string, std::string>>& arrays, size_t n) {
    uint64_t size = 22;
    for (const auto& [array, descr] : arrays) {
      const uint64_t name = array.size() + 4;
      size += 30 + name + NpyHeader(descr, n).size() + 8 * static_cast<uint64_t>(n) + 46 + name;
    }
    return size;
  }

 private:
  struct Entry {
    std::string name;
    uint32_t crc;
    uint64_t size;
    uint64_t offset;
  };

  static std::string NpyHeader(const std::string& descr, size_t n) {
    std::string dict = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': (" +
                       std::to_string(n) + ",), }";
    // Padded with spaces and ended by '\n' so that the data start on a multiple of 64 bytes.
    const size_t total = (10 + dict.size() + 1 + 63) / 64 * 64;
    dict.append(total - 10 - dict.size() - 1, ' ');
    dict += '\n';
    std::string header = "\x93NUMPY";
    header += '\x01';
    header += '\x00';
    header += static_cast<char>(dict.size() & 0xFF);
    header += static_cast<char>(dict.size() >> 8);
    return header + dict;
  }

  template <typename Fill, typename Use>
  static void ForEachChunk(size_t n, const Fill& fill, const Use& use) {
    constexpr size_t kChunk = 8192;
    char buffer[kChunk * 8];
    for (size_t begin = 0; begin < n; begin += kChunk) {
      const size_t end = std::min(n, begin + kChunk);
      fill(begin, end, buffer);
      use(buffer, (end - begin) * 8);
    }
  }

  void WriteHeader(uint32_t signature, const Entry& e, bool central) {
    Put(signature, 4);
    if (central) Put(20, 2);  // made by: zip 2.0
    Put(20, 2);               // needed: zip 2.0
    Put(0, 2), Put(0, 2);     // flags, method (stored)
    Put(0, 2), Put(0x21, 2);  // time and date: 1980-01-01 00:00 (reproducible output)
    Put(e.crc, 4), Put(e.size, 4), Put(e.size, 4);
    Put(e.name.size(), 2), Put(0, 2);
    if (central) Put(0, 2), Put(0, 2), Put(0, 2), Put(0, 4), Put(e.offset, 4);
    Write(e.name.data(), e.name.size());
  }

  void Put(uint64_t x, int bytes) {
    char b[8];
    for (int k = 0; k < bytes; ++k) b[k] = static_cast<char>((x >> (8 * k)) & 0xFF);
    Write(b, bytes);
  }
  void Write(const char* p, size_t n) {
    out_.write(p, static_cast<std::streamsize>(n));
    offset_ += n;
  }

  std::ostream& out_;
  uint64_t offset_ = 0;
  std::vector<Entry> entries_;
};

// x's 8 bytes, little-endian.
template <typename T>
void PutLe(T x, char* out) {
  static_assert(sizeof(T) == 8);
  std::memcpy(out, &x, 8);
  if (!kLittleEndianHost) std::reverse(out, out + 8);
}

}  // namespace

void WriteSamplesNpz(const fs::path& path, const SampleSet& samples) {
  CheckSamplesWritable(path, samples);
  const size_t n = samples.size();
  const bool has_viewer = !samples.viewer.empty(), has_weight = !samples.weight.empty();
  std::vector<std::pair<std::string, std::string>> arrays = {{"light", "<i8"}};
  for (int c = kPx; c < kNumColumns; ++c) {
    if ((c >= kVx && c <= kVz && !has_viewer) || (c == kWeight && !has_weight)) continue;
    arrays.emplace_back(std::string(kColumnNames[c]), "<f8");
  }
  if (NpzWriter::Size(arrays, n) >= kSize32Max) {
    throw InputError(path.string() + ": not written: " + std::to_string(n) +
                     " samples make an archive beyond 4 GiB, which needs zip64 (not written by "
                     "phongfit): write a .csv instead");
  }
  // Column c of sample i.
  auto value = [&](int c, size_t i) {
    switch (c) {
      case kPx:
      case kPy:
      case kPz:
        return samples.position[i][c - kPx];
      case kNx:
      case kNy:
      case kNz:
        return samples.normal[i][c - kNx];
      case kR:
      case kG:
      case kB:
        return samples.value[i][c - kR];
      case kVx:
      case kVy:
      case kVz:
        return samples.viewer[i][c - kVx];
      default:
        return samples.weight[i];
    }
  };
  WriteFileAtomically(path, [&](std::ostream& out) {
    NpzWriter writer(out);
    writer.Add("light", "<i8", n, [&](size_t begin, size_t end, char* p) {
      for (size_t i = begin; i < end; ++i) PutLe(int64_t{samples.light[i]}, p + 8 * (i - begin));
    });
    for (size_t a = 1; a < arrays.size(); ++a) {
      int c = 0;
      while (kColumnNames[c] != arrays[a].first) ++c;
      writer.Add(arrays[a].first, "<f8", n, [&](size_t begin, size_t end, char* p) {
        for (size_t i = begin; i < end; ++i) PutLe(value(c, i), p + 8 * (i - begin));
      });
    }
    writer.Finish();
  });
}

namespace {

bool IsNpzName(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext == ".npz";
}

}  // namespace

size_t ReadSamples(const fs::path& path, size_t num_lights, SampleSink* sink,
                   const ProgressCallback& progress, int num_threads) {
  if (path == "-") {
    return ParseSamplesCsv(std::cin, "standard input", num_lights, sink, progress, num_threads);
  }
  // A zip archive starts with a member's header ("PK\3\4") or, empty, with the end record.
  char magic[4] = {};
  {
    std::ifstream in(path, std::ios::binary);
    in.read(magic, 4);
  }
  const bool zip =
      std::memcmp(magic, "PK\x03\x04", 4) == 0 || std::memcmp(magic, "PK\x05\x06", 4) == 0;
  if (zip || IsNpzName(path)) return ReadSamplesNpz(path, num_lights, sink, progress, num_threads);
  return ReadSamplesCsv(path, num_lights, sink, progress, num_threads);
}

SampleSet ReadSamples(const fs::path& path, size_t num_lights, const ProgressCallback& progress) {
  SampleSet samples;
  SampleSetSink sink(&samples);
  ReadSamples(path, num_lights, &sink, progress);
  return samples;
}

void WriteSamples(const fs::path& path, const SampleSet& samples) {
  if (IsNpzName(path)) {
    WriteSamplesNpz(path, samples);
  } else {
    WriteSamplesCsv(path, samples);
  }
}

}  // namespace phongfit

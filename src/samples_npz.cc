// Samples as a NumPy archive (.npz): a zip file of .npy arrays, one a column, named like
// samples.csv's columns (light.npy, px.npy, …). np.savez stores the members; np.savez_compressed
// deflates them (zlib). The reader streams: every column is read a block of rows at a time (a
// read position in the file, or an inflate stream, a column), converted to double and handed on
// a block at a time, so memory holds a block a thread, not the arrays; where every member is
// stored, a sink that takes blocks in any order (the fit's) is handed each block by the thread
// that read it, the blocks read where they lie in the file on every thread. Only what NumPy writes
// is read: 1-D arrays of float (2, 4, 8 bytes) or integer (1, 2, 4, 8 bytes, signed or not) dtypes,
// either byte order; zip64 sizes and offsets; no encryption and no other compression.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <exception>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "file_util.h"
#include "phongfit/core/error.h"
#include "phongfit/core/samples.h"
#include "sample_columns.h"
#include "util/format.h"
#include "util/huge_pages.h"
#include "util/parallel.h"

namespace phongfit {

namespace fs = std::filesystem;

namespace {

constexpr bool kLittleEndianHost = __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__;

uint64_t Le(const unsigned char* p, int bytes) {
  uint64_t x = 0;
  for (int k = bytes - 1; k >= 0; --k) x = (x << 8) | p[k];
  return x;
}

// The archive, read by position.
class ArchiveFile {
 public:
  explicit ArchiveFile(const fs::path& path) : name_(path.string()) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) throw InputError(name_ + ": cannot open for reading: " + std::strerror(errno));
    struct stat st;
    if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd_);
      throw InputError(name_ + ": not a regular file");
    }
    size_ = static_cast<uint64_t>(st.st_size);
  }
  ~ArchiveFile() { ::close(fd_); }
  ArchiveFile(const ArchiveFile&) = delete;
  ArchiveFile& operator=(const ArchiveFile&) = delete;

  const std::string& name() const { return name_; }
  uint64_t size() const { return size_; }
  [[noreturn]] void Fail(const std::string& what) const { throw InputError(name_ + ": " + what); }

  // Exactly `n` bytes at `offset`; `what` names the part for the error where the file ends first.
  void ReadAt(uint64_t offset, void* out, size_t n, const std::string& what) const {
    if (offset > size_ || n > size_ - offset) Fail(what + ": the file ends inside it (truncated?)");
    auto* p = static_cast<char*>(out);
    while (n > 0) {
      const ssize_t got = ::pread(fd_, p, n, static_cast<off_t>(offset));
      if (got < 0 && errno == EINTR) continue;
      if (got <= 0) Fail(what + ": read failed: " + std::strerror(got < 0 ? errno : EIO));
      p += got, offset += static_cast<uint64_t>(got), n -= static_cast<size_t>(got);
    }
  }

 private:
  std::string name_;
  int fd_ = -1;
  uint64_t size_ = 0;
};

struct ZipEntry {
  std::string name;
  uint16_t method = 0;  // 0 stored, 8 deflated
  uint16_t flags = 0;
  uint32_t crc = 0;
  uint64_t compressed = 0, uncompressed = 0, local_offset = 0;
};

constexpr uint32_t kEndSignature = 0x06054b50, kEnd64Signature = 0x06064b50,
                   kEnd64LocatorSignature = 0x07064b50, kCentralSignature = 0x02014b50,
                   kLocalSignature = 0x04034b50;
constexpr uint32_t kSize32Max = 0xFFFFFFFF;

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

// One member's bytes in order, stored or inflated, with its CRC checked once all are read.
class MemberReader {
 public:
  MemberReader(const ArchiveFile& file, const ZipEntry& entry, std::string what)
      : file_(file), entry_(entry), what_(std::move(what)) {
    if (entry.flags & 1) file.Fail(what_ + ": encrypted");
    if (entry.method != 0 && entry.method != 8) {
      file.Fail(what_ + ": compression method " + std::to_string(entry.method) +
                " (only stored, np.savez, and deflated, np.savez_compressed, are read)");
    }
    unsigned char local[30];
    file.ReadAt(entry.local_offset, local, 30, what_);
    if (Le(local, 4) != kLocalSignature) file.Fail(what_ + ": zip member header is damaged");
    data_offset_ = entry.local_offset + 30 + Le(local + 26, 2) + Le(local + 28, 2);
    // A stored member is as long as its data, and deflate expands at most 1032:1: any other
    // claimed size is a damaged (or forged) entry, refused before anything is reserved for it.
    if ((entry.method == 0 && entry.uncompressed != entry.compressed) ||
        (entry.method == 8 && entry.uncompressed / 1032 > entry.compressed + 1)) {
      file.Fail(what_ + ": claims " + std::to_string(entry.uncompressed) + " bytes from " +
                std::to_string(entry.compressed) + " compressed (the archive is damaged)");
    }
    if (data_offset_ > file.size() || entry.compressed > file.size() - data_offset_) {
      file.Fail(what_ + ": the file ends inside it (truncated?)");
    }
    if (entry.method == 8) {
      stream_ = std::make_unique<z_stream>();
      std::memset(stream_.get(), 0, sizeof(z_stream));
      if (inflateInit2(stream_.get(), -MAX_WBITS) != Z_OK) file.Fail(what_ + ": inflate failed");
      input_.resize(size_t{64} << 10);
    }
  }
  ~MemberReader() {
    if (stream_) inflateEnd(stream_.get());
  }
  MemberReader(const MemberReader&) = delete;
  MemberReader& operator=(const MemberReader&) = delete;

  uint64_t uncompressed() const { return entry_.uncompressed; }
  uint64_t consumed() const { return consumed_; }  // compressed bytes read so far
  uint64_t produced() const { return produced_; }  // the member's bytes Read has read
  bool stored() const { return !stream_; }

  // A stored member's `n` bytes from `at` bytes into it, from any thread (Read's position stays
  // where it is), and their CRC (crc32 from 0) for CheckRest, or 0 without `crc`; the range must
  // lie in the member.
  uint32_t ReadStoredAt(uint64_t at, void* out, size_t n, bool crc = true) const {
    file_.ReadAt(data_offset_ + at, out, n, what_);
    return crc ? static_cast<uint32_t>(crc32_z(0, static_cast<const Bytef*>(out), n)) : 0;
  }
  // Where ReadStoredAt read the `rest` bytes after Read's, the CRC of those bytes (`rest_crc`,
  // their blocks' CRCs combined in order) completes the member's: a mismatch is a damaged member.
  void CheckRest(uint32_t rest_crc, uint64_t rest) const {
    const uLong crc = crc32_combine64(crc_, rest_crc, static_cast<z_off64_t>(rest));
    if (produced_ + rest != entry_.uncompressed || crc != entry_.crc) {
      file_.Fail(what_ + ": CRC mismatch (the archive is damaged)");
    }
  }

  void Read(void* out, size_t n) {
    if (n > entry_.uncompressed - produced_) {
      file_.Fail(what_ + ": its data end early (" + std::to_string(entry_.uncompressed) +
                 " bytes; truncated or ragged?)");
    }
    if (!stream_) {
      file_.ReadAt(data_offset_ + produced_, out, n, what_);
      consumed_ += n;
    } else {
      Inflate(out, n);
    }
    crc_ = crc32_z(crc_, static_cast<const Bytef*>(out), n);
    produced_ += n;
    if (produced_ == entry_.uncompressed && crc_ != entry_.crc) {
      file_.Fail(what_ + ": CRC mismatch (the archive is damaged)");
    }
  }

 private:
  void Inflate(void* out, size_t n) {
    z_stream& z = *stream_;
    z.next_out = static_cast<Bytef*>(out);
    z.avail_out = static_cast<uInt>(n);
    while (z.avail_out > 0) {
      if (z.avail_in == 0) {
        const uint64_t left = entry_.compressed - consumed_;
        if (left == 0) file_.Fail(what_ + ": compressed data end early (truncated?)");
        const size_t chunk = static_cast<size_t>(std::min<uint64_t>(left, input_.size()));
        file_.ReadAt(data_offset_ + consumed_, input_.data(), chunk, what_);
        consumed_ += chunk;
        z.next_in = input_.data();
        z.avail_in = static_cast<uInt>(chunk);
      }
      const int status = inflate(&z, Z_NO_FLUSH);
      if (status == Z_STREAM_END && z.avail_out > 0) {
        file_.Fail(what_ + ": compressed data end early (truncated?)");
      }
      if (status != Z_OK && status != Z_STREAM_END && status != Z_BUF_ERROR) {
        file_.Fail(what_ + ": compressed data are damaged (" +
                   std::string(z.msg != nullptr ? z.msg : "inflate error") + ")");
      }
    }
  }

  const ArchiveFile& file_;
  const ZipEntry entry_;
  const std::string what_;
  uint64_t data_offset_ = 0;
  uint64_t produced_ = 0, consumed_ = 0;
  uint32_t crc_ = 0;
  std::unique_ptr<z_stream> stream_;
  std::vector<Bytef> input_;
};

// An array's element type, from its .npy descr ('<f8', '|u1', '>i4', …).
struct DType {
  char kind = 0;  // 'f', 'i' or 'u'
  int size = 0;
  bool swap = false;  // stored in the other byte order than this machine's
};

double HalfToDouble(uint16_t h) {
  const int exponent = (h >> 10) & 0x1F, mantissa = h & 0x3FF;
  const double sign = (h & 0x8000) != 0 ? -1.0 : 1.0;
  if (exponent == 0) return sign * std::ldexp(mantissa, -24);
  if (exponent == 31) return mantissa == 0 ? sign * INFINITY : NAN;
  return sign * std::ldexp(mantissa + 1024, exponent - 25);
}

template <typename T>
T Load(const unsigned char* bytes) {
  T x;
  std::memcpy(&x, bytes, sizeof(T));
  return x;
}

// One element as a double (exact for every float and for integers up to 2^53).
double ElementAsDouble(const DType& t, const unsigned char* bytes) {
  unsigned char b[8];
  std::memcpy(b, bytes, t.size);
  if (t.swap) std::reverse(b, b + t.size);
  const int size = t.size;
  if (t.kind == 'f') {
    return size == 8   ? Load<double>(b)
           : size == 4 ? Load<float>(b)
                       : HalfToDouble(Load<uint16_t>(b));
  }
  if (t.kind == 'i') {
    return size == 8   ? static_cast<double>(Load<int64_t>(b))
           : size == 4 ? Load<int32_t>(b)
           : size == 2 ? Load<int16_t>(b)
                       : Load<int8_t>(b);
  }
  return size == 8   ? static_cast<double>(Load<uint64_t>(b))
         : size == 4 ? Load<uint32_t>(b)
         : size == 2 ? Load<uint16_t>(b)
                     : Load<uint8_t>(b);
}

// The value of `key` in the .npy header's dictionary text ("{'descr': '<f8', 'fortran_order':
// False, 'shape': (100,), }"): the text up to the next ',' outside parentheses.
std::optional<std::string> HeaderValue(const std::string& header, const std::string& key) {
  const size_t at = header.find("'" + key + "'");
  if (at == std::string::npos) return std::nullopt;
  size_t p = header.find(':', at);
  if (p == std::string::npos) return std::nullopt;
  ++p;
  int depth = 0;
  size_t end = p;
  for (; end < header.size(); ++end) {
    const char c = header[end];
    if (c == '(' || c == '[') ++depth;
    if (c == ')' || c == ']') --depth;
    if ((c == ',' && depth == 0) || (c == '}' && depth == 0)) break;
  }
  std::string value = header.substr(p, end - p);
  const size_t first = value.find_first_not_of(' '), last = value.find_last_not_of(' ');
  return first == std::string::npos ? "" : value.substr(first, last - first + 1);
}

// One column of the archive: its member, dtype and length.
struct NpyColumn {
  int column = -1;
  std::string array;  // its name in the archive, for messages: "px"
  DType type;
  uint64_t rows = 0;
  std::unique_ptr<MemberReader> reader;
};

// Opens `entry` as a .npy array: reads its header (format 1.0 to 3.0) and checks the dtype and
// shape.
void OpenColumn(const ArchiveFile& file, const ZipEntry& entry, NpyColumn* c) {
  const std::string what = "array '" + c->array + "'";
  c->reader = std::make_unique<MemberReader>(file, entry, what);
  unsigned char magic[10];
  if (entry.uncompressed < 10) file.Fail(what + ": not a .npy array (too short)");
  c->reader->Read(magic, 10);
  if (std::memcmp(magic, "\x93NUMPY", 6) != 0) file.Fail(what + ": not a .npy array");
  const int major = magic[6];
  if (major < 1 || major > 3) {
    file.Fail(what + ": .npy format version " + std::to_string(major) + " is not read");
  }
  uint64_t header_length = Le(magic + 8, 2);
  if (major >= 2) {
    unsigned char more[2];
    c->reader->Read(more, 2);
    header_length |= Le(more, 2) << 16;
  }
  if (header_length > c->reader->uncompressed()) file.Fail(what + ": .npy header is damaged");
  std::string header(header_length, '\0');
  c->reader->Read(header.data(), header_length);
  const std::optional<std::string> descr = HeaderValue(header, "descr");
  const std::optional<std::string> shape = HeaderValue(header, "shape");
  if (!descr || !shape) file.Fail(what + ": .npy header lacks descr or shape");
  // descr: a quoted byte order, kind and size, e.g. '<f8'.
  const std::string d = descr->size() >= 2 ? descr->substr(1, descr->size() - 2) : "";
  const bool quoted = descr->size() >= 2 && (descr->front() == '\'' || descr->front() == '"');
  DType& t = c->type;
  if (quoted && d.size() >= 3 && std::string_view("<>|=").find(d[0]) != std::string_view::npos) {
    t.kind = d[1];
    t.size = std::atoi(d.c_str() + 2);
    const bool little = d[0] == '<' || (d[0] != '>' && kLittleEndianHost);
    t.swap = t.size > 1 && little != kLittleEndianHost;
  }
  const bool valid = (t.kind == 'f' && (t.size == 2 || t.size == 4 || t.size == 8)) ||
                     ((t.kind == 'i' || t.kind == 'u') &&
                      (t.size == 1 || t.size == 2 || t.size == 4 || t.size == 8));
  if (!valid || d.size() != 3) {
    file.Fail(what + ": dtype " + Printable(*descr, 40) +
              " is not a number type (expected a float or integer dtype, e.g. '<f8' or '<i8')");
  }
  // shape: "(N,)" for one dimension.
  const std::string& s = *shape;
  char* end = nullptr;
  const unsigned long long n = s.size() > 2 ? std::strtoull(s.c_str() + 1, &end, 10) : 0;
  if (end == nullptr || std::string(end) != ",)" || s.front() != '(') {
    file.Fail(what + ": shape " + Printable(s, 40) + ": expected one dimension, (rows,)");
  }
  c->rows = n;
  const uint64_t consumed = 10 + (major >= 2 ? 2 : 0) + header_length;
  const uint64_t data_bytes = c->reader->uncompressed() - consumed;
  // Compared by division first: n · size may wrap around 2^64 for a forged shape.
  if (n > data_bytes / static_cast<uint64_t>(t.size) ||
      data_bytes != n * static_cast<uint64_t>(t.size)) {
    file.Fail(what + ": holds " + std::to_string(data_bytes) + " bytes of data for its shape " + s +
              " of " + std::to_string(t.size) + "-byte elements (damaged?)");
  }
}

// A block of checked rows (and their viewers), and the archive bytes read up to it.
struct NpzBlock {
  std::vector<SampleRow> rows;
  std::vector<glm::dvec3> viewers;
  uint64_t consumed = 0;
};

// What a block's reading needs besides its rows: each column's values as doubles, and its bytes
// as stored where they are not float64 in this machine's byte order.
struct ColumnScratch {
  std::array<std::vector<double>, kNumColumns> values;
  std::array<std::vector<unsigned char>, kNumColumns> bytes;
};

// The archive's columns, and what every block's rows are checked against.
struct NpzColumns {
  const ArchiveFile& file;
  std::vector<NpyColumn*> present;
  bool has_viewer = false, has_weight = false;
  size_t num_lights = 0;
};

// Rows a block, for either way of reading (so that both report the same row's error): a block's
// columns and rows (about 1.8 MB) stay in a core's cache between the reading and the sink (read +
// build of 1e6 rows on 2 threads, bench/read_bench: 0.083 s with 8192, 0.099 s with 32768).
constexpr size_t kBlockRows = 8192;
// Rows a job of a block's checks where a block's reading is spread over threads: 4 jobs a block,
// so two threads share it evenly.
constexpr size_t kRowsPerJob = 2048;

// Reads the `count` rows from `begin` into `block`: each column's bytes by read(column, out, n)
// (its columns at once, each its own member, on `fill_threads` threads), then its rows checked in
// jobs. ParallelFor rethrows the lowest column's or job's error: the one a reader of one column
// and one row at a time would meet first. Where `lights_ahead` is given, each row's light must be
// the one it holds (the archive was not changed while it was read).
template <typename ReadColumn>
void FillBlock(const NpzColumns& in, uint64_t begin, size_t count, int fill_threads,
               const std::vector<int32_t>* lights_ahead, const ReadColumn& read,
               ColumnScratch* scratch, NpzBlock* block) {
  const ArchiveFile& file = in.file;
  block->rows.resize(count);
  if (in.has_viewer) block->viewers.resize(count);
  ParallelFor(in.present.size(), fill_threads, [&](size_t j) {
    NpyColumn* c = in.present[j];
    std::vector<double>& v = scratch->values[c->column];
    v.resize(count);
    if (c->type.kind == 'f' && c->type.size == 8 && !c->type.swap) {
      read(*c, v.data(), count * 8);  // np.savez's float64: as stored
    } else {
      std::vector<unsigned char>& bytes = scratch->bytes[c->column];
      bytes.resize(count * c->type.size);
      read(*c, bytes.data(), bytes.size());
      for (size_t k = 0; k < count; ++k) {
        v[k] = ElementAsDouble(c->type, &bytes[k * c->type.size]);
      }
    }
    for (size_t k = 0; k < count; ++k) {
      if (!std::isfinite(v[k])) {
        file.Fail("array '" + c->array + "', row " + std::to_string(begin + k) +
                  ": expected a finite number (got " + FormatShort(v[k]) + ")");
      }
    }
  });
  ParallelFor((count + kRowsPerJob - 1) / kRowsPerJob, fill_threads, [&](size_t job) {
    std::array<double, kNumColumns> row{};
    const size_t end = std::min(count, (job + 1) * kRowsPerJob);
    for (size_t k = job * kRowsPerJob; k < end; ++k) {
      for (const NpyColumn* c : in.present) row[c->column] = scratch->values[c->column][k];
      SampleRow& out = block->rows[k];
      glm::dvec3* viewer = in.has_viewer ? &block->viewers[k] : nullptr;
      const auto at = [&] { return ", row " + std::to_string(begin + k); };
      const RowProblem problem =
          MakeSampleRow(row, in.has_viewer, in.has_weight, in.num_lights, &out, viewer);
      switch (problem) {
        case RowProblem::kNone:
          break;
        case RowProblem::kLight:
          file.Fail("array 'light'" + at() + ": " + LightIndexExpectation(in.num_lights) +
                    " (got " + FormatShort(row[kLight]) + ")");
        case RowProblem::kNormal:
          file.Fail("arrays nx, ny, nz" + at() + ": normal (" + FormatShort(row[kNx]) + ", " +
                    FormatShort(row[kNy]) + ", " + FormatShort(row[kNz]) +
                    ") cannot be normalised");
        case RowProblem::kFarPosition:
        case RowProblem::kFarViewer: {
          const bool position = problem == RowProblem::kFarPosition;
          const int first = position ? kPx : kVx;
          file.Fail(std::string(position ? "arrays px, py, pz" : "arrays vx, vy, vz") + at() +
                    ": " +
                    FarPointProblem(problem, FormatShort(row[first]), FormatShort(row[first + 1]),
                                    FormatShort(row[first + 2])));
        }
        case RowProblem::kNegativeWeight:
          file.Fail("array 'weight'" + at() + ": expected a non-negative weight (got " +
                    FormatShort(row[kWeight]) + ")");
      }
      if (lights_ahead != nullptr && (*lights_ahead)[begin + k] != out.light) {
        file.Fail("array 'light'" + at() + ": changed while the archive was read");
      }
      out.row = static_cast<size_t>(begin + k);
    }
  });
}

// Every row's light (ReadSamplesNpz's first pass where the sink TakesBlocks), or nothing where a
// light is out of range: the blocks' reading then meets it and says where, in its order. Read in
// chunks spread over `threads` threads, without the CRC: the blocks' reading checks it, and that
// each row's light is the one read here.
std::optional<std::vector<int32_t>> ReadLightsAhead(const NpyColumn& c, uint64_t rows,
                                                    size_t num_lights, int threads) {
  std::vector<int32_t> light;
  light.reserve(static_cast<size_t>(rows));
  AdviseHugePages(light);
  PrefaultForWriting(light, threads);  // written whole: its pages at once
  light.resize(static_cast<size_t>(rows));
  constexpr size_t kChunk = 65536;
  // np.savez's int64 compared as it is (the same test as IsLightIndex of its double: the indices
  // in range are exact either way); any other dtype through its double.
  const bool int64 = c.type.kind == 'i' && c.type.size == 8 && !c.type.swap;
  const auto count_lights = static_cast<int64_t>(std::min<size_t>(num_lights, INT32_MAX));
  std::atomic<bool> out_of_range{false};
  const size_t num_chunks = static_cast<size_t>((rows + kChunk - 1) / kChunk);
  ParallelFor(num_chunks, threads, [&](size_t chunk) {
    // Read in pieces through a buffer on the stack (8 bytes an element at most: a dtype's size is
    // checked when the archive is opened), not one on the heap a chunk, whose fresh pages would
    // fault in each time.
    constexpr size_t kPiece = 2048;
    unsigned char bytes[kPiece * 8];
    const uint64_t chunk_begin = chunk * uint64_t{kChunk};
    const uint64_t chunk_end = std::min<uint64_t>(rows, chunk_begin + kChunk);
    for (uint64_t begin = chunk_begin; begin < chunk_end; begin += kPiece) {
      if (out_of_range.load(std::memory_order_relaxed)) return;
      const size_t count = static_cast<size_t>(std::min<uint64_t>(kPiece, chunk_end - begin));
      c.reader->ReadStoredAt(c.reader->produced() + begin * c.type.size, bytes, count * c.type.size,
                             /*crc=*/false);
      int32_t* out = &light[begin];
      bool in_range = true;
      if (int64) {
        for (size_t k = 0; k < count; ++k) {
          int64_t l;
          std::memcpy(&l, &bytes[k * 8], 8);
          in_range = in_range && l >= 0 && l < count_lights;
          out[k] = static_cast<int32_t>(l);
        }
      } else {
        for (size_t k = 0; k < count && in_range; ++k) {
          const double l = ElementAsDouble(c.type, &bytes[k * c.type.size]);
          in_range = IsLightIndex(l, num_lights);
          if (in_range) out[k] = static_cast<int32_t>(l);
        }
      }
      if (!in_range) out_of_range = true;
    }
  });
  if (out_of_range) return std::nullopt;
  return light;
}

// ReadSamplesNpz for a sink that TakesBlocks, where every member is stored: the lights ahead, then
// blocks of rows read where they lie in the file, each by one thread from start to AddBlock, the
// blocks spread over `threads` threads; each column's CRC from its blocks' CRCs once all are read.
void ReadBlocksAnyOrder(const NpzColumns& in, uint64_t rows, SampleSink* sink,
                        const ProgressCallback& progress, int threads) {
  const std::optional<std::vector<int32_t>> lights_ahead =
      ReadLightsAhead(*in.present[0], rows, in.num_lights, threads);  // present[0] is the light
  sink->BeginBlocks(lights_ahead ? &*lights_ahead : nullptr, threads);
  sink->SizeBlocks(static_cast<size_t>(rows));
  const size_t num_blocks = static_cast<size_t>((rows + kBlockRows - 1) / kBlockRows);
  std::vector<std::array<uint32_t, kNumColumns>> crc(num_blocks);
  // One scratch a thread at most: a job takes a free one (or makes one) and gives it back.
  std::mutex mutex;
  std::vector<std::unique_ptr<std::pair<ColumnScratch, NpzBlock>>> free_scratch;
  uint64_t consumed = 0;
  // Blocks after the lowest that failed are skipped: its error is the one reported.
  std::atomic<size_t> first_failed{num_blocks};
  ParallelFor(num_blocks, threads, [&](size_t b) {
    if (b > first_failed.load()) return;
    try {
      std::unique_ptr<std::pair<ColumnScratch, NpzBlock>> scratch;
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (!free_scratch.empty()) {
          scratch = std::move(free_scratch.back());
          free_scratch.pop_back();
        }
      }
      if (!scratch) scratch = std::make_unique<std::pair<ColumnScratch, NpzBlock>>();
      const uint64_t begin = uint64_t{b} * kBlockRows;
      const size_t count = static_cast<size_t>(std::min<uint64_t>(kBlockRows, rows - begin));
      uint64_t bytes = 0;
      FillBlock(
          in, begin, count, 1, lights_ahead ? &*lights_ahead : nullptr,
          [&](const NpyColumn& c, void* out, size_t n) {
            crc[b][c.column] =
                c.reader->ReadStoredAt(c.reader->produced() + begin * c.type.size, out, n);
            bytes += n;
          },
          &scratch->first, &scratch->second);
      sink->AddBlock(static_cast<size_t>(begin), scratch->second.rows.data(), count);
      std::lock_guard<std::mutex> lock(mutex);
      consumed += bytes;
      if (progress) progress(consumed, in.file.size());
      free_scratch.push_back(std::move(scratch));
    } catch (...) {
      for (size_t seen = first_failed.load();
           b < seen && !first_failed.compare_exchange_weak(seen, b);) {
      }
      throw;
    }
  });
  // Every block read: each column's CRC, its blocks' combined in order (all but the last are
  // equally long, so one operator joins them).
  for (const NpyColumn* c : in.present) {
    const uint64_t block_bytes = kBlockRows * c->type.size;
    const uLong join = crc32_combine_gen64(static_cast<z_off64_t>(block_bytes));
    uLong whole = crc[0][c->column];
    for (size_t b = 1; b < num_blocks; ++b) {
      const uint64_t n = std::min<uint64_t>(kBlockRows, rows - uint64_t{b} * kBlockRows);
      whole = n == kBlockRows ? crc32_combine_op(whole, crc[b][c->column], join)
                              : crc32_combine64(whole, crc[b][c->column],
                                                static_cast<z_off64_t>(n * c->type.size));
    }
    c->reader->CheckRest(static_cast<uint32_t>(whole), rows * c->type.size);
  }
}

// The hand-over of blocks between a thread that fills them and one that uses them, through
// `slots` buffers: block b lives in slot b mod slots.
class BlockPipeline {
 public:
  explicit BlockPipeline(size_t slots) : blocks_(slots), ready_(slots, false) {}

  // The filler: block b's slot once it is free (the user is done with block b − slots), or null
  // where the user stopped.
  NpzBlock* Free(size_t b) {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return stopped_ || !ready_[b % blocks_.size()]; });
    return stopped_ ? nullptr : &blocks_[b % blocks_.size()];
  }
  void Ready(size_t b) { Set(b, true); }
  void Fail(std::exception_ptr error) {
    std::lock_guard<std::mutex> lock(mutex_);
    error_ = std::move(error);
    changed_.notify_all();
  }
  // The user: block b once it is filled; rethrows the filler's error where it failed first.
  const NpzBlock& Next(size_t b) {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return error_ != nullptr || ready_[b % blocks_.size()]; });
    if (!ready_[b % blocks_.size()]) std::rethrow_exception(error_);
    return blocks_[b % blocks_.size()];
  }
  void Done(size_t b) { Set(b, false); }
  void Stop() {
    std::lock_guard<std::mutex> lock(mutex_);
    stopped_ = true;
    changed_.notify_all();
  }

 private:
  void Set(size_t b, bool ready) {
    std::lock_guard<std::mutex> lock(mutex_);
    ready_[b % blocks_.size()] = ready;
    changed_.notify_all();
  }

  std::vector<NpzBlock> blocks_;
  std::vector<bool> ready_;
  std::exception_ptr error_;
  bool stopped_ = false;
  std::mutex mutex_;
  std::condition_variable changed_;
};

}  // namespace

size_t ReadSamplesNpz(const fs::path& path, size_t num_lights, SampleSink* sink,
                      const ProgressCallback& progress, int num_threads) {
  const ArchiveFile file(path);
  const std::vector<ZipEntry> entries = ReadCentralDirectory(file);
  std::array<std::optional<NpyColumn>, kNumColumns> columns;
  std::string names;  // the archive's arrays, for messages
  for (const ZipEntry& entry : entries) {
    std::string array = entry.name;
    if (array.size() > 4 && array.substr(array.size() - 4) == ".npy")
      array.resize(array.size() - 4);
    names += (names.empty() ? "" : ", ") + Printable(array, 40);
    int found = -1;
    for (int c = 0; c < kNumColumns; ++c) {
      if (array == kColumnNames[c]) found = c;
    }
    if (found < 0) {
      file.Fail("unknown array '" + Printable(array, 40) +
                "' (known: light, px, py, pz, nx, ny, nz, r, g, b, vx, vy, vz, weight)");
    }
    if (columns[found]) file.Fail("array '" + array + "' appears twice");
    NpyColumn& column = columns[found].emplace();
    column.column = found;
    column.array = array;
    OpenColumn(file, entry, &column);
  }
  for (int c = 0; c < kNumRequired; ++c) {
    if (!columns[c]) {
      file.Fail("no array '" + std::string(kColumnNames[c]) + "' (required: light, px, py, pz, " +
                "nx, ny, nz, r, g, b; the archive has: " + (names.empty() ? "none" : names) + ")");
    }
  }
  const int num_viewer =
      columns[kVx].has_value() + columns[kVy].has_value() + columns[kVz].has_value();
  if (num_viewer != 0 && num_viewer != 3) {
    file.Fail("the archive has some but not all of the arrays vx, vy, vz");
  }
  const bool has_viewer = num_viewer == 3, has_weight = columns[kWeight].has_value();
  const uint64_t rows = columns[kLight]->rows;
  for (const auto& c : columns) {
    if (c && c->rows != rows) {
      file.Fail("array '" + c->array + "' has " + std::to_string(c->rows) +
                " rows, array 'light' " + std::to_string(rows) + ": every array needs one a row");
    }
  }
  if (rows == 0) file.Fail("no samples: the arrays have no rows");

  sink->Begin(static_cast<size_t>(rows), has_viewer, has_weight);
  const int threads = ResolveThreadCount(num_threads);
  NpzColumns in{file, {}, has_viewer, has_weight, num_lights};
  for (auto& c : columns) {
    if (c) in.present.push_back(&*c);
  }
  if (sink->TakesBlocks() && std::all_of(in.present.begin(), in.present.end(),
                                         [](const NpyColumn* c) { return c->reader->stored(); })) {
    ReadBlocksAnyOrder(in, rows, sink, progress, threads);
    return static_cast<size_t>(rows);
  }
  // Otherwise blocks in order, a block of rows handed on at once (AddBatch), two blocks in flight
  // where the next is read ahead.
  ColumnScratch scratch;
  const auto fill = [&](uint64_t begin, int fill_threads, NpzBlock* block) {
    const size_t count = static_cast<size_t>(std::min<uint64_t>(kBlockRows, rows - begin));
    FillBlock(
        in, begin, count, fill_threads, nullptr,
        [](const NpyColumn& c, void* out, size_t n) { c.reader->Read(out, n); }, &scratch, block);
    block->consumed = 0;
    for (const NpyColumn* c : in.present) block->consumed += c->reader->consumed();
  };
  auto hand_on = [&](const NpzBlock& block) {
    sink->AddBatch(block.rows.data(), block.rows.size());
    if (progress) progress(block.consumed, file.size());
  };
  if (threads == 1 || rows <= kBlockRows) {
    NpzBlock block;
    for (uint64_t begin = 0; begin < rows; begin += kBlockRows) {
      fill(begin, threads, &block);
      hand_on(block);
    }
    return static_cast<size_t>(rows);
  }
  // A pipeline of two: the next block is read on a thread of its own (and its checks on the
  // threads left) while this one hands the last to the sink. The sink sees the same blocks in the
  // same order, and an error of the reading is rethrown where a serial reader would throw it:
  // after the blocks before it.
  BlockPipeline pipeline(2);
  std::thread reader([&] {
    for (uint64_t begin = 0, b = 0; begin < rows; begin += kBlockRows, ++b) {
      NpzBlock* block = pipeline.Free(b);
      if (block == nullptr) return;  // the sink failed: stop
      try {
        fill(begin, std::max(1, threads - 1), block);
      } catch (...) {
        pipeline.Fail(std::current_exception());
        return;
      }
      pipeline.Ready(b);
    }
  });
  try {
    for (uint64_t begin = 0, b = 0; begin < rows; begin += kBlockRows, ++b) {
      const NpzBlock& block = pipeline.Next(b);  // rethrows the reader's error
      hand_on(block);
      pipeline.Done(b);
    }
  } catch (...) {
    pipeline.Stop();
    reader.join();
    throw;
  }
  reader.join();
  return static_cast<size_t>(rows);
}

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

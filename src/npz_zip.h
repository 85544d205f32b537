// The zip container of a NumPy archive (.npz), read by position: the file (ArchiveFile), its
// central directory's members (ZipEntry, zip64 sizes and offsets included) and one member's bytes
// in order, stored or inflated by zlib, with its CRC-32 checked (MemberReader). Only what np.savez
// and np.savez_compressed write is read: no encryption and no compression but deflate.
#ifndef PHONGFIT_SRC_NPZ_ZIP_H_
#define PHONGFIT_SRC_NPZ_ZIP_H_

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "phongfit/core/error.h"

namespace phongfit::npz {

namespace fs = std::filesystem;

constexpr bool kLittleEndianHost = __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__;

inline uint64_t Le(const unsigned char* p, int bytes) {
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
std::vector<ZipEntry> ReadCentralDirectory(const ArchiveFile& file);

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

}  // namespace phongfit::npz

#endif  // PHONGFIT_SRC_NPZ_ZIP_H_

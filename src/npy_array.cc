// The header of a .npy array in a NumPy archive: "\x93NUMPY", the format version, the header's
// length and its dictionary text ({'descr': '<f8', 'fortran_order': False, 'shape': (N,), }),
// read and checked against the member's size (OpenColumn).
#include "npy_array.h"

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "npz_zip.h"
#include "util/format.h"

namespace phongfit::npz {

namespace {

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

}  // namespace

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

}  // namespace phongfit::npz

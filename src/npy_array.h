// One .npy array of a NumPy archive: its element type (DType, from the header's descr), each
// element as a double (ElementAsDouble: float16/32/64 and 8- to 64-bit integers, either byte
// order), and the column it fills (NpyColumn), opened by OpenColumn, which reads and checks the
// .npy header (format 1.0 to 3.0: a 1-D array of a number dtype whose data fill the member).
#ifndef PHONGFIT_SRC_NPY_ARRAY_H_
#define PHONGFIT_SRC_NPY_ARRAY_H_

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>

#include "npz_zip.h"

namespace phongfit::npz {

// An array's element type, from its .npy descr ('<f8', '|u1', '>i4', …).
struct DType {
  char kind = 0;  // 'f', 'i' or 'u'
  int size = 0;
  bool swap = false;  // stored in the other byte order than this machine's
};

inline double HalfToDouble(uint16_t h) {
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
inline double ElementAsDouble(const DType& t, const unsigned char* bytes) {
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
void OpenColumn(const ArchiveFile& file, const ZipEntry& entry, NpyColumn* c);

}  // namespace phongfit::npz

#endif  // PHONGFIT_SRC_NPY_ARRAY_H_

// Large arrays backed by transparent huge pages where the kernel offers them on request
// (/sys/kernel/mm/transparent_hugepage/enabled = madvise, Debian's default): the fit data of 1e6
// samples are 60 MB, 15000 page faults of 4 KiB (measured: a quarter of reading a 1e6-row .npz,
// on a virtual machine where a fault costs several µs) and 30 of 2 MiB. Only address space is
// advised: pages are still allocated when first written, so the peak memory is unchanged but for
// the last, partly used huge page of each array.
#ifndef PHONGFIT_SRC_UTIL_HUGE_PAGES_H_
#define PHONGFIT_SRC_UTIL_HUGE_PAGES_H_

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "util/parallel.h"

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace phongfit {

constexpr uintptr_t kPageBytes = 4096;                    // the smallest page
constexpr uintptr_t kHugePageBytes = uintptr_t{2} << 20;  // a transparent huge page

// Advises the whole 2 MiB pages inside the vector's capacity (nothing for smaller arrays).
template <typename T, typename A>
void AdviseHugePages(const std::vector<T, A>& v) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  const auto begin = reinterpret_cast<uintptr_t>(v.data());
  const uintptr_t end = begin + v.capacity() * sizeof(T);
  const uintptr_t first = (begin + kHugePageBytes - 1) & ~(kHugePageBytes - 1);
  const uintptr_t last = end & ~(kHugePageBytes - 1);
  // Advice only: where the kernel refuses (no THP, an old kernel) the pages stay small.
  if (last > first) ::madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
#else
  (void)v;
#endif
}

// The pages under a vector's capacity, for PrefaultForWriting.
struct PageSpan {
  uintptr_t first = 0, last = 0;  // page-aligned; first == last: none
};
template <typename T, typename A>
PageSpan PagesOf(const std::vector<T, A>& v) {
  const auto begin = reinterpret_cast<uintptr_t>(v.data());
  const uintptr_t end = begin + v.capacity() * sizeof(T);
  if (end == begin) return {};
  return {begin & ~(kPageBytes - 1), (end + kPageBytes - 1) & ~(kPageBytes - 1)};
}

// PrefaultForWriting's pieces of `spans`, in order: each span cut at the 2 MiB boundaries that
// leave pieces of at most `piece` bytes (a multiple of 2 MiB).
inline std::vector<PageSpan> PrefaultPieces(const std::vector<PageSpan>& spans, uintptr_t piece) {
  std::vector<PageSpan> pieces;
  for (const PageSpan& span : spans) {
    for (uintptr_t at = span.first; at < span.last;) {
      const uintptr_t end = std::min(span.last, (at + piece) & ~(kHugePageBytes - 1));
      pieces.push_back({at, end});
      at = end;
    }
  }
  return pieces;
}

// Faults in every page of `spans` at once (MADV_POPULATE_WRITE, Linux 5.14), for arrays about to
// be written whole: one system call a piece instead of a fault a page, which on a virtual machine
// costs several µs each (the fit data's 4 KiB pages at the edges of the huge ones; with the arrays
// also no longer zeroed, `phongfit check` of a 1e6-row .npz took 7897 page faults before and 2127
// after, perf stat). The pieces, of 16 MiB cut at huge-page boundaries (no huge page of a span
// is split between two threads), are spread over `num_threads` threads: the kernel clears each page
// it hands out, and where the host has taken back the memory a process freed (free page reporting:
// on this virtual machine, memory freed a few seconds earlier), each page costs the host a fault
// too. Reading a 1e7-row .npz into the fit's arrays on such memory (bench/data_path.py --pause 6,
// two runs) took 1.27–1.53 s with its 670 MB faulted in on one thread and 0.99–1.06 s on two; 0.58
// and 0.56 s where the guest still held the memory (bench/prefault_bench times this alone).
// The pages are committed now, so only for capacities that will be used; where the kernel
// refuses, the writes fault as before.
inline void PrefaultForWriting(const std::vector<PageSpan>& spans, int num_threads) {
#if defined(__linux__) && defined(MADV_POPULATE_WRITE)
  const std::vector<PageSpan> pieces = PrefaultPieces(spans, uintptr_t{16} << 20);
  ParallelFor(pieces.size(), num_threads, [&](size_t i) {
    ::madvise(reinterpret_cast<void*>(pieces[i].first), pieces[i].last - pieces[i].first,
              MADV_POPULATE_WRITE);
  });
#else
  (void)spans;
  (void)num_threads;
#endif
}
template <typename T, typename A>
void PrefaultForWriting(const std::vector<T, A>& v, int num_threads) {
  PrefaultForWriting(std::vector<PageSpan>{PagesOf(v)}, num_threads);
}

}  // namespace phongfit

#endif  // PHONGFIT_SRC_UTIL_HUGE_PAGES_H_

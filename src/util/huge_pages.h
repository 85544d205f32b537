// Large arrays backed by transparent huge pages where the kernel offers them on request
// (/sys/kernel/mm/transparent_hugepage/enabled = madvise, Debian's default): the fit data of 1e6
// samples are 60 MB, 15000 page faults of 4 KiB (measured: a quarter of reading a 1e6-row .npz,
// on a virtual machine where a fault costs several µs) and 30 of 2 MiB. Only address space is
// advised: pages are still allocated when first written, so the peak memory is unchanged but for
// the last, partly used huge page of each array.
#ifndef PHONGFIT_SRC_UTIL_HUGE_PAGES_H_
#define PHONGFIT_SRC_UTIL_HUGE_PAGES_H_

#include <cstddef>
#include <cstdint>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace phongfit {

// Advises the whole 2 MiB pages inside the vector's capacity (nothing for smaller arrays).
template <typename T, typename A>
void AdviseHugePages(const std::vector<T, A>& v) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr uintptr_t kHugePage = uintptr_t{2} << 20;
  const auto begin = reinterpret_cast<uintptr_t>(v.data());
  const uintptr_t end = begin + v.capacity() * sizeof(T);
  const uintptr_t first = (begin + kHugePage - 1) & ~(kHugePage - 1), last = end & ~(kHugePage - 1);
  // Advice only: where the kernel refuses (no THP, an old kernel) the pages stay small.
  if (last > first) ::madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
#else
  (void)v;
#endif
}

// Faults in every page of the vector's capacity at once (MADV_POPULATE_WRITE, Linux 5.14), for an
// array about to be written whole: one system call instead of a fault a page, which on a virtual
// machine costs several µs each (the fit data's 4 KiB pages at the edges of the huge ones; with
// the arrays also no longer zeroed, `phongfit check` of a 1e6-row .npz took 7897 page faults
// before and 2127 after, perf stat). The pages are committed now, so only for capacities that
// will be used; where the kernel refuses, the writes fault as before.
template <typename T, typename A>
void PrefaultForWriting(const std::vector<T, A>& v) {
#if defined(__linux__) && defined(MADV_POPULATE_WRITE)
  constexpr uintptr_t kPage = 4096;
  const auto begin = reinterpret_cast<uintptr_t>(v.data());
  const uintptr_t end = begin + v.capacity() * sizeof(T);
  const uintptr_t first = begin & ~(kPage - 1), last = (end + kPage - 1) & ~(kPage - 1);
  if (last > first) ::madvise(reinterpret_cast<void*>(first), last - first, MADV_POPULATE_WRITE);
#else
  (void)v;
#endif
}

}  // namespace phongfit

#endif  // PHONGFIT_SRC_UTIL_HUGE_PAGES_H_

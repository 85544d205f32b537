// The two parallel loops phongfit runs, on std::thread (no pool: every loop is long enough that
// starting its threads is noise).
// - ForEachChunk, for reductions: chunk k always covers the same items, whatever the number of
//   threads, so per-chunk partial sums reduced in chunk order give the same bits on every run and
//   for every thread count.
// - ParallelFor, for independent jobs of uneven cost (images, scenes): each thread takes the next
//   item as it finishes one, and an exception is rethrown for the lowest item that threw, so what
//   a user sees does not depend on the threads' timing.
#ifndef PHONGFIT_UTIL_PARALLEL_H_
#define PHONGFIT_UTIL_PARALLEL_H_

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <thread>
#include <vector>

namespace phongfit {

// `requested` threads, or as many as the machine has where it is 0 (or less).
// The chunk of the fit's sums over samples (fit/sample_cost.cc, fit/uncertainty_sums.cc): large
// enough that a thread's start-up is negligible, small enough that two cores get balanced work
// from 1e5 samples up. One size for every such sum, so that chunk k is the same samples in each.
constexpr size_t kSampleChunkSize = 16384;

inline int ResolveThreadCount(int requested) {
  if (requested > 0) return requested;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

// Calls fn(chunk, begin, end) for every chunk [k·chunk_size, min((k+1)·chunk_size, n)), spread
// over up to `num_threads` threads (the calling thread is one of them).
template <typename Fn>
void ForEachChunk(size_t n, size_t chunk_size, int num_threads, const Fn& fn) {
  const size_t num_chunks = (n + chunk_size - 1) / chunk_size;
  const size_t num_workers = std::min<size_t>(std::max(1, num_threads), num_chunks);
  auto work = [&](size_t worker) {
    for (size_t k = worker; k < num_chunks; k += num_workers) {
      fn(k, k * chunk_size, std::min(n, (k + 1) * chunk_size));
    }
  };
  std::vector<std::thread> threads;
  threads.reserve(num_workers > 0 ? num_workers - 1 : 0);
  for (size_t t = 1; t < num_workers; ++t) threads.emplace_back(work, t);
  if (num_workers > 0) work(0);
  for (std::thread& thread : threads) thread.join();
}

// Calls fn(i) for i in [0, n) on up to ResolveThreadCount(num_threads) threads (the calling
// thread is one of them), then rethrows the exception of the lowest i that threw.
template <typename Fn>
void ParallelFor(size_t n, int num_threads, const Fn& fn) {
  const size_t workers = std::min<size_t>(n, ResolveThreadCount(num_threads));
  std::vector<std::exception_ptr> errors(n);
  std::atomic<size_t> next{0};
  auto work = [&] {
    for (size_t i = next++; i < n; i = next++) {
      try {
        fn(i);
      } catch (...) {
        errors[i] = std::current_exception();
      }
    }
  };
  std::vector<std::thread> threads;
  for (size_t t = 1; t < workers; ++t) threads.emplace_back(work);
  if (workers > 0) work();
  for (std::thread& thread : threads) thread.join();
  for (const std::exception_ptr& error : errors) {
    if (error) std::rethrow_exception(error);
  }
}

}  // namespace phongfit

#endif  // PHONGFIT_UTIL_PARALLEL_H_

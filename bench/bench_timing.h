// Timing helpers shared by the benchmarks that time themselves (not Google Benchmark's).
#ifndef PHONGFIT_BENCH_BENCH_TIMING_H_
#define PHONGFIT_BENCH_BENCH_TIMING_H_

#include <algorithm>
#include <chrono>
#include <ctime>
#include <vector>

namespace phongfit::bench {

inline double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The wall seconds fn() takes.
template <typename Fn>
double Seconds(const Fn& fn) {
  const auto began = std::chrono::steady_clock::now();
  fn();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();
}

// The process's CPU seconds (every thread's): on a machine shared with other work the wall time
// depends on the others' load, the CPU time much less.
inline double CpuSeconds() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

}  // namespace phongfit::bench

#endif  // PHONGFIT_BENCH_BENCH_TIMING_H_

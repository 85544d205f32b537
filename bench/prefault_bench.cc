// Faulting in fresh memory, as the fit data's arrays are before a file is read into them
// (PrefaultForWriting, src/util/huge_pages.h):
//   prefault_bench [--megabytes 600] [--threads 1 2 4] [--repeats 3] [--pause 6]
// For each thread count, interleaved, --repeats times: an array of --megabytes advised for huge
// pages and faulted in with PrefaultForWriting on that many threads, then freed. Prints the wall
// seconds of each run and their median. --pause sleeps before each run: on a virtual machine whose
// host takes back the memory a guest frees (free page reporting), every page then costs the host
// a fault as well; with --pause 0 the runs reuse memory the guest still holds.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "bench_timing.h"
#include "util/huge_pages.h"

namespace phongfit {
namespace {

int Run(size_t megabytes, const std::vector<int>& threads, int repeats, double pause) {
  std::vector<std::vector<double>> seconds(threads.size());
  for (int r = 0; r < repeats; ++r) {
    for (size_t t = 0; t < threads.size(); ++t) {
      std::this_thread::sleep_for(std::chrono::duration<double>(pause));
      std::vector<char> bytes;
      bytes.reserve(megabytes << 20);
      AdviseHugePages(bytes);
      seconds[t].push_back(bench::Seconds([&] { PrefaultForWriting(bytes, threads[t]); }));
    }
  }
  std::printf("| MB | threads | pause s | runs s | median s |\n|---:|---:|---:|---|---:|\n");
  for (size_t t = 0; t < threads.size(); ++t) {
    std::string runs;
    for (double s : seconds[t]) {
      char cell[32];
      std::snprintf(cell, sizeof cell, "%s%.3f", runs.empty() ? "" : ", ", s);
      runs += cell;
    }
    std::printf("| %zu | %d | %g | %s | %.3f |\n", megabytes, threads[t], pause, runs.c_str(),
                bench::Median(seconds[t]));
  }
  return 0;
}

}  // namespace
}  // namespace phongfit

int main(int argc, char** argv) {
  CLI::App app{"Faulting in fresh memory on several threads"};
  size_t megabytes = 600;
  std::vector<int> threads{1, 2, 4};
  int repeats = 3;
  double pause = 6.0;
  app.add_option("--megabytes", megabytes, "the array's size (MiB)")->check(CLI::Range(1, 65536));
  app.add_option("--threads", threads, "thread counts")->check(CLI::PositiveNumber);
  app.add_option("--repeats", repeats, "runs of each thread count")->check(CLI::PositiveNumber);
  app.add_option("--pause", pause, "seconds to sleep before each run")
      ->check(CLI::NonNegativeNumber);
  CLI11_PARSE(app, argc, argv);
  return phongfit::Run(megabytes, threads, repeats, pause);
}

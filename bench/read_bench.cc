// Reading samples, CSV against .npz, the stages `phongfit fit` runs before its solve:
//   read_bench --scene S --csv F.csv --npz F.npz [--threads 0 1] [--repeats 5]
// The same rows as a CSV and as an .npz (e.g. `phongfit synth -o` of both). For each file and
// thread count, interleaved (a loaded machine slows every configuration alike), the medians over
// --repeats runs of: reading alone (every row parsed and checked, handed to a sink that keeps
// nothing) and reading into the fit's arrays (FitDataBuilder, Blinn-Phong, as `phongfit fit`
// does), wall and CPU seconds. The page cache holds both files after the first run: the figures
// are of parsing and building, not of the disk.
#include <CLI/CLI.hpp>
#include <array>
#include <cstdio>
#include <string>
#include <vector>

#include "bench_timing.h"
#include "phongfit/core/error.h"
#include "phongfit/core/samples.h"
#include "phongfit/core/scene.h"
#include "phongfit/fit/fit_data.h"

namespace phongfit {
namespace {

using bench::CpuSeconds;
using bench::Median;

// Keeps nothing but a count and a sum of the values (so that no read can be left out).
class DiscardingSink : public SampleSink {
 public:
  void Begin(size_t, bool, bool) override {}
  void Add(const SampleRow& row) override {
    ++rows;
    sum += row.value[0];
  }
  void AddBatch(const SampleRow* r, size_t n) override {
    for (size_t i = 0; i < n; ++i) sum += r[i].value[0];
    rows += n;
  }
  size_t rows = 0;
  double sum = 0.0;
};

struct Times {
  std::vector<double> wall, cpu;
  void Add(double w, double c) {
    wall.push_back(w);
    cpu.push_back(c);
  }
};

int Run(const std::string& scene_path, const std::vector<std::string>& files,
        const std::vector<int>& threads, int repeats) {
  const Scene scene = ReadScene(scene_path);
  const size_t num_lights = scene.lights.size();
  // [file][thread count][0: read alone, 1: read and build]
  std::vector<std::vector<std::array<Times, 2>>> times(
      files.size(), std::vector<std::array<Times, 2>>(threads.size()));
  std::vector<size_t> rows(files.size(), 0);
  for (int r = 0; r < repeats; ++r) {
    for (size_t f = 0; f < files.size(); ++f) {
      for (size_t t = 0; t < threads.size(); ++t) {
        double cpu = CpuSeconds();
        DiscardingSink sink;
        double wall =
            bench::Seconds([&] { ReadSamples(files[f], num_lights, &sink, nullptr, threads[t]); });
        times[f][t][0].Add(wall, CpuSeconds() - cpu);
        rows[f] = sink.rows;
        cpu = CpuSeconds();
        size_t built = 0;
        wall = bench::Seconds([&] {
          FitDataBuilder builder(scene, ShadingModel::kBlinnPhong);
          ReadSamples(files[f], num_lights, &builder, nullptr, threads[t]);
          built = builder.Finish().size();
        });
        times[f][t][1].Add(wall, CpuSeconds() - cpu);
        if (built != sink.rows) {
          std::fprintf(stderr, "%s: %zu rows read, %zu built\n", files[f].c_str(), sink.rows,
                       built);
          return 1;
        }
      }
    }
  }
  std::printf("| file | rows | threads | read s (CPU s) | read + build s (CPU s) | build s |\n");
  std::printf("|---|---:|---:|---:|---:|---:|\n");
  for (size_t f = 0; f < files.size(); ++f) {
    for (size_t t = 0; t < threads.size(); ++t) {
      const std::array<Times, 2>& x = times[f][t];
      std::printf("| %s | %zu | %d | %.3f (%.3f) | %.3f (%.3f) | %.3f |\n", files[f].c_str(),
                  rows[f], threads[t], Median(x[0].wall), Median(x[0].cpu), Median(x[1].wall),
                  Median(x[1].cpu), Median(x[1].wall) - Median(x[0].wall));
    }
  }
  return 0;
}

}  // namespace
}  // namespace phongfit

int main(int argc, char** argv) {
  CLI::App app{"Reading samples, CSV against .npz"};
  std::string scene, csv, npz;
  std::vector<int> threads{0, 1};
  int repeats = 5;
  app.add_option("--scene", scene, "the samples' scene (its lights)")->required();
  app.add_option("--csv", csv, "the rows as a CSV")->required();
  app.add_option("--npz", npz, "the same rows as an .npz")->required();
  app.add_option("--threads", threads, "thread counts (0: every core)");
  app.add_option("--repeats", repeats, "runs of each configuration")->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  try {
    return phongfit::Run(scene, {csv, npz}, threads, repeats);
  } catch (const phongfit::InputError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
}

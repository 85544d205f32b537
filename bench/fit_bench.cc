// One fit of synthetic data, measured: `fit_bench --config C --n N` prints one CSV row with the
// solve time, the end-to-end time (synthesis excluded), the process's peak memory, iterations,
// the final cost and every parameter's error against the truth. bench/run_bench.py runs it once
// per configuration and size (a process each, so that peak memory is the configuration's own)
// and fits the same data with scipy side by side.
//
// Configurations:
//   streaming       the tool's fit (search + Levenberg-Marquardt on the streamed normal
//                   equations), all cores
//   streaming-1t    the same on one thread
//   streaming-fast  the same with looser tolerances (function 1e-8, parameter 1e-6)
//   streaming-user-gauge
//                   the same with every iteration in the user's attenuation gauge (a = 1)
//                   instead of the centred one (FitOptions::centred_attenuation)
//   autodiff        plain Ceres: autodiff, 100 samples a residual block, dense normal Cholesky,
//                   2 threads, from the streaming fit's start (see fit/autodiff_fit.h)
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "autodiff_fit.h"
#include "bench_data.h"
#include "initialize.h"
#include "phongfit/fit/fit.h"

namespace phongfit::bench {
namespace {

double PeakMegabytes() {
  rusage usage;
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;  // ru_maxrss is in KiB on Linux
}

// Writes the data and the start for bench/scipy_fit.py: a raw little-endian file of float64
// columns n_dot_l, spec_base, distance, r, g, b (n each), and a JSON sidecar.
void ExportData(const FitData& data, const ParameterPlan& plan,
                const std::array<double, kNumParameters>& start, const std::string& path) {
  std::ofstream out(path, std::ios::binary);
  auto column = [&](auto get) {
    std::vector<double> v(data.size());
    for (size_t i = 0; i < data.size(); ++i) v[i] = get(i);
    out.write(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(double));
  };
  column([&](size_t i) { return data.n_dot_l[i]; });
  column([&](size_t i) { return data.spec_base[i]; });
  column([&](size_t i) { return data.distance[i]; });
  for (int c = 0; c < 3; ++c) column([&](size_t i) { return data.observed[i][c]; });
  nlohmann::json meta;
  meta["n"] = data.size();
  meta["ambient"] = data.lighting[0].ambient;
  meta["diffuse"] = data.lighting[0].diffuse;
  meta["specular"] = data.lighting[0].specular;
  meta["start"] = start;
  meta["free"] = plan.FreeIndices();
  std::ofstream(path + ".json") << meta.dump(2);
}

int Main(int argc, char** argv) {
  CLI::App app{"phongfit fit benchmark: one configuration, one size"};
  std::string config = "streaming", export_path;
  double n = 1e5, noise = 0.01;
  uint64_t seed = 1;
  bool header = false;
  app.add_option("--config", config)
      ->check(CLI::IsMember(
          {"streaming", "streaming-1t", "streaming-fast", "streaming-user-gauge", "autodiff"}));
  app.add_option("--n", n, "samples");
  app.add_option("--noise", noise, "relative noise");
  app.add_option("--seed", seed);
  app.add_option("--export", export_path, "write the data and start for scipy_fit.py");
  app.add_flag("--header", header, "print the CSV header first");
  CLI11_PARSE(app, argc, argv);

  const Scene scene = BenchScene();
  const Material truth = BenchMaterial();
  const FitData data = MakeBenchData(scene, truth, static_cast<size_t>(n), noise, seed);

  FitOptions options;
  options.trace = std::getenv("PHONGFIT_TRACE") != nullptr;  // each stage's seconds (README)
  if (config == "streaming-1t") options.num_threads = 1;
  if (config == "streaming-user-gauge") options.centred_attenuation = false;
  if (config == "streaming-fast") {
    options.function_tolerance = 1e-8;
    options.parameter_tolerance = 1e-6;
  }
  const auto start = std::chrono::steady_clock::now();
  std::array<double, kNumParameters> theta{};
  double solve_seconds = 0.0, cost = 0.0;
  int iterations = 0;
  std::vector<std::pair<int, std::string>> fixed;  // by the fit's rules, for --export
  if (config == "autodiff") {
    const ParameterPlan plan = PlanParameters(data, options);
    theta = FindInitialGuess(data, plan).theta;
    const auto solve_start = std::chrono::steady_clock::now();
    AutodiffFitOptions autodiff;
    autodiff.samples_per_block = 100;
    autodiff.num_threads = 2;
    autodiff.linear_solver = ceres::DENSE_NORMAL_CHOLESKY;
    cost = FitMaterialAutodiff(data, plan, options, autodiff, &theta, &iterations);
    solve_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - solve_start).count();
  } else {
    const FitResult result = FitMaterial(data, options);
    theta = MaterialToTheta(result.material);
    solve_seconds = result.seconds;
    cost = result.cost;
    iterations = result.iterations;
    fixed = result.fixed;
  }
  const double total_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  if (!export_path.empty()) {
    // The problem the fit solved in the end: with what its rules held (b or c at 0 where the
    // data cannot tell them from 0, issue 5), so that scipy solves the same one.
    ParameterPlan plan = PlanParameters(data, options);
    for (const auto& [index, why] : fixed) plan.Fix(index, theta[index], why);
    ExportData(data, plan, FindInitialGuess(data, plan).theta, export_path);
  }

  const auto truth_theta = MaterialToTheta(truth);
  if (header) {
    std::printf("config,n,solve_s,total_s,peak_mb,iterations,cost");
    for (int i = 0; i < kNumParameters; ++i) std::printf(",err_%s", ParameterName(i).c_str());
    std::printf("\n");
  }
  std::printf("%s,%.0f,%.6f,%.6f,%.1f,%d,%.17g", config.c_str(), n, solve_seconds, total_seconds,
              PeakMegabytes(), iterations, cost);
  for (int i = 0; i < kNumParameters; ++i) {
    // Shininess as s, not log s; relative errors except for exact zeros.
    double f = theta[i], t = truth_theta[i];
    if (i == kLogShininess) f = std::exp(f), t = std::exp(t);
    std::printf(",%.3e", t != 0.0 ? (f - t) / t : f - t);
  }
  std::printf("\n");
  return 0;
}

}  // namespace
}  // namespace phongfit::bench

int main(int argc, char** argv) { return phongfit::bench::Main(argc, argv); }

// One pass of the fit over the samples (fit/sample_cost.h Accumulate): the cost alone, and the
// cost with JᵀJ and Jᵀr, per thread count. This is what each Levenberg-Marquardt iteration costs.
#include <benchmark/benchmark.h>

#include "bench_data.h"
#include "phongfit/fit/fit.h"
#include "sample_cost.h"

namespace phongfit::bench {
namespace {

const FitData& Data() {
  static const FitData data = MakeBenchData(BenchScene(), BenchMaterial(), 1000000, 0.01, 1);
  return data;
}

void BM_Accumulate(benchmark::State& state) {
  const FitData& data = Data();
  const bool with_jacobian = state.range(0) != 0;
  const int threads = static_cast<int>(state.range(1));
  const auto theta = MaterialToTheta(BenchMaterial());
  NormalEquations sums;
  for (auto _ : state) {
    Accumulate(data, theta.data(), nullptr, with_jacobian, threads, &sums);
    benchmark::DoNotOptimize(sums.cost);
  }
  state.SetItemsProcessed(state.iterations() * data.size());
}

BENCHMARK(BM_Accumulate)
    ->ArgNames({"jacobian", "threads"})
    ->ArgsProduct({{0, 1}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace phongfit::bench

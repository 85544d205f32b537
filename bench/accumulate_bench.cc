// One pass of the fit over the samples (fit/sample_cost.h Accumulate): the cost alone, the cost
// with JᵀJ and Jᵀr, and (jacobian:2) with the exact Hessian's second-order term as well, per
// thread count. This is what each Levenberg-Marquardt iteration costs.
#include <benchmark/benchmark.h>

#include <cmath>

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
  const bool with_jacobian = state.range(0) != 0, second_order = state.range(0) == 2;
  const int threads = static_cast<int>(state.range(1));
  const auto theta = MaterialToTheta(BenchMaterial());
  NormalEquations sums;
  for (auto _ : state) {
    Accumulate(data, theta.data(), 0.0, nullptr, with_jacobian, threads, &sums, second_order);
    benchmark::DoNotOptimize(sums.cost);
  }
  state.SetItemsProcessed(state.iterations() * data.size());
}

BENCHMARK(BM_Accumulate)
    ->ArgNames({"jacobian", "threads"})
    ->ArgsProduct({{0, 1, 2}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// One thread, with the Jacobian, at the benchmark's shininess (40) and at a DiLiGenT-like 2000
// (most samples' spec^s underflows to 0 there), plain least squares and Huber (scale 0.01).
void BM_AccumulateShininessLoss(benchmark::State& state) {
  const FitData& data = Data();
  auto theta = MaterialToTheta(BenchMaterial());
  theta[kLogShininess] = std::log(static_cast<double>(state.range(0)));
  const ceres::HuberLoss huber(0.01);
  const ceres::LossFunction* loss = state.range(1) != 0 ? &huber : nullptr;
  NormalEquations sums;
  for (auto _ : state) {
    Accumulate(data, theta.data(), loss, /*with_jacobian=*/true, 1, &sums);
    benchmark::DoNotOptimize(sums.cost);
  }
  state.SetItemsProcessed(state.iterations() * data.size());
}

BENCHMARK(BM_AccumulateShininessLoss)
    ->ArgNames({"shininess", "huber"})
    ->ArgsProduct({{40, 2000}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace phongfit::bench

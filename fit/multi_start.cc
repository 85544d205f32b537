#include "multi_start.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <utility>
#include <vector>

#include "sample_cost.h"
#include "solve.h"

namespace phongfit {

// See multi_start.h.
std::array<double, kNumParameters> ChooseStart(const FitData& data, const ParameterPlan& plan,
                                               const InitialGuess& guess, const FitOptions& options,
                                               int num_threads) {
  if (!options.multi_start || guess.alternatives.empty() || !plan.free[kLogShininess]) {
    return guess.theta;
  }
  constexpr size_t kSolvedWhole = 8192;
  std::optional<FitData> subset;
  if (data.size() > kSolvedWhole) subset = PresolveSubset(data, 1024, 4096);
  const FitData& on = subset ? *subset : data;
  std::vector<std::array<double, kNumParameters>> candidates{guess.theta};
  for (const auto& alternative : guess.alternatives) {
    const bool tried = std::any_of(candidates.begin(), candidates.end(), [&](const auto& c) {
      return std::abs(c[kLogShininess] - alternative[kLogShininess]) < std::log(10.0) / 4.0;
    });
    if (!tried) candidates.push_back(alternative);
  }
  // Enough to reach a basin's floor, not to converge in it: the full solve follows.
  FitOptions quick = options;
  quick.max_iterations = std::min(options.max_iterations, 10);
  std::array<double, kNumParameters> best = guess.theta;
  double best_cost = INFINITY;
  // At most a few thousand samples: one thread, whose passes cost less than starting two.
  const int threads = on.size() <= 8192 ? 1 : num_threads;
  const auto cost_at = [&](const std::array<double, kNumParameters>& theta) -> double {
    if (!std::all_of(theta.begin(), theta.end(), [](double x) { return std::isfinite(x); })) {
      return INFINITY;
    }
    NormalEquations sums;
    Accumulate(on, theta.data(), nullptr, false, threads, &sums);
    return sums.cost;
  };
  // Every start with s held; the two best then with s free (a start whose s-held cost is far
  // behind is in no better basin once s moves: measured over the random scenes, the winner was
  // always among the two best), and the search's best point too, wherever it ranks: ten
  // iterations with s held do not always reach a basin's floor, and where a few samples see a
  // narrow highlight every held cost is the misfit of the rest, within 25% of each other
  // (measured: random scene 121004191, the search's s = 12922 third of seven, the two freed went
  // to s = 0.36 and 4e5, the truth 35373).
  std::vector<std::pair<double, std::array<double, kNumParameters>>> held_fits;
  for (const std::array<double, kNumParameters>& start : candidates) {
    std::array<double, kNumParameters> theta = start;
    FitResult scratch;
    scratch.initial_cost = NAN;
    ParameterPlan held = plan;
    held.Fix(kLogShininess, start[kLogShininess], "");
    Solve(on, held, nullptr, quick, threads, &theta, &scratch, /*search_on_bounds=*/false);
    held_fits.emplace_back(cost_at(theta), theta);
  }
  // held_fits[0] is the search's best (candidates[0]); it is freed whatever its rank.
  const std::array<double, kNumParameters> search_fit = held_fits[0].second;
  std::sort(held_fits.begin(), held_fits.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  constexpr size_t kFreed = 2;
  std::vector<std::array<double, kNumParameters>> freed;
  for (size_t k = 0; k < std::min(kFreed, held_fits.size()); ++k)
    freed.push_back(held_fits[k].second);
  if (std::none_of(freed.begin(), freed.end(), [&](const auto& f) { return f == search_fit; })) {
    freed.push_back(search_fit);
  }
  for (const std::array<double, kNumParameters>& from : freed) {
    std::array<double, kNumParameters> theta = from;
    FitResult scratch;
    scratch.initial_cost = NAN;
    Solve(on, plan, nullptr, quick, threads, &theta, &scratch, /*search_on_bounds=*/false);
    const double cost = cost_at(theta);
    if (options.trace) {
      std::fprintf(stderr, "phongfit trace: start s = %.6g → s = %.6g: cost %.6g\n",
                   std::exp(from[kLogShininess]), std::exp(theta[kLogShininess]), cost);
    }
    if (cost < best_cost) best_cost = cost, best = theta;
  }
  return best;
}

}  // namespace phongfit

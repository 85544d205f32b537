#include "varying/start.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

#include "parameter_plan.h"
#include "varying/pixel_choice.h"
#include "varying/shared_solve.h"

namespace phongfit::varying {

namespace {

// The free linear shared parameters (ka, ks): at a given s and attenuation the projected cost
// is a quadratic in them (with the pixels' values eliminated), so one Gauss-Newton step puts them
// at their least squares.
std::vector<int> LinearShared(const std::vector<int>& free) {
  std::vector<int> linear;
  for (int k : free) {
    if (k < kLogShininess) linear.push_back(k);
  }
  return linear;
}

// The projected cost's profile at `*at`'s s and attenuation: the `linear` entries of `*at` (from
// LinearShared) set to their least squares for them (one Gauss-Newton step from `*at`'s, which
// is exact for them, then held ≥ 0), and the cost there (INFINITY where not finite).
double ProfileCost(const PixelFitData& input, const PixelIndex& index,
                   const std::vector<int>& linear, const Projection& projection, int num_threads,
                   std::array<double, kNumParameters>* at) {
  ProjectedSums sums;
  ProjectAll(input, index, at->data(), projection, num_threads, &sums, nullptr);
  if (!linear.empty()) {
    const int n = static_cast<int>(linear.size());
    Eigen::MatrixXd h(n, n);
    Eigen::VectorXd g(n);
    for (int a = 0; a < n; ++a) {
      g(a) = sums.jtr(linear[a]);
      for (int b = 0; b < n; ++b) h(a, b) = sums.jtj(linear[a], linear[b]);
    }
    // A singular block (a ks no sample's highlight moves at this s) leaves those entries.
    const Eigen::VectorXd step = h.completeOrthogonalDecomposition().solve(-g);
    for (int a = 0; a < n && step.allFinite(); ++a) {
      (*at)[linear[a]] = std::max((*at)[linear[a]] + step(a), 0.0);
    }
    ProjectAll(input, index, at->data(), projection, num_threads, &sums, nullptr);
  }
  return std::isfinite(sums.cost) ? sums.cost : INFINITY;
}

// The projected cost over a grid of shininesses, four a decade over 1 … 1e6 (the uniform fit's
// search's, initialize.h), each with the linear shared parameters (ka, ks) at their least squares
// for it (ProfileCost), the attenuation at `theta`'s. Returns the grid's local minima, at most
// kMaxProfileStarts of them, the lowest first.
std::vector<double> ProfileMinima(const PixelFitData& input, const PixelIndex& index,
                                  const std::vector<int>& free, const Rgb& fallback,
                                  int num_threads,
                                  const std::array<double, kNumParameters>& theta) {
  constexpr int kMaxProfileStarts = 3;
  constexpr int kProfilePerDecade = 4;
  const std::vector<int> linear = LinearShared(free);
  const Projection projection{fallback, {}, {}, {}};
  std::vector<double> grid, cost;
  for (int k = 0; k <= 6 * kProfilePerDecade; ++k) {
    std::array<double, kNumParameters> at = theta;
    at[kLogShininess] = std::log(10.0) * k / kProfilePerDecade;
    cost.push_back(ProfileCost(input, index, linear, projection, num_threads, &at));
    grid.push_back(at[kLogShininess]);
  }
  std::vector<std::pair<double, double>> minima;  // (cost, log s)
  for (size_t k = 0; k < grid.size(); ++k) {
    const bool below_left = k == 0 || cost[k] < cost[k - 1];
    const bool below_right = k + 1 == grid.size() || cost[k] <= cost[k + 1];
    if (below_left && below_right && std::isfinite(cost[k])) minima.emplace_back(cost[k], grid[k]);
  }
  std::sort(minima.begin(), minima.end());
  std::vector<double> out;
  for (size_t k = 0; k < minima.size() && k < kMaxProfileStarts; ++k)
    out.push_back(minima[k].second);
  return out;
}

// The minimum in t = log s of the profile (ProfileCost) at `*theta`'s attenuation, within
// `half_width` of `*theta`'s t: a scan of kRefineCells cells, then golden sections of the best
// point's two cells down to kRefineTolerance. `*theta` is moved there (t and the linear shared
// parameters) where that is below `cost`; returns the cost `*theta` then has.
//
// Why: where few samples show a narrow highlight, and those in its tail (lobe 1e-4 … 1e-6 of its
// peak), the shared ks that fits them grows as (N·H)^−s, by e^8 … e^14 per unit of log s, and
// the projected cost's valley in (ks, t) is that curved. Levenberg-Marquardt over ks and t
// together crawls along it: its linear model of ks·(N·H)^s holds only for steps in t far below
// 1/8, and where an attenuation coefficient rests on its bound 0 the box's projection of each step
// also drops the part the model counted on (its ratio of actual to predicted decrease stays at
// 0.1 … 0.2 for steps of 1e-10). Measured on two random noise-free scenes (seeds 7000199 and
// 8000129: 2 highlight samples, b or c truly 0): the multi-start's best start ended at s = 3162
// (truth 3902) and 20308 (truth 17395), and the solve from there stopped on its function tolerance
// at 1e-16 … 1e-14 of the values' cost, s 20% off, its standard error claiming 0.3% and 1%. With
// ks eliminated the profile in t alone is straight: its minimum is within 1e-4 of the truth's,
// and the solve from there ends at the truth to 1e-6 (the second only with SolveProjected's
// active set: without it, c = 0 on its bound, it stopped with s 1.6e-4 off, 43 standard errors).
double RefineProfileMinimum(const PixelFitData& input, const PixelIndex& index,
                            const std::vector<int>& free, const Projection& projection,
                            int num_threads, double half_width, double cost,
                            std::array<double, kNumParameters>* theta) {
  // 8 cells over the window (scan points an eighth of a decade apart at 2 starts a decade): a
  // narrow basin of the profile inside the window is not stepped over.
  constexpr int kRefineCells = 8;
  // In log s: a relative change of 1e-4 in s, far below the step Levenberg-Marquardt then takes
  // reliably (its linear model holds for |Δt·s·log(N·H)| ≪ 1, s·log(N·H) ≥ −14 where a lobe
  // above 1e-6 of its peak is seen).
  constexpr double kRefineTolerance = 1e-4;
  const std::vector<int> linear = LinearShared(free);
  const double lo = std::log(kMinShininess), hi = std::log(kMaxShininess);
  const double t0 = (*theta)[kLogShininess];
  auto profile = [&](double t, std::array<double, kNumParameters>* at) {
    *at = *theta;
    (*at)[kLogShininess] = std::clamp(t, lo, hi);  // within the box the solve keeps s in
    return ProfileCost(input, index, linear, projection, num_threads, at);
  };
  std::array<double, kNumParameters> at;
  double best_cost = INFINITY, best_t = t0;
  const double cell = 2.0 * half_width / kRefineCells;
  for (int k = 0; k <= kRefineCells; ++k) {
    const double t = std::clamp(t0 - half_width + cell * k, lo, hi);
    const double c = profile(t, &at);
    if (c < best_cost) best_cost = c, best_t = t;
  }
  if (!std::isfinite(best_cost)) return cost;
  // Golden sections of [best − cell, best + cell]: the profile is unimodal there wherever the
  // scan resolved its basin.
  const double golden = (std::sqrt(5.0) - 1.0) / 2.0;
  double a = std::max(best_t - cell, lo), b = std::min(best_t + cell, hi);
  double x1 = b - golden * (b - a), x2 = a + golden * (b - a);
  double f1 = profile(x1, &at), f2 = profile(x2, &at);
  while (b - a > kRefineTolerance) {
    if (f1 <= f2) {
      b = x2, x2 = x1, f2 = f1;
      x1 = b - golden * (b - a);
      f1 = profile(x1, &at);
    } else {
      a = x1, x1 = x2, f1 = f2;
      x2 = a + golden * (b - a);
      f2 = profile(x2, &at);
    }
  }
  if (f1 < best_cost) best_cost = f1, best_t = x1;
  if (f2 < best_cost) best_cost = f2, best_t = x2;
  if (!(best_cost < cost)) return cost;
  profile(best_t, &at);
  *theta = at;
  return best_cost;
}

}  // namespace

std::array<double, kNumParameters> ChooseProjectedStart(
    const PixelFitData& input, const PixelIndex& index, const std::vector<int>& free,
    const Rgb& fallback, bool vary_ks, const FitOptions& options, int num_threads,
    const std::array<double, kNumParameters>& uniform_theta, pipeline::StageTrace* trace) {
  const bool fits_shininess = std::find(free.begin(), free.end(), kLogShininess) != free.end();
  if (!fits_shininess || !options.multi_start) return uniform_theta;
  PixelFitData subset_storage;
  PixelIndex subset_index_storage;
  const Subset part =
      PixelSubset(input, index, kMultiStartSamples, &subset_storage, &subset_index_storage);
  const PixelFitData& subset = *part.data;
  const PixelIndex& subset_index = *part.index;
  FitOptions short_solve = options;
  short_solve.max_iterations = 10;  // a basin's depth shows within a few steps
  short_solve.trace = false;
  std::vector<double> starts = {uniform_theta[kLogShininess]};
  // Two a decade, and the profile's local minima: a narrow highlight that few samples see has a
  // basin in s narrower than a decade (measured on random noise-free scenes, one start a decade:
  // s = 3e4, 1.7e4 and 5.5e3 left at the start nearest them, rmse 1e-13 to 2e-8 of the values,
  // called usable; two a decade found the first two, the profile the third). Those starts cost
  // as much on a large set as on a small one (the subset is the same size): on the DiLiGenT ball
  // (1.5e6 samples) 0.38 s, a third of the per-pixel fit, for the same answer to the bit. Above
  // kStartSamples samples the fit keeps one start a decade: a gap where a large set's highlight is
  // seen by one or two samples only, which no test here covers.
  const bool dense = input.data.size() <= kStartSamples;
  const int per_decade = dense ? 2 : 1;
  for (int k = 0; k <= 5 * per_decade; ++k) starts.push_back(std::log(10.0) * k / per_decade);
  if (dense) {
    for (double log_s :
         ProfileMinima(subset, subset_index, free, fallback, num_threads, uniform_theta)) {
      starts.push_back(log_s);
    }
  }
  std::array<double, kNumParameters> best = uniform_theta;
  double best_cost = INFINITY;
  Projection best_projection{fallback, {}, {}, {}};  // the best start's (its pixels' own ks)
  for (double log_s : starts) {
    std::array<double, kNumParameters> theta = uniform_theta;
    theta[kLogShininess] = log_s;
    Projection projection{fallback, {}, {}, {}};
    std::vector<int> start_free = free;
    if (vary_ks) {
      KsChoice choice = ChooseOwnKs(subset, subset_index, theta.data(), fallback, num_threads);
      projection.own_ks = std::move(choice.own);
    }
    std::vector<int> held_s;
    for (int k : start_free) {
      if (k != kLogShininess) held_s.push_back(k);
    }
    SolveOutcome scratch;
    SolveProjected(subset, subset_index, held_s, projection, short_solve, num_threads, false,
                   &theta, &scratch);
    SolveProjected(subset, subset_index, start_free, projection, short_solve, num_threads, false,
                   &theta, &scratch);
    ProjectedSums sums;
    ProjectAll(subset, subset_index, theta.data(), projection, num_threads, &sums, nullptr);
    if (trace != nullptr) {
      char line[160];
      std::snprintf(line, sizeof(line), "start s = %.6g → s = %.6g: cost %.6g", std::exp(log_s),
                    std::exp(theta[kLogShininess]), sums.cost);
      trace->Note(line);
    }
    if (std::isfinite(sums.cost) && sums.cost < best_cost) {
      best_cost = sums.cost, best = theta;
      best_projection = std::move(projection);
    }
  }
  // The best start's minimum in t with ks eliminated (RefineProfileMinimum), within half the
  // starts' spacing.
  const double refined =
      RefineProfileMinimum(subset, subset_index, free, best_projection, num_threads,
                           0.5 * std::log(10.0) / per_decade, best_cost, &best);
  if (trace != nullptr) {
    char line[160];
    std::snprintf(line, sizeof(line), "profile's minimum: s = %.6g: cost %.6g",
                  std::exp(best[kLogShininess]), refined);
    trace->Note(line);
  }
  return best;
}

}  // namespace phongfit::varying

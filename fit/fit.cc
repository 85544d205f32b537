#include "fit.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <numeric>
#include <optional>
#include <tuple>

#include "error.h"
#include "generic_fit.h"
#include "identifiability.h"
#include "initialize.h"
#include "material_io.h"
#include "parallel.h"
#include "sample_cost.h"

namespace phongfit {

namespace {

std::unique_ptr<ceres::LossFunction> MakeLoss(LossType type, double scale) {
  switch (type) {
    case LossType::kHuber:
      return std::make_unique<ceres::HuberLoss>(scale);
    case LossType::kCauchy:
      return std::make_unique<ceres::CauchyLoss>(scale);
    case LossType::kNone:
      break;
  }
  return nullptr;
}

// σ of the residuals at θ from their median absolute value (robust to the outliers a robust loss
// is for): σ = 1.4826·median|r|, exact for Gaussian residuals. Over the first `channels` channels:
// where the channels are tied (1) channels g and b are 0 in the data and in the fit, and their
// residuals, exactly 0, would be two thirds of the median's sample (measured on grey data: σ at
// the 1e-12 floor, every residual down-weighted, Cauchy's kd 4.7× off).
double RobustSigma(const FitData& data, const double* theta, int channels) {
  const double shininess = std::exp(theta[kLogShininess]);
  std::vector<double> abs_residuals;
  abs_residuals.reserve(3 * data.size());
  double rgb[3];
  double scale = 0.0;
  for (size_t i = 0; i < data.size(); ++i) {
    ShadeRgbWithPartials(theta, shininess, data.n_dot_l[i], data.spec_base[i], data.log_spec[i],
                         data.distance[i], data.Directional(i), data.lighting[data.light[i]], rgb,
                         nullptr);
    for (int c = 0; c < channels; ++c) {
      abs_residuals.push_back(std::sqrt(data.Weight(i)) * std::abs(rgb[c] - data.observed[i][c]));
      scale = std::max(scale, std::abs(data.observed[i][c]));
    }
  }
  auto mid = abs_residuals.begin() + abs_residuals.size() / 2;
  std::nth_element(abs_residuals.begin(), mid, abs_residuals.end());
  // A perfect start (noise-free data) has σ = 0, which would make the loss degenerate; a floor
  // at rounding level of the data keeps it a valid, effectively quadratic-then-linear loss.
  return std::max(1.4826 * *mid, 1e-12 * std::max(scale, 1e-300));
}

// Whether a fit without a highlight missed one: the samples nearest the mirror direction (the
// largest specular bases, 1% of the samples and at least 10) under-predicted in some channel by
// more than kMissedHighlight robust standard errors of their mean. Where a few samples see a
// narrow highlight, the local solver can settle in a minimum that gives up the highlight and
// bends the attenuation towards the rest instead (measured on random noise-free scenes: 1 in 150
// such fits, rmse 1e-7 of the values, kd 10⁵ times too large). `why` says by how much.
bool MissedHighlight(const FitData& data, const double* theta, const std::vector<int>& free,
                     int channels, std::string* why) {
  const size_t n = data.size();
  if (n == 0) return false;
  const size_t count = std::min(n, std::max<size_t>(10, n / 100));
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::nth_element(order.begin(), order.begin() + (count - 1), order.end(),
                   [&](size_t i, size_t j) { return data.spec_base[i] > data.spec_base[j]; });
  const double sigma = RobustSigma(data, theta, channels);
  const double shininess = std::exp(theta[kLogShininess]);
  double sum[3] = {0.0, 0.0, 0.0};
  for (size_t k = 0; k < count; ++k) {
    const size_t i = order[k];
    double rgb[3];
    ShadeRgbWithPartials(theta, shininess, data.n_dot_l[i], data.spec_base[i], data.log_spec[i],
                         data.distance[i], data.Directional(i), data.lighting[data.light[i]], rgb,
                         nullptr);
    for (int c = 0; c < 3; ++c)
      sum[c] += std::sqrt(data.Weight(i)) * (data.observed[i][c] - rgb[c]);
  }
  // A t statistic: the mean residual over its standard error σ/√count.
  constexpr double kMissedHighlight = 5.0;
  for (int c = 0; c < 3; ++c) {
    const double t = sum[c] / (sigma * std::sqrt(static_cast<double>(count)));
    if (t > kMissedHighlight) {
      std::string names;
      for (int k : free) names += (names.empty() ? "" : ", ") + ParameterName(k);
      *why = "the fit has no highlight, yet the " + std::to_string(count) +
             " samples nearest the mirror direction are under-predicted by " + FormatShort(t) +
             " standard errors of their mean: a highlight was missed (a local minimum), and " +
             names +
             " fitted without it are biased. Try --fix s=VALUE with a guess of the "
             "shininess";
      return true;
    }
  }
  return false;
}

// Runs Levenberg-Marquardt from `theta` (updated in place) and adds its outcome to `result`.
// The attenuation polynomial is in d − distance_origin (see CentredGauge); with
// `bound_attenuation` false its coefficients b and c have no bounds (they are checked afterwards,
// see Solve).
void SolveWithCeres(const FitData& data, const ParameterPlan& plan, const ceres::LossFunction* loss,
                    const FitOptions& options, int num_threads, bool bound_attenuation,
                    double distance_origin, std::array<double, kNumParameters>* theta,
                    FitResult* result) {
  const std::vector<int> free = plan.FreeIndices();
  if (free.empty()) {
    result->termination = "every parameter is fixed: nothing to fit";
    result->converged = true;
    return;
  }
  std::vector<double> x(free.size());
  for (size_t k = 0; k < free.size(); ++k) x[k] = (*theta)[free[k]];
  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  auto* cost = new SampleCostFunction(data, plan, loss, num_threads, distance_origin);
  problem.AddResidualBlock(cost, nullptr, x.data());
  for (size_t k = 0; k < free.size(); ++k) {
    if (free[k] == kLogShininess) {
      x[k] = std::clamp(x[k], std::log(kMinShininess), std::log(kMaxShininess));
      problem.SetParameterLowerBound(x.data(), k, std::log(kMinShininess));
      problem.SetParameterUpperBound(x.data(), k, std::log(kMaxShininess));
    } else if (bound_attenuation || (free[k] != kAttLinear && free[k] != kAttQuadratic)) {
      // Reflectances and attenuation coefficients are non-negative.
      problem.SetParameterLowerBound(x.data(), k, 0.0);
    }
  }
  ceres::Solver::Options solver_options;
  solver_options.minimizer_type = ceres::TRUST_REGION;
  solver_options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  // The residual Ceres sees has P+1 ≤ 14 entries: a dense QR of it costs nothing.
  solver_options.linear_solver_type = ceres::DENSE_QR;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.function_tolerance = options.function_tolerance;
  solver_options.parameter_tolerance = options.parameter_tolerance;
  solver_options.gradient_tolerance = options.gradient_tolerance;
  solver_options.initial_trust_region_radius = 1e12;
  solver_options.num_threads = 1;  // the cost function runs its own threads
  solver_options.logging_type = ceres::SILENT;
  // Diagnostics for developers: PHONGFIT_TRACE=1 prints Ceres' per-iteration table on standard
  // output (so not together with `-o -`).
  if (std::getenv("PHONGFIT_TRACE")) {
    solver_options.logging_type = ceres::PER_MINIMIZER_ITERATION;
    solver_options.minimizer_progress_to_stdout = true;
  }
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  *theta = cost->FullTheta(x.data());
  // The first solve's start is the fit's: its cost there is the fit's initial cost.
  if (std::isnan(result->initial_cost)) result->initial_cost = summary.initial_cost;
  result->iterations += static_cast<int>(summary.iterations.size()) - 1;
  result->termination = summary.message;
  result->brief_report = summary.BriefReport();
  result->converged = summary.termination_type == ceres::CONVERGENCE && summary.IsSolutionUsable();
}

// The centred attenuation gauge. Over a narrow range of distances (one light, d from 4.4 to 6.4
// say) 1/(a + b·d + c·d²) with a held at 1 is nearly a function of two numbers, its value and
// slope at the distances seen, so kd, ks, b and c trade off along a long, curved valley of the
// cost where Levenberg-Marquardt crawls (measured: 18 iterations at 1e7 samples against 5 at
// 1e6, each step cut short by the bounds). Written around the mean distance d₀,
//   a + b·d + c·d² = A·g(d),  g(d) = 1 + β·(d − d₀) + γ·(d − d₀)²,  A = a + b·d₀ + c·d₀²,
// with kd' = kd/A and ks' = ks/A, the same model has value, slope and curvature at d₀ as its
// coordinates: the valley becomes straight and nearly axis-aligned. The fit runs there (the
// kernels take d − d₀ as the distance and α = 1 as the constant) and converts back:
//   A = a/g(0),  b = A·(β − 2γ·d₀),  c = A·γ,  kd = A·kd',  ks = A·ks'.
// The bounds a, b, c ≥ 0 are γ ≥ 0, β ≥ 2γ·d₀ and g(0) > 0. They are checked after the fit, not
// imposed on it (even γ ≥ 0, which would be a box bound: a bound that cuts every step short makes
// Levenberg-Marquardt crawl), and where one fails the constrained optimum is found on the bound
// (see Solve).
class CentredGauge {
 public:
  // Whether `plan` can be fitted centred: every light a point light (a directional light's
  // samples see kd and ks without attenuation, so folding A into kd and ks would change them; a
  // directional light that lights no sample also turns the gauge off, which costs only speed), a
  // held at a positive value (the gauge), b free, c free or held at 0, and no kd or ks held at a
  // non-zero value (kd' = kd/A would move with A).
  static bool Applies(const FitData& data, const ParameterPlan& plan) {
    for (uint8_t directional : data.light_directional) {
      if (directional != 0) return false;
    }
    if (plan.free[kAttConstant] || !(plan.theta[kAttConstant] > 0.0)) return false;
    if (!plan.free[kAttLinear]) return false;
    if (!plan.free[kAttQuadratic] && plan.theta[kAttQuadratic] != 0.0) return false;
    for (int k = kKd; k < kKs + 3; ++k) {
      if (!plan.free[k] && plan.theta[k] != 0.0) return false;
    }
    return true;
  }

  // d₀: the mean distance of the samples.
  CentredGauge(const FitData& data, const ParameterPlan& plan)
      : constant_(plan.theta[kAttConstant]) {
    double sum = 0.0;
    for (size_t i = 0; i < data.size(); ++i) sum += data.distance[i];
    origin_ = data.size() > 0 ? sum / data.size() : 0.0;
  }

  double origin() const { return origin_; }

  // The plan in the centred gauge: α held at 1.
  ParameterPlan Plan(const ParameterPlan& plan) const {
    ParameterPlan centred = plan;
    centred.theta[kAttConstant] = 1.0;
    return centred;
  }

  std::array<double, kNumParameters> ToCentred(std::array<double, kNumParameters> theta) const {
    const double a = theta[kAttConstant], b = theta[kAttLinear], c = theta[kAttQuadratic];
    const double scale = a + b * origin_ + c * origin_ * origin_;  // A > 0: a > 0, b, c ≥ 0
    theta[kAttConstant] = 1.0;
    theta[kAttLinear] = (b + 2.0 * c * origin_) / scale;
    theta[kAttQuadratic] = c / scale;
    for (int k = kKd; k < kKs + 3; ++k) theta[k] /= scale;
    return theta;
  }

  enum Mapping {
    kValid,             // a, b, c ≥ 0
    kNegative,          // g(0) > 0 but b < 0 or c < 0: *theta is the image
    kNegativeConstant,  // g(0) ≤ 0: a would be ≤ 0; *theta is not set
  };
  // θ in the user's gauge.
  Mapping FromCentred(std::array<double, kNumParameters> centred,
                      std::array<double, kNumParameters>* theta) const {
    const double beta = centred[kAttLinear], gamma = centred[kAttQuadratic];
    const double at_zero = 1.0 + origin_ * (gamma * origin_ - beta);  // g(0)
    const double scale = constant_ / at_zero;                         // A
    // A beyond the doubles (g(0) at rounding level) is a = 0 for every purpose.
    if (!(at_zero > 0.0) || !std::isfinite(scale)) return kNegativeConstant;
    centred[kAttConstant] = constant_;
    centred[kAttLinear] = scale * (beta - 2.0 * gamma * origin_);
    centred[kAttQuadratic] = scale * gamma;
    for (int k = kKd; k < kKs + 3; ++k) centred[k] *= scale;
    *theta = centred;
    return centred[kAttLinear] >= 0.0 && centred[kAttQuadratic] >= 0.0 ? kValid : kNegative;
  }

 private:
  double constant_;  // the user's gauge: a held at this value
  double origin_ = 0.0;
};

// The fit with some attenuation coefficients held at 0, from the search's start for what is left
// free: centred where the plan still allows it, else in the user's gauge (b held leaves at most c,
// and no valley), in both without bounds on the attenuation. The outcome of the solve is in
// `outcome`.
struct BoundCandidate {
  std::array<double, kNumParameters> theta{};
  double cost = INFINITY;
  bool feasible = false;  // a, b, c ≥ 0
  bool kkt = false;       // every held coefficient's ∂cost/∂coefficient ≥ 0
  FitResult outcome;
};

// From `entry` (its held coefficients set to 0) and, with `search`, from a search of the reduced
// plan's own; the better of the two (feasible, then Karush-Kuhn-Tucker, then cost). The search
// alone can land in another basin than the one the entry was chosen in (measured on random
// scenes: the multi-start's start at cost 1e-22 of exact data, the bound's search at 1e-7).
BoundCandidate SolveOnBounds(const FitData& data, const ParameterPlan& plan,
                             const std::vector<int>& held, const ceres::LossFunction* loss,
                             const FitOptions& options, int num_threads, double initial_cost,
                             const std::array<double, kNumParameters>& entry, bool search) {
  ParameterPlan active = plan;
  for (int k : held) active.Fix(k, 0.0, "");
  const auto solve_from = [&](const std::array<double, kNumParameters>& start) {
    BoundCandidate candidate;
    candidate.outcome.initial_cost = initial_cost;  // already set: these solves do not change it
    candidate.theta = start;
    for (int k : held) candidate.theta[k] = 0.0;
    if (CentredGauge::Applies(data, active)) {
      const CentredGauge gauge(data, active);
      std::array<double, kNumParameters> centred = gauge.ToCentred(candidate.theta);
      SolveWithCeres(data, gauge.Plan(active), loss, options, num_threads,
                     /*bound_attenuation=*/false, gauge.origin(), &centred, &candidate.outcome);
      candidate.feasible = gauge.FromCentred(centred, &candidate.theta) == CentredGauge::kValid;
    } else {
      // Unbounded too (a bound on c would make the fit crawl where c's optimum is 0): a c < 0
      // here is the candidate that holds both.
      SolveWithCeres(data, active, loss, options, num_threads, /*bound_attenuation=*/false, 0.0,
                     &candidate.theta, &candidate.outcome);
      candidate.feasible =
          candidate.theta[kAttLinear] >= 0.0 && candidate.theta[kAttQuadratic] >= 0.0;
    }
    if (!candidate.feasible) return candidate;
    NormalEquations sums;
    Accumulate(data, candidate.theta.data(), loss, /*with_jacobian=*/true, num_threads, &sums);
    candidate.cost = sums.cost;
    // Karush-Kuhn-Tucker: at a minimum on the bound 0, ∂cost/∂coefficient = (Jᵀr)_k ≥ 0.
    candidate.kkt =
        std::all_of(held.begin(), held.end(), [&](int k) { return sums.jtr[k] >= 0.0; });
    return candidate;
  };
  BoundCandidate best = solve_from(entry);
  if (!search) return best;
  BoundCandidate searched = solve_from(FindInitialGuess(data, active).theta);
  searched.outcome.iterations += best.outcome.iterations;
  const auto rank = [](const BoundCandidate& c) { return std::make_tuple(!c.feasible, !c.kkt); };
  if (rank(searched) < rank(best) || (rank(searched) == rank(best) && searched.cost < best.cost)) {
    return searched;
  }
  best.outcome.iterations = searched.outcome.iterations;
  return best;
}

// Levenberg-Marquardt from `theta` (the user's gauge, updated in place): in the centred gauge
// where the plan allows. Where the centred optimum lies outside b, c ≥ 0, the constrained optimum
// is on a bound: each way of holding the free ones of b and c at 0 ({c}, {b}, {b, c}) is fitted
// and the best feasible one that satisfies the Karush-Kuhn-Tucker condition is taken; the held
// coefficients stay fitted parameters that ended on their bound. Holding a bound instead of
// leaving it to Ceres' box constraints matters: Levenberg-Marquardt crawls where a bound cuts
// every step short (measured: 100 iterations, not converged, against 8), and which coefficient
// belongs on its bound is not always the one the unconstrained optimum has negative (measured:
// holding c where b belonged gave 27× the cost). Each active set starts from the entry's θ with
// the held coefficients at 0 and, with `search_on_bounds`, also from a search of its own (not for
// the multi-start's short solves, where a search for each would cost more than the solves).
void Solve(const FitData& data, const ParameterPlan& plan, const ceres::LossFunction* loss,
           const FitOptions& options, int num_threads, std::array<double, kNumParameters>* theta,
           FitResult* result, bool search_on_bounds = true) {
  const std::array<double, kNumParameters> entry = *theta;  // the start, for the bounds
  if (options.centred_attenuation && CentredGauge::Applies(data, plan)) {
    const CentredGauge gauge(data, plan);
    std::array<double, kNumParameters> centred = gauge.ToCentred(*theta);
    SolveWithCeres(data, gauge.Plan(plan), loss, options, num_threads, /*bound_attenuation=*/false,
                   gauge.origin(), &centred, result);
    std::array<double, kNumParameters> user;
    const CentredGauge::Mapping mapping = gauge.FromCentred(centred, &user);
    if (mapping == CentredGauge::kValid) {
      *theta = user;
      return;
    }
    if (mapping == CentredGauge::kNegativeConstant) {
      // The suggestion keeps what the plan holds: with c held at 0 (by --fix c=0, say) the
      // steepest fall-off left is 1/(b·d).
      const bool c_held = !plan.free[kAttQuadratic];
      result->warnings.push_back(
          std::string("the samples fall off with distance faster than 1/(a + b·d + c·d²) allows "
                      "with a, b, c ≥ 0 and a = 1: the best fit needs a < 0. Try ") +
          (c_held ? "--fix a=0 --fix b=1" : "--fix a=0 --fix c=1"));
    } else {
      std::vector<std::vector<int>> active_sets;
      if (plan.free[kAttQuadratic]) active_sets.push_back({kAttQuadratic});
      active_sets.push_back({kAttLinear});
      if (plan.free[kAttQuadratic]) active_sets.push_back({kAttLinear, kAttQuadratic});
      std::optional<BoundCandidate> best;
      for (const std::vector<int>& held : active_sets) {
        BoundCandidate candidate = SolveOnBounds(data, plan, held, loss, options, num_threads,
                                                 result->initial_cost, entry, search_on_bounds);
        result->iterations += candidate.outcome.iterations;
        if (!candidate.feasible) continue;
        // Fulfilling the condition first, then the lower cost.
        if (!best || (candidate.kkt && !best->kkt) ||
            (candidate.kkt == best->kkt && candidate.cost < best->cost)) {
          best = std::move(candidate);
        }
      }
      if (best) {
        *theta = best->theta;
        result->termination = best->outcome.termination;
        result->brief_report = best->outcome.brief_report;
        result->converged = best->outcome.converged;
        if (best->kkt) return;
        // A held coefficient wants to be positive: the bounded fit from the best point.
      }
    }
  }
  SolveWithCeres(data, plan, loss, options, num_threads, /*bound_attenuation=*/true, 0.0, theta,
                 result);
}

// The start of the fit, by multi-start: the local solver runs from the search's best point and
// from each alternative (InitialGuess::alternatives: other basins of the shininess), and the
// lowest cost wins. The search compares points with the attenuation on its grid, where a wrong
// shininess can absorb the misfit; the local solver frees both (measured on random noise-free
// scenes: about 1 fit in 40 started in a wrong basin, to a wrong s or no highlight at all). Each
// start first fits everything but s with s held at the start's value, then everything: freed at
// once, a shininess whose highlight a few samples show is pulled to a lobe that absorbs the
// attenuation's misfit instead (measured: from s = 1e4 to the bound 0.01, truth 1.7e4). Small sets
// are solved whole (up to 8192 samples); larger ones on the weighted subset of PresolveSubset,
// whose cost estimates the full cost (1024 near a highlight, 4096 spread), so that the extra starts
// cost little beside the full solve. Plain least squares: the robust loss's scale is not known yet.
// Starts within a quarter decade of s of one already tried add nothing and are skipped.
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
  // always among the two best).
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
  std::sort(held_fits.begin(), held_fits.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  constexpr size_t kFreed = 2;
  for (size_t k = 0; k < std::min(kFreed, held_fits.size()); ++k) {
    std::array<double, kNumParameters> theta = held_fits[k].second;
    FitResult scratch;
    scratch.initial_cost = NAN;
    Solve(on, plan, nullptr, quick, threads, &theta, &scratch, /*search_on_bounds=*/false);
    const double cost = cost_at(theta);
    if (std::getenv("PHONGFIT_TRACE")) {
      std::fprintf(stderr, "phongfit trace: start s = %.6g → s = %.6g: cost %.6g\n",
                   std::exp(held_fits[k].second[kLogShininess]), std::exp(theta[kLogShininess]),
                   cost);
    }
    if (cost < best_cost) best_cost = cost, best = theta;
  }
  return best;
}

// Reflectances (ka, kd, ks) that ended on their bound 0 were stopped there by Ceres' box
// constraint, which cuts Levenberg-Marquardt's steps short along the bound: measured, with ks.r
// pulled below 0, 51 iterations that stopped on the parameter tolerance 2Δcost = 150 σ̂² above the
// optimum on the bound (b 5 standard errors off). As for the attenuation's bounds (Solve), the
// fit is rerun with them held at 0 and kept where it lowers the cost and the data still pull
// each below 0 (Karush-Kuhn-Tucker: ∂cost/∂θ_k ≥ 0); they stay fitted parameters on their bound.
// Returns true if `theta` changed.
bool RefitOnReflectanceBounds(const FitData& data, const ParameterPlan& plan,
                              const ceres::LossFunction* loss, const FitOptions& options,
                              int num_threads, std::array<double, kNumParameters>* theta,
                              FitResult* result) {
  ParameterPlan held = plan;
  std::vector<int> indices;
  for (const auto& [index, why] : result->uncertainty.at_bound) {
    if (index >= kLogShininess || !plan.free[index]) continue;
    held.Fix(index, 0.0, "");
    indices.push_back(index);
  }
  if (indices.empty()) return false;
  std::array<double, kNumParameters> candidate = *theta;
  for (int k : indices) candidate[k] = 0.0;
  FitResult outcome;
  outcome.initial_cost = result->initial_cost;  // already set: this solve does not change it
  Solve(data, held, loss, options, num_threads, &candidate, &outcome);
  result->iterations += outcome.iterations;
  NormalEquations before, after;
  Accumulate(data, theta->data(), loss, /*with_jacobian=*/false, num_threads, &before);
  Accumulate(data, candidate.data(), loss, /*with_jacobian=*/true, num_threads, &after);
  const bool kkt =
      std::all_of(indices.begin(), indices.end(), [&](int k) { return after.jtr[k] >= 0.0; });
  const bool finite =
      std::all_of(candidate.begin(), candidate.end(), [](double x) { return std::isfinite(x); });
  if (!finite || !kkt || !outcome.converged || !(after.cost < before.cost)) return false;
  *theta = candidate;
  result->termination = outcome.termination;
  result->brief_report = outcome.brief_report;
  result->converged = outcome.converged;
  return true;
}

// Diagnostics for developers: with PHONGFIT_TRACE set, the seconds each stage of a fit took, on
// standard error.
class StageTrace {
 public:
  StageTrace() : enabled_(std::getenv("PHONGFIT_TRACE") != nullptr) {}
  void Mark(const char* stage) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    std::fprintf(stderr, "phongfit trace: %-28s %8.4f s\n", stage,
                 std::chrono::duration<double>(now - last_).count());
    last_ = now;
  }
  void Print(const char* what, const std::array<double, kNumParameters>& theta) const {
    if (!enabled_) return;
    std::fprintf(stderr, "phongfit trace: %s", what);
    for (double t : theta) std::fprintf(stderr, " %.6g", t);
    std::fprintf(stderr, "\n");
  }

 private:
  bool enabled_;
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

}  // namespace

std::vector<int> ParameterPlan::FreeIndices() const {
  std::vector<int> indices;
  for (int i = 0; i < kNumParameters; ++i) {
    if (free[i]) indices.push_back(i);
  }
  return indices;
}

void ParameterPlan::Fix(int index, double value, std::string reason) {
  if (!free[index]) return;  // the first reason stands
  free[index] = false;
  theta[index] = value;
  fixed.emplace_back(index, std::move(reason));
}

void ParameterPlan::Release(int index) {
  free[index] = true;
  fixed.erase(std::remove_if(fixed.begin(), fixed.end(),
                             [index](const auto& entry) { return entry.first == index; }),
              fixed.end());
}

ParameterPlan PlanParameters(const FitData& data, const FitOptions& options) {
  if (data.size() == 0) {
    throw InputError("no usable samples: every row was dropped (" + std::to_string(data.dropped) +
                     " with zero weight or undefined geometry)");
  }
  ParameterPlan plan;
  plan.free.fill(true);
  for (const auto& [index, value] : options.fixed) {
    plan.Fix(index, index == kLogShininess ? std::log(value) : value, "fixed by --fix");
  }

  // What the samples can show.
  bool any_point = false, any_highlight = false;
  double d_min = INFINITY, d_max = 0.0;
  for (size_t i = 0; i < data.size(); ++i) {
    if (!data.Directional(i)) {
      any_point = true;
      d_min = std::min(d_min, data.distance[i]);
      d_max = std::max(d_max, data.distance[i]);
    }
    any_highlight = any_highlight || data.spec_base[i] > 0.0;
  }
  Rgb ambient{0.0, 0.0, 0.0};
  for (const SampleLighting& lighting : data.lighting) ambient = lighting.ambient;

  for (int c = 0; c < 3; ++c) {
    if (ambient[c] == 0.0) {
      plan.Fix(kKa + c, 0.0, "the scene has no ambient light in this channel (La = 0)");
    }
  }
  if (!any_highlight) {
    plan.Fix(kKs + 0, 0.0, "no sample can show a highlight (spec = 0 everywhere)");
    plan.Fix(kKs + 1, 0.0, "no sample can show a highlight (spec = 0 everywhere)");
    plan.Fix(kKs + 2, 0.0, "no sample can show a highlight (spec = 0 everywhere)");
    plan.Fix(kLogShininess, 0.0, "no sample can show a highlight (spec = 0 everywhere)");
  }
  if (!any_point) {
    const char* why = "no sample is lit by a point light: attenuation is not observable";
    plan.Fix(kAttConstant, 1.0, why);
    plan.Fix(kAttLinear, 0.0, why);
    plan.Fix(kAttQuadratic, 0.0, why);
  } else {
    // Only a coefficient held at a non-zero value fixes the scale: λ·0 = 0, so a hold at 0 (c = 0
    // for linear fall-off) leaves the gauge as free as before, and a = 1 is still held.
    bool user_pinned = false;
    for (int k = kAttConstant; k <= kAttQuadratic; ++k) {
      user_pinned = user_pinned || (!plan.free[k] && plan.theta[k] != 0.0);
    }
    if (!user_pinned) {
      plan.Fix(kAttConstant, 1.0,
               "gauge: scaling kd, ks and a, b, c together changes no value, so one coefficient "
               "is pinned (a = 1, OpenGL's default; pin another with --fix)");
    }
    // Relative spread of distances below this is at the rounding level of the positions: the
    // attenuation is then one constant, indistinguishable from the scale of kd and ks.
    if (d_max - d_min <= 1e-9 * d_max) {
      const char* why = "every sample is at the same distance from its light";
      bool positive = false;  // f_att needs one positive coefficient
      for (int k = kAttConstant; k <= kAttQuadratic; ++k) {
        positive = positive || (!plan.free[k] && plan.theta[k] > 0.0);
      }
      for (int k = kAttConstant; k <= kAttQuadratic; ++k) {
        if (!plan.free[k]) continue;
        plan.Fix(k, positive ? 0.0 : 1.0, why);
        positive = true;
      }
    }
    // λ·(kd, ks, a, b, c) renders the same: only a value held away from 0 among them fixes λ.
    // Not so where the user held a at 0 and nothing else at a non-zero value (--fix a=0 alone).
    plan.scale_pinned = false;
    for (int k = kKd; k <= kAttQuadratic; ++k) {
      if (k == kLogShininess) continue;
      plan.scale_pinned = plan.scale_pinned || (!plan.free[k] && plan.theta[k] != 0.0);
    }
  }
  return plan;
}

FitResult FitMaterial(const FitData& input, const FitOptions& options) {
  // The model is the data's (BuildFitData's); one without an analytic kernel is fitted from its
  // descriptor alone.
  if (!HasFastKernel(input.model)) return FitGeneric(input, options);
  std::vector<std::string> errors;
  if (!options.Check(&errors)) {
    std::string message = "invalid fit options:";
    for (const std::string& e : errors) message += "\n  " + e;
    throw InputError(message);
  }
  const auto start = std::chrono::steady_clock::now();
  StageTrace trace;
  FitResult result;
  result.options = options;
  result.dropped = input.dropped;

  // What the samples can tell: uninformative samples and tied channels (identifiability.h).
  if (input.size() == 0) PlanParameters(input, options);  // throws its message for no samples
  const PreparedData prepared = PrepareFitData(input, options);
  trace.Mark("prepare data");
  const FitData& data = prepared.data();
  result.samples = data.size();
  result.skipped = prepared.skipped();
  result.warnings = prepared.warnings();
  // Under plain least squares a sample that decides the fit alone makes it untrustworthy; a
  // robust loss is the remedy the warning names.
  if (options.loss == LossType::kNone) result.distrust = prepared.warnings();
  // Everything below runs in the data's units (PreparedData::value_scale / distance_scale) and is
  // converted back at the end.
  const FitOptions fit_options = prepared.ScaledOptions(options);
  ParameterPlan plan = PlanParameters(data, fit_options);
  PlanObservability(data, &plan);
  if (prepared.tied()) TieChannels(&plan);
  const int num_threads = ResolveThreadCount(options.num_threads);
  trace.Mark("plan");

  InitialGuess guess = FindInitialGuess(data, plan);
  trace.Mark("search");
  const ParameterPlan before_separability = plan;
  std::vector<int> start_holds;  // attenuation coefficients held at the start, to check after
  if (PlanAttenuationSeparability(data, guess.theta, num_threads, &plan,
                                  prepared.distance_scale())) {
    for (int k = kAttConstant; k <= kAttQuadratic; ++k) {
      if (before_separability.free[k] && !plan.free[k]) start_holds.push_back(k);
    }
    guess = FindInitialGuess(data, plan);
  }
  trace.Mark("separability");
  guess.theta = ChooseStart(data, plan, guess, options, num_threads);
  trace.Mark("multi-start");
  result.fixed = plan.fixed;
  trace.Print("start", guess.theta);
  // The robust scale, where automatic, comes from the residuals at the current estimate; the
  // start is a least-squares fit that outliers have pulled, so the scale is re-estimated from the
  // robust fit and the fit repeated until the scale settles (within 5%, at most 4 rounds).
  const bool auto_scale = options.loss != LossType::kNone && options.loss_scale == 0.0;
  // Huber's and Cauchy's 95%-efficiency constants.
  const double k_scale = options.loss == LossType::kHuber ? 1.345 : 2.385;
  const int channels_fitted = prepared.tied() ? 1 : 3;
  result.loss_scale = auto_scale ? k_scale * RobustSigma(data, guess.theta.data(), channels_fitted)
                                 : fit_options.loss_scale;
  std::unique_ptr<ceres::LossFunction> loss = MakeLoss(options.loss, result.loss_scale);

  result.initial_cost = NAN;  // set by the first solve (SolveWithCeres)

  std::array<double, kNumParameters> theta = guess.theta;
  // After the fit, an attenuation coefficient the data cannot tell from 0 is held there and the
  // fit rerun (at most twice: b and c), see identifiability.h.
  // The state before the last coefficient was held at 0, to go back to if the hold does not hold.
  struct BeforeHold {
    FitResult result;
    std::array<double, kNumParameters> theta;
    ParameterPlan plan;
  };
  std::optional<BeforeHold> before;
  for (int pass = 0;; ++pass) {
    constexpr int kMaxScaleRounds = 4;
    for (int round = 0; round < kMaxScaleRounds; ++round) {
      Solve(data, plan, loss.get(), options, num_threads, &theta, &result);
      trace.Mark("levenberg-marquardt");
      if (!auto_scale) break;
      const double scale = k_scale * RobustSigma(data, theta.data(), channels_fitted);
      const bool settled = std::abs(scale - result.loss_scale) <= 0.05 * result.loss_scale;
      if (settled) break;
      result.loss_scale = scale;
      loss = MakeLoss(options.loss, result.loss_scale);
    }

    // Bounds keep θ finite in exact arithmetic; should rounding ever give a non-finite value,
    // the start (finite by construction) is returned instead and the fit marked as not converged.
    if (!std::all_of(theta.begin(), theta.end(), [](double x) { return std::isfinite(x); })) {
      theta = guess.theta;
      result.converged = false;
      result.termination += " (the solver returned a non-finite parameter: the start is returned)";
    }

    // What the data determine at the solution (uncertainty.h).
    result.uncertainty =
        EstimateUncertainty(data, theta.data(), plan.FreeIndices(), loss.get(),
                            ToString(options.loss), prepared.tied() ? 1 : 3, num_threads);
    trace.Mark("uncertainty");
    if (before) {
      // The hold's check by likelihood ratio (kHoldRejected, identifiability.h), both costs under
      // the current loss.
      NormalEquations held_sums, free_sums;
      Accumulate(data, theta.data(), loss.get(), false, num_threads, &held_sums);
      Accumulate(data, before->theta.data(), loss.get(), false, num_threads, &free_sums);
      const double sigma = before->result.uncertainty.residual_sigma;
      if (sigma > 0.0 && 2.0 * (held_sums.cost - free_sums.cost) > kHoldRejected * sigma * sigma) {
        const int iterations = result.iterations;
        result = before->result;
        result.iterations = iterations;
        theta = before->theta;
        plan = before->plan;
        loss = MakeLoss(options.loss, result.loss_scale);
        break;
      }
    }
    std::string why;
    const int drop = InseparableAttenuation(result.uncertainty, theta, plan, &why);
    if (drop < 0 || pass >= 2) break;
    before = BeforeHold{result, theta, plan};
    plan.Fix(drop, 0.0, why);
    theta[drop] = 0.0;
    result.fixed = plan.fixed;
  }

  // A hold made at the start (PlanAttenuationSeparability) is judged from a grid point, where
  // the columns of b and c can look dependent though the data separate them at the solution
  // (measured: b held at 0 where its truth was 0.72, c invented to 0.0043, kd and ks 83% low,
  // on noise-free data). Each is checked like the holds after the fit: by the cost on the full
  // data, freed where the samples reject it (the likelihood ratio, kHoldRejected), with σ̂ from
  // the freed fit.
  for (int k : start_holds) {
    ParameterPlan released = plan;
    released.Release(k);
    std::array<double, kNumParameters> free_theta = theta;
    FitResult free_result = result;
    Solve(data, released, loss.get(), options, num_threads, &free_theta, &free_result);
    if (!std::all_of(free_theta.begin(), free_theta.end(),
                     [](double x) { return std::isfinite(x); })) {
      continue;
    }
    NormalEquations held_sums, free_sums;
    Accumulate(data, theta.data(), loss.get(), false, num_threads, &held_sums);
    Accumulate(data, free_theta.data(), loss.get(), false, num_threads, &free_sums);
    const FitUncertainty free_uncertainty =
        EstimateUncertainty(data, free_theta.data(), released.FreeIndices(), loss.get(),
                            ToString(options.loss), prepared.tied() ? 1 : 3, num_threads);
    const double sigma = free_uncertainty.residual_sigma;
    const double excess = 2.0 * (held_sums.cost - free_sums.cost);
    // Rejected, the hold goes, even where the freed coefficient is not determined: the freed
    // fit is then not usable and names what trades with it (fit.unconstrained), where the hold
    // would have been a confident wrong answer (measured on random noise-free scenes: one light,
    // distances over ±1.7%, b held where its truth added 9 to a: kd 5× low, rmse 3e-7 of the
    // values, 2Δcost = 9e21 σ̂² against the freed fit).
    const bool rejected = excess > kHoldRejected * sigma * sigma && excess > 0.0;
    if (!rejected) continue;
    result = free_result;  // a copy of result with the freed solve's iterations added
    result.uncertainty = free_uncertainty;
    theta = free_theta;
    plan = released;
    result.fixed = plan.fixed;
  }

  if (RefitOnReflectanceBounds(data, plan, loss.get(), options, num_threads, &theta, &result)) {
    result.uncertainty =
        EstimateUncertainty(data, theta.data(), plan.FreeIndices(), loss.get(),
                            ToString(options.loss), prepared.tied() ? 1 : 3, num_threads);
    trace.Mark("refit on reflectance bounds");
  }

  // A fit that did not converge is not at a minimum, and a user must know which values to
  // distrust: a few more iterations from where it stopped show the parameters still moving
  // (measured on random noise-free scenes: where one or two samples see a narrow highlight, ks
  // and s crawl along their valley for hundreds of iterations while the rest is exact).
  if (!result.converged && !plan.FreeIndices().empty()) {
    constexpr int kProbeIterations = 25;
    std::array<double, kNumParameters> probe = theta;
    FitOptions more = options;
    more.max_iterations = kProbeIterations;
    FitResult scratch;
    scratch.initial_cost = 0.0;
    Solve(data, plan, loss.get(), more, num_threads, &probe, &scratch);
    double reflectance = 0.0;  // changes of ka, kd, ks are judged against the largest of them
    for (int k = kKa; k < kLogShininess; ++k) reflectance = std::max(reflectance, theta[k]);
    std::string moving;
    for (int k : plan.FreeIndices()) {
      const double reference = k == kLogShininess ? 1.0
                               : k < kLogShininess
                                   ? reflectance
                                   : std::max(std::abs(theta[k]), std::abs(probe[k]));
      // A coefficient at 0 that stays there did not move (0/0 would say it did).
      if (probe[k] == theta[k]) continue;
      const double change = std::abs(probe[k] - theta[k]) / reference;
      // 1e-6: the precision asked of an exact fit; below it a value is as good as converged.
      if (!(change <= 1e-6)) {
        moving += (moving.empty() ? "" : ", ") + ParameterName(k) + " (by " + FormatShort(change) +
                  (k == kLogShininess ? " in log s)" : " relative)");
      }
    }
    if (!moving.empty()) {
      result.warnings.push_back(
          "the fit did not converge, so these values are not at a minimum: in " +
          std::to_string(kProbeIterations) + " more iterations " + moving + " still changed");
    }
  }

  const bool no_highlight =
      plan.free[kLogShininess] &&
      std::any_of(result.uncertainty.unconstrained.begin(), result.uncertainty.unconstrained.end(),
                  [](const auto& u) { return u.first == kLogShininess; });
  if (no_highlight) {
    std::string why;
    if (MissedHighlight(data, theta.data(), plan.FreeIndices(), prepared.tied() ? 1 : 3, &why)) {
      result.warnings.push_back(why);
      result.distrust.push_back(why);
    }
  }

  if (std::isnan(result.initial_cost)) {  // nothing was fitted: the start is the solution
    NormalEquations initial;
    Accumulate(data, guess.theta.data(), loss.get(), false, num_threads, &initial);
    result.initial_cost = initial.cost;
  }
  // A tied fit ran on one channel; the objective over three is three times its value. Values
  // in the data's units are value_scale times smaller, weights weight_scale times, costs
  // value_scale²·weight_scale times.
  const double value_scale = prepared.value_scale();
  // In the input's units a cost can exceed the largest double where the data's cost does not
  // (values of 1e155: squares of 1e310): multiplied factor by factor, left to right, so that only
  // a cost truly beyond the doubles overflows, and such a cost is reported as the largest double,
  // with a warning (never as null). The fit itself ran in the data's units and is not affected.
  const double residual_scale = prepared.ResidualScale();
  const auto to_input_units = [&](double cost) {
    const double scaled = cost * residual_scale * residual_scale;
    if (std::isfinite(scaled) || !std::isfinite(cost)) return scaled;
    result.warnings.push_back("the cost in the values' units exceeds the largest double (" +
                              FormatShort(cost) + " · " + FormatShort(residual_scale) +
                              "²): reported as " + FormatShort(std::numeric_limits<double>::max()));
    return std::numeric_limits<double>::max();
  };
  const double channels = prepared.tied() ? 3.0 : 1.0;
  result.initial_cost = to_input_units(channels * result.initial_cost);
  NormalEquations final_sums;
  Accumulate(data, theta.data(), loss.get(), false, num_threads, &final_sums);
  result.cost = to_input_units(channels * final_sums.cost);
  // rmse from plain residuals, whatever the loss (for plain least squares, the cost's).
  NormalEquations plain = final_sums;
  if (loss != nullptr) Accumulate(data, theta.data(), nullptr, false, num_threads, &plain);
  double weight_sum = 0.0;
  for (size_t i = 0; i < data.size(); ++i) weight_sum += data.Weight(i);
  result.rmse = value_scale * std::sqrt(2.0 * channels * plain.cost / (3.0 * weight_sum));
  trace.Mark("final cost, rmse");

  // The robust scale the fit ended with, as a σ (RobustSigma).
  if (loss != nullptr) {
    result.uncertainty.robust_sigma =
        value_scale * RobustSigma(data, theta.data(), channels_fitted);
  }
  // A tied channel's copies share its uncertainty.
  if (prepared.tied()) {
    CopyTiedChannels(&theta);
    const auto copy_channel = [](auto* list) {
      const auto copy = *list;
      for (const auto& [index, value] : copy) {
        if (index >= kLogShininess || index % 3 != 0) continue;
        list->emplace_back(index + 1, value);
        list->emplace_back(index + 2, value);
      }
      std::sort(list->begin(), list->end());
    };
    copy_channel(&result.uncertainty.standard_error);
    copy_channel(&result.uncertainty.bound_limit);
    copy_channel(&result.uncertainty.unconstrained);
    copy_channel(&result.uncertainty.at_bound);
  }
  // Back to the input's units.
  prepared.Unscale(&theta);
  for (auto* list : {&result.uncertainty.standard_error, &result.uncertainty.bound_limit}) {
    for (auto& [index, value] : *list) value = prepared.UnscaleStandardError(index, value);
  }
  result.uncertainty.residual_sigma *= prepared.ResidualScale();
  result.loss_scale *= prepared.ResidualScale();
  result.unconstrained = result.uncertainty.unconstrained;
  for (const auto& [index, why] : result.unconstrained) {
    result.warnings.push_back(ParameterName(index) + " is not determined by the data: " + why);
  }
  if (!plan.scale_pinned && result.uncertainty.ambiguous) {
    // The null direction above is the gauge, not a lack of data: say so, and how to pin it.
    result.unpinned_scale =
        "no scale is pinned: a is held at 0 and none of kd, ks, a, b, c at a non-zero value, so "
        "scaling them together changes no value and the data cannot fix it; hold one at a "
        "non-zero value, e.g. --fix c=1 (inverse-square fall-off)";
    result.warnings.push_back(result.unpinned_scale);
  }
  for (const auto& [index, why] : result.uncertainty.at_bound) {
    result.warnings.push_back(ParameterName(index) + " is " + why +
                              ": no symmetric interval is given (see fit.uncertainty.at_bound)");
  }
  if (!result.uncertainty.untrustworthy.empty()) {
    // The cause biases the whole fit, not one parameter: every fitted value is named.
    std::string names;
    for (int k : plan.FreeIndices()) names += (names.empty() ? "" : ", ") + ParameterName(k);
    result.warnings.push_back("not usable: " + result.uncertainty.untrustworthy +
                              "; so none of the fitted values (" + names + ") can be trusted");
  }
  for (const std::string& w : result.uncertainty.warnings) result.warnings.push_back(w);
  if (!result.uncertainty.note.empty()) {
    result.warnings.push_back("uncertainty: " + result.uncertainty.note);
  }

  result.material = ThetaToMaterial(theta.data(), data.model);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!std::isfinite(result.cost) || !std::isfinite(result.rmse)) {
    result.converged = false;
    result.termination += " (the final cost is not finite)";
  }
  result.usable = result.converged && !result.uncertainty.ambiguous &&
                  result.uncertainty.untrustworthy.empty() && result.distrust.empty();
  trace.Mark("report");
  return result;
}

std::string FitResult::UnusableReason() const {
  if (!converged) return termination;
  if (usable) return "";
  if (!unpinned_scale.empty()) return unpinned_scale;
  if (!distrust.empty()) return distrust.front();
  if (!uncertainty.ambiguous && !uncertainty.untrustworthy.empty()) {
    return uncertainty.untrustworthy;
  }
  std::string names;
  for (const auto& [index, why] : unconstrained) {
    names += (names.empty() ? "" : ", ") + ParameterName(index);
  }
  return "the data do not determine " + names + " (see fit.unconstrained)";
}

namespace {

// null in place of NaN or Inf (JSON has neither): no non-finite number leaves the tool.
void ReplaceNonFinite(nlohmann::json* j) {
  if (j->is_number_float() && !std::isfinite(j->get<double>())) {
    *j = nullptr;
  } else if (j->is_structured()) {
    for (auto& item : *j) ReplaceNonFinite(&item);
  }
}

nlohmann::json UncertaintyToJson(const FitResult& result) {
  const FitUncertainty& u = result.uncertainty;
  nlohmann::json out;
  out["available"] = u.available;
  out["method"] = u.method;
  if (!u.note.empty()) out["note"] = u.note;
  out["residuals"] = u.residuals;
  out["parameters"] = u.parameters;
  out["residual_sigma"] = u.residual_sigma;
  out["condition_number"] = u.condition_number;
  nlohmann::json se = nlohmann::json::object();
  for (const auto& [index, value] : u.standard_error) {
    if (index == kLogShininess) {
      se["shininess"] = u.shininess_standard_error;
      se["log_shininess"] = value;
    } else {
      se[ParameterName(index)] = value;
    }
  }
  out["standard_error"] = se;
  if (!u.noise_model.empty()) out["noise_model"] = u.noise_model;
  if (u.noise_model == "relative") out["relative_sigma"] = u.relative_sigma;
  nlohmann::json at_bound = nlohmann::json::object();
  for (const auto& [index, why] : u.at_bound) at_bound[ParameterName(index)] = why;
  out["at_bound"] = at_bound;
  nlohmann::json limit = nlohmann::json::object();
  for (const auto& [index, value] : u.bound_limit) {
    limit[ParameterName(index)] = index == kLogShininess ? std::exp(value) : value;
  }
  out["one_sided_95"] = limit;
  if (result.options.loss != LossType::kNone) {
    out["robust_sigma"] = u.robust_sigma;
    out["downweighted_fraction"] = u.downweighted_fraction;
    if (u.outlier_shift_parameter >= 0) {
      out["outlier_shift"] = {{"parameter", ParameterName(u.outlier_shift_parameter)},
                              {"standard_errors", u.outlier_shift}};
    }
  }
  return out;
}

}  // namespace

nlohmann::json FitResultToJson(const FitResult& result) {
  nlohmann::json out = MaterialToJson(result.material);
  nlohmann::json fit;
  fit["cost"] = result.cost;
  fit["initial_cost"] = result.initial_cost;
  fit["rmse"] = result.rmse;
  fit["iterations"] = result.iterations;
  fit["seconds"] = result.seconds;
  fit["samples"] = result.samples;
  fit["dropped"] = result.dropped;
  fit["converged"] = result.converged;
  fit["usable"] = result.usable;
  fit["termination"] = result.termination;
  nlohmann::json fixed = nlohmann::json::object();
  for (const auto& [index, why] : result.fixed) fixed[ParameterName(index)] = why;
  fit["fixed"] = fixed;
  nlohmann::json skipped = nlohmann::json::object();
  for (const auto& [what, why] : result.skipped) skipped[what] = why;
  fit["skipped"] = skipped;
  nlohmann::json unconstrained = nlohmann::json::object();
  for (const auto& [index, why] : result.unconstrained) unconstrained[ParameterName(index)] = why;
  fit["unconstrained"] = unconstrained;
  fit["uncertainty"] = UncertaintyToJson(result);
  fit["warnings"] = result.warnings;
  fit["options"] = result.options.ToJson();
  fit["options"]["model"] = std::string(ToString(result.material.model));  // the data's model
  if (result.options.loss != LossType::kNone) fit["options"]["loss_scale"] = result.loss_scale;
  out["fit"] = fit;
  ReplaceNonFinite(&out);
  return out;
}

}  // namespace phongfit

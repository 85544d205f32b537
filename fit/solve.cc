#include "solve.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "estimate_uncertainty.h"
#include "initialize.h"
#include "sample_cost.h"

namespace phongfit {

void SetStoppingRules(const FitOptions& options, ceres::Solver::Options* solver_options) {
  solver_options->trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  solver_options->max_num_iterations = options.max_iterations;
  solver_options->function_tolerance = options.function_tolerance;
  solver_options->parameter_tolerance = options.parameter_tolerance;
  solver_options->gradient_tolerance = options.gradient_tolerance;
}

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

namespace {

// Runs Levenberg-Marquardt from `theta` (updated in place) and adds its outcome to `result`.
// The attenuation polynomial is in d − distance_origin (see CentredGauge); with
// `bound_attenuation` false its coefficients b and c have no bounds (they are checked afterwards,
// see Solve).
void SolveWithCeres(const FitData& data, const ParameterPlan& plan, const ceres::LossFunction* loss,
                    const FitOptions& options, int num_threads, bool bound_attenuation,
                    double distance_origin, std::array<double, kNumParameters>* theta,
                    FitResult* result, std::optional<SumsAtTheta>* final_sums = nullptr) {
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
  auto* cost =
      new SampleCostFunction(data, plan, loss, num_threads, distance_origin, options.exact_hessian);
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
  SetStoppingRules(options, &solver_options);
  // The residual Ceres sees has P+1 ≤ 14 entries: a dense QR of it costs nothing.
  solver_options.linear_solver_type = ceres::DENSE_QR;
  solver_options.initial_trust_region_radius = 1e12;
  // The cost function runs its own threads. One Ceres thread is also what makes its cache of the
  // last evaluation safe without a lock (SampleCostFunction, sample_cost.h): Ceres must never
  // call Evaluate from two threads at once.
  solver_options.num_threads = 1;
  solver_options.logging_type = ceres::SILENT;
  // Diagnostics for developers: FitOptions::trace prints Ceres' per-iteration table on standard
  // output (so not together with `-o -`).
  if (options.trace) {
    solver_options.logging_type = ceres::PER_MINIMIZER_ITERATION;
    solver_options.minimizer_progress_to_stdout = true;
  }
  ceres::Solver::Summary summary;
  assert(solver_options.num_threads == 1 && "SampleCostFunction's cache has no lock");
  ceres::Solve(solver_options, &problem, &summary);
  *theta = cost->FullTheta(x.data());
  if (final_sums != nullptr) {
    SumsAtTheta at;
    if (cost->SumsAt(x.data(), &at)) final_sums->emplace(std::move(at));
  }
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
// plan's own; the better of the two (feasible, then the lower cost). The search alone can land in
// another basin than the one the entry was chosen in (measured on random scenes: the
// multi-start's start at cost 1e-22 of exact data, the bound's search at 1e-7).
BoundCandidate SolveOnBounds(const FitData& data, const ParameterPlan& plan,
                             const std::vector<int>& held, const ceres::LossFunction* loss,
                             const FitOptions& options, int num_threads, double initial_cost,
                             const std::array<double, kNumParameters>& entry, bool search,
                             double value_norm) {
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
    // Karush-Kuhn-Tucker: at a minimum on the bound 0, ∂cost/∂coefficient = (Jᵀr)_k ≥ 0
    // (within rounding: PullsAboveBound).
    candidate.kkt = std::none_of(held.begin(), held.end(),
                                 [&](int k) { return PullsAboveBound(sums, k, value_norm); });
    return candidate;
  };
  BoundCandidate best = solve_from(entry);
  if (!search) return best;
  BoundCandidate searched = solve_from(FindInitialGuess(data, active).theta);
  searched.outcome.iterations += best.outcome.iterations;
  // Not Karush-Kuhn-Tucker before the cost: at an exact fit ∂cost/∂coefficient is rounding, of
  // either sign, and a wrong basin's minimum that fulfils the condition beat the exact one
  // (random scene 755836804012: cost 2.9e-30 from the entry, 8.8e-7 from the search, s 0.034
  // where its truth was 17008). A candidate that fails it is finished by the bounded fit (Solve).
  if ((searched.feasible && !best.feasible) ||
      (searched.feasible == best.feasible && searched.cost < best.cost)) {
    return searched;
  }
  best.outcome.iterations = searched.outcome.iterations;
  return best;
}

}  // namespace

// See solve.h.
void Solve(const FitData& data, const ParameterPlan& plan, const ceres::LossFunction* loss,
           const FitOptions& options, int num_threads, std::array<double, kNumParameters>* theta,
           FitResult* result, bool search_on_bounds, std::optional<SumsAtTheta>* final_sums,
           bool* attenuation_boxed) {
  if (final_sums != nullptr) final_sums->reset();
  if (attenuation_boxed != nullptr) *attenuation_boxed = false;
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
      // The suggestion keeps what the plan holds: with c held at 0
      // (FitOptions::fixed[attenuation.quadratic] = 0, say) the steepest fall-off left is 1/(b·d).
      const bool c_held = !plan.free[kAttQuadratic];
      result->warnings.push_back(
          std::string("the samples fall off with distance faster than 1/(a + b·d + c·d²) allows "
                      "with a, b, c ≥ 0 and a = 1: the best fit needs a < 0. Try ") +
          (c_held ? "FitOptions::fixed[attenuation.constant] = 0 and "
                    "FitOptions::fixed[attenuation.linear] = 1"
                  : "FitOptions::fixed[attenuation.constant] = 0 and "
                    "FitOptions::fixed[attenuation.quadratic] = 1"));
    } else {
      std::vector<std::vector<int>> active_sets;
      if (plan.free[kAttQuadratic]) active_sets.push_back({kAttQuadratic});
      active_sets.push_back({kAttLinear});
      if (plan.free[kAttQuadratic]) active_sets.push_back({kAttLinear, kAttQuadratic});
      std::optional<BoundCandidate> best;
      const double value_norm = std::sqrt(WeightedSquareSum(data, num_threads));
      for (const std::vector<int>& held : active_sets) {
        BoundCandidate candidate =
            SolveOnBounds(data, plan, held, loss, options, num_threads, result->initial_cost, entry,
                          search_on_bounds, value_norm);
        result->iterations += candidate.outcome.iterations;
        if (!candidate.feasible) continue;
        // The lowest cost, whether or not it fulfils the condition (see SolveOnBounds): where it
        // does not, the bounded fit below starts from it and can only lower the cost further.
        if (!best || candidate.cost < best->cost) best = std::move(candidate);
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
  if (attenuation_boxed != nullptr) *attenuation_boxed = true;
  SolveWithCeres(data, plan, loss, options, num_threads, /*bound_attenuation=*/true, 0.0, theta,
                 result, final_sums);
}

}  // namespace phongfit

// FitMaterial as a pipeline of stages, each a function below, in the order they run:
//   prepare (identifiability.h) → plan (parameter_plan.h) → start (initialize.h, multi_start.h)
//   → solve with holds (solve.h) → post-fit checks → report.
// Every stage before the report works in the data's units (PreparedData::ScaledOptions); the
// report converts the result back to the input's and is the only one that sees the user's options.
#include "fit.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <numeric>
#include <optional>

#include "error.h"
#include "identifiability.h"
#include "initialize.h"
#include "multi_start.h"
#include "parallel.h"
#include "parameter_plan.h"
#include "sample_cost.h"
#include "solve.h"

namespace phongfit {

namespace {

// Diagnostics for developers: with FitOptions::trace, the seconds each stage of a fit took, on
// standard error.
class StageTrace {
 public:
  explicit StageTrace(bool enabled) : enabled_(enabled) {}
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

bool AllFinite(const std::array<double, kNumParameters>& theta) {
  return std::all_of(theta.begin(), theta.end(), [](double x) { return std::isfinite(x); });
}

// What every stage reads and none changes: the prepared data and the options in its units.
struct FitContext {
  const FitData& data;
  const FitOptions& options;  // in the data's units (PreparedData::ScaledOptions)
  int num_threads;
  int channels_fitted;  // 1 where the channels are tied (PreparedData::tied), else 3
  // A robust loss whose scale the fit chooses (AutomaticLossScale, decided on the user's options:
  // a scale too small for the data's units must not turn automatic).
  bool automatic_loss_scale;
  StageTrace* trace;
};

// The start the stages after the search begin from.
struct FitStart {
  std::array<double, kNumParameters> theta{};
  // Attenuation coefficients PlanAttenuationSeparability held at the start, to check after the
  // fit (ReleaseStartHolds).
  std::vector<int> holds;
};

// What the stages from the solve on carry between them.
struct FitState {
  ParameterPlan plan;
  std::array<double, kNumParameters> theta{};
  FitResult result;
  std::unique_ptr<ceres::LossFunction> loss;  // at result.loss_scale; null for least squares
};

void CheckOptions(const FitOptions& options) {
  std::vector<std::string> errors;
  if (!options.Check(&errors)) {
    std::string message = "invalid fit options:";
    for (const std::string& e : errors) message += "\n  " + e;
    throw InputError(message);
  }
}

// The result's fields the preparation decides: what was used and left out, and the data's
// warnings.
FitResult PreparedResult(const PreparedData& prepared, const FitOptions& options) {
  FitResult result;
  result.samples = prepared.data().size();
  result.skipped = prepared.skipped();
  result.warnings = prepared.warnings();
  // Under plain least squares a sample that decides the fit alone makes it untrustworthy; a
  // robust loss is the remedy the warning names.
  if (options.loss == LossType::kNone) result.distrust = prepared.warnings();
  return result;
}

// Stage "plan": the rules of parameter_plan.h that need no start.
ParameterPlan PlanFit(const FitContext& fit) {
  ParameterPlan plan = PlanParameters(fit.data, fit.options);
  PlanObservability(fit.data, &plan);
  if (fit.channels_fitted == 1) TieChannels(&plan);
  fit.trace->Mark("plan");
  return plan;
}

// Stage "start": the search (initialize.h), the holds the start's Jacobian calls for (which
// change the plan, and then the search is rerun on it), and the multi-start (multi_start.h).
FitStart FindStart(const FitContext& fit, double distance_unit, ParameterPlan* plan) {
  InitialGuess guess = FindInitialGuess(fit.data, *plan);
  fit.trace->Mark("search");
  FitStart start;
  const ParameterPlan before_separability = *plan;
  if (PlanAttenuationSeparability(fit.data, guess.theta, fit.num_threads, plan, distance_unit)) {
    for (int k = kAttConstant; k <= kAttQuadratic; ++k) {
      if (before_separability.free[k] && !plan->free[k]) start.holds.push_back(k);
    }
    guess = FindInitialGuess(fit.data, *plan);
  }
  fit.trace->Mark("separability");
  start.theta = ChooseStart(fit.data, *plan, guess, fit.options, fit.num_threads);
  fit.trace->Mark("multi-start");
  fit.trace->Print("start", start.theta);
  return start;
}

// The robust scale, where automatic, comes from the residuals at the current estimate; the
// start is a least-squares fit that outliers have pulled, so the scale is re-estimated from the
// robust fit and the fit repeated until the scale settles (within 5%, at most 4 rounds).
bool AutomaticLossScale(const FitOptions& options) {
  return options.loss != LossType::kNone && options.loss_scale == 0.0;
}

// Huber's and Cauchy's 95%-efficiency constants.
double LossScaleFactor(LossType loss) { return loss == LossType::kHuber ? 1.345 : 2.385; }

// The state the solve begins from: the plan, the start, and the loss at its first scale.
FitState InitialState(const FitContext& fit, ParameterPlan plan, const FitStart& start,
                      FitResult result) {
  FitState state;
  state.plan = std::move(plan);
  state.theta = start.theta;
  state.result = std::move(result);
  state.result.fixed = state.plan.fixed;
  state.result.loss_scale = fit.automatic_loss_scale
                                ? LossScaleFactor(fit.options.loss) *
                                      RobustSigma(fit.data, start.theta.data(), fit.channels_fitted)
                                : fit.options.loss_scale;
  state.loss = MakeLoss(fit.options.loss, state.result.loss_scale);
  state.result.initial_cost = NAN;  // set by the first solve (Solve)
  return state;
}

// What the data determine at the solution (uncertainty.h), for `state` as it stands.
FitUncertainty Uncertainty(const FitContext& fit, const FitState& state, const ParameterPlan& plan,
                           const std::array<double, kNumParameters>& theta) {
  return EstimateUncertainty(fit.data, theta.data(), plan.FreeIndices(), state.loss.get(),
                             ToString(fit.options.loss), fit.channels_fitted, fit.num_threads);
}

// The cost at θ under the current loss.
double CostAt(const FitContext& fit, const FitState& state,
              const std::array<double, kNumParameters>& theta) {
  NormalEquations sums;
  Accumulate(fit.data, theta.data(), state.loss.get(), false, fit.num_threads, &sums);
  return sums.cost;
}

// One solve of the plan as it stands, the robust scale re-estimated until it settles
// (AutomaticLossScale), then the uncertainty at the solution.
void SolveAndAnalyse(const FitContext& fit, const std::array<double, kNumParameters>& start,
                     FitState* state) {
  constexpr int kMaxScaleRounds = 4;
  for (int round = 0; round < kMaxScaleRounds; ++round) {
    Solve(fit.data, state->plan, state->loss.get(), fit.options, fit.num_threads, &state->theta,
          &state->result);
    fit.trace->Mark("levenberg-marquardt");
    if (!fit.automatic_loss_scale) break;
    const double scale = LossScaleFactor(fit.options.loss) *
                         RobustSigma(fit.data, state->theta.data(), fit.channels_fitted);
    const bool settled =
        std::abs(scale - state->result.loss_scale) <= 0.05 * state->result.loss_scale;
    if (settled) break;
    state->result.loss_scale = scale;
    state->loss = MakeLoss(fit.options.loss, state->result.loss_scale);
  }

  // Bounds keep θ finite in exact arithmetic; should rounding ever give a non-finite value,
  // the start (finite by construction) is returned instead and the fit marked as not converged.
  if (!AllFinite(state->theta)) {
    state->theta = start;
    state->result.converged = false;
    state->result.termination +=
        " (the solver returned a non-finite parameter: the start is returned)";
  }

  state->result.uncertainty = Uncertainty(fit, *state, state->plan, state->theta);
  fit.trace->Mark("uncertainty");
}

// Stage "solve with holds". After the fit, an attenuation coefficient the data cannot tell from
// 0 is held there and the fit rerun (at most twice: b and c), see parameter_plan.h
// (InseparableAttenuation); a hold the samples reject (HoldRejected) is undone, back to the
// state before it.
void SolveWithHolds(const FitContext& fit, const std::array<double, kNumParameters>& start,
                    FitState* state) {
  // The state before the last coefficient was held at 0, to go back to if the hold does not hold.
  struct BeforeHold {
    FitResult result;
    std::array<double, kNumParameters> theta;
    ParameterPlan plan;
  };
  std::optional<BeforeHold> before;
  for (int pass = 0;; ++pass) {
    SolveAndAnalyse(fit, start, state);
    if (before) {
      // The hold's check by likelihood ratio (kHoldRejected), both costs under the current loss,
      // σ̂ from the fit without the hold; where that fit has no σ̂ the hold stands.
      const double sigma = before->result.uncertainty.residual_sigma;
      if (sigma > 0.0 && HoldRejected(CostAt(fit, *state, state->theta),
                                      CostAt(fit, *state, before->theta), sigma)) {
        const int iterations = state->result.iterations;
        state->result = before->result;
        state->result.iterations = iterations;
        state->theta = before->theta;
        state->plan = before->plan;
        state->loss = MakeLoss(fit.options.loss, state->result.loss_scale);
        break;
      }
    }
    std::string why;
    const int drop =
        InseparableAttenuation(state->result.uncertainty, state->theta, state->plan, &why);
    if (drop < 0 || pass >= 2) break;
    before = BeforeHold{state->result, state->theta, state->plan};
    state->plan.Fix(drop, 0.0, why);
    state->theta[drop] = 0.0;
    state->result.fixed = state->plan.fixed;
  }
}

// A hold made at the start (PlanAttenuationSeparability) is judged from a grid point, where
// the columns of b and c can look dependent though the data separate them at the solution
// (measured: b held at 0 where its truth was 0.72, c invented to 0.0043, kd and ks 83% low,
// on noise-free data). Each is checked like the holds after the fit: by the cost on the full
// data, freed where the samples reject it (the likelihood ratio, HoldRejected), with σ̂ from
// the freed fit.
void ReleaseStartHolds(const FitContext& fit, const std::vector<int>& holds, FitState* state) {
  for (int k : holds) {
    ParameterPlan released = state->plan;
    released.Release(k);
    std::array<double, kNumParameters> free_theta = state->theta;
    FitResult free_result = state->result;
    Solve(fit.data, released, state->loss.get(), fit.options, fit.num_threads, &free_theta,
          &free_result);
    if (!AllFinite(free_theta)) continue;
    const double held_cost = CostAt(fit, *state, state->theta);
    const double free_cost = CostAt(fit, *state, free_theta);
    const FitUncertainty free_uncertainty = Uncertainty(fit, *state, released, free_theta);
    // Rejected, the hold goes, even where the freed coefficient is not determined: the freed
    // fit is then not usable and names what trades with it (fit.unconstrained), where the hold
    // would have been a confident wrong answer (measured on random noise-free scenes: one light,
    // distances over ±1.7%, b held where its truth added 9 to a: kd 5× low, rmse 3e-7 of the
    // values, 2Δcost = 9e21 σ̂² against the freed fit).
    if (!HoldRejected(held_cost, free_cost, free_uncertainty.residual_sigma)) continue;
    state->result = free_result;  // a copy of result with the freed solve's iterations added
    state->result.uncertainty = free_uncertainty;
    state->theta = free_theta;
    state->plan = released;
    state->result.fixed = state->plan.fixed;
  }
}

// Reflectances (ka, kd, ks) that ended on their bound 0 were stopped there by Ceres' box
// constraint, which cuts Levenberg-Marquardt's steps short along the bound: measured, with ks.r
// pulled below 0, 51 iterations that stopped on the parameter tolerance 2Δcost = 150 σ̂² above the
// optimum on the bound (b 5 standard errors off). As for the attenuation's bounds (Solve), the
// fit is rerun with them held at 0 and kept where it lowers the cost and the data still pull
// each below 0 (Karush-Kuhn-Tucker: ∂cost/∂θ_k ≥ 0); they stay fitted parameters on their bound;
// the uncertainty is then estimated anew.
void RefitOnReflectanceBounds(const FitContext& fit, FitState* state) {
  const ParameterPlan& plan = state->plan;
  FitResult* result = &state->result;
  ParameterPlan held = plan;
  std::vector<int> indices;
  for (const auto& [index, why] : result->uncertainty.at_bound) {
    if (index >= kLogShininess || !plan.free[index]) continue;
    held.Fix(index, 0.0, "");
    indices.push_back(index);
  }
  if (indices.empty()) return;
  std::array<double, kNumParameters> candidate = state->theta;
  for (int k : indices) candidate[k] = 0.0;
  FitResult outcome;
  outcome.initial_cost = result->initial_cost;  // already set: this solve does not change it
  Solve(fit.data, held, state->loss.get(), fit.options, fit.num_threads, &candidate, &outcome);
  result->iterations += outcome.iterations;
  NormalEquations before, after;
  Accumulate(fit.data, state->theta.data(), state->loss.get(), /*with_jacobian=*/false,
             fit.num_threads, &before);
  Accumulate(fit.data, candidate.data(), state->loss.get(), /*with_jacobian=*/true, fit.num_threads,
             &after);
  const bool kkt =
      std::all_of(indices.begin(), indices.end(), [&](int k) { return after.jtr[k] >= 0.0; });
  if (!AllFinite(candidate) || !kkt || !outcome.converged || !(after.cost < before.cost)) return;
  state->theta = candidate;
  result->termination = outcome.termination;
  result->brief_report = outcome.brief_report;
  result->converged = outcome.converged;
  result->uncertainty = Uncertainty(fit, *state, state->plan, state->theta);
  fit.trace->Mark("refit on reflectance bounds");
}

// A fit that did not converge is not at a minimum, and a user must know which values to
// distrust: a few more iterations from where it stopped show the parameters still moving
// (measured on random noise-free scenes: where one or two samples see a narrow highlight, ks
// and s crawl along their valley for hundreds of iterations while the rest is exact).
void ProbeNonConvergence(const FitContext& fit, FitState* state) {
  const ParameterPlan& plan = state->plan;
  const std::array<double, kNumParameters>& theta = state->theta;
  if (state->result.converged || plan.FreeIndices().empty()) return;
  constexpr int kProbeIterations = 25;
  std::array<double, kNumParameters> probe = theta;
  FitOptions more = fit.options;
  more.max_iterations = kProbeIterations;
  FitResult scratch;
  scratch.initial_cost = 0.0;
  Solve(fit.data, plan, state->loss.get(), more, fit.num_threads, &probe, &scratch);
  double reflectance = 0.0;  // changes of ka, kd, ks are judged against the largest of them
  for (int k = kKa; k < kLogShininess; ++k) reflectance = std::max(reflectance, theta[k]);
  std::string moving;
  for (int k : plan.FreeIndices()) {
    const double reference = k == kLogShininess  ? 1.0
                             : k < kLogShininess ? reflectance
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
    state->result.warnings.push_back(
        "the fit did not converge, so these values are not at a minimum: in " +
        std::to_string(kProbeIterations) + " more iterations " + moving + " still changed");
  }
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
             " fitted without it are biased. Try FitOptions::fixed[shininess] = VALUE with a "
             "guess of the shininess";
      return true;
    }
  }
  return false;
}

// A fit that ended without a highlight (s unconstrained) is checked for one it missed.
void CheckMissedHighlight(const FitContext& fit, FitState* state) {
  const bool no_highlight = state->plan.free[kLogShininess] &&
                            std::any_of(state->result.uncertainty.unconstrained.begin(),
                                        state->result.uncertainty.unconstrained.end(),
                                        [](const auto& u) { return u.first == kLogShininess; });
  if (!no_highlight) return;
  std::string why;
  if (MissedHighlight(fit.data, state->theta.data(), state->plan.FreeIndices(), fit.channels_fitted,
                      &why)) {
    state->result.warnings.push_back(why);
    state->result.distrust.push_back(why);
  }
}

// Stage "post-fit checks", each of which may change the result.
void CheckSolution(const FitContext& fit, FitState* state) {
  RefitOnReflectanceBounds(fit, state);
  ProbeNonConvergence(fit, state);
  CheckMissedHighlight(fit, state);
}

// The report's costs in the input's units: the initial and final cost, the rmse, the robust σ.
void ReportCosts(const FitContext& fit, const PreparedData& prepared,
                 const std::array<double, kNumParameters>& start, FitState* state) {
  const FitData& data = fit.data;
  FitResult& result = state->result;
  if (std::isnan(result.initial_cost)) {  // nothing was fitted: the start is the solution
    result.initial_cost = CostAt(fit, *state, start);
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
  const double channels = fit.channels_fitted == 1 ? 3.0 : 1.0;
  result.initial_cost = to_input_units(channels * result.initial_cost);
  NormalEquations final_sums;
  Accumulate(data, state->theta.data(), state->loss.get(), false, fit.num_threads, &final_sums);
  result.cost = to_input_units(channels * final_sums.cost);
  // rmse from plain residuals, whatever the loss (for plain least squares, the cost's).
  NormalEquations plain = final_sums;
  if (state->loss != nullptr) {
    Accumulate(data, state->theta.data(), nullptr, false, fit.num_threads, &plain);
  }
  double weight_sum = 0.0;
  for (size_t i = 0; i < data.size(); ++i) weight_sum += data.Weight(i);
  result.rmse = value_scale * std::sqrt(2.0 * channels * plain.cost / (3.0 * weight_sum));
  fit.trace->Mark("final cost, rmse");

  // The robust scale the fit ended with, as a σ (RobustSigma).
  if (state->loss != nullptr) {
    result.uncertainty.robust_sigma =
        value_scale * RobustSigma(data, state->theta.data(), fit.channels_fitted);
  }
}

// θ and the uncertainty for every channel and in the input's units.
void ReportInInputUnits(const PreparedData& prepared, FitState* state) {
  FitUncertainty& uncertainty = state->result.uncertainty;
  // A tied channel's copies share its uncertainty.
  if (prepared.tied()) {
    CopyTiedChannels(&state->theta);
    const auto copy_channel = [](auto* list) {
      const auto copy = *list;
      for (const auto& [index, value] : copy) {
        if (index >= kLogShininess || index % 3 != 0) continue;
        list->emplace_back(index + 1, value);
        list->emplace_back(index + 2, value);
      }
      std::sort(list->begin(), list->end());
    };
    copy_channel(&uncertainty.standard_error);
    copy_channel(&uncertainty.bound_limit);
    copy_channel(&uncertainty.unconstrained);
    copy_channel(&uncertainty.at_bound);
  }
  // Back to the input's units.
  prepared.Unscale(&state->theta);
  for (auto* list : {&uncertainty.standard_error, &uncertainty.bound_limit}) {
    for (auto& [index, value] : *list) value = prepared.UnscaleStandardError(index, value);
  }
  uncertainty.residual_sigma *= prepared.ResidualScale();
  state->result.loss_scale *= prepared.ResidualScale();
}

// What the analysis found, as warnings a user reads before trusting the values.
void ReportFindings(const ParameterPlan& plan, FitResult* result) {
  const FitUncertainty& uncertainty = result->uncertainty;
  result->unconstrained = uncertainty.unconstrained;
  for (const auto& [index, why] : result->unconstrained) {
    result->warnings.push_back(ParameterName(index) + " is not determined by the data: " + why);
  }
  if (!plan.scale_pinned && uncertainty.ambiguous) {
    // The null direction above is the gauge, not a lack of data: say so, and how to pin it.
    result->unpinned_scale =
        "no scale is pinned: a is held at 0 and none of kd, ks, a, b, c at a non-zero value, so "
        "scaling them together changes no value and the data cannot fix it; hold one at a "
        "non-zero value, e.g. FitOptions::fixed[attenuation.quadratic] = 1 (inverse-square "
        "fall-off)";
    result->warnings.push_back(result->unpinned_scale);
  }
  for (const auto& [index, why] : uncertainty.at_bound) {
    result->warnings.push_back(ParameterName(index) + " is " + why +
                               ": no symmetric interval is given (see fit.uncertainty.at_bound)");
  }
  if (!uncertainty.untrustworthy.empty()) {
    // The cause biases the whole fit, not one parameter: every fitted value is named.
    std::string names;
    for (int k : plan.FreeIndices()) names += (names.empty() ? "" : ", ") + ParameterName(k);
    result->warnings.push_back("not usable: " + uncertainty.untrustworthy +
                               "; so none of the fitted values (" + names + ") can be trusted");
  }
  for (const std::string& w : uncertainty.warnings) result->warnings.push_back(w);
  if (!uncertainty.note.empty()) result->warnings.push_back("uncertainty: " + uncertainty.note);
}

// Stage "report": the result in the input's units, with the user's options, its warnings and
// its verdict.
FitResult Report(const FitContext& fit, const PreparedData& prepared, const FitOptions& options,
                 const std::array<double, kNumParameters>& start,
                 std::chrono::steady_clock::time_point began, FitState* state) {
  ReportCosts(fit, prepared, start, state);
  ReportInInputUnits(prepared, state);
  FitResult& result = state->result;
  ReportFindings(state->plan, &result);
  result.options = options;
  result.dropped = fit.data.dropped;
  result.material = ThetaToMaterial(state->theta.data(), fit.data.model);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();
  if (!std::isfinite(result.cost) || !std::isfinite(result.rmse)) {
    result.converged = false;
    result.termination += " (the final cost is not finite)";
  }
  result.usable = result.converged && !result.uncertainty.ambiguous &&
                  result.uncertainty.untrustworthy.empty() && result.distrust.empty();
  fit.trace->Mark("report");
  return std::move(result);
}

}  // namespace

FitResult FitMaterial(const FitData& input, const FitOptions& options) {
  CheckOptions(options);
  CheckHasSamples(input);
  const auto began = std::chrono::steady_clock::now();
  StageTrace trace(options.trace);

  // What the samples can tell: uninformative samples and tied channels (identifiability.h). The
  // preparation reads the user's options (it decides the units); every stage after it the
  // options in the data's units, and only the report the user's again.
  const PreparedData prepared = PrepareFitData(input, options);
  trace.Mark("prepare data");
  const FitOptions scaled = prepared.ScaledOptions(options);
  const FitContext fit{prepared.data(),
                       scaled,
                       ResolveThreadCount(options.num_threads),
                       prepared.tied() ? 1 : 3,
                       AutomaticLossScale(options),
                       &trace};

  ParameterPlan plan = PlanFit(fit);
  const FitStart start = FindStart(fit, prepared.distance_scale(), &plan);
  FitState state = InitialState(fit, std::move(plan), start, PreparedResult(prepared, options));
  SolveWithHolds(fit, start.theta, &state);
  ReleaseStartHolds(fit, start.holds, &state);
  CheckSolution(fit, &state);
  return Report(fit, prepared, options, start.theta, began, &state);
}

}  // namespace phongfit

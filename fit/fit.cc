// FitMaterial as a pipeline of stages, each a function below, in the order they run:
//   prepare (identifiability.h) → plan (parameter_plan.h) → start (initialize.h, multi_start.h)
//   → solve with holds (solve.h) → post-fit checks (post_fit_checks.cc) → report (fit_report.cc),
// over the state in fit_stages.h.
// Every stage before the report works in the data's units (PreparedData::ScaledOptions); the
// report converts the result back to the input's and is the only one that sees the user's options.
#include "phongfit/fit/fit.h"

#include <chrono>
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "fit_stages.h"
#include "generic_fit.h"
#include "identifiability.h"
#include "initialize.h"
#include "multi_start.h"
#include "parameter_plan.h"
#include "phongfit/core/error.h"
#include "solve.h"
#include "util/parallel.h"

namespace phongfit {

namespace pipeline {

namespace {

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

// One solve of the plan as it stands, the robust scale re-estimated until it settles
// (AutomaticLossScale), then the uncertainty at the solution.
void SolveAndAnalyse(const FitContext& fit, const std::array<double, kNumParameters>& start,
                     FitState* state) {
  constexpr int kMaxScaleRounds = 4;
  for (int round = 0; round < kMaxScaleRounds; ++round) {
    Solve(fit.data, state->plan, state->loss.get(), fit.options, fit.num_threads, &state->theta,
          &state->result, /*search_on_bounds=*/true, &state->sums, &state->attenuation_boxed);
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
    bool attenuation_boxed;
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
        state->attenuation_boxed = before->attenuation_boxed;
        state->loss = MakeLoss(fit.options.loss, state->result.loss_scale);
        state->data_holds.pop_back();
        break;
      }
    }
    std::string why;
    const int drop =
        InseparableAttenuation(state->result.uncertainty, state->theta, state->plan, &why);
    if (drop < 0 || pass >= 2) break;
    before = BeforeHold{state->result, state->theta, state->plan, state->attenuation_boxed};
    state->plan.Fix(drop, 0.0, why);
    state->data_holds.push_back(drop);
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
    bool free_boxed = false;
    Solve(fit.data, released, state->loss.get(), fit.options, fit.num_threads, &free_theta,
          &free_result, /*search_on_bounds=*/true, /*final_sums=*/nullptr, &free_boxed);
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
    state->attenuation_boxed = free_boxed;
    state->result.fixed = state->plan.fixed;
  }
  for (int k : holds) {
    if (!state->plan.free[k]) state->data_holds.push_back(k);
  }
}

// A hold made by a rule of the data (FitState::data_holds) is a choice the data did not force: the
// coefficient is told from 0 only weakly, and the errors of the parameters it trades with (kd, ks
// through f_att) conditional on it held are too narrow (measured on random scenes of one or two
// point lights under 1% relative noise: 95% intervals covered the truth 79% of the time, kd 7–80%
// off at up to 136 standard errors where b was held at 0). The errors reported are those of the
// covariance with the held coefficients free at the solution (their uncertainty kept, not their
// bound: EstimateUncertainty's `unconditional`). Where the data do not determine a held
// coefficient even so (a null direction), the intervals stay conditional, and say so.
void UnconditionalErrors(const FitContext& fit, FitState* state) {
  FitUncertainty& reported = state->result.uncertainty;
  if (state->data_holds.empty() || !reported.available) return;
  ParameterPlan released = state->plan;
  for (int k : state->data_holds) released.Release(k);
  const FitUncertainty freed = Uncertainty(fit, *state, released, state->theta, state->data_holds);
  std::string names;
  for (int k : state->data_holds) names += (names.empty() ? "" : ", ") + ParameterName(k);
  bool determined = freed.available;
  for (const auto& [index, why] : freed.unconstrained) {
    determined = determined && std::find(state->data_holds.begin(), state->data_holds.end(),
                                         index) == state->data_holds.end();
  }
  if (!determined) {
    reported.conditional_on = state->data_holds;
    reported.note += std::string(reported.note.empty() ? "" : "; ") +
                     "the standard errors are conditional on " + names +
                     " held by the fit: the data do not determine it even so";
    return;
  }
  for (auto& [index, se] : reported.standard_error) {
    for (const auto& [j, freed_se] : freed.standard_error) {
      // At least the conditional error: the freed covariance's block is no smaller, up to
      // rounding.
      if (j == index) se = std::max(se, freed_se);
    }
    if (index == kLogShininess) {
      reported.shininess_standard_error = std::exp(state->theta[kLogShininess]) * se;
    }
  }
  reported.note += std::string(reported.note.empty() ? "" : "; ") +
                   "the standard errors include the uncertainty of " + names +
                   ", held by the fit (the covariance with it free at the solution)";
}

}  // namespace

}  // namespace pipeline

namespace {

// FitMaterial after its checks: `prepare()` gives the PreparedData (of a copy of the input, or of
// the input itself where the fit owns it).
template <typename Prepare>
FitResult FitPrepared(const FitOptions& options, const Prepare& prepare) {
  const auto began = std::chrono::steady_clock::now();
  pipeline::StageTrace trace(options.trace);

  // What the samples can tell: uninformative samples and tied channels (identifiability.h). The
  // preparation reads the user's options (it decides the units); every stage after it the
  // options in the data's units, and only the report the user's again.
  const PreparedData prepared = prepare();
  trace.Mark("prepare data");
  const FitOptions scaled = prepared.ScaledOptions(options);
  const pipeline::FitContext fit{prepared.data(),
                                 scaled,
                                 ResolveThreadCount(options.num_threads),
                                 prepared.tied() ? 1 : 3,
                                 pipeline::AutomaticLossScale(options),
                                 &trace};

  ParameterPlan plan = pipeline::PlanFit(fit);
  const pipeline::FitStart start = pipeline::FindStart(fit, prepared.distance_scale(), &plan);
  pipeline::FitState state = pipeline::InitialState(fit, std::move(plan), start,
                                                    pipeline::PreparedResult(prepared, options));
  pipeline::SolveWithHolds(fit, start.theta, &state);
  pipeline::ReleaseStartHolds(fit, start.holds, &state);
  pipeline::CheckSolution(fit, &state);
  pipeline::UnconditionalErrors(fit, &state);
  return pipeline::Report(fit, prepared, options, start.theta, began, &state);
}

}  // namespace

FitResult FitMaterial(const FitData& input, const FitOptions& options) {
  // The model is the data's (BuildFitData's); one without an analytic kernel is fitted from its
  // descriptor alone.
  if (!HasFastKernel(input.model)) return FitGeneric(input, options);
  pipeline::CheckOptions(options);
  CheckHasSamples(input);
  return FitPrepared(options, [&] { return PrepareFitData(input, options); });
}

FitResult FitMaterial(FitData&& input, const FitOptions& options) {
  if (!HasFastKernel(input.model)) return FitGeneric(input, options);
  pipeline::CheckOptions(options);
  CheckHasSamples(input);
  return FitPrepared(options, [&] { return PrepareFitData(std::move(input), options); });
}

}  // namespace phongfit

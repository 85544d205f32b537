// The per-pixel fit (varying_fit.h) as a pipeline of stages, each a function below over the state
// they share, in the order they run (FitInDataUnits):
//   pixel index (pixel_index.h) → uniform fit (fit.h) → plan (parameter_plan.h) → start
//   (start.h) → shared solve (shared_solve.h) ⇄ pixel choice (pixel_choice.h) → errors
//   (shared_errors.h) → maps (maps.h) → verdict → report (report.cc).
// Every pass over the pixels is the variable projection of projection.h. Every stage between the
// uniform fit and the report works in the data's units (ChooseDataUnits); Unscale converts the
// result back to the input's.
#include "phongfit/fit/varying_fit.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "estimate_uncertainty.h"
#include "fit_stages.h"
#include "generic_fit.h"
#include "identifiability.h"
#include "parameter_plan.h"
#include "phongfit/core/error.h"
#include "sample_cost.h"
#include "util/format.h"
#include "util/parallel.h"
#include "varying/maps.h"
#include "varying/pixel_choice.h"
#include "varying/pixel_index.h"
#include "varying/projection.h"
#include "varying/shared_errors.h"
#include "varying/shared_solve.h"
#include "varying/start.h"
#include "varying/varying_stages.h"

namespace phongfit {

namespace varying {

namespace {

// The per-pixel fit's own rules beside VaryingParameters::Check (every problem reported at once).
void CheckVaryingOptions(const FitData& data, const FitOptions& options,
                         const VaryingParameters& vary) {
  std::vector<std::string> errors;
  vary.Check(&errors, "VaryingParameters", "VaryingParameters::shrink");
  // The projection assembles the Phong family's values and partials (phong_kernel.h).
  if (!HasFastKernel(data.model)) {
    errors.push_back("model " + std::string(ToString(data.model)) +
                     ": a per-pixel fit is of blinn-phong or phong only");
  }
  if (options.loss != LossType::kNone) {
    errors.push_back("FitOptions::loss: a per-pixel fit is plain least squares only, got " +
                     std::string(ToString(options.loss)));
  }
  for (const auto& [index, value] : options.fixed) {
    if ((index >= kKd && index < kKd + 3) || (vary.ks && index >= kKs && index < kKs + 3)) {
      errors.push_back("FitOptions::fixed[" + ParameterName(index) + "]: " +
                       (index < kKs ? "kd" : "ks") + " varies per pixel and cannot be held");
    }
    if (vary.shininess && index == kLogShininess) {
      errors.push_back("FitOptions::fixed[" + ParameterName(index) +
                       "]: the shininess varies per pixel and cannot be held");
    }
  }
  if (errors.empty()) return;
  std::string message = errors.front();
  for (size_t k = 1; k < errors.size(); ++k) message += "\n  " + errors[k];
  throw InputError(message);
}

// The one material's cost ½Σw·r² over every sample of `data`.
double UniformCost(const FitData& data, const Material& material, int num_threads) {
  const std::array<double, kNumParameters> theta = MaterialToTheta(material);
  NormalEquations sums;
  Accumulate(data, theta.data(), nullptr, false, ResolveThreadCount(num_threads), &sums);
  return sums.cost;
}

// Σ w over the rows of `data`.
double TotalWeight(const FitData& data) {
  double total = 0.0;
  for (size_t i = 0; i < data.size(); ++i) total += data.Weight(i);
  return total;
}

// √(Σ w·r² / (3·Σ w)) of a cost ½Σ w·r² over three channels; 0 where no row has weight.
double WeightedRmse(double cost, double total_weight) {
  return total_weight > 0.0 ? std::sqrt(2.0 * cost / (3.0 * total_weight)) : 0.0;
}

// Stage "plan": what the scene and the options let the shared parameters show — the plan's rules
// before any fit (the user's holds, the gauge, no ambient light, no point light, no highlight; see
// parameter_plan.h). The uniform fit's later holds are not carried over: they judged a model
// without per-pixel kd (measured: b held at 0 by the uniform fit of a checker, so the varying
// fit ended at 4e-5 instead of 0 on exact data).
VaryingState PlanShared(const VaryingContext& fit, VaryingFitResult* result) {
  VaryingState state;
  state.plan = PlanParameters(fit.input.data, fit.options);
  PlanObservability(fit.input.data, &state.plan);
  state.theta = MaterialToTheta(fit.uniform);
  for (int i = 0; i < kNumParameters; ++i) {
    if (i >= kKd && i < kKd + 3) continue;  // per pixel
    if (state.plan.free[i]) {
      state.free.push_back(i);
    } else {
      state.theta[i] = state.plan.theta[i];
    }
  }
  for (const auto& [index, why] : state.plan.fixed) {
    if (index < kKd || index >= kKd + 3) result->fixed.emplace_back(index, why);
  }
  result->pixels = fit.index.size();
  result->samples = fit.input.data.size();
  state.total_weight = TotalWeight(fit.input.data);
  return state;
}

// Stage "start": the multi-start's basin (start.h) and, with ks per pixel, the fit of kd alone
// (one ks for every pixel) solved to its end from there, where the pixels that fit their own ks
// are then chosen (measured on 1200 random noise-free scenes, half of them with ks per pixel: 4
// usable and wrong when each start chose the pixels at its own shininess, 2 so, neither with ks
// per pixel).
void FindSharedStart(const VaryingContext& fit, VaryingState* state, VaryingFitResult* result) {
  state->theta = ChooseProjectedStart(fit.input, fit.index, state->free, fit.uniform.kd,
                                      /*vary_ks=*/false, fit.options, fit.num_threads, state->theta,
                                      &fit.trace);
  fit.trace.Mark("multi-start");
  state->projection = Projection{fit.uniform.kd, {}, {}, {}};
  if (!fit.vary.ks) return;
  SolveOutcome kd_alone;
  SolveProjected(fit.input, fit.index, state->free, state->projection, fit.options, fit.num_threads,
                 true, &state->theta, &kd_alone);
  result->iterations += kd_alone.iterations;
  fit.trace.Mark("kd alone");
}

// The pixel choice at the state's θ (pixel_choice.h), and what it leaves to the shared solve.
void Choose(const VaryingContext& fit, VaryingState* state) {
  state->choice = ChoosePixels(fit.input, fit.index, state->theta.data(), fit.uniform.kd,
                               fit.vary.shininess, fit.num_threads);
  state->free = FreeForChoice(state->plan_free, state->choice);
  state->projection.own_ks = state->choice.own;
  state->projection.own_s = state->choice.own_s;
}

// The most a pixel choice that has not settled may move the shared parameters, in their standard
// errors, for the fit to be trusted: the rule kOutlierShift makes for a robust fit's trimmed step
// (estimate_uncertainty.h), the same question (does what the fit cannot decide move the answer
// beyond its intervals?). Measured: 1.04 on a 144-pixel set at σ = 0.5% of the values, where 8
// pixels near the thresholds flip (its errors cover the truth as they should).
constexpr double kMaxChoiceShift = 3.0;

// Where the pixel choice has not settled: how far the shared parameters move, in their standard
// errors at the state's θ, when solved again with the `next` choice (the largest over the free
// shared parameters; infinite where an error is 0 and a parameter moves, or where σ̂ is not
// known). Noise moves pixels near the choice's thresholds back and forth (measured: 8 of 144
// pixels, σ = 0.5% of the values, --vary kd,ks,shininess); where that changes the shared
// parameters by less than their errors, the choice is settled as far as the data can tell.
double ChoiceShift(const VaryingContext& fit, const VaryingState& state, const KsChoice& next) {
  ProjectedSums sums;
  ProjectAll(fit.input, fit.index, state.theta.data(), state.projection, fit.num_threads, &sums,
             nullptr);
  const double sigma2 = SharedSigma2(sums, state.free.size(), 3 * fit.input.data.size(),
                                     std::sqrt(WeightedSquareSum(fit.input.data, fit.num_threads)));
  if (!(sigma2 > 0.0)) return INFINITY;  // no degree of freedom left: σ̂ is not known
  std::string undetermined;
  const Eigen::MatrixXd covariance = CovarianceOf(sums, state.free, sigma2, &undetermined);
  Projection projection = state.projection;
  projection.own_ks = next.own;
  projection.own_s = next.own_s;
  std::array<double, kNumParameters> theta = state.theta;
  SolveOutcome outcome;
  SolveProjected(fit.input, fit.index, FreeForChoice(state.plan_free, next), projection,
                 fit.options, fit.num_threads, true, &theta, &outcome);
  double shift = 0.0;
  for (int k : state.free) {
    const double change = std::abs(theta[k] - state.theta[k]);
    const double se = std::sqrt(std::max(covariance(k, k), 0.0));
    if (change == 0.0) continue;
    shift = std::max(shift, se > 0.0 ? change / se : INFINITY);
  }
  return shift;
}

// Stage "shared solve": the projected solve (shared_solve.h). With ks per pixel, which pixels fit
// their own ks depends on the lobe (ChooseOwnKs): chosen at the start, then again at each solve's
// end, and solved again until the choice holds (at most kMaxKsRounds solves). The shared ks is
// then a parameter of θ that only the other pixels use.
void SolveShared(const VaryingContext& fit, VaryingState* state, VaryingFitResult* result) {
  state->plan_free = state->free;
  if (fit.vary.ks) Choose(fit, state);
  for (int round = 0;; ++round) {
    SolveOutcome solve;
    SolveProjected(fit.input, fit.index, state->free, state->projection, fit.options,
                   fit.num_threads, true, &state->theta, &solve);
    if (round == 0) result->initial_cost = solve.initial_cost;
    result->iterations += solve.iterations;
    result->converged = solve.converged;
    result->termination = solve.termination;
    if (!fit.vary.ks) break;
    KsChoice next = ChoosePixels(fit.input, fit.index, state->theta.data(), fit.uniform.kd,
                                 fit.vary.shininess, fit.num_threads);
    const Projection& projection = state->projection;
    if (next.own == projection.own_ks && next.own_s == projection.own_s) break;
    if (round + 1 == kMaxKsRounds) {
      size_t changed = 0;
      for (size_t k = 0; k < fit.index.size(); ++k) {
        changed += next.own[k] != projection.own_ks[k] ||
                   (fit.vary.shininess && next.own_s[k] != projection.own_s[k]);
      }
      const std::string what = std::string("which pixels fit their own ks") +
                               (fit.vary.shininess ? " and s" : "") + " still changed after " +
                               std::to_string(kMaxKsRounds) + " solves (" +
                               std::to_string(changed) + " pixels)";
      const double moved = ChoiceShift(fit, *state, next);
      if (moved <= kMaxChoiceShift) {
        result->warnings.push_back(
            what + ": the shared parameters solved with either choice differ by " +
            FormatShort(moved) +
            " standard errors at most; the maps are those of the last solve's choice");
      } else {
        // The shared parameters are the optimum of a choice their own solution does not make, and
        // the other choice's optimum is beyond their errors: no fixed point was found, and
        // nothing says the last solve is near one.
        state->unsettled_reason = what + ": the shared parameters solved with the next choice " +
                                  "move by " + FormatShort(moved) + " standard errors";
      }
      break;
    }
    state->choice = std::move(next);
    state->free = FreeForChoice(state->plan_free, state->choice);
    state->projection.own_ks = state->choice.own;
    state->projection.own_s = state->choice.own_s;
  }
  fit.trace.Mark("projected solve");
}

// Stage "errors": the final pass at the solution, its cost, what the data do not determine
// (shared_errors.h), the shared parameters' covariance and standard errors, and the stop check.
Eigen::MatrixXd SharedErrorsAtSolution(const VaryingContext& fit, const VaryingState& state,
                                       VaryingFitResult* result) {
  const PixelFitData& input = fit.input;
  ProjectedSums sums;
  ProjectAll(input, fit.index, state.theta.data(), state.projection, fit.num_threads, &sums,
             nullptr);
  if (state.free.empty()) result->initial_cost = sums.cost;
  result->cost = sums.cost;
  result->rmse = WeightedRmse(sums.cost, state.total_weight);
  const double value_norm = std::sqrt(WeightedSquareSum(input.data, fit.num_threads));
  std::vector<int> determined = state.free;
  NameUnmeasuredHighlight(input, fit.index, state.theta, state.projection, fit.num_threads, sums,
                          value_norm, &determined, result);
  if (SharedSHeldByChoice(fit, state)) {
    // The shared ks is fitted at a width no sample chose (the held s), from the few highlight
    // samples of the pixels that keep the shared lobe, if any: it is not measured, and its
    // standard error, conditional on the held s, would claim what the data do not say (measured
    // on random image scenes, --vary kd,ks,shininess: the shared ks.r 0.52 against a truth of
    // 58.6 at 1.1e6 standard errors, ks 0 against 0.69 with an error of 1e-14). It is named and
    // reported without an error, but stays in the covariance: what trades with it (c, ka through
    // the shared lobe's tails) keeps its uncertainty, or is named with it where the trade is a
    // null direction (measured: left out, c 4925 against a truth of 0.056 at 81 standard errors).
    for (int k : determined) {
      if (k >= kKs && k < kKs + 3) {
        result->unconstrained.emplace_back(
            k,
            "the shared shininess is held (no pixel that keeps the shared lobe shows it): the "
            "shared ks, fitted at a width the data did not choose, is not measured");
      }
    }
  }
  const Eigen::MatrixXd covariance =
      SharedCovariance(sums, determined, 3 * input.data.size(), value_norm, result);
  // A stop farther from the minimum than the standard errors say it may be: not converged
  // (the verdict), however Ceres' tests ended the solve.
  if (result->converged && result->unusable_reason.empty()) {
    // In σ̂, but not below kStopRoundingSlack of its floor: on exact data what is left is rounding.
    const double sigma =
        std::max(result->residual_sigma,
                 kStopRoundingSlack * RoundingSigma(value_norm, 3 * input.data.size()));
    const double distance = StopDistance(sums, determined, state.theta, sigma * sigma);
    if (distance > kMaxStopDistance) {
      result->converged = false;
      result->termination = "it stopped " + FormatShort(distance) +
                            " standard errors from the minimum of its linear model (" +
                            result->termination + ")";
    }
  }
  for (int i = 0; i < kNumParameters; ++i) {
    double se = std::sqrt(std::max(covariance(i, i), 0.0));
    // The shininess is fitted as log s: its standard error in s is s·σ(log s) (first order).
    if (i == kLogShininess) se *= std::exp(state.theta[kLogShininess]);
    result->standard_error[i] = se;
  }
  return covariance;
}

// The maps again at the same θ with the prior, towards the shared material (the λ = 0 maps'
// precision-weighted kd, θ's ks). Their standard errors are those of the joint problem with the
// pseudo-samples among the data, σ̂²·(JᵀJ + P)⁻¹: a pass with the prior gives the Schur
// complement with H_ll + P, whose inverse is that problem's shared block, and a second pass each
// pixel's errors from it. σ̂ stays the λ = 0 fit's (the shrunk maps' residuals hold the prior's
// bias, which is no noise), and so do the shared parameters' reported errors: θ was fitted
// without the prior.
void Shrink(const VaryingContext& fit, VaryingState* state, const SharedErrors& errors,
            std::vector<PixelOutcome>* outcomes, VaryingFitResult* result) {
  Projection& projection = state->projection;
  projection.shrink.weight = fit.vary.shrink;
  projection.shrink.kd = PrecisionWeightedKd(*outcomes, result->material.kd);
  projection.shrink.ks = result->material.ks;
  TypicalInformation(*outcomes, &projection.shrink);
  ProjectedSums shrunk;
  ProjectAll(fit.input, fit.index, state->theta.data(), projection, fit.num_threads, &shrunk,
             nullptr);
  // The prior adds curvature to the pixels' values only: a shared direction it leaves
  // undetermined is one the λ = 0 analysis has named already.
  std::string undetermined;
  const Eigen::MatrixXd shrunk_covariance =
      CovarianceOf(shrunk, state->free, errors.sigma2, &undetermined);
  const SharedErrors shrunk_errors{&shrunk_covariance, errors.sigma2};
  ProjectAll(fit.input, fit.index, state->theta.data(), projection, fit.num_threads, &shrunk,
             outcomes, &shrunk_errors);
  result->shrink_kd = projection.shrink.kd;
  result->shrink_ks = projection.shrink.ks;
  result->unshrunk_cost = result->cost;
  result->cost = shrunk.cost;
  result->prior_cost = shrunk.prior_cost;
  result->rmse = WeightedRmse(shrunk.cost, state->total_weight);
}

// Stage "maps": every pixel's values and standard errors at the solution (maps.h), shrunk where
// asked, and the shared material beside them.
void MakeMaps(const VaryingContext& fit, VaryingState* state, const Eigen::MatrixXd& covariance,
              VaryingFitResult* result) {
  std::vector<PixelOutcome> outcomes(fit.index.size());
  const SharedErrors errors{&covariance, result->residual_sigma * result->residual_sigma};
  {
    ProjectedSums again;
    ProjectAll(fit.input, fit.index, state->theta.data(), state->projection, fit.num_threads,
               &again, &outcomes, &errors);
  }
  result->material = ThetaToMaterial(state->theta.data(), fit.input.data.model);
  result->material.kd = MeanKd(fit.index, outcomes, fit.uniform.kd);
  if (fit.vary.shrink > 0.0) Shrink(fit, state, errors, &outcomes, result);
  const bool highlight_unmeasured =
      std::any_of(result->unconstrained.begin(), result->unconstrained.end(),
                  [](const auto& u) { return u.first == kLogShininess; });
  FillMaps(fit.input, fit.index, outcomes, result->material, fit.vary, highlight_unmeasured,
           result);
}

// The varying fit in the data's units, as a pipeline of the stages above:
//   plan → start → shared solve (⇄ pixel choice) → errors → maps → verdict.
void FitInDataUnits(const VaryingContext& fit, VaryingFitResult* result) {
  VaryingState state = PlanShared(fit, result);
  FindSharedStart(fit, &state, result);
  SolveShared(fit, &state, result);
  ReportChoice(fit, state, result);
  const Eigen::MatrixXd covariance = SharedErrorsAtSolution(fit, state, result);
  MakeMaps(fit, &state, covariance, result);
  Verdict(state, result);
  fit.trace.Mark("final pass and maps");
}

// `result`, fitted in `units`, in the input's units: every reflectance (the material's, the maps'
// and their standard errors, the shrinkage's targets) × value / light, b ÷ distance, c ÷
// distance², costs × value²·weight, rmse × value, σ̂ × value·√weight. Powers of 2: exact.
void Unscale(const DataUnits& units, VaryingFitResult* result) {
  std::array<double, kNumParameters> theta = MaterialToTheta(result->material);
  for (int k = 0; k < kNumParameters; ++k) {
    theta[k] = units.Unscale(k, theta[k]);
    if (k != kLogShininess) {
      result->standard_error[k] = units.Unscale(k, result->standard_error[k]);
    }
  }
  result->material = ThetaToMaterial(theta.data(), result->material.model);
  auto unscale_rgb = [&units](int first, Rgb* rgb) {
    for (int c = 0; c < 3; ++c) (*rgb)[c] = units.Unscale(first + c, (*rgb)[c]);
  };
  MaterialMaps& maps = result->maps;
  for (Rgb& kd : maps.kd) unscale_rgb(kKd, &kd);
  for (Rgb& se : maps.kd_standard_error) unscale_rgb(kKd, &se);
  for (Rgb& ks : maps.ks) unscale_rgb(kKs, &ks);
  for (Rgb& se : maps.ks_standard_error) unscale_rgb(kKs, &se);
  unscale_rgb(kKd, &result->shrink_kd);
  unscale_rgb(kKs, &result->shrink_ks);
  const double cost = units.value * units.value * units.weight;
  for (double* c :
       {&result->initial_cost, &result->cost, &result->prior_cost, &result->unshrunk_cost}) {
    *c *= cost;
  }
  result->rmse *= units.value;
  result->residual_sigma *= units.value * std::sqrt(units.weight);
}

// The whole fit: the pixel index, the uniform fit it starts from, FitInDataUnits in the data's
// units, and the uniform fit's figures beside it.
VaryingFitResult Fit(const PixelFitData& input, const FitOptions& options,
                     const VaryingParameters& vary) {
  CheckVaryingOptions(input.data, options, vary);
  CheckHasSamples(input.data);
  const auto began = std::chrono::steady_clock::now();
  VaryingFitResult result;
  result.vary = vary;
  pipeline::StageTrace trace(options.trace);
  const PixelIndex index = IndexPixels(input);
  trace.Mark("pixel index");
  // The start: the uniform fit (its global search, fit.h) of every pixel's samples, or of a
  // subset of whole pixels where there are many (the start needs the shared parameters' basin,
  // not their last digit, which the projected solve on all samples then finds).
  {
    PixelFitData storage;
    PixelIndex storage_index;
    const Subset start = PixelSubset(input, index, kStartSamples, &storage, &storage_index);
    result.uniform_pixels = start.index->size();
    // With Gauss-Newton's model (FitOptions::exact_hessian off): the per-pixel fit was made
    // exact or saying why not (varying_random_scenes_test) from these starts. From the exact
    // Hessian's, regression seed 5000148's projected solve stalled in the lobe's curved valley
    // 575 standard errors from the truth and StopDistance, whose linear model counts the stall's
    // residuals as noise, did not say so.
    FitOptions uniform_options = options;
    uniform_options.exact_hessian = false;
    result.uniform = FitMaterial(start.data->data, uniform_options);
  }
  trace.Mark("uniform fit");
  // The projected solve runs in the data's own units, as the uniform fit does (identifiability.h):
  // values, distances, weights and light colours far from unit scale are rescaled by powers of 2
  // (exact), so that a fit does not depend on them (measured on random noise-free scenes before:
  // weights of 1e-21 left every gradient below Ceres' resolution, and the solve stopped at its
  // start). Data already near unit scale, as photographs are, are fitted as they are, uncopied.
  const DataUnits units = ChooseDataUnits(input.data);
  if (!units.Rescaled()) {
    FitInDataUnits({input, index, options, vary, result.uniform.material,
                    ResolveThreadCount(options.num_threads), trace},
                   &result);
  } else {
    PixelFitData scaled;
    scaled.data = InDataUnits(input.data, units);
    scaled.pixel = input.pixel;
    scaled.width = input.width;
    scaled.height = input.height;
    std::array<double, kNumParameters> uniform = MaterialToTheta(result.uniform.material);
    for (int k = 0; k < kNumParameters; ++k) {
      if (k != kLogShininess) uniform[k] /= units.Unscale(k, 1.0);
    }
    const FitOptions scaled_options = units.ScaledOptions(options);
    const Material scaled_uniform = ThetaToMaterial(uniform.data(), input.data.model);
    FitInDataUnits({scaled, index, scaled_options, vary, scaled_uniform,
                    ResolveThreadCount(scaled_options.num_threads), trace},
                   &result);
    Unscale(units, &result);
  }
  // The one material's cost and rmse, in the input's units (it was fitted in them).
  result.uniform_cost = UniformCost(input.data, result.uniform.material, options.num_threads);
  result.uniform_rmse = WeightedRmse(result.uniform_cost, TotalWeight(input.data));
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();
  return result;
}

}  // namespace

}  // namespace varying

VaryingFitResult FitVaryingMaterial(const PixelFitData& input, const FitOptions& options,
                                    const VaryingParameters& vary) {
  return varying::Fit(input, options, vary);
}

}  // namespace phongfit

// Stage "post-fit checks" of a fit (fit_stages.h): what the solution is checked for before it
// is reported.
#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <string>
#include <vector>

#include "estimate_uncertainty.h"
#include "fit_stages.h"
#include "solve.h"
#include "util/format.h"

namespace phongfit::pipeline {

namespace {

// Reflectances (ka, kd, ks) that ended on their bound 0 were stopped there by Ceres' box
// constraint, which cuts Levenberg-Marquardt's steps short along the bound: measured, with ks.r
// pulled below 0, 51 iterations that stopped on the parameter tolerance 2Δcost = 150 σ̂² above the
// optimum on the bound (b 5 standard errors off). So were a, b and c where the fit ran in the
// user's gauge (a directional light among the samples: the centred fit holds them itself, Solve):
// measured on random noise-free scenes, c on its bound and every step's gain a quarter of what
// Levenberg-Marquardt's model predicted, a parameter-tolerance stop at rmse 1e-7 of the values
// (scene 73000885, 40 samples). The fit is rerun with them held at 0 and kept where it lowers the
// cost and the data still pull each below 0 or agree with it (Karush-Kuhn-Tucker: ∂cost/∂θ_k ≥ 0
// within rounding, PullsAboveBound); they stay fitted parameters on their bound; the uncertainty
// is then estimated anew.
void RefitOnBounds(const FitContext& fit, FitState* state) {
  const ParameterPlan& plan = state->plan;
  FitResult* result = &state->result;
  ParameterPlan held = plan;
  std::vector<int> indices;
  for (const auto& [index, why] : result->uncertainty.at_bound) {
    // Not the shininess: its bounds are no answer (FitUncertainty::untrustworthy). Nor a, b, c
    // where no box held them (FitState::attenuation_boxed: the centred fit, its active sets): no
    // box stopped them short, and the refit would cost a solve and three passes for nothing
    // (measured on 1e6 exact samples whose c is 0, one thread: 0.214 s against 0.155 s, medians
    // of 7, interleaved).
    if (index == kLogShininess || !plan.free[index]) continue;
    if (index >= kAttConstant && !state->attenuation_boxed) continue;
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
  const double value_norm = std::sqrt(WeightedSquareSum(fit.data, fit.num_threads));
  const bool kkt = std::none_of(indices.begin(), indices.end(),
                                [&](int k) { return PullsAboveBound(after, k, value_norm); });
  if (!AllFinite(candidate) || !kkt || !outcome.converged || !(after.cost < before.cost)) return;
  state->theta = candidate;
  result->termination = outcome.termination;
  result->brief_report = outcome.brief_report;
  result->converged = outcome.converged;
  result->uncertainty = Uncertainty(fit, *state, state->plan, state->theta);
  fit.trace->Mark("refit on bounds");
}

// A solve that ended farther from its linear model's minimum than the standard errors say it may
// be did not converge, whatever stopped it (FitUncertainty::stop_distance): measured on random
// noise-free scenes, scene 12001186 (a highlight of s ≈ 8400 seen by few samples) stopped on
// Ceres' parameter tolerance after 67 steps of ever less along the ks-s valley, rmse 2.5e-8 of
// the values and ks 3× its truth, called converged and usable.
void CheckStopDistance(FitState* state) {
  FitResult& result = state->result;
  const double distance = result.uncertainty.stop_distance;
  // And a step beyond kConvergedChange: on exact data a solve that stopped a hair from the
  // minimum (rmse 1e-12 of the values, say) has residuals its model explains all of, so a
  // distance of √(m − p) in its own σ̂, and a step far below it.
  if (!result.converged || !(distance > kMaxStopDistance) ||
      !(result.uncertainty.stop_step > kConvergedChange)) {
    return;
  }
  result.converged = false;
  result.termination = "it stopped " + FormatShort(distance) +
                       " standard errors from the minimum of its linear model (" +
                       result.termination + ")";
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
  std::string moving;
  for (int k : plan.FreeIndices()) {
    // A coefficient at 0 that stays there did not move (0/0 would say it did).
    if (probe[k] == theta[k]) continue;
    const double change =
        std::abs(probe[k] - theta[k]) / ChangeReference(theta.data(), k, probe[k]);
    if (!(change <= kConvergedChange)) {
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

}  // namespace

void CheckSolution(const FitContext& fit, FitState* state) {
  RefitOnBounds(fit, state);
  CheckStopDistance(state);
  ProbeNonConvergence(fit, state);
  CheckMissedHighlight(fit, state);
}

}  // namespace phongfit::pipeline

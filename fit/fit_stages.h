// The state a fit's stages share (fit.cc lists them): internal to fit/, not part of the API.
// fit.cc runs prepare, plan, start and the solve with holds; post_fit_checks.cc the checks of
// the solution; fit_report.cc the report.
#ifndef PHONGFIT_FIT_FIT_STAGES_H_
#define PHONGFIT_FIT_FIT_STAGES_H_

#include <ceres/loss_function.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <vector>

#include "estimate_uncertainty.h"
#include "identifiability.h"
#include "parameter_plan.h"
#include "phongfit/core/model.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_data.h"
#include "phongfit/fit/fit_options.h"
#include "sample_cost.h"

namespace phongfit::pipeline {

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
  void Note(const char* line) const {
    if (enabled_) std::fprintf(stderr, "phongfit trace: %s\n", line);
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

inline bool AllFinite(const std::array<double, kNumParameters>& theta) {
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
  // The last solve's pass at the θ it returned, where it has one (Solve's final_sums): the
  // uncertainty and the costs at that θ are taken from it, not summed again.
  std::optional<SumsAtTheta> sums;
  // Whether the solve that gave θ kept a, b, c ≥ 0 by Ceres' box (Solve's attenuation_boxed):
  // only then is a coefficient on its bound refitted held (post_fit_checks.cc RefitOnBounds).
  bool attenuation_boxed = false;
  // Attenuation coefficients held by a rule of the data (SolveWithHolds' InseparableAttenuation,
  // the start's PlanAttenuationSeparability), not by the user or the gauge: the reported errors
  // are made unconditional on them (fit.cc UnconditionalErrors).
  std::vector<int> data_holds;
};

// The solve's sums where they are those at θ under the current loss (plain least squares), else
// null.
inline const NormalEquations* SumsAt(const FitState& state,
                                     const std::array<double, kNumParameters>& theta) {
  return state.loss == nullptr && state.sums && state.sums->At(theta) ? &state.sums->sums : nullptr;
}

// What the data determine at the solution (uncertainty.h), for `state` as it stands.
// `unconditional` as EstimateUncertainty's.
inline FitUncertainty Uncertainty(const FitContext& fit, const FitState& state,
                                  const ParameterPlan& plan,
                                  const std::array<double, kNumParameters>& theta,
                                  const std::vector<int>& unconditional = {}) {
  return EstimateUncertainty(fit.data, theta.data(), plan.FreeIndices(), state.loss.get(),
                             ToString(fit.options.loss), fit.channels_fitted, fit.num_threads,
                             kNullDirectionRatio, /*test_noise_model=*/true, SumsAt(state, theta),
                             unconditional);
}

// The cost at θ under the current loss. (A pass with the Jacobian sums the cost as one without:
// the same bits.)
inline double CostAt(const FitContext& fit, const FitState& state,
                     const std::array<double, kNumParameters>& theta) {
  if (const NormalEquations* sums = SumsAt(state, theta)) return sums->cost;
  NormalEquations sums;
  Accumulate(fit.data, theta.data(), state.loss.get(), false, fit.num_threads, &sums);
  return sums.cost;
}

// Stage "post-fit checks" (post_fit_checks.cc): the reflectance-bound refit, the non-convergence
// probe and the missed-highlight check, each of which may change the result.
void CheckSolution(const FitContext& fit, FitState* state);

// Stage "report" (fit_report.cc): the result in the input's units, with the user's `options`,
// its warnings and its verdict. `start` is the solve's start, `began` when the fit began.
FitResult Report(const FitContext& fit, const PreparedData& prepared, const FitOptions& options,
                 const std::array<double, kNumParameters>& start,
                 std::chrono::steady_clock::time_point began, FitState* state);

}  // namespace phongfit::pipeline

#endif  // PHONGFIT_FIT_FIT_STAGES_H_

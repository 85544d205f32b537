// Options of a fit, as data: every field has a default and a reason; Check() reports every problem
// at once; ToJson() records them in the output so a result says how it was made.
#ifndef PHONGFIT_FIT_FIT_OPTIONS_H_
#define PHONGFIT_FIT_FIT_OPTIONS_H_

#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "phongfit/core/model.h"

namespace phongfit {

enum class LossType { kNone, kHuber, kCauchy };
std::string_view ToString(LossType loss);
std::optional<LossType> ParseLossType(std::string_view name);

// "ka.r", …, "ks.b", "shininess", "attenuation.constant", "attenuation.linear",
// "attenuation.quadratic": the names of θ's entries (see model.h ParameterIndex).
std::string ParameterName(int index);

struct FitOptions {
  // (The model fitted is the FitData's, from BuildFitData: it is given once.)

  // Parameters held at a given value instead of fitted: θ index → value, shininess as s (not
  // log s). Unless one of a, b, c is held here at a non-zero value, a = 1 is held to pin the
  // gauge (see parameter_plan.h).
  std::map<int, double> fixed;

  // The loss applied to each residual; kNone is plain least squares.
  LossType loss = LossType::kNone;
  // The loss's scale (where it turns from quadratic to robust), in the values' units. 0: chosen
  // from the residuals of the initial fit (1.345 σ for Huber, 2.385 σ for Cauchy, σ from the
  // median absolute residual: 95% efficiency under Gaussian noise).
  double loss_scale = 0.0;

  // Levenberg-Marquardt iterations at most.
  int max_iterations = 100;
  // Stop when the cost changes by less than this fraction in an iteration. A change of 1e-12 of
  // the cost moves the parameters by ~1e-6 of their standard errors (statistically nothing),
  // and it stays above the rounding of the cost's sum over 1e7 samples (~1e-14), where steps
  // would only be rejected at random.
  double function_tolerance = 1e-12;
  // Stop when the step is smaller than this fraction of the parameters.
  double parameter_tolerance = 1e-12;
  // Stop when the largest gradient entry falls below this (the cost is ½Σ w r² in the values'
  // units, so this is tiny on purpose: the two relative tolerances above decide).
  double gradient_tolerance = 1e-30;

  // Fit the attenuation in the centred gauge where the plan allows (solve.cc, CentredGauge): the
  // same minimum in far fewer iterations where the distances span little. false runs every
  // iteration in the user's gauge: for tests and benchmarks that compare the two. Not recorded in
  // ToJson(): it changes how the minimum is reached, not which.
  bool centred_attenuation = true;

  // Levenberg-Marquardt's model of the cost: where the fit's residuals are large (its
  // linearisation explains less than kNewtonSwitch of them, sample_cost.h) and the exact Hessian
  // JᵀJ + S, S = Σ w·r·∇²I, predicted the last step better, that instead of Gauss-Newton's JᵀJ,
  // which there converges only linearly (docs/diligent.md, "Convergence"; the conditions in
  // SampleCostFunction::ChooseExactHessian). Plain least squares only (robust losses keep JᵀJ).
  // false is Gauss-Newton's model throughout: for tests and benchmarks that compare the two. Not
  // recorded in ToJson(), like centred_attenuation.
  bool exact_hessian = true;

  // Start the fit from the best of several local solves on the data (or a subset of it), one
  // from each basin of the shininess the search found (multi_start.h, ChooseStart). false starts
  // from the search's best point: for tests and benchmarks that measure the solver from one start.
  // Not recorded in ToJson(), like centred_attenuation.
  bool multi_start = true;

  // Diagnostics for developers: Ceres' per-iteration table on standard output, the multi-start's
  // starts and each stage's seconds on standard error. Not recorded in ToJson(), like
  // multi_start: it changes what is printed, not the fit.
  bool trace = false;

  // Threads for evaluating the residuals; 0: as many as the machine has. The result does not
  // depend on this: samples are summed in fixed chunks, in a fixed order.
  int num_threads = 0;

  // Appends every problem to `errors`; returns true if there was none.
  bool Check(std::vector<std::string>* errors) const;
  nlohmann::json ToJson() const;
};

// Holds the θ entries NAME stands for at `values` in `options->fixed`: NAME ka, kd or ks (one
// value for all three channels, or three: r, g, b), ka.r … ks.b, shininess (or s: the value is s,
// not log s), a, b, c (or constant, linear, quadratic, or attenuation.constant …). Returns false
// with `error` saying why (an unknown name, a wrong number of values, an entry already held at
// another value) and holds nothing. The command line's --fix and the Python module's `fix` both
// come through here. Values are checked later, by Check().
bool AddHold(std::string_view name, const std::vector<double>& values, FitOptions* options,
             std::string* error);

}  // namespace phongfit

#endif  // PHONGFIT_FIT_FIT_OPTIONS_H_

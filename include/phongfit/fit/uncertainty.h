// What the data determine at the solution θ̂: standard errors, the conditioning of the problem and
// the parameter directions the data do not constrain.
//
// Over the p free parameters, with J the Jacobian of the m weighted residuals √w·r:
//  - plain least squares: Cov = σ̂²·(JᵀJ)⁻¹, σ̂² = 2·cost/(m − p) (the residual variance; exact to
//    first order when the weighted residuals are independent with equal variance);
//  - a robust loss ρ: the sandwich Cov = m/(m − p) · A⁻¹BA⁻¹ with A = Σ (ρ' + 2sρ'')·w·g gᵀ (the
//    M-estimator's Hessian, s = w·r²) and B = Σ (ρ'·w·r)²·g gᵀ (the gradient's spread), g = ∂I/∂θ.
//    Where A is not positive definite (Cauchy's ρ'' < 0 on large residuals) Ceres' A = Σ ρ'·w·g gᵀ
//    is used instead.
//  - least squares on residuals whose variance grows with the prediction (relative noise, as
//    `phongfit synth` adds by default): σ̂²(JᵀJ)⁻¹ assumes equal variance and is too narrow where
//    the values are large. The noise model is chosen by likelihood (kRelativeNoiseEvidence) and,
//    where relative, the heteroscedasticity-consistent sandwich m/(m − p)·A⁻¹BA⁻¹ with
//    A = JᵀJ, B = Σ (w·r)²·g gᵀ is used (the robust sandwich with ρ(s) = s).
// Parameters at a bound of the fit (ka, kd, ks, a, b, c at 0, s at kMinShininess or
// kMaxShininess) get no standard error: the estimate's distribution is cut there, so θ̂ ± 1.96·SE
// would claim a coverage it does not have. They are listed with a one-sided 95% limit, and the
// other parameters' covariance is the one conditional on a reflectance held at its bound (the
// model's constraint); b and c at 0, where the data put them, keep their uncertainty in it.
// Identifiability is read from the column-scaled matrix S = D⁻¹AD⁻¹, D = diag(√A_jj), whose
// diagonal is 1 and whose eigenvalues λ measure how well each combination of parameters, in units
// of its own effect on the predictions, is determined; the condition number is λ_max/λ_min.
// The thresholds named here are defined, each with its reason, in the library's source
// (fit/estimate_uncertainty.h); FitUncertainty is the result.
#ifndef PHONGFIT_FIT_UNCERTAINTY_H_
#define PHONGFIT_FIT_UNCERTAINTY_H_

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "phongfit/core/model.h"

namespace phongfit {

struct FitUncertainty {
  // False where no standard error can be given (see `note`).
  bool available = false;
  std::string method;           // "least squares" or "sandwich (huber)" / "sandwich (cauchy)"
  std::string note;             // why standard errors are missing or were approximated
  size_t residuals = 0;         // m
  size_t parameters = 0;        // p, the free parameters
  double residual_sigma = 0.0;  // σ̂ = √(2·cost/(m − p)), in the values' units
  // λ_max/λ_min of S; eigenvalues are floored at machine ε·λ_max (rounding cannot resolve less),
  // so this is finite: ~4.5e15 means singular.
  double condition_number = 1.0;
  // θ index → standard error, log s at kLogShininess; only for parameters the data constrain.
  std::vector<std::pair<int, double>> standard_error;
  double shininess_standard_error = 0.0;  // of s itself, s·SE(log s) (first order)
  // θ index → why the data do not determine it (a zero column, a null direction, …).
  std::vector<std::pair<int, std::string>> unconstrained;
  // Parameters that are determined but poorly: the standard error exceeds the value.
  std::vector<std::string> warnings;
  // Least squares: "constant" (equal variance) or "relative" (variance ∝ prediction²: the
  // sandwich is used, method "sandwich (relative noise)"); "" where not examined (a robust loss,
  // no residual degrees of freedom, residuals at rounding level).
  std::string noise_model;
  double relative_sigma = 0.0;  // τ̂ where relative: the residuals' σ over the prediction
  // θ index → why it sits on a bound of the fit; no standard error is given for it, and the
  // others' are conditional on it held there where it is a reflectance (not b or c).
  std::vector<std::pair<int, std::string>> at_bound;
  // θ index → the one-sided 95% limit of a parameter at a bound, θ̂ + 1.645·SE at a lower bound
  // (an upper limit), θ̂ − 1.645·SE at an upper one, SE the unconditional standard error; in
  // θ's units (log s at kLogShininess).
  std::vector<std::pair<int, double>> bound_limit;
  // Least squares: how far θ is from the minimum of the fit's linear model, in standard errors,
  // √(gᵀ(JᵀJ)⁻¹g)/σ̂ over the parameters determined and off their bounds (σ̂ at least ten times
  // its rounding floor). Near 0 at a minimum; above kMaxStopDistance (1) the fit is reported as
  // not converged, whatever stopped the solver. 0 for a robust loss.
  double stop_distance = 0.0;
  // ... and the largest change that model's step, −(JᵀJ)⁻¹g, makes to one of those parameters:
  // reflectances relative to the largest reflectance, log s absolutely, b and c relative to
  // themselves.
  double stop_step = 0.0;
  // A robust loss: the fraction of the m residuals with ρ' ≤ ½ (down-weighted to at most half).
  double downweighted_fraction = 0.0;
  double robust_sigma = 0.0;  // set by FitMaterial: 1.4826·median|√w·r| at the solution
  // A robust loss: the largest move, in standard errors, of one least-squares step over the
  // residuals the loss keeps (ρ' > ½), and the θ index it moves (−1: none).
  double outlier_shift = 0.0;
  int outlier_shift_parameter = -1;
  // Why the values should not be trusted although the data determine them ("" where nothing is
  // wrong): a shininess at its bound, a robust fit past breakdown (kBreakdownFraction,
  // kOutlierShift).
  std::string untrustworthy;
  // θ indices of coefficients the fit held by a rule of the data (not the user's holds or the
  // gauge) on which the standard errors are conditional, because the data do not determine them
  // even with the rest; empty where the errors include their uncertainty (or there is no such
  // hold).
  std::vector<int> conditional_on;
  // True if an unconstrained parameter changes the predictions (a trade-off between parameters, or
  // a shininess not measured): the values returned are then one of many equally good ones.
  bool ambiguous = false;
};

}  // namespace phongfit

#endif  // PHONGFIT_FIT_UNCERTAINTY_H_

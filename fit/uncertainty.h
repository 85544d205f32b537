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
// Identifiability is read from the column-scaled matrix S = D⁻¹AD⁻¹, D = diag(√A_jj), whose
// diagonal is 1 and whose eigenvalues λ measure how well each combination of parameters, in units
// of its own effect on the predictions, is determined; the condition number is λ_max/λ_min.
#ifndef PHONGFIT_FIT_UNCERTAINTY_H_
#define PHONGFIT_FIT_UNCERTAINTY_H_

#include <ceres/ceres.h>

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "fit_data.h"
#include "model.h"

namespace phongfit {

// A direction of S with λ below this fraction of λ_max is one the data do not constrain: the
// normal equations in double precision (ε = 2.2e-16) resolve it to fewer than 4 significant
// digits even for exact data (ε/λ > 2e-4), and moving the parameters one unit of their own
// effect along it changes the predictions by √1e-12 = 1e-6 of what the best-determined direction
// does, below the precision of any measured value (camera noise ≥ 1e-4, 8-bit steps 3.9e-3).
// Where noise rather than rounding hides a direction, the standard errors say so.
constexpr double kNullDirectionRatio = 1e-12;
// A shininess whose log has a standard error above this is not known to within a factor e at one
// standard deviation (a factor ~7 for a 95% interval): the highlight's width is not measured.
constexpr double kMaxLogShininessError = 1.0;
// A fitted highlight below this fraction of a sample's value is invisible there: the precision
// asked of an exact fit, and far below any camera's noise.
constexpr double kVisibleHighlight = 1e-6;
// The fewest samples that must show the highlight for its width to count as measured: one fixes
// only ks·spec^s, two at nearly equal specular bases little more.
constexpr size_t kMinHighlightSamples = 3;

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
  // True if an unconstrained parameter changes the predictions (a trade-off between parameters, or
  // a shininess not measured): the values returned are then one of many equally good ones.
  bool ambiguous = false;
};

// Analyses the fit at `theta` over the `free` θ indices. `residuals_per_sample` is the number of
// independent residuals a sample contributes (3, or 1 where the channels are tied). `loss` may be
// null (plain least squares). `null_direction_ratio` is the λ/λ_max below which a direction is
// reported as not constrained.
FitUncertainty EstimateUncertainty(const FitData& data, const double* theta,
                                   const std::vector<int>& free, const ceres::LossFunction* loss,
                                   std::string_view loss_name, int residuals_per_sample,
                                   int num_threads,
                                   double null_direction_ratio = kNullDirectionRatio);

}  // namespace phongfit

#endif  // PHONGFIT_FIT_UNCERTAINTY_H_

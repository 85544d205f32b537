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
// other parameters' covariance is the one conditional on them held at the bound.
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
// Relative noise (variance τ²·μ², μ the prediction) is taken over equal variance where it makes
// the residuals more likely by 2·Δlog L above this: 2·ln 1000, a likelihood ratio of 1000. Both
// models have one parameter, so no penalty for size is due; where the predictions vary (a lit
// sphere: by a factor 10 or more) the wrong model loses by thousands (measured: 2·Δlog L from
// −2900 to −3200 under absolute and from +2700 to +4900 under relative noise, 6000 residuals), so
// the margin only decides where the two models are nearly one (predictions nearly constant) and
// either formula is right.
constexpr double kRelativeNoiseEvidence = 13.8;
// A robust fit in which more than this fraction of the residuals get at most half their
// least-squares weight (ρ' ≤ ½) is not trusted. Under Gaussian noise that happens to 0.7% of the
// residuals with Huber (|r| ≥ 2·1.345σ) and 1.7% with Cauchy (|r| ≥ 2.385σ); relative noise adds
// the bright samples, large against a scale from the median (measured: 6–8% on a lit sphere);
// at 20% a fifth of the data is treated as outliers, where an M-estimator's bias (for one-sided
// outliers growing with the contaminated fraction ε as ε/(1 − ε) times the scale, and unbounded
// for a redescending loss that settles between inliers and outliers) can exceed the standard
// errors many times over. Measured on 2000 samples, 1% relative noise: 5% outliers down-weight
// 11–13% and leave every parameter within 5%; 30% down-weight 23% (Huber: b 100% off) and 30%
// (Cauchy: b 1900× off), which were reported usable before this rule.
constexpr double kBreakdownFraction = 0.2;
// A robust fit whose trimmed least-squares step (FitUncertainty::outlier_shift) moves a parameter
// by more than this many standard errors is not trusted: the down-weighted residuals still bias it
// beyond what its intervals allow. Measured as above: 0.5–1.75 standard errors at 5% outliers,
// 9 (Huber) and 17 (Cauchy) at 30%; without outliers no fit of 100 replicates exceeds it.
constexpr double kOutlierShift = 3.0;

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
  // others' are conditional on it held there.
  std::vector<std::pair<int, std::string>> at_bound;
  // θ index → the one-sided 95% limit of a parameter at a bound, θ̂ + 1.645·SE at a lower bound
  // (an upper limit), θ̂ − 1.645·SE at an upper one, SE the unconditional standard error; in
  // θ's units (log s at kLogShininess).
  std::vector<std::pair<int, double>> bound_limit;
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
  // True if an unconstrained parameter changes the predictions (a trade-off between parameters, or
  // a shininess not measured): the values returned are then one of many equally good ones.
  bool ambiguous = false;
};

// Analyses the fit at `theta` over the `free` θ indices. `residuals_per_sample` is the number of
// independent residuals a sample contributes (3, or 1 where the channels are tied). `loss` may be
// null (plain least squares). `null_direction_ratio` is the λ/λ_max below which a direction is
// reported as not constrained. Without `test_noise_model` equal variance is assumed (for the
// start's analysis, which asks only which directions are constrained: a pass over the samples
// less).
FitUncertainty EstimateUncertainty(const FitData& data, const double* theta,
                                   const std::vector<int>& free, const ceres::LossFunction* loss,
                                   std::string_view loss_name, int residuals_per_sample,
                                   int num_threads,
                                   double null_direction_ratio = kNullDirectionRatio,
                                   bool test_noise_model = true);

}  // namespace phongfit

#endif  // PHONGFIT_FIT_UNCERTAINTY_H_

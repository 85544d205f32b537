// The analysis behind FitUncertainty (uncertainty.h, which explains the method): the
// thresholds it judges by and EstimateUncertainty, for the fit's stages. Internal: the result
// type is public, the machinery is not.
#ifndef PHONGFIT_FIT_ESTIMATE_UNCERTAINTY_H_
#define PHONGFIT_FIT_ESTIMATE_UNCERTAINTY_H_

#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

#include "phongfit/core/model.h"
#include "phongfit/fit/fit_data.h"
#include "phongfit/fit/uncertainty.h"

namespace phongfit {

struct NormalEquations;  // sample_cost.h (which includes this file through parameter_plan.h)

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

// Σ w·|y|² over the samples, in chunks reduced in order (reproducible bits).
double WeightedSquareSum(const FitData& data, int num_threads);

// The floor of σ̂ over `residuals` values of norm `value_norm`: no residual is known below the
// rounding of its own computation, a dozen or so operations each off by up to ε of the value
// (16ε of the values' rms).
double RoundingSigma(double value_norm, size_t residuals);

// The precision asked of an exact fit: a change of a parameter, relative to ChangeReference, at
// or below this is as good as converged (ProbeNonConvergence, FitUncertainty::stop_step).
constexpr double kConvergedChange = 1e-6;

// What a change of θ_k to `other` is judged against: ka, kd, ks against the largest reflectance
// in θ, log s absolutely (a relative change of s), a, b, c against the larger of the two values.
inline double ChangeReference(const double* theta, int k, double other) {
  if (k == kLogShininess) return 1.0;
  if (k > kLogShininess) return std::max(std::abs(theta[k]), std::abs(other));
  double reflectance = 0.0;
  for (int j = kKa; j < kLogShininess; ++j) reflectance = std::max(reflectance, theta[j]);
  return reflectance;
}

// The farthest a converged solve may end from its linear model's minimum, in its standard errors
// (FitUncertainty::stop_distance): one, so that the errors it reports cover how far it may be
// from the minimum. Farther, the fit did not converge, whatever stopped it.
constexpr double kMaxStopDistance = 1.0;
// ... its standard errors counted in σ̂ or, where larger, this many times σ̂'s floor
// (RoundingSigma). On exact data the residuals are rounding, which is not independent of the
// model (and the per-pixel fit's projected cost is only piecewise smooth where pixels' values
// rest on 0): measured, a per-pixel fit exact to 1e-6 with kd and ks on their bounds
// (varying_fit_test's RecoversKdAndKsOnTheirBounds) stopped 4.4 of the floor's standard errors
// from that minimum.
constexpr double kStopRoundingSlack = 10.0;

// The samples whose fitted highlight, ks·Is·f_att·spec^s in some channel, exceeds
// kVisibleHighlight of the value predicted there (by θ), counted up to `enough`.
size_t SamplesShowingHighlight(const FitData& data, const double* theta, size_t enough);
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

// Analyses the fit at `theta` over the `free` θ indices. `residuals_per_sample` is the number of
// independent residuals a sample contributes (3, or 1 where the channels are tied). `loss` may be
// null (plain least squares). `null_direction_ratio` is the λ/λ_max below which a direction is
// reported as not constrained. Without `test_noise_model` equal variance is assumed (for the
// start's analysis, which asks only which directions are constrained: a pass over the samples
// less). `sums_at_theta`, for plain least squares: Accumulate(data, theta, nullptr, true, …)'s
// sums, where the caller has them (the solve's last pass: SumsAtTheta), in place of that pass.
// A parameter of `unconditional` (θ indices) at a bound gets no standard error as any other, but
// the others' covariance keeps its uncertainty rather than holding it there (the unconditional
// covariance of a coefficient the fit held by a rule of the data: fit.cc UnconditionalErrors).
FitUncertainty EstimateUncertainty(const FitData& data, const double* theta,
                                   const std::vector<int>& free, const ceres::LossFunction* loss,
                                   std::string_view loss_name, int residuals_per_sample,
                                   int num_threads,
                                   double null_direction_ratio = kNullDirectionRatio,
                                   bool test_noise_model = true,
                                   const NormalEquations* sums_at_theta = nullptr,
                                   const std::vector<int>& unconditional = {});

}  // namespace phongfit

#endif  // PHONGFIT_FIT_ESTIMATE_UNCERTAINTY_H_

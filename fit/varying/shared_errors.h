// The per-pixel fit's uncertainty of the shared parameters at the solution: their covariance
// from the projected normal equations (the shared block of the joint problem's Gauss-Newton
// covariance), the directions the data do not determine, how far the solve stopped from its
// linear model's minimum, and whether any sample measures the fitted highlight.
#ifndef PHONGFIT_FIT_VARYING_SHARED_ERRORS_H_
#define PHONGFIT_FIT_VARYING_SHARED_ERRORS_H_

#include <Eigen/Dense>
#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "phongfit/core/model.h"
#include "phongfit/fit/varying_fit.h"
#include "varying/projection.h"

namespace phongfit::varying {

// The shared parameters' covariance σ̂²·H⁻¹ (H the Schur-reduced normal equations `sums.jtj`
// at the solution: the shared block of the joint problem's Gauss-Newton covariance), over θ's 13
// entries (0 where held). The parameters that move along a free shared direction the data do not
// determine are named in `*undetermined_out` ("" where there is none).
Eigen::MatrixXd CovarianceOf(const ProjectedSums& sums, const std::vector<int>& free, double sigma2,
                             std::string* undetermined_out);

// σ̂² of a pass over the pixels with `free` shared parameters: 2·cost over the degrees of freedom
// left by them and the pixels' own values, at least the rounding floor; 0 where none is left.
// `value_norm` is √(Σ w·|y|²).
double SharedSigma2(const ProjectedSums& sums, size_t free, size_t residuals, double value_norm);

// σ̂ and CovarianceOf the solve's final pass; a free shared direction the data do not determine
// makes the fit not usable and is named.
// `value_norm` is √(Σ w·|y|²).
Eigen::MatrixXd SharedCovariance(const ProjectedSums& sums, const std::vector<int>& free,
                                 size_t residuals, double value_norm, VaryingFitResult* result);

// How far the solve's end `theta` is from the minimum of its own linear model, in standard
// errors of σ = √sigma2: the Gauss-Newton step δ = −H⁻¹g over the `determined` entries off
// their bounds (those on one are the box's answer, their gradient pointing out of it), as
// √(δᵀHδ/σ²) = √(gᵀ·σ²H⁻¹·g)/σ². At a minimum g is 0 up to the data's noise or rounding, and so
// is the distance; a solve stopped by its function tolerance on a curved valley
// (Levenberg-Marquardt taking ever shorter steps along it) has a linear model that still points
// far along the valley. 0 where σ is 0 (no degree of freedom left). Measured in σ̂ on random
// noise-free scenes: 0.1 and 0.3 at two fits exact to 1e-6 (seeds 7000199, 8000129); 43 at
// both without RefineProfileMinimum and the active set; 4 and 30 at two that stopped on their
// function tolerance with rmse 1e-5 of the values (7000043) and ks 2e-5 off (7000021).
double StopDistance(const ProjectedSums& sums, const std::vector<int>& determined,
                    const std::array<double, kNumParameters>& theta, double sigma2);

// Whether the lobe is measured, as the uniform fit judges it (uncertainty_curvature.cc:
// FindActive, CheckHighlightSamples): kMinHighlightSamples rows must show the fitted highlight
// above kVisibleHighlight of their value. Where none does (or the shininess's column is below
// 1e-9 of the values' norm, ks ≈ 0), the shininess changes no value: it is named in
// `unconstrained` and left out of `*free`'s covariance. So is the shared ks, where the pixels'
// samples tell it from kd (a narrower lobe would hide any ks); where they do not (a pixel's kd
// can take up its highlight: one lit sample each), ks stays in `*free`, and the covariance names
// it among what the data do not determine. (Measured on random noise-free scenes: ks 1e-20 and s
// at a start of the multi-start, any value, called usable.) Where one or two rows show it, the
// width is not measured and what they show is split between the lobe and the other terms: the
// fit is not usable.
void NameUnmeasuredHighlight(const PixelFitData& input, const PixelIndex& index,
                             const std::array<double, kNumParameters>& theta,
                             const Projection& projection, int num_threads,
                             const ProjectedSums& sums, double value_norm, std::vector<int>* free,
                             VaryingFitResult* result);

}  // namespace phongfit::varying

#endif  // PHONGFIT_FIT_VARYING_SHARED_ERRORS_H_

// Fitting a model from its descriptor alone (include/phongfit/core/model_descriptor.h): the path
// for a model that has no analytic kernel (kHasFastKernel false). FitMaterial (fit.h) sends such
// models here.
//
//  0. The units: the fit runs in the data's units (ChooseDataUnits, identifiability.h: values,
//     distances, weights and light colours far from unit scale divided by powers of 2, so the
//     change is exact), and the result is reported in the input's, as the fast path's is.
//  1. What is fitted: every entry of θ less the user's holds (FitOptions::fixed), the gauge
//     (Model::kGaugeParameter at kGaugeValue, unless the user holds one of kScaleParameters at a
//     non-zero value) and the entries no sample's value depends on: a zero column of the Jacobian
//     at the descriptor's start point (ka without ambient light, ks and s where no sample can
//     show a highlight, the attenuation without a point light). Each is reported in
//     FitResult::fixed with its reason.
//  2. The start: a grid over the free log-scaled entries between their bounds, the free linear
//     entries solved exactly (non-negative least squares) at each point and the others at their
//     descriptor start, on a subset of at most kGenericStartSamples samples.
//  3. Levenberg-Marquardt on all samples from the best grid point of each basin (at most
//     kGenericStarts), by autodiff of the descriptor's Shade<T> (model_residual.h), within the
//     descriptor's bounds; the lowest final cost wins.
//  4. Standard errors σ̂·(JᵀJ)^-½ at the solution, σ̂² = 2·cost/(m − p); a direction of the
//     column-scaled JᵀJ below kNullDirectionRatio (estimate_uncertainty.h) is reported as not
//     determined and makes the fit not usable; parameters on a bound get no standard error.
//
// What the specialised pipeline adds and this path does not (yet): the centred attenuation
// gauge, the robust loss's scale iteration and sandwich covariance (here the loss-weighted JᵀJ,
// said in FitUncertainty::note), the noise-model test, the missed-highlight check, and the
// streaming cost: Ceres stores the whole Jacobian here, 3·P doubles a sample (312 MB at 1e6).
#ifndef PHONGFIT_FIT_GENERIC_FIT_H_
#define PHONGFIT_FIT_GENERIC_FIT_H_

#include <cstddef>

#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_data.h"

namespace phongfit {

// The grid's subset: enough samples that the few which see a narrow highlight are in it (every
// k-th sample of the data, which is sorted by light only), few enough that 32 grid points cost
// less than one iteration on 1e5 samples.
constexpr size_t kGenericStartSamples = 4096;
// Points per log-scaled entry: over s in [1e-2, 1e7], steps of a factor 1.9, so that a
// highlight's width changes by under 40% between neighbours and no basin falls between two.
constexpr int kGenericGridPoints = 32;
// Local solves from the best point of this many basins of the grid.
constexpr int kGenericStarts = 3;

// Whether fit/ has an analytic kernel for `model` (its descriptor's kHasFastKernel).
bool HasFastKernel(ShadingModel model);

// Fits data.model by the steps above. Throws InputError for invalid options or no usable sample.
FitResult FitGeneric(const FitData& data, const FitOptions& options);

}  // namespace phongfit

#endif  // PHONGFIT_FIT_GENERIC_FIT_H_

// A plain Ceres fit for reference: one autodiff residual block per sample (3 residuals), the
// model descriptor's templated Shade() differentiated by Jets (model_residual.h), Ceres storing
// the whole Jacobian. It is what a
// straightforward use of Ceres looks like; tests check that the streaming fit (fit.h) reaches the
// same minimum, and bench/ compares their speed and memory.
#ifndef PHONGFIT_FIT_AUTODIFF_FIT_H_
#define PHONGFIT_FIT_AUTODIFF_FIT_H_

#include <ceres/ceres.h>

#include <array>

#include "parameter_plan.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_data.h"

namespace phongfit {

struct AutodiffFitOptions {
  // Samples per residual block (1: one block per sample).
  int samples_per_block = 1;
  int num_threads = 1;
  ceres::LinearSolverType linear_solver = ceres::DENSE_QR;
};

// Fits the free parameters of `plan` from `theta` (updated in place). Returns the final cost
// ½Σw·r² and sets `iterations`.
double FitMaterialAutodiff(const FitData& data, const ParameterPlan& plan,
                           const FitOptions& options, const AutodiffFitOptions& autodiff,
                           std::array<double, kNumParameters>* theta, int* iterations);

}  // namespace phongfit

#endif  // PHONGFIT_FIT_AUTODIFF_FIT_H_

// The start of the fit: a coarse search over the nonlinear parameters (log s, and the attenuation
// coefficients left free) where, at each point, ka, kd and ks are linear and solved exactly by
// non-negative least squares per channel. The search runs on a subset that keeps every sample
// that can show a strong highlight, so a narrow highlight (s ~ 1e4) is not missed.
#ifndef PHONGFIT_FIT_INITIALIZE_H_
#define PHONGFIT_FIT_INITIALIZE_H_

#include <array>
#include <vector>

#include "parameter_plan.h"
#include "phongfit/core/model.h"
#include "phongfit/fit/fit_data.h"

namespace phongfit {

struct InitialGuess {
  std::array<double, kNumParameters> theta{};
  double subset_cost = 0.0;  // the objective on the search subset
  // Other starts in other basins of the shininess (each refined local minimum of the search's
  // profile over s, and one a decade of s apart over 1 … 1e5), for a multi-start: the search's
  // best point is not always in the global minimum's basin (multi_start.h, ChooseStart).
  std::vector<std::array<double, kNumParameters>> alternatives;
};

InitialGuess FindInitialGuess(const FitData& data, const ParameterPlan& plan);

// A weighted subset that stands for all of `data` (its weighted cost estimates the full cost):
// the `highlight` samples nearest a highlight and an even spread of `spread`, weighted by how
// many samples each stands for. A fit on it first takes a large data set most of the way to its
// minimum for a fraction of the cost, so that the full fit needs only a few iterations.
FitData PresolveSubset(const FitData& data, size_t highlight, size_t spread);

// Non-negative least squares for ka, kd, ks of one channel given the normal equations over the
// free ones: minimises ½xᵀMx − xᵀv subject to x ≥ 0, exactly, by trying every active set (at most
// 8 for 3 unknowns; the best feasible one is the optimum since the problem is convex).
// `num_free` ≤ 3; returns the objective value ½xᵀMx − xᵀv.
double SolveNonNegative3(const double m[3][3], const double v[3], int num_free, double x[3]);

}  // namespace phongfit

#endif  // PHONGFIT_FIT_INITIALIZE_H_

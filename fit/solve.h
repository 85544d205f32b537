// The local solve: Levenberg-Marquardt (Ceres) over the free parameters of a plan, from a given
// θ, with the attenuation fitted in a centred gauge where the plan allows it and the bounds
// a, b, c ≥ 0 met by fitting on them (see Solve). Below the pipeline (fit.cc) and the multi-start
// (multi_start.cc); the search (initialize.h) is the only fit file it calls.
#ifndef PHONGFIT_FIT_SOLVE_H_
#define PHONGFIT_FIT_SOLVE_H_

#include <ceres/loss_function.h>

#include <array>
#include <memory>
#include <optional>

#include "parameter_plan.h"
#include "phongfit/core/model.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_data.h"
#include "phongfit/fit/fit_options.h"
#include "sample_cost.h"

namespace phongfit {

// Levenberg-Marquardt with the stopping rules of `options` (iterations, function, parameter and
// gradient tolerances): what every local solve of a fit shares.
void SetStoppingRules(const FitOptions& options, ceres::Solver::Options* solver_options);

// The loss of FitOptions::loss at `scale`; null for plain least squares.
std::unique_ptr<ceres::LossFunction> MakeLoss(LossType type, double scale);

// σ of the residuals at θ from their median absolute value (robust to the outliers a robust loss
// is for): σ = 1.4826·median|r|, exact for Gaussian residuals. Over the first `channels` channels:
// where the channels are tied (1) channels g and b are 0 in the data and in the fit, and their
// residuals, exactly 0, would be two thirds of the median's sample (measured on grey data: σ at
// the 1e-12 floor, every residual down-weighted, Cauchy's kd 4.7× off).
double RobustSigma(const FitData& data, const double* theta, int channels);

// Levenberg-Marquardt from `theta` (the user's gauge, updated in place), its outcome added to
// `result` (iterations, termination, convergence, a warning where the samples need a < 0; the
// initial cost where it is still NaN): in the centred gauge where the plan allows. Where the
// centred optimum lies outside b, c ≥ 0, the constrained optimum is on a bound: each way of
// holding the free ones of b and c at 0 ({c}, {b}, {b, c}) is fitted and the feasible one of
// lowest cost is taken; where it does not satisfy the Karush-Kuhn-Tucker condition (a held
// coefficient wants to be positive) the bounded fit continues from it. The held coefficients stay
// fitted parameters that ended on their bound. Holding a bound instead of leaving it to Ceres' box
// constraints matters: Levenberg-Marquardt crawls where a bound cuts every step short (measured:
// 100 iterations, not converged, against 8), and which coefficient belongs on its bound is not
// always the one the unconstrained optimum has negative (measured: holding c where b belonged
// gave 27× the cost). Each active set starts from the entry's θ with the held coefficients at 0
// and, with `search_on_bounds`, also from a search of its own (not for the multi-start's short
// solves, where a search for each would cost more than the solves). `options` are in the data's
// units (PreparedData::ScaledOptions); `loss` may be null. `final_sums`, where given, is set to
// the sums of the solve's last pass at the θ it returns where it has them (plain least squares,
// not centred: SampleCostFunction::SumsAt), and reset otherwise. `attenuation_boxed`, where
// given, is set to whether the returned θ comes from a solve that kept a, b, c ≥ 0 by Ceres' box
// constraints (the user's gauge, or the centred fit's bounded finish), where a coefficient on its
// bound may have been stopped short there; the centred fit and its active sets hold no box.
void Solve(const FitData& data, const ParameterPlan& plan, const ceres::LossFunction* loss,
           const FitOptions& options, int num_threads, std::array<double, kNumParameters>* theta,
           FitResult* result, bool search_on_bounds = true,
           std::optional<SumsAtTheta>* final_sums = nullptr, bool* attenuation_boxed = nullptr);

}  // namespace phongfit

#endif  // PHONGFIT_FIT_SOLVE_H_

// Fitting a material to samples with Ceres.
//
// The objective is ½·Σ_rows Σ_channels ρ(w·(I_c(θ) − observed_c)²), ρ(s) = s for plain least
// squares, over θ = [ka, kd, ks (RGB), log s, a, b, c] less the parameters held fixed: by the user
// (FitOptions::fixed), by the gauge (a = 1 unless the user pins another scale) and by what the
// scene and the samples cannot show. parameter_plan.h holds every such rule; each hold is
// reported with its reason in FitResult::fixed.
//
// The start comes from a search over the nonlinear parameters (log s and the free attenuation
// coefficients) with ka, kd, ks solved exactly (non-negative least squares) at each point, so the
// local solver starts in the basin of the global optimum. See initialize.h; the stages of a fit
// are listed in fit.cc.
#ifndef PHONGFIT_FIT_FIT_H_
#define PHONGFIT_FIT_FIT_H_

#include <array>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "phongfit/core/model.h"
#include "phongfit/fit/fit_data.h"
#include "phongfit/fit/fit_options.h"
#include "phongfit/fit/uncertainty.h"

namespace phongfit {

struct FitResult {
  Material material;
  double initial_cost = 0.0;  // at the start the multi-start chose
  double cost = 0.0;          // the objective at the solution
  double rmse = 0.0;          // √(Σ w·r² / (3·Σ w)): plain residuals, whatever the loss
  // Levenberg-Marquardt iterations over the data (0 where the start is already the minimum: the
  // multi-start's short solves, multi_start.h ChooseStart, are not counted)
  int iterations = 0;
  double seconds = 0.0;  // the search and the solve, without reading or writing files
  size_t samples = 0;    // rows used
  size_t dropped = 0;    // rows given but unusable (see FitData::dropped)
  bool converged = false;
  std::string termination;  // Ceres' message
  std::string brief_report;
  double loss_scale = 0.0;  // the scale used (chosen automatically where options said 0)
  std::vector<std::pair<int, std::string>> fixed;
  // What the fit left out other than parameters (samples, channels), and why
  // (identifiability.h).
  std::vector<std::pair<std::string, std::string>> skipped;
  // Parameters the data do not determine at the solution, and why (uncertainty.h).
  std::vector<std::pair<int, std::string>> unconstrained;
  FitUncertainty uncertainty;
  // Why no hold fixes the common scale of kd, ks and a, b, c ("" if one does; see
  // ParameterPlan::scale_pinned): then the data cannot determine them, whatever they hold.
  std::string unpinned_scale;
  // Everything a user should know before trusting the values.
  std::vector<std::string> warnings;
  // Why the values cannot be trusted although the fit converged and every parameter is
  // determined (e.g. a highlight the fit missed); each is also a warning.
  std::vector<std::string> distrust;
  // Converged, finite, no unconstrained parameter changes a predicted value, nothing to distrust.
  bool usable = false;
  FitOptions options;

  bool IsUsable() const { return usable; }
  // Why the fit is not usable ("" if it is).
  std::string UnusableReason() const;
};

FitResult FitMaterial(const FitData& data, const FitOptions& options);
// The same result, bit for bit, for data the fit may keep: the samples it leaves out and the
// change of units are made in place, so that memory holds the samples once, not twice.
FitResult FitMaterial(FitData&& data, const FitOptions& options);

// {"model", "ka", …, "fit": {cost, rmse, iterations, seconds, samples, converged, usable,
// termination, fixed, skipped, unconstrained, uncertainty, warnings, options, …}}. Non-finite
// numbers never appear: they are written as null (and cannot arise from FitMaterial).
nlohmann::json FitResultToJson(const FitResult& result);

}  // namespace phongfit

#endif  // PHONGFIT_FIT_FIT_H_

// Fitting a material to samples with Ceres.
//
// The objective is ½·Σ_rows Σ_channels ρ(w·(I_c(θ) − observed_c)²), ρ(s) = s for plain least
// squares, over θ = [ka, kd, ks (RGB), log s, a, b, c] less the parameters held fixed:
//  - by the user (FitOptions::fixed);
//  - by the gauge: scaling (kd, ks) and (a, b, c) by the same λ changes no pixel, so a = 1 is held
//    unless the user holds one of a, b, c at a non-zero value (a hold at 0 fixes no scale);
//  - by what the scene cannot show: ka where the ambient light is 0, all attenuation where no
//    sample is lit by a point light, b and c where every sample is at one distance, ks and s where
//    no sample can show a highlight.
// Each is reported with its reason in FitResult::fixed.
//
// The start comes from a search over the nonlinear parameters (log s and the free attenuation
// coefficients) with ka, kd, ks solved exactly (non-negative least squares) at each point, so the
// local solver starts in the basin of the global optimum. See initialize.h.
#ifndef PHONGFIT_FIT_FIT_H_
#define PHONGFIT_FIT_FIT_H_

#include <array>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "fit_data.h"
#include "fit_options.h"
#include "model.h"
#include "uncertainty.h"

namespace phongfit {

// Bounds of the fitted shininess. Below 1e-2 spec^s is 1 wherever a highlight is possible
// (indistinguishable from a constant), above 1e7 it is 0 at every angle a measurement resolves;
// the bounds also keep exp(log s) finite.
constexpr double kMinShininess = 1e-2;
constexpr double kMaxShininess = 1e7;

// Which parameters are fitted, and the values of those that are not.
struct ParameterPlan {
  std::array<double, kNumParameters> theta{};  // fixed values; log s at kLogShininess
  std::array<bool, kNumParameters> free{};
  std::vector<std::pair<int, std::string>> fixed;  // θ index, why it is not fitted
  // false: point lights, and none of kd, ks, a, b, c held at a non-zero value, so their common
  // scale is free (the user held a = 0 and no other coefficient): the fit cannot be usable.
  bool scale_pinned = true;

  std::vector<int> FreeIndices() const;
  void Fix(int index, double value, std::string reason);
  // Frees a parameter held by Fix (its reason is removed).
  void Release(int index);
};

// Decides what is fitted (see the file comment). Throws InputError if the data cannot support a
// fit at all (no samples).
ParameterPlan PlanParameters(const FitData& data, const FitOptions& options);

struct FitResult {
  Material material;
  double initial_cost = 0.0;  // at the start the multi-start chose
  double cost = 0.0;          // the objective at the solution
  double rmse = 0.0;          // √(Σ w·r² / (3·Σ w)): plain residuals, whatever the loss
  // Levenberg-Marquardt iterations over the data (0 where the start is already the minimum: the
  // multi-start's short solves, fit.cc ChooseStart, are not counted)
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

// {"model", "ka", …, "fit": {cost, rmse, iterations, seconds, samples, converged, usable,
// termination, fixed, skipped, unconstrained, uncertainty, warnings, options, …}}. Non-finite
// numbers never appear: they are written as null (and cannot arise from FitMaterial).
nlohmann::json FitResultToJson(const FitResult& result);

}  // namespace phongfit

#endif  // PHONGFIT_FIT_FIT_H_

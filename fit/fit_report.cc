// The report of a fit: the stage that turns the fit's state into a FitResult in the input's
// units (fit_stages.h), the result as JSON, and why it is not usable (fit.h).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "fit_stages.h"
#include "phongfit/core/material_io.h"
#include "phongfit/fit/fit.h"
#include "solve.h"

namespace phongfit {

namespace pipeline {

namespace {

// The report's costs in the input's units: the initial and final cost, the rmse, the robust σ.
void ReportCosts(const FitContext& fit, const PreparedData& prepared,
                 const std::array<double, kNumParameters>& start, FitState* state) {
  const FitData& data = fit.data;
  FitResult& result = state->result;
  if (std::isnan(result.initial_cost)) {  // nothing was fitted: the start is the solution
    result.initial_cost = CostAt(fit, *state, start);
  }
  // A tied fit ran on one channel; the objective over three is three times its value. Values
  // in the data's units are value_scale times smaller, weights weight_scale times, costs
  // value_scale²·weight_scale times.
  const double value_scale = prepared.value_scale();
  // Never Inf (DataUnits::CostInInputUnits): the fit itself ran in the data's units.
  const DataUnits units = prepared.Units();
  const double channels = fit.channels_fitted == 1 ? 3.0 : 1.0;
  result.initial_cost = units.CostInInputUnits(channels * result.initial_cost, &result.warnings);
  // From the solve's last pass where it was at this θ (CostAt).
  const double final_cost = CostAt(fit, *state, state->theta);
  result.cost = units.CostInInputUnits(channels * final_cost, &result.warnings);
  // rmse from plain residuals, whatever the loss (for plain least squares, the cost's).
  double plain_cost = final_cost;
  if (state->loss != nullptr) {
    NormalEquations plain;
    Accumulate(data, state->theta.data(), nullptr, false, fit.num_threads, &plain);
    plain_cost = plain.cost;
  }
  double weight_sum = 0.0;
  for (size_t i = 0; i < data.size(); ++i) weight_sum += data.Weight(i);
  result.rmse = value_scale * std::sqrt(2.0 * channels * plain_cost / (3.0 * weight_sum));
  fit.trace->Mark("final cost, rmse");

  // The robust scale the fit ended with, as a σ (RobustSigma).
  if (state->loss != nullptr) {
    result.uncertainty.robust_sigma =
        value_scale * RobustSigma(data, state->theta.data(), fit.channels_fitted);
  }
}

// θ and the uncertainty for every channel and in the input's units.
void ReportInInputUnits(const PreparedData& prepared, FitState* state) {
  FitUncertainty& uncertainty = state->result.uncertainty;
  // A tied channel's copies share its uncertainty.
  if (prepared.tied()) {
    CopyTiedChannels(&state->theta);
    const auto copy_channel = [](auto* list) {
      const auto copy = *list;
      for (const auto& [index, value] : copy) {
        if (index >= kLogShininess || index % 3 != 0) continue;
        list->emplace_back(index + 1, value);
        list->emplace_back(index + 2, value);
      }
      std::sort(list->begin(), list->end());
    };
    copy_channel(&uncertainty.standard_error);
    copy_channel(&uncertainty.bound_limit);
    copy_channel(&uncertainty.unconstrained);
    copy_channel(&uncertainty.at_bound);
  }
  // Back to the input's units.
  const DataUnits units = prepared.Units();
  units.Unscale(&state->theta);
  UncertaintyToInputUnits(units, &uncertainty);
  state->result.loss_scale *= units.ResidualScale();
}

// What the analysis found, as warnings a user reads before trusting the values.
void ReportFindings(const ParameterPlan& plan, FitResult* result) {
  const FitUncertainty& uncertainty = result->uncertainty;
  result->unconstrained = uncertainty.unconstrained;
  for (const auto& [index, why] : result->unconstrained) {
    result->warnings.push_back(ParameterName(index) + " is not determined by the data: " + why);
  }
  if (!plan.scale_pinned && uncertainty.ambiguous) {
    // The null direction above is the gauge, not a lack of data: say so, and how to pin it.
    result->unpinned_scale =
        "no scale is pinned: a is held at 0 and none of kd, ks, a, b, c at a non-zero value, so "
        "scaling them together changes no value and the data cannot fix it; hold one at a "
        "non-zero value, e.g. FitOptions::fixed[attenuation.quadratic] = 1 (inverse-square "
        "fall-off)";
    result->warnings.push_back(result->unpinned_scale);
  }
  for (const auto& [index, why] : uncertainty.at_bound) {
    result->warnings.push_back(ParameterName(index) + " is " + why +
                               ": no symmetric interval is given (see fit.uncertainty.at_bound)");
  }
  if (!uncertainty.untrustworthy.empty()) {
    // The cause biases the whole fit, not one parameter: every fitted value is named.
    std::string names;
    for (int k : plan.FreeIndices()) names += (names.empty() ? "" : ", ") + ParameterName(k);
    result->warnings.push_back("not usable: " + uncertainty.untrustworthy +
                               "; so none of the fitted values (" + names + ") can be trusted");
  }
  for (const std::string& w : uncertainty.warnings) result->warnings.push_back(w);
  if (!uncertainty.note.empty()) result->warnings.push_back("uncertainty: " + uncertainty.note);
}

}  // namespace

FitResult Report(const FitContext& fit, const PreparedData& prepared, const FitOptions& options,
                 const std::array<double, kNumParameters>& start,
                 std::chrono::steady_clock::time_point began, FitState* state) {
  ReportCosts(fit, prepared, start, state);
  ReportInInputUnits(prepared, state);
  FitResult& result = state->result;
  ReportFindings(state->plan, &result);
  result.options = options;
  result.dropped = fit.data.dropped;
  result.material = ThetaToMaterial(state->theta.data(), fit.data.model);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();
  if (!std::isfinite(result.cost) || !std::isfinite(result.rmse)) {
    result.converged = false;
    result.termination += " (the final cost is not finite)";
  }
  result.usable = result.converged && !result.uncertainty.ambiguous &&
                  result.uncertainty.untrustworthy.empty() && result.distrust.empty();
  fit.trace->Mark("report");
  return std::move(result);
}

}  // namespace pipeline

std::string FitResult::UnusableReason() const {
  if (!converged) return termination;
  if (usable) return "";
  if (!unpinned_scale.empty()) return unpinned_scale;
  if (!distrust.empty()) return distrust.front();
  if (!uncertainty.ambiguous && !uncertainty.untrustworthy.empty()) {
    return uncertainty.untrustworthy;
  }
  std::string names;
  for (const auto& [index, why] : unconstrained) {
    names += (names.empty() ? "" : ", ") + ParameterName(index);
  }
  return "the data do not determine " + names + " (see fit.unconstrained)";
}

namespace {

// null in place of NaN or Inf (JSON has neither): no non-finite number leaves the tool.
void ReplaceNonFinite(nlohmann::json* j) {
  if (j->is_number_float() && !std::isfinite(j->get<double>())) {
    *j = nullptr;
  } else if (j->is_structured()) {
    for (auto& item : *j) ReplaceNonFinite(&item);
  }
}

nlohmann::json UncertaintyToJson(const FitResult& result) {
  const FitUncertainty& u = result.uncertainty;
  nlohmann::json out;
  out["available"] = u.available;
  out["method"] = u.method;
  if (!u.note.empty()) out["note"] = u.note;
  out["residuals"] = u.residuals;
  out["parameters"] = u.parameters;
  out["residual_sigma"] = u.residual_sigma;
  out["condition_number"] = u.condition_number;
  // In standard errors: the same in any units. Least squares only (0 and left out for a robust
  // loss); finite wherever the solution is, but never written otherwise.
  if (result.options.loss == LossType::kNone && std::isfinite(u.stop_distance)) {
    out["stop_distance"] = u.stop_distance;
  }
  nlohmann::json se = nlohmann::json::object();
  for (const auto& [index, value] : u.standard_error) {
    if (index == kLogShininess) {
      se["shininess"] = u.shininess_standard_error;
      se["log_shininess"] = value;
    } else {
      se[ParameterName(index)] = value;
    }
  }
  out["standard_error"] = se;
  if (!u.noise_model.empty()) out["noise_model"] = u.noise_model;
  if (u.noise_model == "relative") out["relative_sigma"] = u.relative_sigma;
  nlohmann::json at_bound = nlohmann::json::object();
  for (const auto& [index, why] : u.at_bound) at_bound[ParameterName(index)] = why;
  out["at_bound"] = at_bound;
  // Holds of the fit's own the intervals are conditional on (FitUncertainty::conditional_on).
  if (!u.conditional_on.empty()) {
    nlohmann::json conditional = nlohmann::json::array();
    for (int index : u.conditional_on) conditional.push_back(ParameterName(index));
    out["conditional_on"] = conditional;
  }
  nlohmann::json limit = nlohmann::json::object();
  for (const auto& [index, value] : u.bound_limit) {
    limit[ParameterName(index)] = index == kLogShininess ? std::exp(value) : value;
  }
  out["one_sided_95"] = limit;
  if (result.options.loss != LossType::kNone) {
    out["robust_sigma"] = u.robust_sigma;
    out["downweighted_fraction"] = u.downweighted_fraction;
    if (u.outlier_shift_parameter >= 0) {
      out["outlier_shift"] = {{"parameter", ParameterName(u.outlier_shift_parameter)},
                              {"standard_errors", u.outlier_shift}};
    }
  }
  return out;
}

}  // namespace

nlohmann::json FitResultToJson(const FitResult& result) {
  nlohmann::json out = MaterialToJson(result.material);
  nlohmann::json fit;
  fit["cost"] = result.cost;
  fit["initial_cost"] = result.initial_cost;
  fit["rmse"] = result.rmse;
  fit["iterations"] = result.iterations;
  fit["seconds"] = result.seconds;
  fit["samples"] = result.samples;
  fit["dropped"] = result.dropped;
  fit["converged"] = result.converged;
  fit["usable"] = result.usable;
  fit["termination"] = result.termination;
  nlohmann::json fixed = nlohmann::json::object();
  for (const auto& [index, why] : result.fixed) fixed[ParameterName(index)] = why;
  fit["fixed"] = fixed;
  nlohmann::json skipped = nlohmann::json::object();
  for (const auto& [what, why] : result.skipped) skipped[what] = why;
  fit["skipped"] = skipped;
  nlohmann::json unconstrained = nlohmann::json::object();
  for (const auto& [index, why] : result.unconstrained) unconstrained[ParameterName(index)] = why;
  fit["unconstrained"] = unconstrained;
  fit["uncertainty"] = UncertaintyToJson(result);
  fit["warnings"] = result.warnings;
  fit["options"] = result.options.ToJson();
  fit["options"]["model"] = std::string(ToString(result.material.model));  // the data's model
  if (result.options.loss != LossType::kNone) fit["options"]["loss_scale"] = result.loss_scale;
  out["fit"] = fit;
  ReplaceNonFinite(&out);
  return out;
}

}  // namespace phongfit

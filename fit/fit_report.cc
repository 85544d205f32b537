// The result of a fit as JSON, and why it is not usable (fit.h).
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "fit.h"
#include "material_io.h"

namespace phongfit {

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
  if (result.options.loss != LossType::kNone) fit["options"]["loss_scale"] = result.loss_scale;
  out["fit"] = fit;
  ReplaceNonFinite(&out);
  return out;
}

}  // namespace phongfit

// material.json of a per-pixel fit (VaryingFitToJson, varying_fit.h): the shared material, the
// maps' files, and the fit's figures with a summary of each map over the pixels that fitted it.
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "parameter_plan.h"
#include "phongfit/core/material_io.h"
#include "phongfit/fit/varying_fit.h"

namespace phongfit {

namespace {

// A map's values per channel over the pixels that fitted it (`bit` of MaterialMaps::fitted):
// mean, standard deviation over the pixels, the 5th, 50th and 95th percentiles, and the median
// standard error (how much of the spread is noise).
nlohmann::json MapSummary(const MaterialMaps& maps, const std::vector<Rgb>& map,
                          const std::vector<Rgb>& standard_error, uint8_t bit) {
  nlohmann::json out = nlohmann::json::object();
  const char* names[3] = {"r", "g", "b"};
  for (int c = 0; c < 3; ++c) {
    std::vector<double> values, errors;
    for (size_t p = 0; p < map.size(); ++p) {
      if (!(maps.fitted[p] & bit)) continue;
      values.push_back(map[p][c]);
      if (!standard_error.empty()) errors.push_back(standard_error[p][c]);
    }
    if (values.empty()) continue;
    double mean = 0.0, square = 0.0;
    for (double v : values) mean += v;
    mean /= values.size();
    for (double v : values) square += (v - mean) * (v - mean);
    auto percentile = [](std::vector<double> v, double q) {
      const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
      std::nth_element(v.begin(), v.begin() + k, v.end());
      return v[k];
    };
    nlohmann::json channel = {{"mean", mean},
                              {"sd", std::sqrt(square / values.size())},
                              {"p5", percentile(values, 0.05)},
                              {"median", percentile(values, 0.5)},
                              {"p95", percentile(values, 0.95)}};
    if (!errors.empty()) channel["median_standard_error"] = percentile(errors, 0.5);
    out[names[c]] = channel;
  }
  return out;
}

// The summaries of every map the fit made (MapSummary) into `fit`.
void AddMapSummaries(const VaryingFitResult& result, nlohmann::json* fit_json) {
  nlohmann::json& fit = *fit_json;
  fit["kd_over_pixels"] = MapSummary(result.maps, result.maps.kd, result.maps.kd_standard_error,
                                     MaterialMaps::kFittedKd);
  if (result.vary.ks) {
    fit["ks_over_pixels"] = MapSummary(result.maps, result.maps.ks, result.maps.ks_standard_error,
                                       MaterialMaps::kFittedKs);
  }
  if (result.vary.shininess) {
    // One value per pixel: the summary of its r channel (the map holds s in each).
    std::vector<Rgb> s(result.maps.shininess.size()), se(s.size());
    for (size_t p = 0; p < s.size(); ++p) {
      const double v = result.maps.shininess[p], e = result.maps.shininess_standard_error[p];
      s[p] = {v, v, v}, se[p] = {e, e, e};
    }
    const nlohmann::json summary = MapSummary(result.maps, s, se, MaterialMaps::kFittedShininess);
    fit["shininess_over_pixels"] = summary.contains("r") ? summary["r"] : nlohmann::json::object();
  }
}

}  // namespace

nlohmann::json VaryingFitToJson(const VaryingFitResult& result,
                                const std::vector<std::pair<std::string, std::string>>& map_files) {
  nlohmann::json out = MaterialToJson(result.material);
  nlohmann::json maps = nlohmann::json::object();
  if (result.maps.space == MapSpace::kTexels) maps["space"] = "uv";
  for (const auto& [name, file] : map_files) maps[name] = file;
  out["maps"] = maps;
  nlohmann::json fit;
  fit["varying"] = result.vary.shininess ? nlohmann::json{"kd", "ks", "shininess"}
                   : result.vary.ks      ? nlohmann::json{"kd", "ks"}
                                         : nlohmann::json{"kd"};
  fit["cost"] = result.cost;
  fit["initial_cost"] = result.initial_cost;
  fit["rmse"] = result.rmse;
  fit["iterations"] = result.iterations;
  fit["seconds"] = result.seconds;
  fit["samples"] = result.samples;
  fit["pixels"] = result.pixels;
  fit["pixels_fitted"] = result.pixels_fitted;
  // The pixels not fitted, by why (varying_fit.h).
  fit["pixels_unlit"] = result.pixels_unlit;
  fit["pixels_partly_lit"] = result.pixels_partly_lit;
  fit["pixels_lone_lit"] = result.pixels_lone_lit;
  if (result.vary.ks) fit["pixels_fitted_ks"] = result.pixels_fitted_ks;
  if (result.vary.shininess) fit["pixels_fitted_shininess"] = result.pixels_fitted_shininess;
  fit["converged"] = result.converged;
  fit["usable"] = result.usable;
  fit["termination"] = result.termination;
  nlohmann::json fixed = nlohmann::json::object();
  for (const auto& [index, why] : result.fixed) fixed[ParameterName(index)] = why;
  fit["fixed"] = fixed;
  nlohmann::json unconstrained = nlohmann::json::object();
  for (const auto& [index, why] : result.unconstrained) unconstrained[ParameterName(index)] = why;
  fit["unconstrained"] = unconstrained;
  nlohmann::json errors = nlohmann::json::object();
  // Held or not determined: no standard error.
  const std::vector<bool> is_fixed = [&] {
    std::vector<bool> v(kNumParameters, false);
    for (const auto& entry : result.fixed) v[entry.first] = true;
    for (const auto& entry : result.unconstrained) v[entry.first] = true;
    return v;
  }();
  for (int i = 0; i < kNumParameters; ++i) {
    if (is_fixed[i] || (i >= kKd && i < kKd + 3)) continue;
    // The shared ks is that of the pixels that keep it (where ks varies).
    errors[ParameterName(i)] = result.standard_error[i];
  }
  fit["standard_errors"] = errors;
  fit["residual_sigma"] = result.residual_sigma;
  AddMapSummaries(result, &fit);
  if (result.vary.shrink > 0.0) {
    // "cost" and "rmse" are the data's, of the shrunk maps; the prior's cost beside them, and the
    // data cost the maps had without it (at the same shared parameters).
    nlohmann::json towards = {{"kd", result.shrink_kd}};
    if (result.vary.ks) towards["ks"] = result.shrink_ks;
    fit["shrinkage"] = {{"weight", result.vary.shrink},
                        {"towards", towards},
                        {"prior_cost", result.prior_cost},
                        {"cost_without", result.unshrunk_cost}};
  }
  fit["warnings"] = result.warnings;
  if (!result.usable) fit["unusable_reason"] = result.unusable_reason;
  fit["uniform"] = {{"cost", result.uniform_cost},
                    {"rmse", result.uniform_rmse},
                    {"pixels", result.uniform_pixels},
                    {"usable", result.uniform.usable},
                    {"kd", result.uniform.material.kd}};
  out["fit"] = fit;
  return out;
}

}  // namespace phongfit

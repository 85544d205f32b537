#include "parameter_plan.h"

#include <algorithm>
#include <cmath>

#include "initialize.h"
#include "phongfit/core/error.h"
#include "util/format.h"

namespace phongfit {

namespace {

// Fixes every free attenuation coefficient, keeping f_att finite: the first fixed one is 1 unless
// a coefficient already fixed is positive.
void FixAttenuation(ParameterPlan* plan, const std::string& why) {
  bool positive = AttenuationKeptPositive(*plan, -1);
  for (int k = kAttConstant; k <= kAttQuadratic; ++k) {
    if (!plan->free[k]) continue;
    plan->Fix(k, positive ? 0.0 : 1.0, why);
    positive = true;
  }
}

// What the samples can show, for the scene rules of PlanParameters.
struct SceneCoverage {
  bool any_point = false, any_highlight = false;
  double d_min = INFINITY, d_max = 0.0;  // over the point lights' samples
  Rgb ambient{0.0, 0.0, 0.0};
};

SceneCoverage Coverage(const FitData& data) {
  SceneCoverage coverage;
  for (size_t i = 0; i < data.size(); ++i) {
    if (!data.Directional(i)) {
      coverage.any_point = true;
      coverage.d_min = std::min(coverage.d_min, data.distance[i]);
      coverage.d_max = std::max(coverage.d_max, data.distance[i]);
    }
    coverage.any_highlight = coverage.any_highlight || data.spec_base[i] > 0.0;
  }
  for (const SampleLighting& lighting : data.lighting) coverage.ambient = lighting.ambient;
  return coverage;
}

// The gauge and the distances, where some sample is lit by a point light.
void PlanPointLightAttenuation(const SceneCoverage& coverage, ParameterPlan* plan) {
  // Only a coefficient held at a non-zero value fixes the scale: λ·0 = 0, so a hold at 0 (c = 0
  // for linear fall-off) leaves the gauge as free as before, and a = 1 is still held.
  bool user_pinned = false;
  for (int k = kAttConstant; k <= kAttQuadratic; ++k) {
    user_pinned = user_pinned || (!plan->free[k] && plan->theta[k] != 0.0);
  }
  if (!user_pinned) {
    plan->Fix(kAttConstant, 1.0,
              "gauge: scaling kd, ks and a, b, c together changes no value, so one coefficient "
              "is pinned (a = 1, OpenGL's default; pin another with FitOptions::fixed)");
  }
  // Relative spread of distances below this is at the rounding level of the positions: the
  // attenuation is then one constant, indistinguishable from the scale of kd and ks.
  if (coverage.d_max - coverage.d_min <= 1e-9 * coverage.d_max) {
    FixAttenuation(plan, "every sample is at the same distance from its light");
  }
  // λ·(kd, ks, a, b, c) renders the same: only a value held away from 0 among them fixes λ.
  // Not so where the user held a at 0 and nothing else at a non-zero value
  // (FitOptions::fixed[attenuation.constant] = 0 alone).
  plan->scale_pinned = false;
  for (int k = kKd; k <= kAttQuadratic; ++k) {
    if (k == kLogShininess) continue;
    plan->scale_pinned = plan->scale_pinned || (!plan->free[k] && plan->theta[k] != 0.0);
  }
}

}  // namespace

void CheckHasSamples(const FitData& data) {
  if (data.size() == 0) {
    throw InputError("no usable samples: every row was dropped (" + std::to_string(data.dropped) +
                     " with zero weight or undefined geometry)");
  }
}

ParameterPlan PlanParameters(const FitData& data, const FitOptions& options) {
  CheckHasSamples(data);
  ParameterPlan plan;
  plan.free.fill(true);
  for (const auto& [index, value] : options.fixed) {
    plan.Fix(index, index == kLogShininess ? std::log(value) : value, "fixed by FitOptions::fixed");
  }

  const SceneCoverage coverage = Coverage(data);
  for (int c = 0; c < 3; ++c) {
    if (coverage.ambient[c] == 0.0) {
      plan.Fix(kKa + c, 0.0, "the scene has no ambient light in this channel (La = 0)");
    }
  }
  if (!coverage.any_highlight) {
    plan.Fix(kKs + 0, 0.0, "no sample can show a highlight (spec = 0 everywhere)");
    plan.Fix(kKs + 1, 0.0, "no sample can show a highlight (spec = 0 everywhere)");
    plan.Fix(kKs + 2, 0.0, "no sample can show a highlight (spec = 0 everywhere)");
    plan.Fix(kLogShininess, 0.0, "no sample can show a highlight (spec = 0 everywhere)");
  }
  if (!coverage.any_point) {
    const char* why = "no sample is lit by a point light: attenuation is not observable";
    plan.Fix(kAttConstant, 1.0, why);
    plan.Fix(kAttLinear, 0.0, why);
    plan.Fix(kAttQuadratic, 0.0, why);
  } else {
    PlanPointLightAttenuation(coverage, &plan);
  }
  return plan;
}

void TieChannels(ParameterPlan* plan) {
  std::vector<std::pair<int, std::string>> fixed;
  for (const auto& entry : plan->fixed) {
    const bool tied_channel = entry.first < kLogShininess && entry.first % 3 != 0;
    if (!tied_channel) fixed.push_back(entry);
  }
  plan->fixed = fixed;
  for (int base : {kKa, kKd, kKs}) {
    for (int c = 1; c < 3; ++c) {
      plan->free[base + c] = true;
      if (plan->free[base]) {
        plan->free[base + c] = false;  // a copy of channel 0, not a fixed value
        plan->theta[base + c] = 0.0;
      } else {
        std::string why;
        for (const auto& [index, reason] : fixed) {
          if (index == base) why = reason;
        }
        plan->Fix(base + c, plan->theta[base], why);
      }
    }
  }
}

void CopyTiedChannels(std::array<double, kNumParameters>* theta) {
  for (int base : {kKa, kKd, kKs}) (*theta)[base + 1] = (*theta)[base + 2] = (*theta)[base];
}

void PlanObservability(const FitData& data, ParameterPlan* plan) {
  bool any_lit = false;
  double max_spec = 0.0;
  for (size_t i = 0; i < data.size(); ++i) {
    any_lit = any_lit || data.n_dot_l[i] > 0.0;
    max_spec = std::max(max_spec, data.spec_base[i]);
  }
  if (!any_lit) {
    const std::string why = "no sample is lit (N·L ≤ 0 everywhere): only ambient light is seen";
    for (int k = kKd; k < kLogShininess; ++k) plan->Fix(k, 0.0, why);
    plan->Fix(kLogShininess, 0.0, why);
    FixAttenuation(plan, why);
    return;
  }
  for (int c = 0; c < 3; ++c) {
    bool diffuse = false, specular = false;
    for (const SampleLighting& lighting : data.lighting) {
      diffuse = diffuse || lighting.diffuse[c] != 0.0;
      specular = specular || lighting.specular[c] != 0.0;
    }
    if (!diffuse) plan->Fix(kKd + c, 0.0, "no light has diffuse colour in this channel (Id = 0)");
    if (!specular) {
      plan->Fix(kKs + c, 0.0, "no light has specular colour in this channel (Is = 0)");
    }
  }
  bool highlight = false;  // some channel can show one: ks free or positive, and Is > 0
  for (int c = 0; c < 3; ++c)
    highlight = highlight || plan->free[kKs + c] || plan->theta[kKs + c] > 0.0;
  if (!highlight) {
    plan->Fix(kLogShininess, 0.0, "ks = 0 in every channel: the shininess changes no value");
  }
  if (max_spec > 0.0 && max_spec < kNegligibleHighlight) {
    const std::string why = "no sample is near a highlight: the largest specular base is " +
                            FormatShort(max_spec) + ", so spec^s ≤ " + FormatShort(max_spec) +
                            " of the peak for every plausible s (≥ 1)";
    for (int c = 0; c < 3; ++c) plan->Fix(kKs + c, 0.0, why);
    plan->Fix(kLogShininess, 0.0, why);
  }
}

bool AttenuationKeptPositive(const ParameterPlan& plan, int except,
                             const std::array<double, kNumParameters>* start) {
  for (int k = kAttConstant; k <= kAttQuadratic; ++k) {
    if (k == except) continue;
    if (!plan.free[k] && plan.theta[k] > 0.0) return true;
    if (start != nullptr && plan.free[k] && (*start)[k] > 0.0) return true;
  }
  return false;
}

namespace {

// The attenuation coefficient a null direction at the start is resolved by: the highest power of
// d free goes first, whichever coefficient dominates the direction, since c needs the curvature
// of f_att over d, b only its slope.
int LeastSeparableAttenuation(const FitData& data, const ParameterPlan& plan) {
  int worst = -1;
  for (int k = kAttConstant; k <= kAttQuadratic; ++k) {
    if (plan.free[k]) worst = k;
  }
  // With b and c both free, either can carry the fall-off the distances show, and the data can
  // still prefer one clearly (measured: one light 19 units away, d over ±2.5%, truth b = 0:
  // holding c instead of b cost 2Δcost = 168 σ̂²). The search, with ka, kd, ks solved exactly,
  // says which does without less; c goes where they tie.
  if (worst == kAttQuadratic && plan.free[kAttLinear]) {
    ParameterPlan without_b = plan, without_c = plan;
    without_b.Fix(kAttLinear, 0.0, "");
    without_c.Fix(kAttQuadratic, 0.0, "");
    if (FindInitialGuess(data, without_b).subset_cost <
        FindInitialGuess(data, without_c).subset_cost) {
      worst = kAttLinear;
    }
  }
  return worst;
}

}  // namespace

bool PlanAttenuationSeparability(const FitData& data,
                                 const std::array<double, kNumParameters>& start, int num_threads,
                                 ParameterPlan* plan, double distance_unit) {
  double d_min = INFINITY, d_max = 0.0;
  for (size_t i = 0; i < data.size(); ++i) {
    if (data.Directional(i)) continue;
    d_min = std::min(d_min, data.distance[i]);
    d_max = std::max(d_max, data.distance[i]);
  }
  bool changed = false;
  for (;;) {
    // The same analysis as after the fit (uncertainty.h), at the start.
    const FitUncertainty at_start =
        EstimateUncertainty(data, start.data(), plan->FreeIndices(), nullptr, "", 3, num_threads,
                            kStartNullDirectionRatio, /*test_noise_model=*/false);
    // Where a null direction involves the attenuation, f_att has one degree of freedom more than
    // the distances show.
    std::string reason;
    for (const auto& [index, why] : at_start.unconstrained) {
      if (index >= kAttConstant && reason.empty()) reason = why;
    }
    if (reason.empty()) break;
    const int worst = LeastSeparableAttenuation(data, *plan);
    // Another coefficient keeps f_att finite.
    const bool positive = AttenuationKeptPositive(*plan, worst, &start);
    // Held at its start value, `worst` would fix the scale no hold fixes
    // (FitOptions::fixed[attenuation.constant] = 0 alone) at an arbitrary value and the fit would
    // look determined: the null direction is left to the report instead (fit.cc ReportFindings, "no
    // scale is pinned").
    if (!positive && !plan->scale_pinned) break;
    const std::string held = positive ? "held at 0" : "held at the search's value";
    std::string why;
    if (!(start[kKd] > 0.0 || start[kKd + 1] > 0.0 || start[kKd + 2] > 0.0 || start[kKs] > 0.0 ||
          start[kKs + 1] > 0.0 || start[kKs + 2] > 0.0)) {
      why = "no light is reflected at the start: the fall-off with distance is not observable";
    } else {
      why = "the distances (" + FormatShort(d_min * distance_unit) + " … " +
            FormatShort(d_max * distance_unit) + ", spread " +
            FormatShort((d_max - d_min) / (d_max + d_min)) +
            " relative) cannot separate the attenuation coefficients at the start of the fit (" +
            reason + "): " + held + ", as the one the search fits the samples better without";
    }
    plan->Fix(worst, positive ? 0.0 : start[worst], why);
    changed = true;
  }
  return changed;
}

int InseparableAttenuation(const FitUncertainty& uncertainty,
                           const std::array<double, kNumParameters>& theta,
                           const ParameterPlan& plan, std::string* why) {
  int worst = -1;
  double worst_ratio = 1.0;
  for (int j : {kAttLinear, kAttQuadratic}) {
    if (!plan.free[j]) continue;
    // f_att must keep a positive coefficient that the fit cannot move to 0.
    if (!AttenuationKeptPositive(plan, j)) continue;
    double ratio = 0.0;
    std::string reason;
    for (const auto& [index, text] : uncertainty.unconstrained) {
      if (index == j) ratio = INFINITY, reason = text;
    }
    for (const auto& [index, se] : uncertainty.standard_error) {
      // A coefficient at its bound 0 is what the data chose; holding it there changes nothing.
      if (index != j || theta[j] == 0.0 || !(se > theta[j])) continue;
      ratio = se / theta[j];
      reason = "its standard error is " + FormatShort(se / theta[j]) + " times its value";
    }
    if (ratio > worst_ratio) worst = j, worst_ratio = ratio, *why = reason;
  }
  if (worst >= 0) {
    *why =
        "the data cannot tell this coefficient from 0 (" + *why + "): held at 0 and the fit rerun";
  }
  return worst;
}

bool HoldRejected(double held_cost, double free_cost, double sigma) {
  const double excess = 2.0 * (held_cost - free_cost);
  return excess > kHoldRejected * sigma * sigma && excess > 0.0;
}

}  // namespace phongfit

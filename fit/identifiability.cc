#include "identifiability.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "error.h"
#include "initialize.h"
#include "uncertainty.h"

namespace phongfit {

namespace {

bool IsGrey(const Rgb& rgb) { return rgb[0] == rgb[1] && rgb[1] == rgb[2]; }

// True if sample i predicts 0 in every channel for every θ: no ambient light, and neither a lit
// diffuse term (N·L > 0 and Id > 0) nor a possible highlight (spec > 0 and Is > 0).
bool CarriesNoInformation(const FitData& data, size_t i) {
  const SampleLighting& lighting = data.lighting[data.light[i]];
  for (int c = 0; c < 3; ++c) {
    if (lighting.ambient[c] != 0.0) return false;
    if (data.n_dot_l[i] > 0.0 && lighting.diffuse[c] != 0.0) return false;
    if (data.spec_base[i] > 0.0 && lighting.specular[c] != 0.0) return false;
  }
  return true;
}

// Fixes every free attenuation coefficient, keeping f_att finite: the first fixed one is 1 unless
// a coefficient already fixed is positive.
void FixAttenuation(ParameterPlan* plan, const std::string& why) {
  bool positive = false;
  for (int k = kAttConstant; k <= kAttQuadratic; ++k) {
    positive = positive || (!plan->free[k] && plan->theta[k] > 0.0);
  }
  for (int k = kAttConstant; k <= kAttQuadratic; ++k) {
    if (!plan->free[k]) continue;
    plan->Fix(k, positive ? 0.0 : 1.0, why);
    positive = true;
  }
}

}  // namespace

bool ChannelsAreTied(const FitData& data, const FitOptions& options) {
  for (const SampleLighting& lighting : data.lighting) {
    if (!IsGrey(lighting.ambient) || !IsGrey(lighting.diffuse) || !IsGrey(lighting.specular)) {
      return false;
    }
  }
  for (int base : {kKa, kKd, kKs}) {
    const auto r = options.fixed.find(base);
    for (int c = 1; c < 3; ++c) {
      const auto other = options.fixed.find(base + c);
      const bool same =
          (r == options.fixed.end() && other == options.fixed.end()) ||
          (r != options.fixed.end() && other != options.fixed.end() && r->second == other->second);
      if (!same) return false;
    }
  }
  for (const Rgb& value : data.observed) {
    if (!IsGrey(value)) return false;
  }
  return true;
}

namespace {

// 2^round(log2 x), or 1 where x is within kRescaleBeyond of 1 (or not a positive number).
// With `even`, an even power of 2 (a power of 4), whose square root is a power of 2 too.
double PowerOfTwoScale(double x, bool even = false) {
  if (!(x > 0.0) || !std::isfinite(x) || (x < kRescaleBeyond && x > 1.0 / kRescaleBeyond)) {
    return 1.0;
  }
  const double log2 = std::log2(x);
  const long exponent = even ? 2 * std::lround(log2 / 2.0) : std::lround(log2);
  return std::ldexp(1.0, static_cast<int>(exponent));
}

// The root mean square of the values, computed so that it neither overflows nor underflows
// wherever each value is a finite double (Σv² of values of 1e155 is Inf, of 1e-170 is 0): the
// values are divided by the largest magnitude first.
double RootMeanSquare(const FitData& data, const std::vector<uint8_t>& used) {
  double largest = 0.0;
  size_t count = 0;
  for (size_t i = 0; i < data.size(); ++i) {
    if (!used[i]) continue;
    ++count;
    for (double v : data.observed[i]) largest = std::max(largest, std::abs(v));
  }
  if (!(largest > 0.0) || count == 0) return 0.0;
  double sum = 0.0;
  for (size_t i = 0; i < data.size(); ++i) {
    if (!used[i]) continue;
    for (double v : data.observed[i]) sum += (v / largest) * (v / largest);
  }
  return largest * std::sqrt(sum / (3.0 * static_cast<double>(count)));
}

// The mean weight, likewise safe from overflow (weights up to the largest double).
double MeanWeight(const FitData& data, const std::vector<uint8_t>& used) {
  if (data.weight.empty()) return 1.0;
  double largest = 0.0, sum = 0.0;
  size_t count = 0;
  for (size_t i = 0; i < data.size(); ++i) {
    if (used[i]) largest = std::max(largest, data.weight[i]), ++count;
  }
  if (!(largest > 0.0)) return 1.0;
  for (size_t i = 0; i < data.size(); ++i) {
    if (used[i]) sum += data.weight[i] / largest;
  }
  return largest * (sum / static_cast<double>(count));
}

}  // namespace

PreparedData PrepareFitData(const FitData& data, const FitOptions& options) {
  PreparedData prepared;
  size_t uninformative = 0;
  double d_min = INFINITY, d_max = 0.0;
  std::vector<uint8_t> used(data.size(), 1);
  for (size_t i = 0; i < data.size(); ++i) {
    if (CarriesNoInformation(data, i)) {
      ++uninformative;
      used[i] = 0;
      continue;
    }
    if (!data.Directional(i)) {
      d_min = std::min(d_min, data.distance[i]);
      d_max = std::max(d_max, data.distance[i]);
    }
  }
  if (data.size() > 0 && uninformative == data.size()) {
    throw InputError("no sample carries information: all " + std::to_string(data.size()) +
                     " are lit from behind (N·L ≤ 0) or by a black light, in a scene without "
                     "ambient light, so every material predicts 0 for them");
  }
  const double rms = RootMeanSquare(data, used);
  prepared.value_scale_ = PowerOfTwoScale(rms);
  // A sample carrying most of Σ w·y² decides a least-squares fit alone: say so (a cell of 1e308
  // among values of 1 is a typo or a broken pixel far more often than a measurement).
  {
    double total = 0.0, largest = 0.0;
    size_t where = 0;
    const double scale = rms;
    for (size_t i = 0; scale > 0.0 && i < data.size(); ++i) {
      if (!used[i]) continue;
      double sum = 0.0;
      for (double v : data.observed[i]) sum += data.Weight(i) * (v / scale) * (v / scale);
      total += sum;
      if (sum > largest) largest = sum, where = i;
    }
    constexpr double kDominant = 0.5;
    if (total > 0.0 && largest > kDominant * total && used.size() > 1) {
      const Rgb& v = data.observed[where];
      prepared.warnings_.push_back(
          "one sample (of light " + std::to_string(data.light[where]) + ", value " +
          FormatShort(v[0]) + ", " + FormatShort(v[1]) + ", " + FormatShort(v[2]) + ") carries " +
          FormatShort(100.0 * largest / total) +
          "% of the weighted sum of squares, so it alone decides the fit: an outlier? (try "
          "--loss huber)");
    }
  }
  prepared.distance_scale_ = d_max > 0.0 ? PowerOfTwoScale(std::sqrt(d_min * d_max)) : 1.0;
  prepared.weight_scale_ = PowerOfTwoScale(MeanWeight(data, used), /*even=*/true);
  // Each light colour (ambient, diffuse, specular; per channel) in units of its largest value
  // over the lights, so that ka, kd and ks are of the values' size whatever the lights' units:
  // light × K and material × 1/K is then one problem for the solver, not a K² spread of JᵀJ.
  bool lights_rescaled = false;
  for (int term = 0; term < 3; ++term) {
    for (int c = 0; c < 3; ++c) {
      double largest = 0.0;
      for (const SampleLighting& lighting : data.lighting) {
        const Rgb& colour = term == 0   ? lighting.ambient
                            : term == 1 ? lighting.diffuse
                                        : lighting.specular;
        largest = std::max(largest, std::abs(colour[c]));
      }
      const double light_scale = PowerOfTwoScale(largest);
      lights_rescaled = lights_rescaled || light_scale != 1.0;
      prepared.light_scale_[3 * term + c] = light_scale;
    }
  }
  const bool tied = data.size() > 0 && ChannelsAreTied(data, options);
  prepared.input_ = &data;
  const bool rescaled = prepared.value_scale_ != 1.0 || prepared.distance_scale_ != 1.0 ||
                        prepared.weight_scale_ != 1.0 || lights_rescaled;
  if (uninformative == 0 && !tied && !rescaled) return prepared;
  FitData& out = prepared.reduced_.emplace();
  out.model = data.model;
  out.lighting = data.lighting;
  for (SampleLighting& lighting : out.lighting) {
    for (int c = 0; c < 3; ++c) {
      lighting.ambient[c] /= prepared.light_scale_[c];
      lighting.diffuse[c] /= prepared.light_scale_[3 + c];
      lighting.specular[c] /= prepared.light_scale_[6 + c];
    }
  }
  out.light_directional = data.light_directional;
  out.dropped = data.dropped;
  for (size_t i = 0; i < data.size(); ++i) {
    if (!used[i]) continue;
    SampleGeometry g;
    g.n_dot_l = data.n_dot_l[i];
    g.spec_base = data.spec_base[i];
    g.distance = data.distance[i] / prepared.distance_scale_;
    g.directional = data.Directional(i);
    Rgb value = data.observed[i];
    for (double& v : value) v /= prepared.value_scale_;
    if (tied) value[1] = value[2] = 0.0;
    out.Add(g, data.light[i], value, data.Weight(i) / prepared.weight_scale_);
  }
  if (uninformative > 0) {
    prepared.skipped_.emplace_back(
        "samples", std::to_string(uninformative) +
                       " lit from behind (N·L ≤ 0) or by a black light, without ambient light: "
                       "they predict 0 for every material and were dropped");
  }
  if (tied) {
    // Channels 1 and 2 see no light and observe 0: their residuals vanish, and the fit's work is
    // that of one channel.
    for (SampleLighting& lighting : out.lighting) {
      for (Rgb* rgb : {&lighting.ambient, &lighting.diffuse, &lighting.specular}) {
        (*rgb)[1] = (*rgb)[2] = 0.0;
      }
    }
    prepared.tied_ = true;
    prepared.skipped_.emplace_back(
        "channels g, b",
        "every observed value and every light is grey: one channel (r) was "
        "fitted and ka, kd, ks copied to g and b");
  }
  return prepared;
}

double PreparedData::ResidualScale() const {
  // Weighted residuals √w·r: w is weight_scale times smaller (a power of 4, so its root is exact).
  return value_scale_ * std::sqrt(weight_scale_);
}

FitOptions PreparedData::ScaledOptions(const FitOptions& options) const {
  FitOptions scaled = options;
  for (auto& [index, value] : scaled.fixed) {
    if (index < kLogShininess) value /= value_scale_ / light_scale_[index];
    if (index == kAttLinear) value *= distance_scale_;
    if (index == kAttQuadratic) value *= distance_scale_ * distance_scale_;
  }
  // The loss compares w·r² with its scale²: in units of √w·r.
  scaled.loss_scale /= ResidualScale();
  return scaled;
}

double PreparedData::UnscaleStandardError(int index, double se) const {
  if (index < kLogShininess) return se * (value_scale_ / light_scale_[index]);
  if (index == kAttLinear) return se / distance_scale_;
  if (index == kAttQuadratic) return se / (distance_scale_ * distance_scale_);
  return se;
}

void PreparedData::Unscale(std::array<double, kNumParameters>* theta) const {
  for (int k = 0; k < kNumParameters; ++k) (*theta)[k] = UnscaleStandardError(k, (*theta)[k]);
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
    // the distances show; the highest power of d free goes first, whichever coefficient dominates
    // the direction: c needs the curvature of f_att over d, b only its slope.
    int worst = -1;
    std::string reason;
    for (const auto& [index, why] : at_start.unconstrained) {
      if (index >= kAttConstant && reason.empty()) reason = why;
    }
    if (reason.empty()) break;
    for (int k = kAttConstant; k <= kAttQuadratic; ++k) {
      if (plan->free[k]) worst = k;
    }
    // With b and c both free, either can carry the fall-off the distances show, and the data can
    // still prefer one clearly (measured: one light 19 units away, d over ±2.5%, truth b = 0:
    // holding c instead of b cost 2Δcost = 168 σ̂²). The search, with ka, kd, ks solved exactly,
    // says which does without less; c goes where they tie.
    if (worst == kAttQuadratic && plan->free[kAttLinear]) {
      ParameterPlan without_b = *plan, without_c = *plan;
      without_b.Fix(kAttLinear, 0.0, "");
      without_c.Fix(kAttQuadratic, 0.0, "");
      if (FindInitialGuess(data, without_b).subset_cost <
          FindInitialGuess(data, without_c).subset_cost) {
        worst = kAttLinear;
      }
    }
    bool positive = false;  // another coefficient keeps f_att finite
    for (int k = kAttConstant; k <= kAttQuadratic; ++k) {
      if (k == worst) continue;
      positive =
          positive || (!plan->free[k] && plan->theta[k] > 0.0) || (plan->free[k] && start[k] > 0.0);
    }
    // Held at its start value, `worst` would fix the scale no hold fixes (--fix a=0 alone) at an
    // arbitrary value and the fit would look determined: the null direction is left to the
    // report instead (fit.cc, "no scale is pinned").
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
    bool positive = false;
    for (int k = kAttConstant; k <= kAttQuadratic; ++k) {
      positive = positive || (k != j && !plan.free[k] && plan.theta[k] > 0.0);
    }
    if (!positive) continue;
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

}  // namespace phongfit

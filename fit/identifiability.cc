#include "identifiability.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "phongfit/core/error.h"
#include "util/format.h"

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

// The samples that carry information (`used`), how many do not, and the range of the point
// lights' distances over the used ones. Throws InputError where none carries information.
struct SampleUse {
  std::vector<uint8_t> used;
  size_t uninformative = 0;
  double d_min = INFINITY, d_max = 0.0;
};

SampleUse FindInformativeSamples(const FitData& data) {
  SampleUse use;
  use.used.assign(data.size(), 1);
  for (size_t i = 0; i < data.size(); ++i) {
    if (CarriesNoInformation(data, i)) {
      ++use.uninformative;
      use.used[i] = 0;
      continue;
    }
    if (!data.Directional(i)) {
      use.d_min = std::min(use.d_min, data.distance[i]);
      use.d_max = std::max(use.d_max, data.distance[i]);
    }
  }
  if (data.size() > 0 && use.uninformative == data.size()) {
    throw InputError("no sample carries information: all " + std::to_string(data.size()) +
                     " are lit from behind (N·L ≤ 0) or by a black light, in a scene without "
                     "ambient light, so every material predicts 0 for them");
  }
  return use;
}

// A sample carrying most of Σ w·y² decides a least-squares fit alone: say so (a cell of 1e308
// among values of 1 is a typo or a broken pixel far more often than a measurement). `rms` is
// the values' root mean square.
void WarnOfDominantSample(const FitData& data, const std::vector<uint8_t>& used, double rms,
                          std::vector<std::string>* warnings) {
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
    warnings->push_back("one sample (of light " + std::to_string(data.light[where]) + ", value " +
                        FormatShort(v[0]) + ", " + FormatShort(v[1]) + ", " + FormatShort(v[2]) +
                        ") carries " + FormatShort(100.0 * largest / total) +
                        "% of the weighted sum of squares, so it alone decides the fit: an "
                        "outlier? (try FitOptions::loss = LossType::kHuber)");
  }
}

// Each light colour (ambient, diffuse, specular; per channel) in units of its largest value
// over the lights, so that ka, kd and ks are of the values' size whatever the lights' units:
// light × K and material × 1/K is then one problem for the solver, not a K² spread of JᵀJ.
// Returns whether any is rescaled.
bool ScaleLights(const FitData& data, std::array<double, kLogShininess>* light_scale) {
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
      const double scale = PowerOfTwoScale(largest);
      lights_rescaled = lights_rescaled || scale != 1.0;
      (*light_scale)[3 * term + c] = scale;
    }
  }
  return lights_rescaled;
}

// The light colours in the data's units (colour / light_scale), channels g and b set to 0 where
// `tied` (they then see no light and observe 0: their residuals vanish, and the fit's work is
// that of one channel).
std::vector<SampleLighting> LightingInDataUnits(
    std::vector<SampleLighting> lighting, bool tied,
    const std::array<double, kLogShininess>& light_scale) {
  for (SampleLighting& l : lighting) {
    for (int c = 0; c < 3; ++c) {
      l.ambient[c] /= light_scale[c];
      l.diffuse[c] /= light_scale[3 + c];
      l.specular[c] /= light_scale[6 + c];
    }
    if (tied) {
      for (Rgb* rgb : {&l.ambient, &l.diffuse, &l.specular}) (*rgb)[1] = (*rgb)[2] = 0.0;
    }
  }
  return lighting;
}

// The scales a sample's terms are divided by (powers of 2: the change is exact).
struct RowUnits {
  bool tied = false;
  double value_scale = 1.0, distance_scale = 1.0, weight_scale = 1.0;
};

// Row `from` of `data` in the data's units, as FitData::Add would store it, into row `to` of
// `out` (which may be `data` itself, with to ≤ from) and its weight, in the data's units, into *w.
void RowInDataUnits(const FitData& data, size_t from, const RowUnits& units, size_t to,
                    FitData* out, double* w) {
  SampleGeometry g;
  g.n_dot_l = data.n_dot_l[from];
  g.spec_base = data.spec_base[from];
  g.distance = data.distance[from] / units.distance_scale;
  g.directional = data.Directional(from);
  Rgb value = data.observed[from];
  for (double& v : value) v /= units.value_scale;
  if (units.tied) value[1] = value[2] = 0.0;
  *w = data.Weight(from) / units.weight_scale;
  out->Set(to, g, data.light[from], value);
}

// The used samples of `data`, in place, in the data's units (values / value_scale, distances /
// distance_scale, weights / weight_scale, light colours / light_scale), channels g and b set to 0
// where `tied`: the used rows move down over the others, in order, so that a fit that owns its
// data holds them once (at 1.5e6 samples a copy grown row by row was 85 MB more at the peak and
// 0.1 s). The weights stay only where one is not 1, as FitData::Add keeps them. (Without weights
// the weight scale is 1: MeanWeight.)
void ToDataUnitsInPlace(const std::vector<uint8_t>& used, const RowUnits& units,
                        const std::array<double, kLogShininess>& light_scale, FitData* data) {
  const bool had_weight = !data->weight.empty();
  bool any_weight = false;
  size_t kept = 0;
  for (size_t i = 0; i < data->size(); ++i) {
    if (!used[i]) continue;
    double w = 1.0;
    RowInDataUnits(*data, i, units, kept, data, &w);
    if (had_weight) data->weight[kept] = w;
    any_weight = any_weight || w != 1.0;
    ++kept;
  }
  data->Resize(kept, had_weight);
  if (!any_weight) data->weight = SampleArray<double>();
  data->lighting = LightingInDataUnits(std::move(data->lighting), units.tied, light_scale);
}

// The units of the samples `use` marks as used (as Prepare chooses them).
DataUnits UnitsOf(const FitData& data, const SampleUse& use) {
  DataUnits units;
  units.value = PowerOfTwoScale(RootMeanSquare(data, use.used));
  units.distance = use.d_max > 0.0 ? PowerOfTwoScale(std::sqrt(use.d_min * use.d_max)) : 1.0;
  units.weight = PowerOfTwoScale(MeanWeight(data, use.used), /*even=*/true);
  ScaleLights(data, &units.light);
  return units;
}

}  // namespace

bool DataUnits::Rescaled() const {
  bool rescaled = value != 1.0 || distance != 1.0 || weight != 1.0;
  for (double l : light) rescaled = rescaled || l != 1.0;
  return rescaled;
}

double DataUnits::Unscale(int index, double x) const {
  if (index < kLogShininess) return x * (value / light[index]);
  if (index == kAttLinear) return x / distance;
  if (index == kAttQuadratic) return x / (distance * distance);
  return x;
}

void DataUnits::Unscale(std::array<double, kNumParameters>* theta) const {
  for (int k = 0; k < kNumParameters; ++k) (*theta)[k] = Unscale(k, (*theta)[k]);
}

double DataUnits::ResidualScale() const {
  // Weighted residuals √w·r: w is `weight` times smaller (a power of 4, so its root is exact).
  return value * std::sqrt(weight);
}

double DataUnits::CostInInputUnits(double cost, std::vector<std::string>* warnings) const {
  const double residual_scale = ResidualScale();
  const double scaled = cost * residual_scale * residual_scale;
  if (std::isfinite(scaled) || !std::isfinite(cost)) return scaled;
  warnings->push_back("the cost in the values' units exceeds the largest double (" +
                      FormatShort(cost) + " · " + FormatShort(residual_scale) + "²): reported as " +
                      FormatShort(std::numeric_limits<double>::max()));
  return std::numeric_limits<double>::max();
}

void UncertaintyToInputUnits(const DataUnits& units, FitUncertainty* uncertainty) {
  for (auto* list : {&uncertainty->standard_error, &uncertainty->bound_limit}) {
    for (auto& [index, value] : *list) value = units.Unscale(index, value);
  }
  uncertainty->residual_sigma *= units.ResidualScale();
}

FitOptions DataUnits::ScaledOptions(const FitOptions& options) const {
  FitOptions scaled = options;
  for (auto& [index, x] : scaled.fixed) {
    if (index < kLogShininess) x /= value / light[index];
    if (index == kAttLinear) x *= distance;
    if (index == kAttQuadratic) x *= distance * distance;
  }
  return scaled;
}

DataUnits ChooseDataUnits(const FitData& data) {
  return UnitsOf(data, FindInformativeSamples(data));
}

FitData InDataUnits(const FitData& data, const DataUnits& units) {
  FitData out = data;
  ToDataUnitsInPlace(std::vector<uint8_t>(data.size(), 1),
                     RowUnits{/*tied=*/false, units.value, units.distance, units.weight},
                     units.light, &out);
  return out;
}

PreparedData PreparedData::Prepare(const FitData& data, const FitOptions& options, FitData* owned) {
  PreparedData prepared;
  const SampleUse use = FindInformativeSamples(data);
  const double rms = RootMeanSquare(data, use.used);
  prepared.value_scale_ = PowerOfTwoScale(rms);
  WarnOfDominantSample(data, use.used, rms, &prepared.warnings_);
  prepared.distance_scale_ =
      use.d_max > 0.0 ? PowerOfTwoScale(std::sqrt(use.d_min * use.d_max)) : 1.0;
  prepared.weight_scale_ = PowerOfTwoScale(MeanWeight(data, use.used), /*even=*/true);
  const bool lights_rescaled = ScaleLights(data, &prepared.light_scale_);
  const bool tied = data.size() > 0 && ChannelsAreTied(data, options);
  const bool rescaled = prepared.value_scale_ != 1.0 || prepared.distance_scale_ != 1.0 ||
                        prepared.weight_scale_ != 1.0 || lights_rescaled;
  const bool changes = use.uninformative > 0 || tied || rescaled;
  if (owned != nullptr) {
    prepared.reduced_.emplace(std::move(*owned));  // `data` is *owned: read no more of it
  } else if (changes) {
    prepared.reduced_.emplace(data);
  } else {
    prepared.input_ = &data;
  }
  if (!changes) return prepared;
  const RowUnits units{tied, prepared.value_scale_, prepared.distance_scale_,
                       prepared.weight_scale_};
  ToDataUnitsInPlace(use.used, units, prepared.light_scale_, &*prepared.reduced_);
  if (use.uninformative > 0) {
    prepared.skipped_.emplace_back(
        "samples", std::to_string(use.uninformative) +
                       " lit from behind (N·L ≤ 0) or by a black light, without ambient light: "
                       "they predict 0 for every material and were dropped");
  }
  if (tied) {
    prepared.tied_ = true;
    prepared.skipped_.emplace_back(
        "channels g, b",
        "every observed value and every light is grey: one channel (r) was "
        "fitted and ka, kd, ks copied to g and b");
  }
  return prepared;
}

PreparedData PrepareFitData(const FitData& data, const FitOptions& options) {
  return PreparedData::Prepare(data, options, nullptr);
}

PreparedData PrepareFitData(FitData&& data, const FitOptions& options) {
  return PreparedData::Prepare(data, options, &data);
}

DataUnits PreparedData::Units() const {
  DataUnits units;
  units.value = value_scale_;
  units.distance = distance_scale_;
  units.weight = weight_scale_;
  units.light = light_scale_;
  return units;
}

FitOptions PreparedData::ScaledOptions(const FitOptions& options) const {
  FitOptions scaled = Units().ScaledOptions(options);
  // The loss compares w·r² with its scale²: in units of √w·r.
  scaled.loss_scale /= ResidualScale();
  return scaled;
}

}  // namespace phongfit

// The data a fit runs on, prepared before anything is planned (parameter_plan.h decides what is
// fitted):
//  - samples that carry no information about θ are dropped: lit from behind (N·L = 0, so neither
//    diffuse light nor a highlight) in a scene without ambient light predict 0 for every θ;
//  - grey input (every observed value has r = g = b, every light is grey, nothing is fixed per
//    channel) is one problem, not three: one channel is fitted and copied to the others
//    (TieChannels, parameter_plan.h);
//  - values, distances, weights and light colours far from unit scale are rescaled by powers of 2
//    (kRescaleBeyond), and the fit runs in those units (PreparedData::ScaledOptions).
#ifndef PHONGFIT_FIT_IDENTIFIABILITY_H_
#define PHONGFIT_FIT_IDENTIFIABILITY_H_

#include <array>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "phongfit/fit/fit_data.h"
#include "phongfit/fit/fit_options.h"
#include "phongfit/fit/uncertainty.h"

namespace phongfit {

// Values or distances whose typical size is beyond this factor from 1 are rescaled before the
// fit: the unscaled JᵀJ's columns span (value · distance²)² (c's column ∝ d²), and the solver's
// compressed residual drops eigenvalues below 1e-15 of the largest (sample_cost.h), so a spread
// of 1e12 from scale alone hides real directions. Within a factor 16 it adds at most 16⁴ ≈ 7e4.
constexpr double kRescaleBeyond = 16.0;

// The units a fit's data are rescaled to (PrepareFitData's, powers of 2 so that the change is
// exact): value_data = value / value, distance_data = distance / distance, weight_data = weight /
// weight (a power of 4), light colours / light[θ index of the reflectance they multiply].
struct DataUnits {
  double value = 1.0;
  double distance = 1.0;
  double weight = 1.0;
  std::array<double, kLogShininess> light{1, 1, 1, 1, 1, 1, 1, 1, 1};
  bool Rescaled() const;
  // A θ entry (or its standard error) from the data's units back to the input's: reflectances ×
  // value / light, b ÷ distance, c ÷ distance²; a and log s have no units.
  double Unscale(int index, double x) const;
  // Every entry of θ likewise.
  void Unscale(std::array<double, kNumParameters>* theta) const;
  // The user's fixed values (FitOptions::fixed) in the data's units.
  FitOptions ScaledOptions(const FitOptions& options) const;
  // The unit of the weighted residuals √w·r (σ̂, the loss scale): value·√weight (weight is a
  // power of 4, so its root is exact).
  double ResidualScale() const;
  // A cost ½Σw·r² in the data's units in the input's: × ResidualScale()². Multiplied factor by
  // factor, so that only a cost truly beyond the doubles overflows (values of 1e155: squares of
  // 1e310, where the data's cost is finite); such a cost is the largest double, with a warning
  // in `warnings`, never Inf (JSON's null).
  double CostInInputUnits(double cost, std::vector<std::string>* warnings) const;
};

// The standard errors (and one-sided limits) and σ̂ of a fit in `units`, in the input's units.
void UncertaintyToInputUnits(const DataUnits& units, FitUncertainty* uncertainty);

// The data a fit runs on: the input itself, or a reduced copy where something was left out (or
// the input, reduced in place, where the fit was given it to keep).
class PreparedData {
 public:
  const FitData& data() const { return reduced_ ? *reduced_ : *input_; }
  bool tied() const { return tied_; }  // only channel 0 is fitted (see TieChannels)
  // What was left out, and why.
  const std::vector<std::pair<std::string, std::string>>& skipped() const { return skipped_; }
  // The data's values and distances are in these units (powers of 2, so the change is exact):
  // value_data = value / value_scale, distance_data = distance / distance_scale.
  double value_scale() const { return value_scale_; }
  double distance_scale() const { return distance_scale_; }
  // Weights likewise (a power of 4): weight_data = weight / weight_scale. Costs in the data's
  // units are value_scale²·weight_scale times smaller.
  double weight_scale() const { return weight_scale_; }
  // The unit of the weighted residuals √w·r (σ̂, the loss scale): value_scale·√weight_scale.
  double ResidualScale() const { return Units().ResidualScale(); }
  // Light colours likewise, per θ index of the reflectance they multiply (La for ka, Id for kd,
  // Is for ks; per channel): colour_data = colour / light_scale, and so
  // reflectance_data = reflectance · light_scale / value_scale.
  double light_scale(int index) const { return light_scale_[index]; }
  // What a user should know about the data before trusting a fit of them.
  const std::vector<std::string>& warnings() const { return warnings_; }
  // `options` in the data's units (fixed ka, kd, ks × light_scale / value_scale, the loss scale
  // / ResidualScale(), fixed b × distance_scale, c × distance_scale²).
  FitOptions ScaledOptions(const FitOptions& options) const;
  // θ from the data's units back to the input's.
  void Unscale(std::array<double, kNumParameters>* theta) const { Units().Unscale(theta); }
  DataUnits Units() const;  // the scales above as one value

 private:
  // PrepareFitData's work. `owned`, where given, is `data` itself, which the result then keeps
  // (changed in place); else the result refers to `data`, or holds a changed copy of it.
  static PreparedData Prepare(const FitData& data, const FitOptions& options, FitData* owned);
  friend PreparedData PrepareFitData(const FitData& data, const FitOptions& options);
  friend PreparedData PrepareFitData(FitData&& data, const FitOptions& options);
  const FitData* input_ = nullptr;
  std::optional<FitData> reduced_;
  bool tied_ = false;
  double value_scale_ = 1.0;
  double distance_scale_ = 1.0;
  double weight_scale_ = 1.0;
  std::array<double, kLogShininess> light_scale_{1, 1, 1, 1, 1, 1, 1, 1, 1};
  std::vector<std::pair<std::string, std::string>> skipped_;
  std::vector<std::string> warnings_;
};

// The units of `data`'s informative samples (kRescaleBeyond), as PrepareFitData chooses them.
DataUnits ChooseDataUnits(const FitData& data);

// Every row of `data` in `units`, in its order (none dropped: the per-pixel fit keeps each row's
// pixel beside it).
FitData InDataUnits(const FitData& data, const DataUnits& units);

// Uninformative samples dropped, grey input reduced to one channel, values and distances far from
// unit scale rescaled (see kRescaleBeyond); `data` must outlive the
// result. Throws InputError if no sample carries information.
PreparedData PrepareFitData(const FitData& data, const FitOptions& options);
// The same for data the fit may keep: they are changed in place (held once, not copied), with
// the same bits as the copy above.
PreparedData PrepareFitData(FitData&& data, const FitOptions& options);

// True where the three channels are one problem: every observed value and light colour is grey
// and the user's fixed values are the same in every channel.
bool ChannelsAreTied(const FitData& data, const FitOptions& options);

}  // namespace phongfit

#endif  // PHONGFIT_FIT_IDENTIFIABILITY_H_

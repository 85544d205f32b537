// What a scene's samples can determine, decided before the fit, beyond the scene rules of
// PlanParameters (fit.h):
//  - samples that carry no information about θ are dropped: lit from behind (N·L = 0, so neither
//    diffuse light nor a highlight) in a scene without ambient light predict 0 for every θ;
//  - grey input (every observed value has r = g = b, every light is grey, nothing is fixed per
//    channel) is one problem, not three: one channel is fitted and copied to the others;
//  - parameters whose light is missing: kd_c where no light has diffuse colour in channel c, ks_c
//    where none has specular colour, everything but ka where no sample is lit at all;
//  - no highlight visible: the largest specular base over the samples is so low that spec^s is
//    below kNegligibleHighlight for every plausible s (s ≥ 1) → ks and s are not fitted;
//  - attenuation coefficients the distances cannot separate, judged from the start's Jacobian: a
//    coefficient in a null direction of the column-scaled JᵀJ (kNullDirectionRatio: its
//    distinct effect is below 1e-6 of the best-determined one's) is held at 0,
//    the highest power of d first; and after the fit, one whose standard error exceeds its value
//    (the noise hides what the distances could separate) is held at 0 and the fit rerun.
#ifndef PHONGFIT_FIT_IDENTIFIABILITY_H_
#define PHONGFIT_FIT_IDENTIFIABILITY_H_

#include <array>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "fit.h"
#include "fit_data.h"
#include "fit_options.h"
#include "uncertainty.h"

namespace phongfit {

// The plausible shininess starts at 1: a lobe broader than a cosine cannot be told from the
// diffuse term. Where max spec_base^1 is below this fraction of the peak, no sample can see a
// highlight of any plausible s: 1e-3 of the peak is below an 8-bit step (1/255 = 3.9e-3) and below
// the noise of any camera measurement.
constexpr double kNegligibleHighlight = 1e-3;

// Null directions at the start are judged as after the fit. The start is a grid point (s within
// a factor 10^⅛ of the optimum), where the columns differ a little from the solution's; whatever
// the start keeps and the solution cannot resolve, the analysis after the fit catches.
constexpr double kStartNullDirectionRatio = kNullDirectionRatio;

// Values or distances whose typical size is beyond this factor from 1 are rescaled before the
// fit: the unscaled JᵀJ's columns span (value · distance²)² (c's column ∝ d²), and the solver's
// compressed residual drops eigenvalues below 1e-15 of the largest (sample_cost.h), so a spread
// of 1e12 from scale alone hides real directions. Within a factor 16 it adds at most 16⁴ ≈ 7e4.
constexpr double kRescaleBeyond = 16.0;

// A coefficient held at 0 by InseparableAttenuation is let go again where the samples reject 0:
// where holding it raises twice the cost by more than this many σ̂² (the likelihood-ratio test at
// the 5% level, χ²₁(0.95) = 3.84). The standard-error rule alone misjudges where b and c trade
// off along a curved valley: it once held a coefficient at 27× the cost.
constexpr double kHoldRejected = 3.84;

// The data a fit runs on: the input itself, or a reduced copy where something was left out.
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
  double ResidualScale() const;
  // Light colours likewise, per θ index of the reflectance they multiply (La for ka, Id for kd,
  // Is for ks; per channel): colour_data = colour / light_scale, and so
  // reflectance_data = reflectance · light_scale / value_scale.
  double light_scale(int index) const { return light_scale_[index]; }
  // What a user should know about the data before trusting a fit of them.
  const std::vector<std::string>& warnings() const { return warnings_; }
  // `options` in the data's units (fixed ka, kd, ks × light_scale / value_scale, the loss scale
  // / ResidualScale(), fixed b × distance_scale, c × distance_scale²).
  FitOptions ScaledOptions(const FitOptions& options) const;
  // θ (and a standard error of θ) from the data's units back to the input's.
  void Unscale(std::array<double, kNumParameters>* theta) const;
  double UnscaleStandardError(int index, double se) const;

 private:
  friend PreparedData PrepareFitData(const FitData& data, const FitOptions& options);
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

// Uninformative samples dropped, grey input reduced to one channel, values and distances far from
// unit scale rescaled (see kRescaleBeyond); `data` must outlive the
// result. Throws InputError if no sample carries information.
PreparedData PrepareFitData(const FitData& data, const FitOptions& options);

// True where the three channels are one problem: every observed value and light colour is grey
// and the user's fixed values are the same in every channel.
bool ChannelsAreTied(const FitData& data, const FitOptions& options);

// Marks channels 1 and 2 of ka, kd, ks as not fitted: each copies channel 0 (CopyTiedChannels).
// Where channel 0 is fixed with a reason, 1 and 2 are fixed with the same reason.
void TieChannels(ParameterPlan* plan);
void CopyTiedChannels(std::array<double, kNumParameters>* theta);

// The rules on missing light and invisible highlights (see the file comment).
void PlanObservability(const FitData& data, ParameterPlan* plan);

// Holds attenuation coefficients the distances cannot separate at 0 (or, where it is the only
// positive one, at its start value). `start` is the search's result. Returns true if it fixed
// any (the search is then rerun on the reduced plan). `distance_unit` converts the data's
// distances to the input's for the message.
bool PlanAttenuationSeparability(const FitData& data,
                                 const std::array<double, kNumParameters>& start, int num_threads,
                                 ParameterPlan* plan, double distance_unit = 1.0);

// After a fit: the free attenuation coefficient (b or c, never the last positive one) whose
// standard error is largest relative to its value, where that exceeds 1 (the data cannot tell it
// from 0) or the coefficient is in a null direction; −1 if there is none. `why` says so.
int InseparableAttenuation(const FitUncertainty& uncertainty,
                           const std::array<double, kNumParameters>& theta,
                           const ParameterPlan& plan, std::string* why);

}  // namespace phongfit

#endif  // PHONGFIT_FIT_IDENTIFIABILITY_H_

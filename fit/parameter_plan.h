// What is fitted, and why: every rule that holds a parameter of θ = [ka, kd, ks (RGB), log s, a,
// b, c] instead of fitting it, in the order the fit applies them.
//  - Before the fit, from the options and the scene (PlanParameters): the user's holds
//    (FitOptions::fixed); the gauge (scaling (kd, ks) and (a, b, c) by the same λ changes no
//    pixel, so a = 1 is held unless the user holds one of a, b, c at a non-zero value: a hold at 0
//    fixes no scale); ka where the ambient light is 0, all attenuation where no sample is lit by a
//    point light, b and c where every sample is at one distance, ks and s where no sample can show
//    a highlight.
//  - Grey input (PreparedData::tied, identifiability.h): one channel is fitted and copied to the
//    others (TieChannels, CopyTiedChannels).
//  - From the samples (PlanObservability): parameters whose light is missing (kd_c where no light
//    has diffuse colour in channel c, ks_c where none has specular colour, everything but ka where
//    no sample is lit at all); no highlight visible (the largest specular base over the samples is
//    so low that spec^s is below kNegligibleHighlight for every plausible s, s ≥ 1: ks and s are
//    not fitted).
//  - From the start's Jacobian (PlanAttenuationSeparability): attenuation coefficients the
//    distances cannot separate, a coefficient in a null direction of the column-scaled JᵀJ
//    (kNullDirectionRatio: its distinct effect is below 1e-6 of the best-determined one's) held
//    at 0, the highest power of d first. Each such hold is checked after the fit by the
//    likelihood ratio (HoldRejected) and let go where the samples reject it.
//  - After the fit (InseparableAttenuation): a coefficient whose standard error exceeds its value
//    (the noise hides what the distances could separate) is held at 0 and the fit rerun, and the
//    hold undone where the likelihood ratio rejects it (HoldRejected).
// Whatever is held, f_att keeps one positive coefficient (AttenuationKeptPositive).
// Each hold is reported with its reason in FitResult::fixed.
#ifndef PHONGFIT_FIT_PARAMETER_PLAN_H_
#define PHONGFIT_FIT_PARAMETER_PLAN_H_

#include <algorithm>
#include <array>
#include <string>
#include <utility>
#include <vector>

#include "estimate_uncertainty.h"
#include "phongfit/core/model.h"
#include "phongfit/fit/fit_data.h"
#include "phongfit/fit/fit_options.h"

namespace phongfit {

// Bounds of the fitted shininess. Below 1e-2 spec^s is 1 wherever a highlight is possible
// (indistinguishable from a constant), above 1e7 it is 0 at every angle a measurement resolves;
// the bounds also keep exp(log s) finite.
constexpr double kMinShininess = 1e-2;
constexpr double kMaxShininess = 1e7;

// The plausible shininess starts at 1: a lobe broader than a cosine cannot be told from the
// diffuse term. Where max spec_base^1 is below this fraction of the peak, no sample can see a
// highlight of any plausible s: 1e-3 of the peak is below an 8-bit step (1/255 = 3.9e-3) and below
// the noise of any camera measurement.
constexpr double kNegligibleHighlight = 1e-3;

// Null directions at the start are judged as after the fit. The start is a grid point (s within
// a factor 10^⅛ of the optimum), where the columns differ a little from the solution's; whatever
// the start keeps and the solution cannot resolve, the analysis after the fit catches.
constexpr double kStartNullDirectionRatio = kNullDirectionRatio;

// A coefficient held at 0 by InseparableAttenuation is let go again where the samples reject 0:
// where holding it raises twice the cost by more than this many σ̂² (the likelihood-ratio test at
// the 5% level, χ²₁(0.95) = 3.84). The standard-error rule alone misjudges where b and c trade
// off along a curved valley: it once held a coefficient at 27× the cost.
constexpr double kHoldRejected = 3.84;

// Which parameters are fitted, and the values of those that are not. The members are defined
// here, inline: the layers below the rules (the cost function, the search, the uncertainty) use
// the plan and need nothing but this header.
struct ParameterPlan {
  std::array<double, kNumParameters> theta{};  // fixed values; log s at kLogShininess
  std::array<bool, kNumParameters> free{};
  std::vector<std::pair<int, std::string>> fixed;  // θ index, why it is not fitted
  // false: point lights, and none of kd, ks, a, b, c held at a non-zero value, so their common
  // scale is free (the user held a = 0 and no other coefficient): the fit cannot be usable.
  bool scale_pinned = true;

  std::vector<int> FreeIndices() const {
    std::vector<int> indices;
    for (int i = 0; i < kNumParameters; ++i) {
      if (free[i]) indices.push_back(i);
    }
    return indices;
  }
  void Fix(int index, double value, std::string reason) {
    if (!free[index]) return;  // the first reason stands
    free[index] = false;
    theta[index] = value;
    fixed.emplace_back(index, std::move(reason));
  }
  // Frees a parameter held by Fix (its reason is removed).
  void Release(int index) {
    free[index] = true;
    fixed.erase(std::remove_if(fixed.begin(), fixed.end(),
                               [index](const auto& entry) { return entry.first == index; }),
                fixed.end());
  }
};

// Throws InputError if `data` has no samples: no fit is possible (every row was dropped).
void CheckHasSamples(const FitData& data);

// Decides what is fitted from the options and the scene (see the file comment). Throws
// InputError if the data cannot support a fit at all (no samples, CheckHasSamples).
ParameterPlan PlanParameters(const FitData& data, const FitOptions& options);

// Marks channels 1 and 2 of ka, kd, ks as not fitted: each copies channel 0 (CopyTiedChannels).
// Where channel 0 is fixed with a reason, 1 and 2 are fixed with the same reason.
void TieChannels(ParameterPlan* plan);
void CopyTiedChannels(std::array<double, kNumParameters>* theta);

// The rules on missing light and invisible highlights (see the file comment).
void PlanObservability(const FitData& data, ParameterPlan* plan);

// Whether an attenuation coefficient other than `except` (−1: none excepted) keeps f_att finite:
// one held at a positive value or, given `start`, one free and positive there.
bool AttenuationKeptPositive(const ParameterPlan& plan, int except,
                             const std::array<double, kNumParameters>* start = nullptr);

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

// The likelihood-ratio test of a hold (kHoldRejected): whether the samples reject it, given the
// cost with the hold, the cost without it (both under the same loss) and σ̂. With σ̂ = 0 (no
// estimate: see FitUncertainty::note) any lower cost without the hold rejects it.
bool HoldRejected(double held_cost, double free_cost, double sigma);

}  // namespace phongfit

#endif  // PHONGFIT_FIT_PARAMETER_PLAN_H_

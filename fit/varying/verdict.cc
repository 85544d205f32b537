#include <cmath>
#include <string>

#include "util/format.h"
#include "varying/varying_stages.h"

namespace phongfit::varying {

bool SharedSHeldByChoice(const VaryingContext& fit, const VaryingState& state) {
  return fit.vary.shininess && !state.choice.SharedSDetermined() && state.plan.free[kLogShininess];
}

void ReportChoice(const VaryingContext& fit, const VaryingState& state, VaryingFitResult* result) {
  if (!fit.vary.ks) return;
  const KsChoice& choice = state.choice;
  if (SharedSHeldByChoice(fit, state)) {
    result->fixed.emplace_back(
        kLogShininess,
        "every pixel that shows its highlight fits its own shininess: the shared s, of the "
        "pixels that do not, is held at the start's (fewer than " +
            std::to_string(kMinPixelHighlightSamples) + " highlight samples show it)");
  }
  const size_t keep_s = choice.few_lobe + choice.lobe_inflated;
  if (fit.vary.shininess && keep_s > 0) {
    result->warnings.push_back(
        std::to_string(keep_s) +
        " pixels with their own ks keep the shared shininess (the fitted map's bit 4 is 0): " +
        std::to_string(choice.few_lobe) + " show their lobe in fewer than " +
        std::to_string(kMinLobeSamples) + " samples at their own s or end on its bound, " +
        std::to_string(choice.lobe_inflated) + " cannot tell s from kd and ks (t's variance " +
        "inflation above " + FormatShort(kMaxLobeInflation) + ")");
  }
  const size_t keep = choice.few_highlights + choice.inseparable;
  if (keep > 0) {
    result->warnings.push_back(
        std::to_string(keep) + " lit pixels keep the shared ks (the fitted map's bit 2 is 0): " +
        std::to_string(choice.few_highlights) + " show their highlight in fewer than " +
        std::to_string(kMinPixelHighlightSamples) + " samples (lobe ≥ " +
        FormatShort(kHighlightLobe) + " of its peak), " + std::to_string(choice.inseparable) +
        " cannot tell kd from ks (1 − ρ² < " + FormatShort(kMinKsSeparation) + ")");
  }
}

void Verdict(const VaryingState& state, VaryingFitResult* result) {
  const std::array<double, kNumParameters>& theta = state.theta;
  for (int i : state.free) {
    if (i == kLogShininess) {
      const bool low = theta[i] <= std::log(kMinShininess),
                 high = theta[i] >= std::log(kMaxShininess);
      if (low || high) {
        // As in the uniform fit: a lobe that broad is nearly constant (it trades with kd), one that
        // narrow is seen by no sample; either way the width is not measured.
        result->unusable_reason += std::string(result->unusable_reason.empty() ? "" : "; ") +
                                   "the shininess is at its " + (low ? "lower" : "upper") +
                                   " bound " + FormatShort(low ? kMinShininess : kMaxShininess);
      }
    } else if (theta[i] == 0.0) {
      result->warnings.push_back(
          ParameterName(i) + " is at its bound 0: its standard error is that of a fit held there");
    }
  }
  bool finite = std::isfinite(result->cost);
  for (double t : theta) finite = finite && std::isfinite(t);
  if (!finite) {
    result->unusable_reason = "it ended at non-finite parameters";
  } else if (!result->unusable_reason.empty()) {
    // a bound or an undetermined direction (above)
  } else if (!result->converged) {
    result->unusable_reason = "the solver did not converge: " + result->termination;
  } else if (!state.unsettled_reason.empty()) {
    result->unusable_reason = state.unsettled_reason;
  } else if (result->pixels_fitted == 0) {
    result->unusable_reason = result->pixels_unlit == result->pixels
                                  ? "no sample lights any pixel: there is no kd to fit"
                                  : "no pixel's kd is determined in every lit channel (" +
                                        std::to_string(result->pixels_partly_lit) +
                                        " pixels lit in some channels only, " +
                                        std::to_string(result->pixels_lone_lit) +
                                        " resting on one lit sample)";
  }
  result->usable = result->unusable_reason.empty();
  if (!result->usable) {
    result->warnings.push_back("the fit is not usable: " + result->unusable_reason);
  }
  if (result->pixels_unlit > 0) {
    result->warnings.push_back(std::to_string(result->pixels_unlit) + " of " +
                               std::to_string(result->pixels) +
                               " pixels have no lit sample: their kd is not fitted (the maps keep "
                               "the shared kd there, and the fitted map marks them 0)");
  }
}

}  // namespace phongfit::varying

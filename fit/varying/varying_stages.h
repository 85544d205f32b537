// The state the per-pixel fit's stages share (varying_fit.cc runs them): internal to fit/varying/.
// verdict.cc holds the stages that judge the result: what the pixel choice left shared, and the
// verdict.
#ifndef PHONGFIT_FIT_VARYING_VARYING_STAGES_H_
#define PHONGFIT_FIT_VARYING_VARYING_STAGES_H_

#include <array>
#include <string>
#include <vector>

#include "fit_stages.h"
#include "parameter_plan.h"
#include "phongfit/core/model.h"
#include "phongfit/fit/fit_options.h"
#include "phongfit/fit/varying_fit.h"
#include "varying/pixel_choice.h"
#include "varying/pixel_index.h"
#include "varying/projection.h"

namespace phongfit::varying {

// Solves of the shared parameters at most, each after choosing the pixels that fit their own ks
// at the last solve's θ (the choice depends on the lobe's width): it settles in one or two.
constexpr int kMaxKsRounds = 3;

// What every stage of a per-pixel fit reads and none changes: the data (in the data's units:
// ChooseDataUnits), its pixel index, the options in the same units, what varies and the uniform
// fit the fit starts from (its material in the same units).
struct VaryingContext {
  const PixelFitData& input;
  const PixelIndex& index;
  const FitOptions& options;
  const VaryingParameters& vary;
  const Material& uniform;
  int num_threads;
  pipeline::StageTrace& trace;
};

// What the stages from the plan on carry between them.
struct VaryingState {
  ParameterPlan plan;
  std::array<double, kNumParameters> theta{};
  std::vector<int> plan_free;  // the shared parameters the plan frees
  std::vector<int> free;       // of those, the ones the pixel choice leaves to the solve
  Projection projection;
  KsChoice choice;
  double total_weight = 0.0;  // Σ w over the samples
  // Where the pixel choice did not settle (SolveShared), why the fit is not usable; else "".
  std::string unsettled_reason;
};

// Whether the pixel choice holds the shared s: every pixel that shows its highlight fits its own
// lobe, and the pixels that keep the shared one show it in fewer than kMinPixelHighlightSamples
// samples (KsChoice::SharedSDetermined).
bool SharedSHeldByChoice(const VaryingContext& fit, const VaryingState& state);

// What the pixel choice left shared, and why, in the result's warnings and holds.
void ReportChoice(const VaryingContext& fit, const VaryingState& state, VaryingFitResult* result);

// Stage "verdict": shared parameters the solve left on a bound (Ceres' box constraints stop
// exactly there), then usable or why not, and the pixels without a lit sample.
void Verdict(const VaryingState& state, VaryingFitResult* result);

}  // namespace phongfit::varying

#endif  // PHONGFIT_FIT_VARYING_VARYING_STAGES_H_

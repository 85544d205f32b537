// The per-pixel fit's start: the shared parameters' basin, chosen among the uniform fit's θ,
// shininesses spread over the allowed range and the projected cost's profile minima over s, by
// short solves on a subset of the pixels.
#ifndef PHONGFIT_FIT_VARYING_START_H_
#define PHONGFIT_FIT_VARYING_START_H_

#include <array>
#include <vector>

#include "fit_stages.h"
#include "phongfit/core/model.h"
#include "phongfit/fit/fit_options.h"
#include "varying/projection.h"

namespace phongfit::varying {

// The start of the projected solve: from the uniform fit's θ, from one shininess a decade
// from 1 to 1e5 (as the uniform fit's multi-start, multi_start.h) and from the local minima of
// the projected cost's profile over s (ProfileMinima), a short solve with s held
// and then free, on a subset; the lowest cost wins. The uniform fit's basin need not be the
// varying fit's: one material's highlight must also explain the kd it cannot vary. (On the
// painted buddha every start ends on the bound s = 0.01 or above its cost: the bound is the
// data's answer there, and the fit says so.) With ks per pixel, each start chooses the pixels
// that fit their own ks at its own shininess (ChooseOwnKs).
std::array<double, kNumParameters> ChooseProjectedStart(
    const PixelFitData& input, const PixelIndex& index, const std::vector<int>& free,
    const Rgb& fallback, bool vary_ks, const FitOptions& options, int num_threads,
    const std::array<double, kNumParameters>& uniform_theta, pipeline::StageTrace* trace);

}  // namespace phongfit::varying

#endif  // PHONGFIT_FIT_VARYING_START_H_

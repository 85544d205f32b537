// The per-pixel fit's shared solve: Levenberg-Marquardt (Ceres) on the projected cost of the
// shared parameters θ (projection.h: every pixel's own values eliminated), a whole pass over the
// pixels per evaluation, with Ceres' stops checked and the bounds held where the box's projection
// would stall the solve.
#ifndef PHONGFIT_FIT_VARYING_SHARED_SOLVE_H_
#define PHONGFIT_FIT_VARYING_SHARED_SOLVE_H_

#include <array>
#include <string>
#include <vector>

#include "phongfit/core/model.h"
#include "phongfit/fit/fit_options.h"
#include "varying/projection.h"

namespace phongfit::varying {

// What a shared solve reports.
struct SolveOutcome {
  double initial_cost = 0.0;  // the projected cost at its start
  int iterations = 0;         // of every Ceres solve it ran
  bool converged = false;
  std::string termination;  // Ceres' message of the last solve
};

// True where entry i of θ rests on a bound of ProjectedCostFunction's box.
bool OnBound(int i, const std::array<double, kNumParameters>& theta);

// SolveChecked, and where it ends with free entries on their bound, again with those held there
// (an active set). Ceres computes each step without the bounds and then projects it onto the box
// (ceres-solver issue #187): where the unconstrained step leaves the box along a coordinate that
// couples to the others, the projection drops the part of the step that the other coordinates'
// parts were computed with. Its ratio of actual to predicted decrease then stays low (measured:
// 0.1 … 0.2 for steps of 1e-10, with c = 0 truly and its gradient pushing it below 0) and the
// solve creeps until its function tolerance stops it short of the minimum (seed 8000129 of
// varying_random_scenes_test: rmse 2e-10 of the values on exact data, s 1.6e-4 off, its
// standard error claiming 4e-6). Held entries whose gradient then points into the box (the bound
// is no longer the data's answer) are freed again and the whole solve repeated, at most
// kMaxActiveSetRounds times.
// With `hold_bounds` false (the multi-start's short solves, where a basin's depth is what counts)
// SolveChecked alone.
void SolveProjected(const PixelFitData& input, const PixelIndex& index,
                    const std::vector<int>& free, const Projection& projection,
                    const FitOptions& options, int num_threads, bool hold_bounds,
                    std::array<double, kNumParameters>* theta, SolveOutcome* result);

}  // namespace phongfit::varying

#endif  // PHONGFIT_FIT_VARYING_SHARED_SOLVE_H_

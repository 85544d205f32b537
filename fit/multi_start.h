// The start of the local solve, by multi-start (see ChooseStart).
#ifndef PHONGFIT_FIT_MULTI_START_H_
#define PHONGFIT_FIT_MULTI_START_H_

#include <array>

#include "initialize.h"
#include "parameter_plan.h"
#include "phongfit/core/model.h"
#include "phongfit/fit/fit_data.h"
#include "phongfit/fit/fit_options.h"

namespace phongfit {

// The start of the fit, by multi-start: the local solver runs from the search's best point and
// from each alternative (InitialGuess::alternatives: other basins of the shininess), and the
// lowest cost wins. The search compares points with the attenuation on its grid, where a wrong
// shininess can absorb the misfit; the local solver frees both (measured on random noise-free
// scenes: about 1 fit in 40 started in a wrong basin, to a wrong s or no highlight at all). Each
// start first fits everything but s with s held at the start's value, then everything: freed at
// once, a shininess whose highlight a few samples show is pulled to a lobe that absorbs the
// attenuation's misfit instead (measured: from s = 1e4 to the bound 0.01, truth 1.7e4). Small sets
// are solved whole (up to 8192 samples); larger ones on the weighted subset of PresolveSubset,
// whose cost estimates the full cost (1024 near a highlight, 4096 spread), so that the extra starts
// cost little beside the full solve. Plain least squares: the robust loss's scale is not known yet.
// Starts within a quarter decade of s of one already tried add nothing and are skipped.
// `options` are in the data's units (PreparedData::ScaledOptions); with FitOptions::multi_start
// false, or nothing to choose from, the search's best point is returned.
std::array<double, kNumParameters> ChooseStart(const FitData& data, const ParameterPlan& plan,
                                               const InitialGuess& guess, const FitOptions& options,
                                               int num_threads);

}  // namespace phongfit

#endif  // PHONGFIT_FIT_MULTI_START_H_

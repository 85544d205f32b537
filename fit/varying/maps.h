// The per-pixel fit's maps: each pixel's values from the final pass (what its samples
// determine, with standard errors), the shared kd readers without maps see, and a shrinkage's
// targets and typical information.
#ifndef PHONGFIT_FIT_VARYING_MAPS_H_
#define PHONGFIT_FIT_VARYING_MAPS_H_

#include <vector>

#include "phongfit/core/model.h"
#include "phongfit/fit/varying_fit.h"
#include "varying/projection.h"

namespace phongfit::varying {

// The maps from the final pass: each pixel's kd (and ks, where it varies), what its samples
// determined (MaterialMaps::fitted's bits) and the standard errors (PixelOutcome). A channel no
// sample lights, and the ks of a pixel that keeps the shared one, hold the shared value.
//
// Where the fit measured no highlight (`highlight_unmeasured`: the shininess and ks are
// unconstrained), a pixel whose kd rests on one lit sample that could show a highlight has no kd
// the data determine: a highlight there, which no other sample would show, is indistinguishable
// from kd (measured on random noise-free scenes: kd 1.3× off on such pixels, the fit exact). It
// keeps the shared kd and is 0 in `fitted`, and a warning counts such pixels.
void FillMaps(const PixelFitData& input, const PixelIndex& index,
              const std::vector<PixelOutcome>& outcomes, const Material& shared,
              const VaryingParameters& vary, bool highlight_unmeasured, VaryingFitResult* result);

// The shared material's kd: the mean of the fitted pixels' kd, each weighted by its samples.
Rgb MeanKd(const PixelIndex& index, const std::vector<PixelOutcome>& outcomes, const Rgb& fallback);

// The value a shrinkage pulls kd towards: the fitted pixels' kd averaged with their precision,
// Σ_p a_p·kd_p / Σ_p a_p per channel (a_p = Σw·u², the inverse of kd_p's variance up to σ̂²).
// Where every pixel has kd alone and none is on its bound this is Σb/Σa, the one kd that best fits
// every sample at θ. A mean over pixels instead would follow the few pixels lit only at grazing
// angles, whose kd = y/u is large and mostly noise (measured on 3 views of the DiLiGenT ball: the
// samples-weighted mean 0.172 in red, the precision-weighted 0.161, the uniform fit 0.161).
Rgb PrecisionWeightedKd(const std::vector<PixelOutcome>& outcomes, const Rgb& fallback);

// A shrinkage's typical sample per channel: the information-weighted mean of each row's w·u²,
// Σ(w·u²)² / Σw·u² over every row of the lit pixels (w·v² likewise over the rows of the pixels
// with their own ks). n rows of it carry n times its information, so a pixel of n typical rows
// is pulled by λ/(n + λ), one of weaker rows (lit at grazing angles, far from the light) more.
void TypicalInformation(const std::vector<PixelOutcome>& outcomes, Shrinkage* shrink);

}  // namespace phongfit::varying

#endif  // PHONGFIT_FIT_VARYING_MAPS_H_

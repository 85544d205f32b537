// Fitting a material that varies over the surface: a diffuse colour kd per pixel of an image
// scene's views (and, with VaryingParameters::ks, a specular colour ks per pixel where its samples
// show its highlight; with VaryingParameters::shininess, a shininess s per pixel too where they
// show its lobe: fit/varying/lobe.h), every other parameter (ka, s, a, b, c; ks and s elsewhere)
// shared by the whole object.
//
// The problem has the structure of bundle adjustment: one kd per pixel and channel touches only
// that pixel's samples (one per view), the shared parameters touch all. For fixed shared θ every
// kd is linear and separate from the others, so it is solved exactly, in closed form (a
// non-negative one-unknown least squares per pixel and channel, two-unknown with ks): the
// variable projection. The
// shared θ are fitted by Levenberg-Marquardt on the projected cost, whose Gauss-Newton matrix is
// the Schur complement of the per-pixel blocks (summed pixel by pixel, never a Jacobian: memory
// is the samples' plus a few numbers per pixel). The start is the uniform fit of the same samples
// (fit.h: its global search), then a multi-start over the shininess; which shared parameters are
// fitted follows the plan's rules for the scene and options (parameter_plan.h).
//
// Shrinkage (VaryingParameters::shrink = λ > 0, `fit --shrink λ`): where a pixel has few samples
// its kd is mostly noise, so λ pseudo-samples that say "kd = kd0" are added to its least squares,
// each as informative as a typical row of the data. Per pixel and channel, with u = ∂I/∂kd:
//   (Σw·u² + p)·kd = Σw·u·(y − g) + p·kd0,   p = λ·ā,   ā = Σ(w·u²)² / Σw·u² over every row,
// ā the information-weighted mean of a row's w·u². A pixel of n rows of that information is
// pulled towards kd0 by λ/(n + λ), one of weaker rows (grazing light, far from it) by more; the
// answer has no units (scaling the lights or the weights scales p as the data), and kd ≥ 0 holds
// as without it. With an own ks (--vary kd,ks) the same with v = ∂I/∂ks (ā over the rows of the
// pixels with their own ks), towards ks0, in the two-unknown problem (p added to each diagonal,
// p·x0 to each right-hand side). kd0 is the λ = 0 maps' kd averaged with each pixel's precision
// (Σ_p a_p·kd_p / Σ_p a_p, a_p = Σw·u²: the one kd that best fits every sample at the solution's
// θ, where no kd is on its bound), ks0 the shared ks (θ's): one material at the solution's shared
// parameters. θ is fitted without the prior (it trades a thin pixel's variance for bias and says
// nothing of θ); the maps are then solved at the final θ with it. λ = 0 is exactly the fit
// without it.
#ifndef PHONGFIT_FIT_VARYING_FIT_H_
#define PHONGFIT_FIT_VARYING_FIT_H_

#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "phongfit/core/material_maps.h"
#include "phongfit/core/model.h"
#include "phongfit/core/samples.h"
#include "phongfit/core/scene.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_data.h"
#include "phongfit/fit/fit_options.h"

namespace phongfit {

// The fit data of an image scene's samples with the pixel each row came from.
struct PixelFitData {
  // Sorted by light within each part Append added (BuildPixelFitData sorts); the fit is the same
  // in any order, only faster where a light's rows are together.
  FitData data;
  std::vector<int32_t> pixel;  // per row of `data`: row·width + column
  int width = 0;
  int height = 0;

  void Reserve(size_t rows);
  // Appends `other`'s rows, in their order (no sort: the rows keep their pixels). An empty set
  // takes `other`'s lights, model and size; otherwise they must be the same.
  void Append(PixelFitData&& other);
};

// BuildFitData of `samples` (rows seen from `scene`'s viewer: an image scene's camera), keeping
// each usable row's entry of `pixel` (one per row of `samples`, in [0, width·height)), on up to
// `num_threads` threads (0: all cores; the result is the same).
PixelFitData BuildPixelFitData(const Scene& scene, const SampleSet& samples,
                               const std::vector<int32_t>& pixel, int width, int height,
                               ShadingModel model, int num_threads = 0);

struct VaryingFitResult {
  // The uniform fit the varying one started from (its material, cost and verdict), of every
  // pixel's samples or, above 300000 samples, of every k-th pixel's (uniform_pixels of them).
  FitResult uniform;
  size_t uniform_pixels = 0;
  double uniform_cost = 0.0;  // its material's ½Σ w·r² over all the samples
  double uniform_rmse = 0.0;  // and rmse
  // The shared parameters; kd is the mean of the fitted pixels' kd (weighted by their samples),
  // for readers that know no maps.
  Material material;
  MaterialMaps maps;
  double initial_cost = 0.0;  // at the projected solve's start (the multi-start's choice)
  // ½Σ w·r² at the solution: the data's cost, of the maps as written (with shrinkage, of the
  // shrunk maps; the prior's own cost is prior_cost, beside it).
  double cost = 0.0;
  double rmse = 0.0;  // √(Σ w·r² / (3·Σ w)), of the same residuals
  // Shrinkage (vary.shrink > 0; all 0 otherwise): the values the pixels are pulled towards (kd0,
  // the λ = 0 maps' precision-weighted kd, and ks0, θ's ks), the prior's cost ½Σ p·(x − x0)² over
  // every pixel's pulled values, and the data cost of the λ = 0 maps at the same θ. `material`
  // (its kd the samples-weighted mean of the λ = 0 maps) is the fit's without shrinkage.
  Rgb shrink_kd{};
  Rgb shrink_ks{};
  double prior_cost = 0.0;
  double unshrunk_cost = 0.0;
  int iterations = 0;
  bool converged = false;
  std::string termination;
  double seconds = 0.0;
  size_t samples = 0;
  size_t pixels = 0;  // pixels with samples
  // Pixels whose kd the samples determine in every channel some sample lights anywhere (a channel
  // no light's diffuse part reaches is measured nowhere and asked of no pixel).
  size_t pixels_fitted = 0;
  size_t pixels_unlit = 0;       // pixels with samples, none of them lit
  size_t pixels_partly_lit = 0;  // pixels lit in some of those channels only: not fitted
  // Pixels whose kd rests on one lit sample that could show a highlight the fit did not measure:
  // not fitted (a highlight there would be taken for kd).
  size_t pixels_lone_lit = 0;
  // Pixels that fit their own ks (--vary kd,ks): kMinPixelHighlightSamples samples show their
  // highlight and their kd and ks separate (fit/varying/projection.h); the others keep the shared
  // ks.
  size_t pixels_fitted_ks = 0;
  // Pixels that fit their own shininess (--vary kd,ks,shininess): of those with their own ks, the
  // ones whose lobe enough samples show at their own s and whose s is told from kd and ks
  // (fit/varying/projection.h: kMinLobeSamples, kMaxLobeInflation); the others keep the shared s.
  size_t pixels_fitted_shininess = 0;
  VaryingParameters vary;  // what varied
  // Shared parameters held, and why (the plan's rules: parameter_plan.h).
  std::vector<std::pair<int, std::string>> fixed;
  // Shared parameters the data do not determine at the solution, and why: where no sample shows
  // the fitted highlight, the shininess changes no value and ks is not measured (a narrower lobe
  // would hide any ks). Their values predict the data as well as any other; no standard error.
  std::vector<std::pair<int, std::string>> unconstrained;
  // Standard errors of the shared parameters (θ order; shininess as s; 0 where held).
  std::array<double, kNumParameters> standard_error{};
  double residual_sigma = 0.0;  // σ̂ = √(Σ w·r² / degrees of freedom)
  std::vector<std::string> warnings;
  // Converged, finite, every fitted shared parameter determined, and some pixel fitted.
  bool usable = false;
  std::string unusable_reason;  // "" where usable
};

// Fits kd per pixel (`vary` must name kd), ks per pixel where `vary` names it and a pixel's
// samples determine it, the shininess per pixel (with ks: a 7-unknown block per pixel, its lobe
// solved in log s, fit/varying/lobe.h) where `vary` names it and the pixel's samples determine
// it, and the other parameters shared; with vary.shrink > 0 the maps shrunk
// towards the shared material (above). Plain least squares only: a robust loss is refused
// (InputError), as is FitOptions::fixed holding kd (or ks, or the shininess, where it varies), a
// shrink that is negative or not finite, and a shrink with a varying shininess.
VaryingFitResult FitVaryingMaterial(const PixelFitData& data, const FitOptions& options,
                                    const VaryingParameters& vary);

// material.json of a varying fit: the shared material's keys, "maps" naming each map file
// (`map_files`: name → path relative to the JSON file), and "fit" with the varying fit's figures
// and the uniform fit's cost beside them.
nlohmann::json VaryingFitToJson(const VaryingFitResult& result,
                                const std::vector<std::pair<std::string, std::string>>& map_files);

}  // namespace phongfit

#endif  // PHONGFIT_FIT_VARYING_FIT_H_

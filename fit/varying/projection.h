// The per-pixel fit's variable projection (varying_fit.h): at given shared parameters θ, each
// pixel's own values (kd; ks where it fits its own; kd, ks and s where it fits its own lobe) solved
// exactly, and the normal equations of the shared parameters with them eliminated (the Schur
// complement of the pixels' blocks), summed pixel by pixel in a fixed order. Every stage of the fit
// after the pixel index sees the data through these passes.
#ifndef PHONGFIT_FIT_VARYING_PROJECTION_H_
#define PHONGFIT_FIT_VARYING_PROJECTION_H_

#include <Eigen/Dense>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "phongfit/core/model.h"
#include "phongfit/fit/varying_fit.h"
#include "varying/pixel_index.h"

namespace phongfit::varying {

// A sample shows a pixel's highlight where its lobe (N·H)^s (R·V for Phong) is at least this
// fraction of its peak: there ks weighs at least a tenth of what it does at the lobe's centre.
constexpr double kHighlightLobe = 0.1;
// A pixel fits its own ks (--vary kd,ks) only from at least this many samples that show its
// highlight: two unknowns per channel, and one sample more so that a residual judges them.
constexpr int kMinPixelHighlightSamples = 3;
// ... and only where its 2×2 system tells kd from ks: 1 − ρ² at least this in every channel (ρ the
// correlation of the two columns, Σw·u·v / √(Σw·u²·Σw·v²)). Below it ks's variance is over 1000
// times what it would be with kd known (its error over 30 times): kd and ks trade along one line
// and the pixel's ks would be the noise's.
constexpr double kMinKsSeparation = 1e-3;
// A pixel fits its own shininess (--vary kd,ks,shininess) only where it fits its own ks and at
// least this many of its samples show the lobe at its own s: kd, ks and the lobe's width per
// channel, and one sample more so that a residual judges them.
constexpr int kMinLobeSamples = 4;
// ... and only where its t = log s is told from its kd and ks: t's variance at most this many
// times what it would be with kd and ks known (1/(1 − R²) ≤ 1000, R² of t's column on the
// others', the bound kMinKsSeparation puts on ks). Above it the lobe's width trades with the
// highlight's height and s would be the noise's.
constexpr double kMaxLobeInflation = 1e3;

// The prior of a shrinkage pass (varying_fit.h): λ pseudo-samples per pixel that say kd = kd0
// (and, for an own ks, ks = ks0), each with a typical sample's information.
struct Shrinkage {
  double weight = 0.0;  // λ; 0: no prior
  Rgb kd{};             // kd0
  Rgb ks{};             // ks0
  // Per channel, a typical sample's w·u² (and w·v² among the pixels with their own ks): the
  // information-weighted mean Σ(w·u²)²/Σw·u² over the rows (TypicalInformation).
  Rgb kd_information{};
  Rgb ks_information{};
};

// How a pass treats the pixels: the kd (and ks) of a channel no sample lights (it changes no
// value there), which pixels (of the index) fit their own ks (empty: none, --vary kd; every
// pixel then uses θ's shared ks), and the shrinkage of the final maps (weight 0 in every pass of
// the solve: θ is fitted without it).
// With --vary kd,ks,shininess, own_s marks the pixels (of the index) that fit their own lobe
// (kd, ks and s: SolveLobe); empty: none.
struct Projection {
  Rgb fallback{};
  std::vector<uint8_t> own_ks;
  Shrinkage shrink;
  std::vector<uint8_t> own_s;
  bool OwnKs(size_t k) const { return !own_ks.empty() && own_ks[k] != 0; }
  bool OwnS(size_t k) const { return !own_s.empty() && own_s[k] != 0; }
};

// The sums of a pass over the pixels at θ: the cost and the normal equations of the shared
// parameters with every pixel's kd (and own ks) eliminated (the Schur complement), over all 13
// entries of θ (kd's rows and columns stay 0; ks's gather the pixels that keep the shared ks).
struct ProjectedSums {
  double cost = 0.0;        // ½Σ w·r² with every per-pixel value at its optimum
  double prior_cost = 0.0;  // ½Σ p·(x − x0)² of a shrinkage pass (Shrinkage); 0 without
  Eigen::Matrix<double, kNumParameters, kNumParameters> jtj =
      Eigen::Matrix<double, kNumParameters, kNumParameters>::Zero();
  Eigen::Matrix<double, kNumParameters, 1> jtr = Eigen::Matrix<double, kNumParameters, 1>::Zero();
  // jtj's diagonal before the pixels' values are eliminated: how much each shared parameter
  // changes the values at all, beside what is left of it once the pixels' own values follow.
  Eigen::Matrix<double, kNumParameters, 1> raw_diagonal =
      Eigen::Matrix<double, kNumParameters, 1>::Zero();
  size_t fitted_values = 0;  // per-pixel values the samples determine (and are > 0)
};

// The shared parameters' covariance σ̂²·H⁻¹ over θ's 13 entries and σ̂², for the per-pixel
// standard errors of the final pass.
struct SharedErrors {
  const Eigen::MatrixXd* covariance = nullptr;
  double sigma2 = 0.0;
};

// What a pass reports of each pixel, where asked.
struct PixelOutcome {
  Rgb kd{};
  Rgb ks{};            // the pixel's own ks where own_ks, else θ's
  Rgb curvature{};     // Σ w·(∂I/∂kd)² per channel: 0 where no sample lights the pixel
  Rgb ks_curvature{};  // Σ w·(∂I/∂ks)² per channel
  // Standard errors of kd and of an own ks (0 where not fitted), where the pass has SharedErrors:
  // σ̂²·[H_ll⁻¹]_jj + c_jᵀ·Σ·c_j, H_ll the pixel's block of its own values, c_j = H_θl·H_ll⁻¹'s
  // column (their coupling to the shared parameters), Σ the shared covariance: the joint
  // problem's Gauss-Newton covariance, which the fit never forms. A value at its bound 0 gets the
  // error of the one-unknown fit without the bound (the scale of what the data resolve there).
  Rgb kd_standard_error{};
  Rgb ks_standard_error{};
  // Σ(w·u²)² and Σ(w·v²)² per channel, for a shrinkage's typical sample (TypicalInformation).
  Rgb information2{};
  Rgb ks_information2{};
  bool own_ks = false;
  // At this pass's θ: the samples that show the pixel's highlight (kHighlightLobe), and the
  // least over the channels of 1 − ρ², how well kd and ks separate (0 where either is unseen).
  int highlight_samples = 0;
  double separation = 0.0;
  // The pixel's kd rests on one lit sample (N·L > 0) that could also show a highlight (spec > 0
  // under a light with a specular part): the sample alone cannot tell the two apart.
  bool lone_lit_sample = false;
  // A pixel with its own lobe (Projection::own_s): its log s, the standard error of s
  // (s·σ(log s), first order; 0 where t is not eliminated), whether t ended strictly inside the
  // allowed range, and t's variance inflation (LobeSolution). highlight_samples is then at its
  // own s.
  bool own_s = false;
  double log_shininess = 0.0;
  double shininess_standard_error = 0.0;
  bool lobe_interior = false;
  double inflation = 0.0;
};

// One pass over every pixel at θ, in fixed chunks reduced in order (the same sums whatever the
// thread count). With `outcomes` (one per pixel of `index`), each pixel's result is kept, and
// with `errors` its standard errors.
void ProjectAll(const PixelFitData& input, const PixelIndex& index, const double* theta,
                const Projection& projection, int num_threads, ProjectedSums* out,
                std::vector<PixelOutcome>* outcomes, const SharedErrors* errors = nullptr);

// Pixel k of `index` at θ, as ProjectAll solves it.
PixelOutcome OutcomeOf(const PixelFitData& input, const PixelIndex& index, const double* theta,
                       const Projection& projection, size_t k);

}  // namespace phongfit::varying

#endif  // PHONGFIT_FIT_VARYING_PROJECTION_H_

// One pixel's own lobe for fixed shared parameters (--vary kd,ks,shininess, varying/projection.cc):
// its kd and ks per channel and its shininess s_p, fitted as t = log s_p, to their optimum.
//
// For fixed t a pixel's (kd_c, ks_c) are the two-unknown non-negative least squares of each
// channel (two_unknown_nnls.h), exact; the pixel's projected cost
//   f(t) = min_{kd, ks ≥ 0} ½Σ w·(ka·I_a + f_att·(kd·I_d·N·L + ks·I_s·spec^(e^t)) − y)²
// is then a function of t alone. It is minimised over the allowed range [log 0.01, log 1e7]
// first on a grid (a step of kLobeGridStep in log s), so that the start does not depend on luck,
// then from the grid's best point by a safeguarded Gauss-Newton iteration on f (its derivative
// Σw·r·∂r/∂t, kd and ks at their optimum; its curvature the Gauss-Newton one of t with kd and
// ks eliminated), kept inside the grid's bracket and taking only steps that do not raise f, to
// full precision. Nothing depends on an earlier pass: f's minimiser is a function of θ alone.
//
// At that optimum the pixel's Gauss-Newton normal equations over its 7 own values (kd, ks, t)
// and the 6 shared parameters it touches (ka per channel; the attenuation a, b, c) are formed
// and its own values off their bounds eliminated (the Schur complement H_θθ − H_θl·H_ll⁻¹·H_lθ),
// for the shared solve; the shared s and ks do not reach such a pixel.
#ifndef PHONGFIT_FIT_VARYING_LOBE_H_
#define PHONGFIT_FIT_VARYING_LOBE_H_

#include <Eigen/Dense>
#include <cstddef>
#include <cstdint>

#include "phongfit/core/model.h"
#include "phongfit/fit/fit_data.h"

namespace phongfit {

// A pixel's own values (kd r, g, b; ks r, g, b; t = log s) and the shared parameters they touch.
constexpr int kLobeLocals = 7;
constexpr int kLobeT = 6;  // t's place among the own values
constexpr int kLobeShared = 6;
// θ index of the k-th shared parameter of a pixel with its own lobe: ka r, g, b, then a, b, c.
int LobeSharedIndex(int k);

// The grid's step in log s: the lobe (N·H)^s changes by at most a factor e^(0.25·|log(N·H)|·s)
// between grid points, so a minimum of f is within a step of the grid's best point unless two
// minima lie within one step of each other.
constexpr double kLobeGridStep = 0.25;

struct LobeSolution {
  Rgb kd{};
  Rgb ks{};
  double log_shininess = 0.0;
  // Per own value: off its bound, so eliminated (kd or ks > 0; t strictly inside the range and
  // with curvature of its own after kd and ks).
  bool eliminated[kLobeLocals] = {};
  int eliminated_count = 0;
  double cost = 0.0;  // ½Σw·r² at the optimum
  // The Schur-reduced normal equations of the 6 shared parameters (LobeSharedIndex order).
  Eigen::Matrix<double, kLobeShared, kLobeShared> jtj =
      Eigen::Matrix<double, kLobeShared, kLobeShared>::Zero();
  Eigen::Matrix<double, kLobeShared, 1> jtr = Eigen::Matrix<double, kLobeShared, 1>::Zero();
  // For the standard errors: [H_ll⁻¹]_jj of each eliminated own value and its coupling to the
  // shared parameters, column j of H_θl·H_ll⁻¹ (0 for a value that is not eliminated).
  double local_inverse[kLobeLocals] = {};
  Eigen::Matrix<double, kLobeShared, kLobeLocals> coupling =
      Eigen::Matrix<double, kLobeShared, kLobeLocals>::Zero();
  double h_diagonal[kLobeLocals] = {};  // H_ll's diagonal, Σw·(∂r/∂x_j)²
  Rgb curvature{};                      // Σw·(∂I/∂kd)² per channel (0: the channel is unlit)
  Rgb ks_curvature{};                   // Σw·(∂I/∂ks)² per channel, at s_p
  // The samples that show the lobe at s_p (at least kHighlightLobe of its peak, under a light
  // with a specular part), and t's variance inflation H_tt·[H_ll⁻¹]_tt: how many times t's
  // variance is what it would be with kd and ks known (∞ where t has no curvature of its own).
  int highlight_samples = 0;
  double inflation = 0.0;
  bool interior = false;  // t strictly inside [log kMinShininess, log kMaxShininess]
};

// The pixel of `rows` (`count` rows of `data`) at θ (its kd, ks and log s entries unused):
// the optimum above and its eliminated normal equations. `fallback_kd`, `fallback_ks`: the value
// of a channel no sample sees (it changes no value there). `highlight_lobe`: the fraction of the
// lobe's peak from which a sample counts as showing it.
LobeSolution SolveLobe(const FitData& data, const uint32_t* rows, size_t count, const double* theta,
                       const Rgb& fallback_kd, const Rgb& fallback_ks, double highlight_lobe);

}  // namespace phongfit

#endif  // PHONGFIT_FIT_VARYING_LOBE_H_

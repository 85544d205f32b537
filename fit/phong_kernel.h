// The Phong family's fast analytic kernel: the fit's specialisation of the Blinn-Phong and Phong
// descriptors (include/phongfit/core/model_descriptor.h). Their ShadeRgb
// (include/phongfit/core/model.h) with its partial derivatives computed by hand, and the
// colour-free basis that lets the plain least-squares pass sum 55 products per sample instead of 84
// (fit/sample_cost.cc). Only the fit uses them; a model without such a kernel is fitted by autodiff
// of its descriptor (generic_fit.h). Tests hold both against autodiff of ShadeRgb
// (tests/phong_kernel_test.cc).
#ifndef PHONGFIT_FIT_PHONG_KERNEL_H_
#define PHONGFIT_FIT_PHONG_KERNEL_H_

#include <array>
#include <cmath>

#include "phongfit/core/model.h"

namespace phongfit {

// exp(x) for spec^s = exp(s·log spec). Below the underflow threshold exp is exactly +0 (its true
// value is under half the smallest subnormal, 2^-1075, whose log is −745.1332191019412), so the
// call is skipped there: glibc's exp takes its slow special-case path for such arguments (2× a
// pass at s ≈ 2000, where most samples' highlights underflow). −745.2 leaves a margin of 0.07 in
// the log (7%) below that boundary, so even a libm that rounds the subnormal range less than
// exactly returns 0 there; tests/phong_kernel_test.cc checks exp itself on the boundary. Same bits
// as std::exp for every argument, NaN included (a NaN compares false and takes the call). Not
// inlined on purpose: to its callers it is an opaque call like std::exp, so their code (which
// products the compiler fuses into FMAs, which it vectorises) stays that of before, bit for bit;
// inlined, the branch changed the robust kernel's contractions in the last bits.
constexpr double kExpUnderflowArgument = -745.2;
__attribute__((noinline)) inline double ExpOrUnderflow(double x) {
  return x < kExpUnderflowArgument ? 0.0 : std::exp(x);
}

// ShadeRgb and its derivatives with respect to θ, computed analytically. The derivative of
// channel c is non-zero only for ka_c, kd_c, ks_c, log s, a, b, c: `partials[c]` holds those
// seven in that order. `log_spec` is log(g.spec_base) when g.spec_base > 0 (the caller
// precomputes it: it is colour- and iteration-free).
struct ChannelPartials {
  std::array<double, kChannelParameters> d;  // ∂I_c/∂[ka_c, kd_c, ks_c, log s, a, b, c]
};
inline void ShadeRgbWithPartials(const double* theta, double shininess, double n_dot_l,
                                 double spec_base, double log_spec, double distance,
                                 bool directional, const SampleLighting& lighting, double* rgb,
                                 ChannelPartials* partials) {
  double f_att = 1.0;
  if (!directional) {
    f_att = 1.0 / (theta[kAttConstant] + theta[kAttLinear] * distance +
                   theta[kAttQuadratic] * (distance * distance));
  }
  // spec^s and ∂(spec^s)/∂(log s) = spec^s · log(spec) · s.
  double spec_pow = 0.0;
  double d_spec_pow = 0.0;
  if (spec_base > 0.0) {
    spec_pow = ExpOrUnderflow(shininess * log_spec);
    d_spec_pow = spec_pow * log_spec * shininess;
  }
  for (int c = 0; c < 3; ++c) {
    const double lambert = lighting.diffuse[c] * n_dot_l;
    const double highlight = lighting.specular[c] * spec_pow;
    const double direct = theta[kKd + c] * lambert + theta[kKs + c] * highlight;
    rgb[c] = theta[kKa + c] * lighting.ambient[c] + f_att * direct;
    if (partials == nullptr) continue;
    std::array<double, kChannelParameters>& d = partials[c].d;
    d[0] = lighting.ambient[c];
    d[1] = f_att * lambert;
    d[2] = f_att * highlight;
    d[3] = f_att * theta[kKs + c] * lighting.specular[c] * d_spec_pow;
    if (directional) {
      d[4] = d[5] = d[6] = 0.0;
    } else {
      // ∂f/∂a = −f², ∂f/∂b = −f²·d, ∂f/∂c = −f²·d².
      const double d_f = -f_att * f_att * direct;
      d[4] = d_f;
      d[5] = d_f * distance;
      d[6] = d_f * distance * distance;
    }
  }
}

// The same derivatives, factored. Within one light, every partial derivative and the value of
// every channel is a linear combination of ten colour-free functions of the sample,
//   φ = [1, fλ, fP, f·∂P, f²λ, f²P, f²λd, f²Pd, f²λd², f²Pd²]
// (λ = N·L, P = spec^s, ∂P = ∂P/∂(log s), f = f_att(d)), with coefficients that depend only on θ
// and the light's colours:
//   I_c            = La_c·ka_c·φ0 + Id_c·kd_c·φ1 + Is_c·ks_c·φ2
//   ∂I_c/∂ka_c     = La_c·φ0,  ∂I_c/∂kd_c = Id_c·φ1,  ∂I_c/∂ks_c = Is_c·φ2
//   ∂I_c/∂(log s)  = ks_c·Is_c·φ3
//   ∂I_c/∂a, ∂b, ∂c = −(kd_c·Id_c·φ{4,6,8} + ks_c·Is_c·φ{5,7,9})   (0 for a directional light)
// So Σ JᵀJ over a light's samples is T·(Σ φφᵀ)·Tᵀ per channel: the fit sums the 55 products of
// φ once per sample instead of 84 per-channel ones (fit/sample_cost.cc). A test holds this
// against ShadeRgbWithPartials.
constexpr int kNumBasis = 10;

inline void ColourFreeBasis(double shininess, double n_dot_l, double spec_base, double log_spec,
                            double distance, double f_att, double* phi) {
  double spec_pow = 0.0, d_spec_pow = 0.0;
  if (spec_base > 0.0) {
    spec_pow = ExpOrUnderflow(shininess * log_spec);
    d_spec_pow = spec_pow * log_spec * shininess;
  }
  const double f2 = f_att * f_att;
  phi[0] = 1.0;
  phi[1] = f_att * n_dot_l;
  phi[2] = f_att * spec_pow;
  phi[3] = f_att * d_spec_pow;
  phi[4] = f2 * n_dot_l;
  phi[5] = f2 * spec_pow;
  phi[6] = phi[4] * distance;
  phi[7] = phi[5] * distance;
  phi[8] = phi[6] * distance;
  phi[9] = phi[7] * distance;
}

// The coefficients above for one light: value[c][j] for j < 3 (the value uses φ0…φ2 only) and
// partial[c][k][j], k over [ka_c, kd_c, ks_c, log s, a, b, c].
struct BasisCoefficients {
  double value[3][3];
  double partial[3][kChannelParameters][kNumBasis];
};

inline void ComputeBasisCoefficients(const double* theta, const SampleLighting& lighting,
                                     bool directional, BasisCoefficients* out) {
  for (int c = 0; c < 3; ++c) {
    const double la = lighting.ambient[c], id = lighting.diffuse[c], is = lighting.specular[c];
    const double kd_id = theta[kKd + c] * id, ks_is = theta[kKs + c] * is;
    out->value[c][0] = theta[kKa + c] * la;
    out->value[c][1] = kd_id;
    out->value[c][2] = ks_is;
    double(&p)[kChannelParameters][kNumBasis] = out->partial[c];
    for (auto& row : p) {
      for (double& x : row) x = 0.0;
    }
    p[0][0] = la;
    p[1][1] = id;
    p[2][2] = is;
    p[3][3] = ks_is;
    if (!directional) {
      for (int k = 0; k < 3; ++k) {
        p[4 + k][4 + 2 * k] = -kd_id;
        p[4 + k][5 + 2 * k] = -ks_is;
      }
    }
  }
}

}  // namespace phongfit

#endif  // PHONGFIT_FIT_PHONG_KERNEL_H_

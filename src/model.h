// The Phong / Blinn-Phong reflectance model, the single definition of the shading equation.
//
// For a surface point with unit normal N, unit vector L towards light i, unit vector V towards the
// viewer, H = (L+V)/|L+V|, R = 2(N·L)N − L and d the distance to light i, per channel c:
//
//   I_c = ka_c·La_c + Σ_i f_att(d_i)·(kd_c·Id_ic·max(N·L_i, 0) + ks_c·Is_ic·spec_i^s)
//   spec_i = max(N·H_i, 0) (Blinn-Phong) or max(R_i·V, 0) (Phong), and 0 where N·L_i ≤ 0
//   f_att(d) = 1 / (a + b·d + c·d²) for point lights, 1 for directional lights.
//
// A sample is one surface point lit by one light, so the sum has a single term per sample.
// Everything that depends on geometry only (N·L, the specular base, d) is a SampleGeometry,
// computed once per sample; ShadeRgb() evaluates the colour channels from it, and
// ShadeRgbWithPartials() adds the analytic derivatives the fit uses (held against autodiff of
// ShadeRgb in tests/model_test.cc).
#ifndef PHONGFIT_SRC_MODEL_H_
#define PHONGFIT_SRC_MODEL_H_

#include <array>
#include <cmath>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>
#include <limits>
#include <optional>
#include <string>
#include <string_view>

namespace phongfit {

using Rgb = std::array<double, 3>;

enum class ShadingModel { kBlinnPhong, kPhong };

// "blinn-phong" or "phong", the names used in files and on the command line.
std::string_view ToString(ShadingModel model);
std::optional<ShadingModel> ParseShadingModel(std::string_view name);

// OpenGL's distance attenuation 1 / (constant + linear·d + quadratic·d²).
struct Attenuation {
  double constant = 1.0;
  double linear = 0.0;
  double quadratic = 0.0;
};

struct Material {
  ShadingModel model = ShadingModel::kBlinnPhong;
  Rgb ka{0.0, 0.0, 0.0};   // ambient reflectance
  Rgb kd{0.0, 0.0, 0.0};   // diffuse reflectance
  Rgb ks{0.0, 0.0, 0.0};   // specular reflectance
  double shininess = 1.0;  // Phong exponent s > 0
  Attenuation attenuation;
};

// A light as OpenGL gives it: position (x, y, z, w), w = 1 a point light at (x, y, z), w = 0 a
// directional light shining from direction (x, y, z) (the vector towards the light).
struct Light {
  glm::dvec4 position{0.0, 0.0, 1.0, 0.0};
  Rgb diffuse{1.0, 1.0, 1.0};   // Id
  Rgb specular{1.0, 1.0, 1.0};  // Is
  bool IsDirectional() const { return position.w == 0.0; }
};

// The viewer, also as an OpenGL position: w = 1 a point (a pinhole's centre), w = 0 a direction
// towards the viewer (orthographic view).
struct Viewer {
  glm::dvec4 position{0.0, 0.0, 1.0, 0.0};
  bool IsDirectional() const { return position.w == 0.0; }
};

// The colour-free terms of one sample: depend on geometry and the light's position only.
struct SampleGeometry {
  double n_dot_l = 0.0;     // max(N·L, 0)
  double spec_base = 0.0;   // max(N·H, 0) or max(R·V, 0); 0 where N·L ≤ 0
  double distance = 0.0;    // |light − p| for a point light; unused for a directional one
  bool directional = true;  // f_att = 1
};

// Unit vector from point p towards the light (or the light's direction), and the distance.
// Returns false where p coincides with a point light (no direction exists).
bool DirectionToLight(const Light& light, const glm::dvec3& p, glm::dvec3* l, double* distance);

// Unit vector from point p towards the viewer. Returns false where it is undefined.
bool DirectionToViewer(const Viewer& viewer, const glm::dvec3& p, glm::dvec3* v);

// The colour-free terms from unit vectors n, l (towards the light) and v (towards the viewer).
SampleGeometry ComputeGeometry(ShadingModel model, const glm::dvec3& n, const glm::dvec3& l,
                               const glm::dvec3& v, double distance, bool directional);

// f_att(d) = 1/(a + b·d + c·d²), templated for autodiff.
template <typename T>
T AttenuationFactor(const T& a, const T& b, const T& c, const SampleGeometry& g) {
  if (g.directional) return T(1.0);
  return T(1.0) / (a + b * g.distance + c * (g.distance * g.distance));
}

// The material's parameters in the order the fit uses: θ = [ka_rgb, kd_rgb, ks_rgb, log s, a, b,
// c]. The fit works with log s because shininess spans five orders of magnitude.
enum ParameterIndex : int {
  kKa = 0,
  kKd = 3,
  kKs = 6,
  kLogShininess = 9,
  kAttConstant = 10,
  kAttLinear = 11,
  kAttQuadratic = 12,
  kNumParameters = 13,
};

// The parameters one colour channel's value depends on: ka_c, kd_c, ks_c, log s, a, b, c.
constexpr int kChannelParameters = 7;

// The light colours a sample sees: the scene's ambient light La and its light's Id and Is.
struct SampleLighting {
  Rgb ambient{0.0, 0.0, 0.0};
  Rgb diffuse{1.0, 1.0, 1.0};
  Rgb specular{1.0, 1.0, 1.0};
};

// The shading equation for one sample, all three channels, from parameters θ (see
// ParameterIndex). Templated on the scalar so that Ceres' Jets differentiate it.
template <typename T>
void ShadeRgb(const T* theta, const SampleGeometry& g, const SampleLighting& lighting, T* rgb) {
  using std::exp;
  using std::log;
  const T f_att =
      AttenuationFactor(theta[kAttConstant], theta[kAttLinear], theta[kAttQuadratic], g);
  // spec^s = exp(s·log spec); a zero base gives no highlight (s > 0 always).
  T spec_pow(0.0);
  if (g.spec_base > 0.0) spec_pow = exp(exp(theta[kLogShininess]) * log(g.spec_base));
  for (int c = 0; c < 3; ++c) {
    rgb[c] = theta[kKa + c] * lighting.ambient[c] +
             f_att * (theta[kKd + c] * (lighting.diffuse[c] * g.n_dot_l) +
                      theta[kKs + c] * (lighting.specular[c] * spec_pow));
  }
}

// θ of a material (shininess as log s).
std::array<double, kNumParameters> MaterialToTheta(const Material& material);
Material ThetaToMaterial(const double* theta, ShadingModel model);

// Convenience: the colour a material gives one sample.
Rgb Shade(const Material& material, const SampleGeometry& g, const SampleLighting& lighting);

// ShadeRgb and its derivatives with respect to θ, computed analytically. The derivative of
// channel c is non-zero only for ka_c, kd_c, ks_c, log s, a, b, c: `partials[c]` holds those
// seven in that order. `log_spec` is log(g.spec_base) when g.spec_base > 0 (the caller
// precomputes it: it is colour- and iteration-free).
struct ChannelPartials {
  std::array<double, 7> d;  // ∂I_c/∂[ka_c, kd_c, ks_c, log s, a, b, c]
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
    spec_pow = std::exp(shininess * log_spec);
    d_spec_pow = spec_pow * log_spec * shininess;
  }
  for (int c = 0; c < 3; ++c) {
    const double lambert = lighting.diffuse[c] * n_dot_l;
    const double highlight = lighting.specular[c] * spec_pow;
    const double direct = theta[kKd + c] * lambert + theta[kKs + c] * highlight;
    rgb[c] = theta[kKa + c] * lighting.ambient[c] + f_att * direct;
    if (partials == nullptr) continue;
    std::array<double, 7>& d = partials[c].d;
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
    spec_pow = std::exp(shininess * log_spec);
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
  double partial[3][7][kNumBasis];
};

inline void ComputeBasisCoefficients(const double* theta, const SampleLighting& lighting,
                                     bool directional, BasisCoefficients* out) {
  for (int c = 0; c < 3; ++c) {
    const double la = lighting.ambient[c], id = lighting.diffuse[c], is = lighting.specular[c];
    const double kd_id = theta[kKd + c] * id, ks_is = theta[kKs + c] * is;
    out->value[c][0] = theta[kKa + c] * la;
    out->value[c][1] = kd_id;
    out->value[c][2] = ks_is;
    double(&p)[7][kNumBasis] = out->partial[c];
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

#endif  // PHONGFIT_SRC_MODEL_H_

// The reflectance models' physics: the shading equation of the Phong family, the materials,
// lights and viewer it is evaluated for, and the per-sample colour-free terms.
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
// computed once per sample; ShadeRgb() evaluates the colour channels from it. Each model is a
// descriptor (shading_models.h: its parameters, bounds, geometric terms and templated Shade);
// ComputeGeometry() and Shade() below dispatch to the material's. The fit's analytic kernel for
// the Phong family lives in fit/phong_kernel.h.
#ifndef PHONGFIT_CORE_MODEL_H_
#define PHONGFIT_CORE_MODEL_H_

#include <array>
#include <cmath>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace phongfit {

using Rgb = std::array<double, 3>;

// One value per descriptor in shading_models.h (ShadingModels lists them).
enum class ShadingModel { kBlinnPhong, kPhong, kNormalizedBlinnPhong };

// The names used in files and on the command line: the descriptors' kName ("blinn-phong",
// "phong", "normalized-blinn-phong"; "blinn" is read as "blinn-phong").
std::string_view ToString(ShadingModel model);
std::optional<ShadingModel> ParseShadingModel(std::string_view name);
// Every model's name, in ShadingModels order (for --model's choices and messages).
std::vector<std::string> ShadingModelNames();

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

// The colour-free terms of one sample: depend on geometry and the light's position only. Every
// model so far needs N·L and one specular base (its descriptor's Geometry() says which); a model
// that needs another term adds it here and to FitData.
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

// The colour-free terms from unit vectors n, l (towards the light) and v (towards the viewer), as
// `model`'s descriptor computes them.
SampleGeometry ComputeGeometry(ShadingModel model, const glm::dvec3& n, const glm::dvec3& l,
                               const glm::dvec3& v, double distance, bool directional);

// f_att(d) = 1/(a + b·d + c·d²), templated for autodiff.
template <typename T>
T AttenuationFactor(const T& a, const T& b, const T& c, const SampleGeometry& g) {
  if (g.directional) return T(1.0);
  return T(1.0) / (a + b * g.distance + c * (g.distance * g.distance));
}

// The Phong family's colour-free terms with the specular base max(N·H, 0) (`half_vector`) or
// max(R·V, 0): what the three models' descriptors compute.
SampleGeometry ComputePhongFamilyGeometry(bool half_vector, const glm::dvec3& n,
                                          const glm::dvec3& l, const glm::dvec3& v, double distance,
                                          bool directional);

// The material's parameters in the order the fit uses: θ = [ka_rgb, kd_rgb, ks_rgb, log s, a, b,
// c], the layout every model in shading_models.h shares (their kParameters). The fit works with
// log s because shininess spans five orders of magnitude.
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

// The Phong / Blinn-Phong shading equation for one sample, all three channels, from parameters θ
// (see ParameterIndex). Templated on the scalar so that Ceres' Jets differentiate it.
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

// The colour a material gives one sample, by its model's descriptor.
Rgb Shade(const Material& material, const SampleGeometry& g, const SampleLighting& lighting);

}  // namespace phongfit

#endif  // PHONGFIT_CORE_MODEL_H_

// What a shading model is, as data: a descriptor struct per model, in the spirit of COLMAP's
// camera models (colmap/sensor/models.h). A descriptor has only static members:
//
//   kModel, kName             its ShadingModel and its name in files and on the command line
//   kNumParameters            the length of its parameter vector θ
//   kParameters               per entry of θ: name, bounds, start, whether it is log-scaled
//                             (θ holds the logarithm) and whether the prediction is linear in it
//   kGaugeParameter, kGaugeValue, kScaleParameters
//                             the entry held to pin the scale the data cannot fix, unless the
//                             user holds one of kScaleParameters at a non-zero value instead
//   kHasFastKernel            whether fit/ has an analytic colour-free kernel for it; without one
//                             the generic fit (fit/generic_fit.h) works from this descriptor alone
//   Geometry(n, l, v, d, directional)
//                             its colour-free per-sample terms, computed once per sample
//   Shade<T>(θ, geometry, lighting, rgb)
//                             the shading equation, templated on the scalar for autodiff
//   ToTheta(material), FromTheta(θ)
//                             θ ↔ Material
//
// Adding a model: a header with its descriptor (normalized_blinn_phong.h is the example), an
// entry in shading_models.h's ShadingModels and a value of the ShadingModel enum (model.h).
#ifndef PHONGFIT_CORE_MODEL_DESCRIPTOR_H_
#define PHONGFIT_CORE_MODEL_DESCRIPTOR_H_

#include <array>
#include <limits>
#include <string_view>

#include "phongfit/core/model.h"

namespace phongfit {

struct ParameterInfo {
  const char* name;  // as material.json and --fix name it
  // Bounds and start in the parameter's own units (a log-scaled entry's θ is their logarithm).
  double lower;
  double upper;
  double start;  // where a fit that has no better guess begins (and where the generic fit probes)
  bool log_scaled;
  // The prediction is linear in it with every other entry held: the generic fit's start solves
  // these exactly (non-negative least squares) and searches over the log-scaled ones.
  bool linear;
};

inline constexpr double kUnbounded = std::numeric_limits<double>::infinity();

// θ = [ka_rgb, kd_rgb, ks_rgb, log s, a, b, c] (model.h ParameterIndex), shared by the Phong
// family. Reflectances and attenuation coefficients are non-negative; the shininess lies in
// [1e-2, 1e7] (fit/parameter_plan.h kMinShininess, kMaxShininess say why; generic_fit.cc asserts
// they agree). The shininess starts at 10, a lobe wide enough that most samples see it.
inline constexpr std::array<ParameterInfo, kNumParameters> kPhongFamilyParameters = {{
    {"ka.r", 0.0, kUnbounded, 0.0, false, true},
    {"ka.g", 0.0, kUnbounded, 0.0, false, true},
    {"ka.b", 0.0, kUnbounded, 0.0, false, true},
    {"kd.r", 0.0, kUnbounded, 0.0, false, true},
    {"kd.g", 0.0, kUnbounded, 0.0, false, true},
    {"kd.b", 0.0, kUnbounded, 0.0, false, true},
    {"ks.r", 0.0, kUnbounded, 0.0, false, true},
    {"ks.g", 0.0, kUnbounded, 0.0, false, true},
    {"ks.b", 0.0, kUnbounded, 0.0, false, true},
    {"shininess", 1e-2, 1e7, 10.0, true, false},
    {"attenuation.constant", 0.0, kUnbounded, 1.0, false, false},
    {"attenuation.linear", 0.0, kUnbounded, 0.0, false, false},
    {"attenuation.quadratic", 0.0, kUnbounded, 0.0, false, false},
}};

// The layout and gauge the Phong family shares. Scaling (kd, ks) and (a, b, c) by the same λ
// changes no value, so one of a, b, c is pinned: a = 1, OpenGL's default constant attenuation.
struct PhongFamilyLayout {
  static constexpr int kNumParameters = phongfit::kNumParameters;
  static constexpr std::array<ParameterInfo, kNumParameters> kParameters = kPhongFamilyParameters;
  static constexpr int kGaugeParameter = kAttConstant;
  static constexpr double kGaugeValue = 1.0;
  static constexpr std::array<int, 3> kScaleParameters = {kAttConstant, kAttLinear, kAttQuadratic};

  static std::array<double, kNumParameters> ToTheta(const Material& m) {
    return MaterialToTheta(m);
  }
};

// Blinn-Phong (spec = max(N·H, 0), kHalfVector) and Phong (spec = max(R·V, 0)): model.h ShadeRgb,
// one descriptor each, the same but for the specular base.
template <bool kHalfVector>
struct PhongFamilyModel : PhongFamilyLayout {
  static constexpr ShadingModel kModel =
      kHalfVector ? ShadingModel::kBlinnPhong : ShadingModel::kPhong;
  static constexpr std::string_view kName = kHalfVector ? "blinn-phong" : "phong";
  static constexpr bool kHasFastKernel = true;  // fit/phong_kernel.h

  static SampleGeometry Geometry(const glm::dvec3& n, const glm::dvec3& l, const glm::dvec3& v,
                                 double distance, bool directional) {
    return ComputePhongFamilyGeometry(kHalfVector, n, l, v, distance, directional);
  }
  template <typename T>
  static void Shade(const T* theta, const SampleGeometry& g, const SampleLighting& lighting,
                    T* rgb) {
    ShadeRgb(theta, g, lighting, rgb);
  }
  static Material FromTheta(const double* theta) { return ThetaToMaterial(theta, kModel); }
};
using BlinnPhongModel = PhongFamilyModel<true>;
using PhongModel = PhongFamilyModel<false>;

}  // namespace phongfit

#endif  // PHONGFIT_CORE_MODEL_DESCRIPTOR_H_

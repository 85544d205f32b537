// The energy-normalised Blinn-Phong model, the form physically based renderers use:
//
//   I_c = ka_c·La_c + f_att(d)·(kd_c·Id_c·max(N·L, 0) + ks_c·Is_c·(s + 8)/(8π)·max(N·H, 0)^s)
//
// with the highlight 0 where N·L ≤ 0, as in model.h. (s + 8)/(8π) makes the lobe's energy nearly
// independent of s (Akenine-Möller, Haines, Hoffman, "Real-Time Rendering", 3rd ed., §7.6), so ks
// is the specular albedo rather than the highlight's peak. The diffuse term is kept as in the
// Phong family (no 1/π), so that kd means the same in every model. θ is the Phong family's
// (model.h ParameterIndex); this model has no analytic kernel, so the fit is the generic one.
#ifndef PHONGFIT_CORE_NORMALIZED_BLINN_PHONG_H_
#define PHONGFIT_CORE_NORMALIZED_BLINN_PHONG_H_

#include <cmath>

#include "phongfit/core/model_descriptor.h"

namespace phongfit {

struct NormalizedBlinnPhongModel : PhongFamilyLayout {
  static constexpr ShadingModel kModel = ShadingModel::kNormalizedBlinnPhong;
  static constexpr std::string_view kName = "normalized-blinn-phong";
  static constexpr bool kHasFastKernel = false;

  static SampleGeometry Geometry(const glm::dvec3& n, const glm::dvec3& l, const glm::dvec3& v,
                                 double distance, bool directional) {
    return ComputePhongFamilyGeometry(/*half_vector=*/true, n, l, v, distance, directional);
  }

  // (s + 8)/(8π): the lobe's normalisation.
  template <typename T>
  static T Normalisation(const T& shininess) {
    return (shininess + 8.0) / (8.0 * M_PI);
  }

  template <typename T>
  static void Shade(const T* theta, const SampleGeometry& g, const SampleLighting& lighting,
                    T* rgb) {
    using std::exp;
    using std::log;
    const T f_att =
        AttenuationFactor(theta[kAttConstant], theta[kAttLinear], theta[kAttQuadratic], g);
    // (N·H)^s = exp(s·log N·H); a zero base gives no highlight (s > 0 always).
    T lobe(0.0);
    if (g.spec_base > 0.0) {
      const T shininess = exp(theta[kLogShininess]);
      lobe = Normalisation(shininess) * exp(shininess * log(g.spec_base));
    }
    for (int c = 0; c < 3; ++c) {
      rgb[c] = theta[kKa + c] * lighting.ambient[c] +
               f_att * (theta[kKd + c] * (lighting.diffuse[c] * g.n_dot_l) +
                        theta[kKs + c] * (lighting.specular[c] * lobe));
    }
  }

  static Material FromTheta(const double* theta) { return ThetaToMaterial(theta, kModel); }

  // The plain Blinn-Phong material that renders the same values: ks·(s + 8)/(8π) as its ks (at a
  // fixed s the normalisation is a constant factor). For exports to formats that know only
  // Blinn-Phong.
  static Material ToBlinnPhong(const Material& m) {
    Material plain = m;
    plain.model = ShadingModel::kBlinnPhong;
    for (double& ks : plain.ks) ks *= Normalisation(m.shininess);
    return plain;
  }
};

}  // namespace phongfit

#endif  // PHONGFIT_CORE_NORMALIZED_BLINN_PHONG_H_

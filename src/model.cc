#include "phongfit/core/model.h"

#include <glm/geometric.hpp>

#include "phongfit/core/shading_models.h"

namespace phongfit {

namespace {

// Every descriptor has its own ShadingModel value (VisitModel finds a model by it).
template <size_t... I>
constexpr bool ModelsDistinct(std::index_sequence<I...>) {
  constexpr ShadingModel models[] = {std::tuple_element_t<I, ShadingModels>::kModel...};
  for (size_t a = 0; a < sizeof...(I); ++a) {
    for (size_t b = 0; b < a; ++b) {
      if (models[a] == models[b]) return false;
    }
  }
  return true;
}
static_assert(ModelsDistinct(std::make_index_sequence<std::tuple_size_v<ShadingModels>>()),
              "two descriptors in ShadingModels share a ShadingModel value");

}  // namespace

std::string_view ToString(ShadingModel model) {
  return VisitModel(model, [](auto descriptor) { return decltype(descriptor)::kName; });
}

std::optional<ShadingModel> ParseShadingModel(std::string_view name) {
  if (name == "blinn") return ShadingModel::kBlinnPhong;  // an older spelling, still read
  std::optional<ShadingModel> found;
  ForEachModel([&](auto descriptor) {
    if (decltype(descriptor)::kName == name) found = decltype(descriptor)::kModel;
  });
  return found;
}

std::vector<std::string> ShadingModelNames() {
  std::vector<std::string> names;
  ForEachModel([&](auto descriptor) { names.emplace_back(decltype(descriptor)::kName); });
  return names;
}

bool DirectionToLight(const Light& light, const glm::dvec3& p, glm::dvec3* l, double* distance) {
  if (light.IsDirectional()) {
    const glm::dvec3 dir(light.position);
    const double len = glm::length(dir);
    if (!(len > 0.0)) return false;
    *l = dir / len;
    *distance = 0.0;
    return true;
  }
  const glm::dvec3 to_light = glm::dvec3(light.position) - p;
  const double len = glm::length(to_light);
  // A point exactly at the light has no direction to it.
  if (!(len > 0.0)) return false;
  *l = to_light / len;
  *distance = len;
  return true;
}

bool DirectionToViewer(const Viewer& viewer, const glm::dvec3& p, glm::dvec3* v) {
  const glm::dvec3 dir =
      viewer.IsDirectional() ? glm::dvec3(viewer.position) : glm::dvec3(viewer.position) - p;
  const double len = glm::length(dir);
  if (!(len > 0.0)) return false;
  *v = dir / len;
  return true;
}

SampleGeometry ComputeGeometry(ShadingModel model, const glm::dvec3& n, const glm::dvec3& l,
                               const glm::dvec3& v, double distance, bool directional) {
  return VisitModel(model, [&](auto descriptor) {
    return decltype(descriptor)::Geometry(n, l, v, distance, directional);
  });
}

SampleGeometry ComputePhongFamilyGeometry(bool half_vector, const glm::dvec3& n,
                                          const glm::dvec3& l, const glm::dvec3& v, double distance,
                                          bool directional) {
  SampleGeometry g;
  g.distance = distance;
  g.directional = directional;
  const double n_dot_l = glm::dot(n, l);
  // A light behind the surface gives neither diffuse light nor a highlight.
  if (!(n_dot_l > 0.0)) return g;
  g.n_dot_l = n_dot_l;
  if (half_vector) {
    const glm::dvec3 half = l + v;
    const double half_len = glm::length(half);
    // H is undefined for L = −V (light exactly opposite the viewer); with N·L > 0 the viewer
    // then sees the back of the surface, where there is no highlight.
    if (half_len > 1e-12) g.spec_base = std::max(glm::dot(n, half) / half_len, 0.0);
  } else {
    const glm::dvec3 r = 2.0 * n_dot_l * n - l;
    g.spec_base = std::max(glm::dot(r, v), 0.0);
  }
  // Unit vectors in floating point can give a dot product a few ulps above 1; the base of a
  // power with exponent up to 1e7 must not exceed 1.
  g.spec_base = std::min(g.spec_base, 1.0);
  g.n_dot_l = std::min(g.n_dot_l, 1.0);
  return g;
}

std::array<double, kNumParameters> MaterialToTheta(const Material& material) {
  std::array<double, kNumParameters> theta{};
  for (int c = 0; c < 3; ++c) {
    theta[kKa + c] = material.ka[c];
    theta[kKd + c] = material.kd[c];
    theta[kKs + c] = material.ks[c];
  }
  theta[kLogShininess] = std::log(material.shininess);
  theta[kAttConstant] = material.attenuation.constant;
  theta[kAttLinear] = material.attenuation.linear;
  theta[kAttQuadratic] = material.attenuation.quadratic;
  return theta;
}

Material ThetaToMaterial(const double* theta, ShadingModel model) {
  Material m;
  m.model = model;
  for (int c = 0; c < 3; ++c) {
    m.ka[c] = theta[kKa + c];
    m.kd[c] = theta[kKd + c];
    m.ks[c] = theta[kKs + c];
  }
  m.shininess = std::exp(theta[kLogShininess]);
  m.attenuation = {theta[kAttConstant], theta[kAttLinear], theta[kAttQuadratic]};
  return m;
}

Rgb Shade(const Material& material, const SampleGeometry& g, const SampleLighting& lighting) {
  return VisitModel(material.model, [&](auto descriptor) {
    using Model = decltype(descriptor);
    const auto theta = Model::ToTheta(material);
    Rgb rgb;
    Model::Shade(theta.data(), g, lighting, rgb.data());
    return rgb;
  });
}

}  // namespace phongfit

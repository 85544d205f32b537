#include "phongfit/core/model.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <glm/geometric.hpp>

namespace phongfit {
namespace {

constexpr double kTol = 1e-14;

SampleLighting WhiteLighting(double ambient = 0.0) {
  return {{ambient, ambient, ambient}, {1.0, 1.0, 1.0}, {1.0, 1.0, 1.0}};
}

Material Only(double ka, double kd, double ks, double s) {
  Material m;
  m.ka = {ka, ka, ka};
  m.kd = {kd, kd, kd};
  m.ks = {ks, ks, ks};
  m.shininess = s;
  return m;
}

TEST(ModelTest, AmbientTermAloneIsKaTimesLa) {
  const SampleGeometry g =
      ComputeGeometry(ShadingModel::kBlinnPhong, {0, 0, 1}, {0, 0, 1}, {0, 0, 1}, 0.0, true);
  SampleLighting lighting{{0.2, 0.4, 0.6}, {0, 0, 0}, {0, 0, 0}};
  const Rgb rgb = Shade(Only(0.5, 0.7, 0.9, 10), g, lighting);
  EXPECT_NEAR(rgb[0], 0.1, kTol);
  EXPECT_NEAR(rgb[1], 0.2, kTol);
  EXPECT_NEAR(rgb[2], 0.3, kTol);
}

TEST(ModelTest, DiffuseTermAloneIsLambert) {
  // Light at 60° from the normal: N·L = 0.5.
  const glm::dvec3 l(std::sin(M_PI / 3), 0.0, std::cos(M_PI / 3));
  const SampleGeometry g =
      ComputeGeometry(ShadingModel::kBlinnPhong, {0, 0, 1}, l, {0, 0, 1}, 0.0, true);
  EXPECT_NEAR(g.n_dot_l, 0.5, kTol);
  SampleLighting lighting{{0, 0, 0}, {1.0, 2.0, 4.0}, {0, 0, 0}};
  const Rgb rgb = Shade(Only(0.0, 0.3, 0.0, 10), g, lighting);
  EXPECT_NEAR(rgb[0], 0.15, kTol);
  EXPECT_NEAR(rgb[1], 0.3, kTol);
  EXPECT_NEAR(rgb[2], 0.6, kTol);
}

TEST(ModelTest, BlinnSpecularUsesHalfVector) {
  // L at 60°, V along N: H at 30°, N·H = cos 30°.
  const glm::dvec3 l(std::sin(M_PI / 3), 0.0, std::cos(M_PI / 3));
  const SampleGeometry g =
      ComputeGeometry(ShadingModel::kBlinnPhong, {0, 0, 1}, l, {0, 0, 1}, 0.0, true);
  EXPECT_NEAR(g.spec_base, std::cos(M_PI / 6), kTol);
  const Rgb rgb = Shade(Only(0.0, 0.0, 0.8, 7.0), g, WhiteLighting());
  EXPECT_NEAR(rgb[0], 0.8 * std::pow(std::cos(M_PI / 6), 7.0), kTol);
}

TEST(ModelTest, PhongSpecularUsesReflection) {
  // L at 60°, V along N: R at −60°, R·V = cos 60° = 0.5.
  const glm::dvec3 l(std::sin(M_PI / 3), 0.0, std::cos(M_PI / 3));
  const SampleGeometry g =
      ComputeGeometry(ShadingModel::kPhong, {0, 0, 1}, l, {0, 0, 1}, 0.0, true);
  EXPECT_NEAR(g.spec_base, 0.5, kTol);
  const Rgb rgb = Shade(Only(0.0, 0.0, 0.8, 3.0), g, WhiteLighting());
  EXPECT_NEAR(rgb[0], 0.8 * 0.125, kTol);
  // The mirror direction gives the full highlight.
  const glm::dvec3 v(-std::sin(M_PI / 3), 0.0, std::cos(M_PI / 3));
  EXPECT_NEAR(ComputeGeometry(ShadingModel::kPhong, {0, 0, 1}, l, v, 0, true).spec_base, 1.0, kTol);
}

TEST(ModelTest, LightBehindSurfaceGivesOnlyAmbient) {
  const glm::dvec3 l = glm::normalize(glm::dvec3(0.3, 0.0, -1.0));
  for (ShadingModel model : {ShadingModel::kBlinnPhong, ShadingModel::kPhong}) {
    const SampleGeometry g = ComputeGeometry(model, {0, 0, 1}, l, {0, 0, 1}, 0.0, true);
    EXPECT_EQ(g.n_dot_l, 0.0);
    EXPECT_EQ(g.spec_base, 0.0);
    const Rgb rgb = Shade(Only(0.5, 0.7, 0.9, 1.0), g, WhiteLighting(0.2));
    EXPECT_NEAR(rgb[0], 0.1, kTol);
  }
}

TEST(ModelTest, GrazingLightGivesNoDiffuse) {
  const SampleGeometry g =
      ComputeGeometry(ShadingModel::kBlinnPhong, {0, 0, 1}, {1, 0, 0}, {0, 0, 1}, 0.0, true);
  EXPECT_EQ(g.n_dot_l, 0.0);
  EXPECT_EQ(g.spec_base, 0.0);
  // Just above the horizon: tiny but positive.
  const glm::dvec3 l = glm::normalize(glm::dvec3(1.0, 0.0, 1e-6));
  const SampleGeometry g2 =
      ComputeGeometry(ShadingModel::kBlinnPhong, {0, 0, 1}, l, {0, 0, 1}, 0.0, true);
  EXPECT_NEAR(g2.n_dot_l, 1e-6, 1e-12);
  EXPECT_GT(g2.spec_base, 0.0);
}

TEST(ModelTest, HalfVectorUndefinedGivesNoHighlight) {
  // L = −V: H does not exist.
  const SampleGeometry g =
      ComputeGeometry(ShadingModel::kBlinnPhong, {0, 0, 1}, {0, 0, 1}, {0, 0, -1}, 0.0, true);
  EXPECT_EQ(g.spec_base, 0.0);
  EXPECT_TRUE(std::isfinite(Shade(Only(0, 1, 1, 10), g, WhiteLighting())[0]));
}

TEST(ModelTest, PointLightIsAttenuatedDirectionalIsNot) {
  Light point;
  point.position = {0.0, 0.0, 3.0, 1.0};
  glm::dvec3 l;
  double d;
  ASSERT_TRUE(DirectionToLight(point, {0, 0, 1}, &l, &d));
  EXPECT_NEAR(d, 2.0, kTol);
  EXPECT_NEAR(l.z, 1.0, kTol);
  const SampleGeometry g =
      ComputeGeometry(ShadingModel::kBlinnPhong, {0, 0, 1}, l, {0, 0, 1}, d, false);
  Material m = Only(0.5, 0.4, 0.0, 1.0);
  m.attenuation = {1.0, 0.5, 0.25};  // f = 1 / (1 + 1 + 1) = 1/3
  const Rgb rgb = Shade(m, g, WhiteLighting(0.2));
  EXPECT_NEAR(rgb[0], 0.1 + 0.4 / 3.0, kTol);  // the ambient term is not attenuated

  Light directional = point;
  directional.position.w = 0.0;
  ASSERT_TRUE(DirectionToLight(directional, {5, 5, 5}, &l, &d));
  const SampleGeometry gd =
      ComputeGeometry(ShadingModel::kBlinnPhong, {0, 0, 1}, l, {0, 0, 1}, d, true);
  EXPECT_NEAR(Shade(m, gd, WhiteLighting(0.2))[0], 0.1 + 0.4, kTol);
}

TEST(ModelTest, PointAtLightHasNoDirection) {
  Light point;
  point.position = {1.0, 2.0, 3.0, 1.0};
  glm::dvec3 l;
  double d;
  EXPECT_FALSE(DirectionToLight(point, {1.0, 2.0, 3.0}, &l, &d));
}

TEST(ModelTest, EnergyBoundedByReflectances) {
  // With unit lights, no ambient and f ≤ 1, the value never exceeds kd + ks: each basis ≤ 1.
  const Material m = Only(0.0, 0.6, 0.4, 20.0);
  for (int i = 0; i < 200; ++i) {
    const double t = M_PI * i / 199.0 - M_PI / 2;
    const glm::dvec3 l(std::sin(t), 0.0, std::cos(t));
    for (ShadingModel model : {ShadingModel::kBlinnPhong, ShadingModel::kPhong}) {
      const SampleGeometry g = ComputeGeometry(model, {0, 0, 1}, l, {0, 0, 1}, 0.0, true);
      const double v = Shade(m, g, WhiteLighting())[0];
      EXPECT_GE(v, 0.0);
      EXPECT_LE(v, 1.0 + 1e-15);
    }
  }
}

TEST(ModelTest, BlinnIsSymmetricInLightAndView) {
  // N·H is unchanged by swapping L and V (Helmholtz reciprocity of the lobe).
  const glm::dvec3 n = glm::normalize(glm::dvec3(0.1, 0.2, 1.0));
  const glm::dvec3 a = glm::normalize(glm::dvec3(0.5, -0.3, 0.8));
  const glm::dvec3 b = glm::normalize(glm::dvec3(-0.2, 0.6, 0.7));
  for (ShadingModel model : {ShadingModel::kBlinnPhong, ShadingModel::kPhong}) {
    EXPECT_NEAR(ComputeGeometry(model, n, a, b, 0, true).spec_base,
                ComputeGeometry(model, n, b, a, 0, true).spec_base, kTol);
  }
}

TEST(ModelTest, ThetaRoundTrip) {
  Material m = Only(0.1, 0.2, 0.3, 42.0);
  m.attenuation = {1.0, 0.2, 0.03};
  const auto theta = MaterialToTheta(m);
  const Material back = ThetaToMaterial(theta.data(), m.model);
  EXPECT_NEAR(back.shininess, 42.0, 1e-12);
  EXPECT_EQ(back.kd, m.kd);
  EXPECT_EQ(back.attenuation.linear, 0.2);
}

TEST(ModelTest, ModelNames) {
  EXPECT_EQ(ParseShadingModel("phong"), ShadingModel::kPhong);
  EXPECT_EQ(ParseShadingModel("blinn-phong"), ShadingModel::kBlinnPhong);
  EXPECT_FALSE(ParseShadingModel("lambert").has_value());
  EXPECT_EQ(ToString(ShadingModel::kPhong), "phong");
}

}  // namespace
}  // namespace phongfit

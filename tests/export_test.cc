#include "phongfit/core/export.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "phongfit/core/material_io.h"
#include "test_util.h"

namespace phongfit {
namespace {

using testing::MakeMaterial;

ExportOptions Options() {
  ExportOptions options;
  options.name = "shiny";
  options.generator = "test";
  return options;
}

// The README's material without attenuation: every format holds it.
Material Plain() { return MakeMaterial(40.0, Attenuation{1.0, 0.0, 0.0}); }

bool HasWarning(const ExportResult& result, const std::string& fragment) {
  return std::any_of(result.warnings.begin(), result.warnings.end(),
                     [&](const std::string& w) { return w.find(fragment) != std::string::npos; });
}

TEST(ExportFormat, NamesRoundTrip) {
  for (ExportFormat f : {ExportFormat::kMtl, ExportFormat::kGl, ExportFormat::kGltf}) {
    EXPECT_EQ(ParseExportFormat(ToString(f)), f);
  }
  EXPECT_FALSE(ParseExportFormat("obj").has_value());
  EXPECT_EQ(FileExtension(ExportFormat::kMtl), ".mtl");
  EXPECT_EQ(FileExtension(ExportFormat::kGl), ".gl.h");
  EXPECT_EQ(FileExtension(ExportFormat::kGltf), ".gltf");
}

TEST(ExportOptions, NameMustBeAnIdentifier) {
  std::vector<std::string> errors;
  ExportOptions options;
  options.name = "brushed_steel_2";
  EXPECT_TRUE(options.Check(&errors));
  for (const char* bad : {"", "two words", "2nd", "a-b", "x;y"}) {
    options.name = bad;
    errors.clear();
    EXPECT_FALSE(options.Check(&errors)) << bad;
    ASSERT_EQ(errors.size(), 1u);
    EXPECT_EQ(errors[0].find("ExportOptions::name = '" + std::string(bad) + "'"), 0u) << errors[0];
  }
}

TEST(ExportMtl, ExactTextWithoutWarnings) {
  const ExportResult r = ExportMtl(Plain(), Options());
  EXPECT_TRUE(r.warnings.empty());
  EXPECT_EQ(r.text,
            "# shiny: blinn-phong material (test)\n"
            "# MTL illum 2: color = Ka*Ia + sum_j (Kd*(N.L_j) + Ks*(N.H_j)^Ns)*I_j. Its "
            "highlight\n"
            "# is not gated by N.L (a light behind the surface can still add Ks) and it has no\n"
            "# light attenuation.\n"
            "newmtl shiny\n"
            "Ka 0.2 0.15 0.1\n"
            "Kd 0.6 0.4 0.3\n"
            "Ks 0.5 0.5 0.45\n"
            "Ns 40\n"
            "illum 2\n");
}

TEST(ExportMtl, NumbersReadBackExactly) {
  Material m = Plain();
  m.kd = {0.1 + 0.2, 1.0 / 3.0, 2.0 / 3.0};
  m.shininess = 123.456789012345;
  const ExportResult r = ExportMtl(m, Options());
  EXPECT_NE(r.text.find("Kd 0.30000000000000004 0.3333333333333333 0.6666666666666666\n"),
            std::string::npos);
  EXPECT_NE(r.text.find("Ns 123.456789012345\n"), std::string::npos);
}

TEST(ExportMtl, WarnsThatAttenuationIsDropped) {
  const ExportResult r = ExportMtl(MakeMaterial(40.0, {1.0, 0.1, 0.05}), Options());
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_TRUE(HasWarning(r, "no light attenuation"));
  EXPECT_TRUE(HasWarning(r, "a = 1, b = 0.1, c = 0.05"));
  // The warning is in the file too, as a comment, and the colours are not changed.
  EXPECT_NE(r.text.find("# warning: MTL has no light attenuation"), std::string::npos);
  EXPECT_NE(r.text.find("Kd 0.6 0.4 0.3\n"), std::string::npos);
}

TEST(ExportMtl, ConstantAttenuationIsFoldedExactly) {
  // f_att = 1/2 everywhere: the file's Kd, Ks must be half the fit's, with no warning.
  const ExportResult r = ExportMtl(MakeMaterial(40.0, {2.0, 0.0, 0.0}), Options());
  EXPECT_TRUE(r.warnings.empty());
  EXPECT_NE(r.text.find("Kd 0.3 0.2 0.15\n"), std::string::npos);
  EXPECT_NE(r.text.find("Ks 0.25 0.25 0.225\n"), std::string::npos);
  EXPECT_NE(r.text.find("Ka 0.2 0.15 0.1\n"), std::string::npos);  // ambient is not attenuated
  EXPECT_NE(r.text.find("# note: the fitted attenuation is the constant 1/2"), std::string::npos);
}

TEST(ExportMtl, WarnsAboveNsLimitButWritesTheFit) {
  Material m = Plain();
  m.shininess = 1000.0;
  EXPECT_TRUE(ExportMtl(m, Options()).warnings.empty());  // the limit itself is fine
  m.shininess = 5000.0;
  const ExportResult r = ExportMtl(m, Options());
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_TRUE(HasWarning(r, "Ns = 5000 is above 1000"));
  EXPECT_NE(r.text.find("Ns 5000\n"), std::string::npos);
}

TEST(ExportMtl, WarnsForColoursAboveOne) {
  Material m = Plain();
  m.kd = {1.5, 0.4, 0.3};
  const ExportResult r = ExportMtl(m, Options());
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_TRUE(HasWarning(r, "Kd = 1.5 0.4 0.3 has a component above 1"));
  EXPECT_NE(r.text.find("Kd 1.5 0.4 0.3\n"), std::string::npos);
}

TEST(ExportMtl, WarnsForPhongFits) {
  const Material m = MakeMaterial(40.0, {1.0, 0.0, 0.0}, ShadingModel::kPhong);
  const ExportResult r = ExportMtl(m, Options());
  ASSERT_EQ(r.warnings.size(), 1u);
  // In the library's words; the command line says --model blinn-phong (cli_flags_test.cc).
  EXPECT_TRUE(HasWarning(r, "FitData::model = ShadingModel::kBlinnPhong"));
  EXPECT_NE(r.text.find("# shiny: phong material"), std::string::npos);
}

TEST(ExportGl, ExactText) {
  const ExportResult r = ExportGl(MakeMaterial(40.0, {1.0, 0.1, 0.05}), Options());
  EXPECT_TRUE(r.warnings.empty());  // GL holds attenuation and s ≤ 128
  EXPECT_EQ(r.text,
            "/* shiny: blinn-phong material for OpenGL 1.x fixed-function lighting (test).\n"
            " *\n"
            " * The model's ambient term is ka*La, La the scene's ambient light, not attenuated: "
            "give\n"
            " * La to GL_LIGHT_MODEL_AMBIENT and set each light's GL_AMBIENT to 0 (GL attenuates "
            "a\n"
            " * light's own ambient term). A fit whose viewer is a point, not a direction, needs\n"
            " * GL_LIGHT_MODEL_LOCAL_VIEWER = GL_TRUE. */\n"
            "static void shiny_material(GLenum face) {\n"
            "  static const GLfloat ambient[4] = {0.2f, 0.15f, 0.1f, 1.0f};\n"
            "  static const GLfloat diffuse[4] = {0.6f, 0.4f, 0.3f, 1.0f};\n"
            "  static const GLfloat specular[4] = {0.5f, 0.5f, 0.45f, 1.0f};\n"
            "  glMaterialfv(face, GL_AMBIENT, ambient);\n"
            "  glMaterialfv(face, GL_DIFFUSE, diffuse);\n"
            "  glMaterialfv(face, GL_SPECULAR, specular);\n"
            "  glMaterialf(face, GL_SHININESS, 40.0f);\n"
            "}\n"
            "\n"
            "/* The fitted attenuation 1/(a + b*d + c*d^2): OpenGL keeps it per light, so call "
            "this\n"
            " * for every point light (directional lights ignore it). */\n"
            "static void shiny_attenuation(GLenum light) {\n"
            "  glLightf(light, GL_CONSTANT_ATTENUATION, 1.0f);\n"
            "  glLightf(light, GL_LINEAR_ATTENUATION, 0.1f);\n"
            "  glLightf(light, GL_QUADRATIC_ATTENUATION, 0.05f);\n"
            "}\n");
}

TEST(ExportGl, ClampsShininessTo128WithAWarning) {
  Material m = Plain();
  m.shininess = 128.0;
  EXPECT_TRUE(ExportGl(m, Options()).warnings.empty());
  m.shininess = 300.5;
  const ExportResult r = ExportGl(m, Options());
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_TRUE(HasWarning(r, "the fitted 300.5 is clamped to 128"));
  EXPECT_NE(r.text.find("GL_SHININESS, 128.0f);"), std::string::npos);
  EXPECT_EQ(r.text.find("300.5f"), std::string::npos);
  EXPECT_NE(r.text.find(" * warning: GL_SHININESS is limited"), std::string::npos);
}

TEST(ShininessToRoughness, FollowsTheBeckmannRelation) {
  // s = 2/α² − 2, α = r²: s = 0 is the roughest glTF surface; s = 2 gives α² = 1/2.
  EXPECT_DOUBLE_EQ(ShininessToRoughness(0.0), 1.0);
  EXPECT_DOUBLE_EQ(ShininessToRoughness(2.0), std::pow(0.5, 0.25));
  EXPECT_DOUBLE_EQ(ShininessToRoughness(40.0), std::pow(2.0 / 42.0, 0.25));
  double previous = 2.0;
  for (double s : {0.01, 1.0, 10.0, 100.0, 1e3, 1e5, 1e7}) {
    const double r = ShininessToRoughness(s);
    EXPECT_GT(r, 0.0);
    EXPECT_LE(r, 1.0);
    EXPECT_LT(r, previous) << "sharper highlights must be smoother";
    previous = r;
    EXPECT_NEAR(RoughnessToShininess(r), s, 1e-9 * std::max(1.0, s));
  }
}

TEST(ExportGltf, MetallicRoughnessAndExtras) {
  const ExportResult r = ExportGltf(Plain(), Options());
  const nlohmann::json gltf = nlohmann::json::parse(r.text);
  EXPECT_EQ(gltf["asset"]["version"], "2.0");
  EXPECT_EQ(gltf["asset"]["generator"], "test");
  ASSERT_EQ(gltf["materials"].size(), 1u);
  const nlohmann::json& m = gltf["materials"][0];
  EXPECT_EQ(m["name"], "shiny");
  const nlohmann::json& pbr = m["pbrMetallicRoughness"];
  EXPECT_EQ(pbr["baseColorFactor"], nlohmann::json({0.6, 0.4, 0.3, 1.0}));
  EXPECT_EQ(pbr["metallicFactor"], 0.0);
  EXPECT_DOUBLE_EQ(pbr["roughnessFactor"].get<double>(), std::pow(2.0 / 42.0, 0.25));
  // The whole material survives in extras, so nothing the fit found is lost.
  const Material back = MaterialFromJson(m["extras"]["phongfit"]["material"], "extras");
  EXPECT_EQ(back.ks, Plain().ks);
  EXPECT_EQ(back.shininess, 40.0);
  // ka and ks have no glTF counterpart.
  EXPECT_EQ(r.warnings.size(), 2u);
  EXPECT_TRUE(HasWarning(r, "no ambient reflectance"));
  EXPECT_TRUE(HasWarning(r, "no specular colour"));
  EXPECT_EQ(m["extras"]["phongfit"]["warnings"].size(), 2u);
}

TEST(ExportGltf, NoWarningForADiffuseMaterial) {
  Material m = Plain();
  m.ka = {0.0, 0.0, 0.0};
  m.ks = {0.0, 0.0, 0.0};
  EXPECT_TRUE(ExportGltf(m, Options()).warnings.empty());
}

TEST(ExportGltf, ClampsBaseColourToOne) {
  Material m = Plain();
  m.kd = {1.25, 0.5, 0.0};
  const ExportResult r = ExportGltf(m, Options());
  const nlohmann::json gltf = nlohmann::json::parse(r.text);
  EXPECT_EQ(gltf["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"],
            nlohmann::json({1.0, 0.5, 0.0, 1.0}));
  EXPECT_TRUE(HasWarning(r, "baseColorFactor is clamped to [0, 1]"));
}

TEST(ExportMaterial, DispatchesOnFormat) {
  const Material m = Plain();
  EXPECT_EQ(ExportMaterial(m, ExportFormat::kMtl, Options()).text, ExportMtl(m, Options()).text);
  EXPECT_EQ(ExportMaterial(m, ExportFormat::kGl, Options()).text, ExportGl(m, Options()).text);
  EXPECT_EQ(ExportMaterial(m, ExportFormat::kGltf, Options()).text, ExportGltf(m, Options()).text);
}

}  // namespace
}  // namespace phongfit

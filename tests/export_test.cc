#include "phongfit/core/export.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <nlohmann/json.hpp>
#include <sstream>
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

// RFC 4648 base64, decoded independently of the exporter's encoder.
std::string DecodeBase64(const std::string& text) {
  const std::string digits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  uint32_t bits = 0;
  int count = 0;
  for (char ch : text) {
    if (ch == '=') break;
    const size_t value = digits.find(ch);
    EXPECT_NE(value, std::string::npos) << ch;
    bits = (bits << 6) | static_cast<uint32_t>(value);
    count += 6;
    if (count >= 8) {
      count -= 8;
      out.push_back(static_cast<char>((bits >> count) & 0xff));
    }
  }
  return out;
}

float FloatAt(const std::string& bytes, size_t offset) {
  uint32_t word = 0;
  for (int k = 0; k < 4; ++k)
    word |= static_cast<uint32_t>(static_cast<uint8_t>(bytes[offset + k])) << (8 * k);
  float x;
  std::memcpy(&x, &word, sizeof(x));
  return x;
}

// Every index the document holds points at something it has, every accessor's data lies inside
// its buffer view and every view inside its buffer (glTF 2.0, sections 3.6 and 5); returns the
// decoded buffer.
std::string ExpectValidGltf(const nlohmann::json& gltf) {
  EXPECT_EQ(gltf["asset"]["version"], "2.0");
  const auto size = [&](const char* key) { return gltf.contains(key) ? gltf[key].size() : 0u; };
  EXPECT_EQ(size("buffers"), 1u);
  const std::string prefix = "data:application/octet-stream;base64,";
  const std::string uri = gltf["buffers"][0]["uri"];
  EXPECT_EQ(uri.rfind(prefix, 0), 0u);
  const std::string bytes = DecodeBase64(uri.substr(prefix.size()));
  EXPECT_EQ(bytes.size(), gltf["buffers"][0]["byteLength"].get<size_t>());
  for (const auto& view : gltf["bufferViews"]) {
    EXPECT_LT(view["buffer"].get<size_t>(), size("buffers"));
    EXPECT_LE(view["byteOffset"].get<size_t>() + view["byteLength"].get<size_t>(), bytes.size());
  }
  for (const auto& accessor : gltf["accessors"]) {
    const size_t view = accessor["bufferView"];
    if (view >= size("bufferViews")) {
      ADD_FAILURE() << "bufferView " << view;
      continue;
    }
    const std::string type = accessor["type"];
    const size_t components = type == "VEC3" ? 3 : type == "VEC2" ? 2 : 1;
    const size_t bytes_each = accessor["componentType"] == 5126 ? 4 : 2;
    EXPECT_LE(accessor["count"].get<size_t>() * components * bytes_each,
              gltf["bufferViews"][view]["byteLength"].get<size_t>());
  }
  for (const auto& mesh : gltf["meshes"]) {
    for (const auto& primitive : mesh["primitives"]) {
      for (const auto& [name, accessor] : primitive["attributes"].items()) {
        EXPECT_LT(accessor.get<size_t>(), size("accessors")) << name;
      }
      const nlohmann::json& position =
          gltf["accessors"][primitive["attributes"]["POSITION"].get<size_t>()];
      EXPECT_TRUE(position.contains("min") && position.contains("max"));
      EXPECT_LT(primitive["indices"].get<size_t>(), size("accessors"));
      EXPECT_LT(primitive["material"].get<size_t>(), size("materials"));
      // Every index names a vertex.
      const nlohmann::json& indices = gltf["accessors"][primitive["indices"].get<size_t>()];
      const nlohmann::json& view = gltf["bufferViews"][indices["bufferView"].get<size_t>()];
      for (size_t k = 0; k < indices["count"].get<size_t>(); ++k) {
        const size_t at = view["byteOffset"].get<size_t>() + 2 * k;
        const size_t index = static_cast<uint8_t>(bytes[at]) | static_cast<uint8_t>(bytes[at + 1])
                                                                   << 8;
        EXPECT_LT(index, position["count"].get<size_t>());
      }
    }
  }
  for (const auto& node : gltf["nodes"]) EXPECT_LT(node["mesh"].get<size_t>(), size("meshes"));
  for (const auto& scene : gltf["scenes"]) {
    for (const auto& node : scene["nodes"]) EXPECT_LT(node.get<size_t>(), size("nodes"));
  }
  EXPECT_LT(gltf["scene"].get<size_t>(), size("scenes"));
  for (const auto& texture : gltf["textures"]) {
    EXPECT_LT(texture["source"].get<size_t>(), size("images"));
    EXPECT_LT(texture["sampler"].get<size_t>(), size("samplers"));
  }
  return bytes;
}

TEST(ExportGltf, MapsAreTexturesOnAPreviewQuad) {
  const ExportTextures textures{"a.kd.png", "a.ks.png", 64, 32};
  const ExportResult result = ExportGltf(Plain(), Options(), &textures);
  const nlohmann::json gltf = nlohmann::json::parse(result.text);
  const std::string bytes = ExpectValidGltf(gltf);
  const nlohmann::json& material = gltf["materials"][0];
  const nlohmann::json& pbr = material["pbrMetallicRoughness"];
  // The texture is kd itself: the factor that multiplies it is 1.
  EXPECT_EQ(pbr["baseColorFactor"], nlohmann::json({1.0, 1.0, 1.0, 1.0}));
  const size_t kd = pbr["baseColorTexture"]["index"];
  const nlohmann::json& specular = material["extensions"]["KHR_materials_specular"];
  const size_t ks = specular["specularColorTexture"]["index"];
  EXPECT_EQ(gltf["images"][gltf["textures"][kd]["source"].get<size_t>()]["uri"], "a.kd.png");
  EXPECT_EQ(gltf["images"][gltf["textures"][ks]["source"].get<size_t>()]["uri"], "a.ks.png");
  EXPECT_EQ(gltf["extensionsUsed"], nlohmann::json({"KHR_materials_specular"}));
  EXPECT_TRUE(HasWarning(result, "specularColorTexture"));
  EXPECT_FALSE(HasWarning(result, "ks = "));  // not dropped
  // The quad has the maps' aspect (64 × 32), and the image's top row (v = 0) at its top edge.
  const nlohmann::json& primitive = gltf["meshes"][0]["primitives"][0];
  const nlohmann::json& position =
      gltf["accessors"][primitive["attributes"]["POSITION"].get<size_t>()];
  EXPECT_EQ(position["max"], nlohmann::json({0.5, 0.25, 0.0}));
  EXPECT_EQ(position["min"], nlohmann::json({-0.5, -0.25, 0.0}));
  const size_t uv_offset =
      gltf["bufferViews"]
          [gltf["accessors"][primitive["attributes"]["TEXCOORD_0"].get<size_t>()]["bufferView"]
               .get<size_t>()]["byteOffset"];
  const size_t position_offset =
      gltf["bufferViews"][position["bufferView"].get<size_t>()]["byteOffset"];
  for (int k = 0; k < 4; ++k) {
    const float x = FloatAt(bytes, position_offset + 12 * k),
                y = FloatAt(bytes, position_offset + 12 * k + 4);
    const float u = FloatAt(bytes, uv_offset + 8 * k), v = FloatAt(bytes, uv_offset + 8 * k + 4);
    EXPECT_EQ(u, x > 0 ? 1.0f : 0.0f) << k;
    EXPECT_EQ(v, y > 0 ? 0.0f : 1.0f) << k;
  }

  // kd alone: no specular extension, and ks is dropped as for a uniform material.
  const ExportTextures kd_only{"a.kd.png", "", 8, 8};
  const ExportResult diffuse = ExportGltf(Plain(), Options(), &kd_only);
  const nlohmann::json plain = nlohmann::json::parse(diffuse.text);
  ExpectValidGltf(plain);
  EXPECT_FALSE(plain.contains("extensionsUsed"));
  EXPECT_FALSE(plain["materials"][0].contains("extensions"));
  EXPECT_EQ(plain["images"].size(), 1u);
  EXPECT_TRUE(HasWarning(diffuse, "no specular colour"));
}

TEST(ExportMtl, MapsAndThePreviewObj) {
  const ExportTextures textures{"a.kd.png", "a.ks.png", 64, 32};
  const std::string mtl = ExportMtl(Plain(), Options(), &textures).text;
  for (const char* line :
       {"\nmap_Kd a.kd.png\n", "\nmap_Ks a.ks.png\n", "\nKd 1 1 1\n", "\nKs 1 1 1\n"}) {
    EXPECT_NE(mtl.find(line), std::string::npos) << line << mtl;
  }
  // A constant attenuation folded into the colours is the textures' factor.
  const std::string folded =
      ExportMtl(MakeMaterial(40.0, Attenuation{2.0, 0.0, 0.0}), Options(), &textures).text;
  EXPECT_NE(folded.find("\nKd 0.5 0.5 0.5\n"), std::string::npos) << folded;
  const std::string obj = ExportPreviewObj(textures, "a.mtl", Options());
  EXPECT_NE(obj.find("\nmtllib a.mtl\n"), std::string::npos) << obj;
  EXPECT_NE(obj.find("\nusemtl shiny\n"), std::string::npos) << obj;
  std::istringstream lines(obj);
  std::string line;
  std::vector<std::array<float, 3>> v;
  std::vector<std::array<float, 2>> vt;
  int faces = 0;
  while (std::getline(lines, line)) {
    std::istringstream in(line);
    std::string key;
    in >> key;
    if (key == "v") {
      std::array<float, 3> p;
      in >> p[0] >> p[1] >> p[2];
      v.push_back(p);
    } else if (key == "vt") {
      std::array<float, 2> t;
      in >> t[0] >> t[1];
      vt.push_back(t);
    } else if (key == "f") {
      ++faces;
      std::string corner;
      while (in >> corner) {
        const int vertex = std::stoi(corner), uv = std::stoi(corner.substr(corner.find('/') + 1));
        ASSERT_GE(vertex, 1);
        ASSERT_LE(vertex, static_cast<int>(v.size()));
        ASSERT_EQ(uv, vertex);
      }
    }
  }
  ASSERT_EQ(v.size(), 4u);
  ASSERT_EQ(vt.size(), 4u);
  EXPECT_EQ(faces, 2);
  // OBJ's v runs up: the top edge (y > 0) shows the image's top row at v = 1.
  for (size_t k = 0; k < 4; ++k) {
    EXPECT_EQ(vt[k][0], v[k][0] > 0 ? 1.0f : 0.0f) << k;
    EXPECT_EQ(vt[k][1], v[k][1] > 0 ? 1.0f : 0.0f) << k;
  }
}

}  // namespace
}  // namespace phongfit

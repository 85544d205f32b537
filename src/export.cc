#include "phongfit/core/export.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "phongfit/core/material_io.h"
#include "phongfit/core/normalized_blinn_phong.h"
#include "util/format.h"

namespace phongfit {
namespace {

// The shortest decimal that reads back to the same float: GL takes floats.
std::string FormatGlFloat(double x) {
  std::string text = FormatShortest(static_cast<float>(x));
  // "1f" is not a C literal: a float literal needs a '.' or an exponent.
  if (text.find_first_of(".e") == std::string::npos) text += ".0";
  return text + "f";
}

std::string FormatRgb(const Rgb& rgb) {
  return FormatShortest(rgb[0]) + " " + FormatShortest(rgb[1]) + " " + FormatShortest(rgb[2]);
}

bool IsUnitAttenuation(const Attenuation& att) {
  return att.constant == 1.0 && att.linear == 0.0 && att.quadratic == 0.0;
}

// Where b = c = 0 the attenuation is the constant 1/a: folding it into kd and ks is exact, and
// formats without attenuation then render the fit as it is. Returns the note saying so, or "".
std::string FoldConstantAttenuation(Material* m) {
  Attenuation& att = m->attenuation;
  if (att.linear != 0.0 || att.quadratic != 0.0 || att.constant == 1.0) return "";
  for (int c = 0; c < 3; ++c) {
    m->kd[c] /= att.constant;
    m->ks[c] /= att.constant;
  }
  const std::string note = "the fitted attenuation is the constant 1/" +
                           FormatShortest(att.constant) +
                           ", folded into the diffuse and specular "
                           "colours (exact)";
  att = Attenuation{};
  return note;
}

std::string AttenuationText(const Attenuation& att) {
  return "1/(a + b*d + c*d^2) with a = " + FormatShortest(att.constant) +
         ", b = " + FormatShortest(att.linear) + ", c = " + FormatShortest(att.quadratic);
}

// A normalised Blinn-Phong fit, for formats that know only Blinn-Phong: at a fixed s its
// normalisation (s + 8)/(8π) is a constant factor of ks, so the plain Blinn-Phong material with
// that factor in ks renders the same values. Returns the note saying so, or "".
std::string NormalisationFoldedIntoKs(Material* m) {
  if (m->model != ShadingModel::kNormalizedBlinnPhong) return "";
  const double factor = NormalizedBlinnPhongModel::Normalisation(m->shininess);
  *m = NormalizedBlinnPhongModel::ToBlinnPhong(*m);
  return "the normalized Blinn-Phong lobe's factor (s + 8)/(8 pi) = " + FormatShortest(factor) +
         " is folded into the specular colour (exact)";
}

// A Phong (R·V) fit exported to a format whose highlight uses the half vector (N·H).
void WarnIfPhong(const Material& m, std::string_view format, std::vector<std::string>* warnings) {
  if (m.model != ShadingModel::kPhong) return;
  warnings->push_back(
      "the fit is Phong (R.V) but " + std::string(format) +
      " uses the half vector (N.H): the same exponent gives a wider highlight (about 4x the "
      "exponent matches its width near the mirror direction); refit with FitData::model = "
      "ShadingModel::kBlinnPhong "
      "for a faithful export");
}

// One warning per colour with a component above 1, which many readers clamp.
void WarnAboveOne(const Rgb& rgb, std::string_view name, std::string_view why,
                  std::vector<std::string>* warnings) {
  const double max = std::max({rgb[0], rgb[1], rgb[2]});
  if (max <= 1.0) return;
  warnings->push_back(std::string(name) + " = " + FormatRgb(rgb) +
                      " has a component above 1: " + std::string(why));
}

bool IsIdentifier(std::string_view name) {
  if (name.empty() || std::isdigit(static_cast<unsigned char>(name[0]))) return false;
  return std::all_of(name.begin(), name.end(), [](char ch) {
    return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_';
  });
}

}  // namespace

std::string_view ToString(ExportFormat format) {
  switch (format) {
    case ExportFormat::kGl:
      return "gl";
    case ExportFormat::kGltf:
      return "gltf";
    case ExportFormat::kMtl:
      break;
  }
  return "mtl";
}

std::optional<ExportFormat> ParseExportFormat(std::string_view name) {
  if (name == "mtl") return ExportFormat::kMtl;
  if (name == "gl") return ExportFormat::kGl;
  if (name == "gltf") return ExportFormat::kGltf;
  return std::nullopt;
}

std::string_view FileExtension(ExportFormat format) {
  switch (format) {
    case ExportFormat::kGl:
      return ".gl.h";
    case ExportFormat::kGltf:
      return ".gltf";
    case ExportFormat::kMtl:
      break;
  }
  return ".mtl";
}

bool ExportOptions::Check(std::vector<std::string>* errors) const {
  const size_t before = errors->size();
  if (!IsIdentifier(name)) {
    errors->push_back("ExportOptions::name = '" + name +
                      "': use letters, digits and '_', not starting with a digit (it names the "
                      "MTL material and the GL functions)");
  }
  if (generator.find_first_of("\n\r") != std::string::npos ||
      generator.find("*/") != std::string::npos) {
    errors->push_back("generator: must be one line without '*/'");
  }
  return errors->size() == before;
}

double ShininessToRoughness(double shininess) {
  // s < 0 has no Beckmann counterpart; 0 is the widest lobe, r = 1.
  return std::pow(2.0 / (std::max(shininess, 0.0) + 2.0), 0.25);
}

double RoughnessToShininess(double roughness) {
  const double alpha = roughness * roughness;
  return 2.0 / (alpha * alpha) - 2.0;
}

ExportResult ExportMtl(const Material& material, const ExportOptions& options) {
  Material m = material;
  const std::string normalised = NormalisationFoldedIntoKs(&m);
  const std::string folded = FoldConstantAttenuation(&m);
  ExportResult result;
  std::vector<std::string>& warnings = result.warnings;
  WarnIfPhong(m, "MTL", &warnings);
  if (!IsUnitAttenuation(m.attenuation)) {
    warnings.push_back("MTL has no light attenuation: the fitted " +
                       AttenuationText(m.attenuation) +
                       " is dropped (Kd and Ks are the colours at f_att = 1); give the "
                       "renderer's lights that falloff");
  }
  if (m.shininess > kMtlMaxShininess) {
    warnings.push_back("Ns = " + FormatShortest(m.shininess) +
                       " is above 1000, where many MTL readers clamp it (written unclamped)");
  }
  const char* clamp_why = "many MTL readers clamp colours to [0, 1] (written unclamped)";
  WarnAboveOne(m.ka, "Ka", clamp_why, &warnings);
  WarnAboveOne(m.kd, "Kd", clamp_why, &warnings);
  WarnAboveOne(m.ks, "Ks", clamp_why, &warnings);

  std::ostringstream out;
  out << "# " << options.name << ": " << ToString(material.model) << " material ("
      << options.generator << ")\n"
      << "# MTL illum 2: color = Ka*Ia + sum_j (Kd*(N.L_j) + Ks*(N.H_j)^Ns)*I_j. Its highlight\n"
      << "# is not gated by N.L (a light behind the surface can still add Ks) and it has no\n"
      << "# light attenuation.\n";
  if (!normalised.empty()) out << "# note: " << normalised << "\n";
  if (!folded.empty()) out << "# note: " << folded << "\n";
  for (const std::string& w : warnings) out << "# warning: " << w << "\n";
  out << "newmtl " << options.name << "\n"
      << "Ka " << FormatRgb(m.ka) << "\n"
      << "Kd " << FormatRgb(m.kd) << "\n"
      << "Ks " << FormatRgb(m.ks) << "\n"
      << "Ns " << FormatShortest(m.shininess) << "\n"
      << "illum 2\n";
  result.text = out.str();
  return result;
}

ExportResult ExportGl(const Material& material, const ExportOptions& options) {
  Material m = material;
  const std::string normalised = NormalisationFoldedIntoKs(&m);
  ExportResult result;
  std::vector<std::string>& warnings = result.warnings;
  WarnIfPhong(m, "OpenGL", &warnings);
  // glMaterialf rejects GL_SHININESS outside [0, 128] (GL_INVALID_VALUE, the call is ignored),
  // so the nearest value it accepts is written.
  const double shininess = std::min(m.shininess, kGlMaxShininess);
  if (m.shininess > kGlMaxShininess) {
    warnings.push_back("GL_SHININESS is limited to [0, 128]: the fitted " +
                       FormatShortest(m.shininess) +
                       " is clamped to 128, a wider highlight (use a shader for more)");
  }

  auto rgba = [](const Rgb& rgb) {
    return "{" + FormatGlFloat(rgb[0]) + ", " + FormatGlFloat(rgb[1]) + ", " +
           FormatGlFloat(rgb[2]) + ", 1.0f}";
  };
  const std::string& name = options.name;
  std::ostringstream out;
  out << "/* " << name << ": " << ToString(material.model)
      << " material for OpenGL 1.x fixed-function lighting (" << options.generator << ").\n"
      << " *\n";
  if (!normalised.empty()) out << " * note: " << normalised << "\n";
  for (const std::string& w : warnings) out << " * warning: " << w << "\n";
  if (!warnings.empty() || !normalised.empty()) out << " *\n";
  out << " * The model's ambient term is ka*La, La the scene's ambient light, not attenuated: "
         "give\n"
      << " * La to GL_LIGHT_MODEL_AMBIENT and set each light's GL_AMBIENT to 0 (GL attenuates a\n"
      << " * light's own ambient term). A fit whose viewer is a point, not a direction, needs\n"
      << " * GL_LIGHT_MODEL_LOCAL_VIEWER = GL_TRUE. */\n"
      << "static void " << name << "_material(GLenum face) {\n"
      << "  static const GLfloat ambient[4] = " << rgba(m.ka) << ";\n"
      << "  static const GLfloat diffuse[4] = " << rgba(m.kd) << ";\n"
      << "  static const GLfloat specular[4] = " << rgba(m.ks) << ";\n"
      << "  glMaterialfv(face, GL_AMBIENT, ambient);\n"
      << "  glMaterialfv(face, GL_DIFFUSE, diffuse);\n"
      << "  glMaterialfv(face, GL_SPECULAR, specular);\n"
      << "  glMaterialf(face, GL_SHININESS, " << FormatGlFloat(shininess) << ");\n"
      << "}\n"
      << "\n"
      << "/* The fitted attenuation 1/(a + b*d + c*d^2): OpenGL keeps it per light, so call this\n"
      << " * for every point light (directional lights ignore it). */\n"
      << "static void " << name << "_attenuation(GLenum light) {\n"
      << "  glLightf(light, GL_CONSTANT_ATTENUATION, " << FormatGlFloat(m.attenuation.constant)
      << ");\n"
      << "  glLightf(light, GL_LINEAR_ATTENUATION, " << FormatGlFloat(m.attenuation.linear)
      << ");\n"
      << "  glLightf(light, GL_QUADRATIC_ATTENUATION, " << FormatGlFloat(m.attenuation.quadratic)
      << ");\n"
      << "}\n";
  result.text = out.str();
  return result;
}

ExportResult ExportGltf(const Material& material, const ExportOptions& options) {
  Material m = material;
  const std::string folded = FoldConstantAttenuation(&m);
  ExportResult result;
  std::vector<std::string>& warnings = result.warnings;
  WarnIfPhong(m, "glTF's roughness mapping", &warnings);
  if (!IsUnitAttenuation(m.attenuation)) {
    warnings.push_back(
        "glTF materials have no attenuation (KHR_lights_punctual lights fall off "
        "as 1/d^2): the fitted " +
        AttenuationText(m.attenuation) + " is dropped");
  }
  if (std::max({m.ka[0], m.ka[1], m.ka[2]}) > 0.0) {
    warnings.push_back("glTF has no ambient reflectance: ka = " + FormatRgb(m.ka) +
                       " is dropped (kept in extras.phongfit.material)");
  }
  if (std::max({m.ks[0], m.ks[1], m.ks[2]}) > 0.0) {
    warnings.push_back(
        "glTF's metallic-roughness model has no specular colour: ks = " + FormatRgb(m.ks) +
        " is dropped (a dielectric reflects F0 = 0.04; kept in extras.phongfit.material)");
  }
  // The schema limits baseColorFactor to [0, 1].
  Rgb base;
  for (int c = 0; c < 3; ++c) base[c] = std::clamp(m.kd[c], 0.0, 1.0);
  if (base != m.kd) {
    warnings.push_back("kd = " + FormatRgb(m.kd) +
                       " has a component above 1: baseColorFactor is clamped to [0, 1]");
  }
  const double roughness = ShininessToRoughness(m.shininess);

  nlohmann::json extras;
  extras["material"] = MaterialToJson(material);  // as material.json: nothing the fit found is lost
  extras["roughness_from_shininess"] =
      "roughness = (2/(shininess + 2))^(1/4): Blinn-Phong s = 2/alpha^2 - 2 (Walter et al., "
      "EGSR 2007, sec. 5.2) with alpha = roughness^2 (glTF 2.0, Appendix B)";
  if (!folded.empty()) extras["note"] = folded;
  extras["warnings"] = warnings;
  nlohmann::json gltf;
  gltf["asset"] = {{"version", "2.0"}, {"generator", options.generator}};
  nlohmann::json gltf_material;
  gltf_material["name"] = options.name;
  gltf_material["pbrMetallicRoughness"] = {{"baseColorFactor", {base[0], base[1], base[2], 1.0}},
                                           {"metallicFactor", 0.0},
                                           {"roughnessFactor", roughness}};
  gltf_material["extras"] = {{"phongfit", extras}};
  gltf["materials"] = nlohmann::json::array({gltf_material});
  result.text = gltf.dump(2) + "\n";
  return result;
}

ExportResult ExportMaterial(const Material& material, ExportFormat format,
                            const ExportOptions& options) {
  switch (format) {
    case ExportFormat::kGl:
      return ExportGl(material, options);
    case ExportFormat::kGltf:
      return ExportGltf(material, options);
    case ExportFormat::kMtl:
      break;
  }
  return ExportMtl(material, options);
}

}  // namespace phongfit

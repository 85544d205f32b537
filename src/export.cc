#include "phongfit/core/export.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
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

// The factor that multiplies a texture so that it renders as the fit: what the export folded into
// the shared colour (1/a of a constant attenuation, the normalised lobe's factor), `folded` the
// shared colour after folding and `fitted` before (1 where it is 0).
double FoldedFactor(const Rgb& folded, const Rgb& fitted) {
  for (int c = 0; c < 3; ++c) {
    if (fitted[c] != 0.0) return folded[c] / fitted[c];
  }
  return 1.0;
}

bool HasKdTexture(const ExportTextures* textures) {
  return textures != nullptr && !textures->kd.empty();
}
bool HasKsTexture(const ExportTextures* textures) {
  return textures != nullptr && !textures->ks.empty();
}
bool HasShininessTexture(const ExportTextures* textures) {
  return textures != nullptr && !textures->shininess.empty();
}
bool HasRoughnessTexture(const ExportTextures* textures) {
  return textures != nullptr && !textures->roughness.empty();
}

// RFC 4648 base64, for the glTF buffer's data URI.
std::string Base64(const std::string& bytes) {
  static constexpr char kDigits[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    uint32_t group = static_cast<uint8_t>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) group |= static_cast<uint8_t>(bytes[i + 1]) << 8;
    if (i + 2 < bytes.size()) group |= static_cast<uint8_t>(bytes[i + 2]);
    out += kDigits[(group >> 18) & 63];
    out += kDigits[(group >> 12) & 63];
    out += i + 1 < bytes.size() ? kDigits[(group >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kDigits[group & 63] : '=';
  }
  return out;
}

// glTF buffers are little-endian, whatever the host.
void AppendLittleEndian(uint32_t word, std::string* out) {
  for (int k = 0; k < 4; ++k) out->push_back(static_cast<char>((word >> (8 * k)) & 0xff));
}
void AppendFloat(float x, std::string* out) {
  uint32_t word;
  std::memcpy(&word, &x, sizeof(word));
  AppendLittleEndian(word, out);
}

// The textures' mesh as glTF: one buffer (a data URI: no file beside the .gltf but the textures)
// with positions, normals (where the mesh has them), UVs and indices, their views and accessors,
// a mesh of one primitive with `material`, and the node and scene that show it.
void AddTexturedMesh(const ExportMesh& mesh, const std::string& name, nlohmann::json* gltf) {
  constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;
  constexpr int kFloat = 5126, kUnsignedInt = 5125;
  std::string bytes;
  nlohmann::json views = nlohmann::json::array(), accessors = nlohmann::json::array();
  nlohmann::json attributes = nlohmann::json::object();
  // The array written to the buffer from `offset` on as a view of it (4-byte components: every
  // offset stays aligned) and an accessor of `count` elements of `type`.
  auto add_view = [&](size_t offset, const char* attribute, size_t count, const char* type,
                      int component, int target) {
    views.push_back({{"buffer", 0},
                     {"byteOffset", offset},
                     {"byteLength", bytes.size() - offset},
                     {"target", target}});
    if (attribute != nullptr) attributes[attribute] = accessors.size();
    accessors.push_back({{"bufferView", views.size() - 1},
                         {"componentType", component},
                         {"count", count},
                         {"type", type}});
  };
  std::array<float, 3> min{}, max{};
  for (size_t i = 0; i < mesh.position.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      const float x = mesh.position[i][k];
      AppendFloat(x, &bytes);
      min[k] = i == 0 ? x : std::min(min[k], x);
      max[k] = i == 0 ? x : std::max(max[k], x);
    }
  }
  add_view(0, "POSITION", mesh.position.size(), "VEC3", kFloat, kArrayBuffer);
  // POSITION must carry its bounds (glTF 2.0, 3.6.2.4).
  accessors.back()["min"] = min;
  accessors.back()["max"] = max;
  if (!mesh.normal.empty()) {
    const size_t offset = bytes.size();
    for (const auto& n : mesh.normal) {
      for (float x : n) AppendFloat(x, &bytes);
    }
    add_view(offset, "NORMAL", mesh.normal.size(), "VEC3", kFloat, kArrayBuffer);
  }
  size_t offset = bytes.size();
  for (const auto& uv : mesh.uv) {
    for (float x : uv) AppendFloat(x, &bytes);
  }
  add_view(offset, "TEXCOORD_0", mesh.uv.size(), "VEC2", kFloat, kArrayBuffer);
  offset = bytes.size();
  for (const auto& t : mesh.triangle) {
    for (uint32_t i : t) AppendLittleEndian(i, &bytes);
  }
  add_view(offset, nullptr, 3 * mesh.triangle.size(), "SCALAR", kUnsignedInt, kElementArrayBuffer);
  (*gltf)["buffers"] = {{{"byteLength", bytes.size()},
                         {"uri", "data:application/octet-stream;base64," + Base64(bytes)}}};
  (*gltf)["bufferViews"] = views;
  (*gltf)["accessors"] = accessors;
  (*gltf)["meshes"] = {
      {{"name", name},
       {"primitives",
        {{{"attributes", attributes}, {"indices", accessors.size() - 1}, {"material", 0}}}}}};
  (*gltf)["nodes"] = {{{"name", name}, {"mesh", 0}}};
  (*gltf)["scenes"] = {{{"nodes", {0}}}};
  (*gltf)["scene"] = 0;
}

// The mesh the textures go on: the caller's, or the preview quad, made in `quad`.
const ExportMesh& MeshOf(const ExportTextures& textures, ExportMesh* quad) {
  if (textures.mesh != nullptr) return *textures.mesh;
  *quad = MakePreviewQuad(textures.width, textures.height);
  return *quad;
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

ExportMesh MakePreviewQuad(int width, int height) {
  const double longer = std::max({width, height, 1});
  const float x = static_cast<float>(0.5 * width / longer),
              y = static_cast<float>(0.5 * height / longer);
  ExportMesh quad;
  quad.description = "the maps' " + std::to_string(width) + "x" + std::to_string(height) +
                     " pixel grid as one quad";
  quad.position = {{-x, -y, 0.0f}, {x, -y, 0.0f}, {x, y, 0.0f}, {-x, y, 0.0f}};
  quad.normal.assign(4, {0.0f, 0.0f, 1.0f});
  quad.uv = {{0.0f, 1.0f}, {1.0f, 1.0f}, {1.0f, 0.0f}, {0.0f, 0.0f}};
  quad.triangle = {{0, 1, 2}, {0, 2, 3}};
  return quad;
}

std::string ExportPreviewObj(const ExportTextures& textures, const std::string& mtl_file,
                             const ExportOptions& options) {
  ExportMesh quad;
  const ExportMesh& mesh = MeshOf(textures, &quad);
  std::ostringstream out;
  out << "# " << options.name << ": the mesh of a material with maps (" << options.generator
      << "):\n# " << mesh.description << ", textured by " << mtl_file << "\n"
      << "mtllib " << mtl_file << "\n";
  for (const auto& p : mesh.position) {
    out << "v " << FormatShortest(p[0]) << " " << FormatShortest(p[1]) << " "
        << FormatShortest(p[2]) << "\n";
  }
  // OBJ's v runs up from the image's bottom row.
  for (const auto& uv : mesh.uv) {
    out << "vt " << FormatShortest(uv[0]) << " " << FormatShortest(1.0f - uv[1]) << "\n";
  }
  for (const auto& n : mesh.normal) {
    out << "vn " << FormatShortest(n[0]) << " " << FormatShortest(n[1]) << " "
        << FormatShortest(n[2]) << "\n";
  }
  out << "usemtl " << options.name << "\n";
  const bool normals = !mesh.normal.empty();
  for (const auto& t : mesh.triangle) {
    out << "f";
    for (uint32_t i : t) {
      // OBJ counts from 1; every vertex has its own UV (and normal).
      const std::string k = std::to_string(i + 1);
      out << " " << k << "/" << k;
      if (normals) out << "/" << k;
    }
    out << "\n";
  }
  return out.str();
}

ExportResult ExportMtl(const Material& material, const ExportOptions& options,
                       const ExportTextures* textures) {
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
  // A mapped colour is the texture times Kd (Ks): the factor is what the export folded in.
  const bool kd_map = HasKdTexture(textures), ks_map = HasKsTexture(textures);
  const double kd_factor = FoldedFactor(m.kd, material.kd),
               ks_factor = FoldedFactor(m.ks, material.ks);
  const Rgb kd = kd_map ? Rgb{kd_factor, kd_factor, kd_factor} : m.kd;
  const Rgb ks = ks_map ? Rgb{ks_factor, ks_factor, ks_factor} : m.ks;
  WarnAboveOne(m.ka, "Ka", clamp_why, &warnings);
  WarnAboveOne(kd, "Kd", clamp_why, &warnings);
  WarnAboveOne(ks, "Ks", clamp_why, &warnings);

  std::ostringstream out;
  out << "# " << options.name << ": " << ToString(material.model) << " material ("
      << options.generator << ")\n"
      << "# MTL illum 2: color = Ka*Ia + sum_j (Kd*(N.L_j) + Ks*(N.H_j)^Ns)*I_j. Its highlight\n"
      << "# is not gated by N.L (a light behind the surface can still add Ks) and it has no\n"
      << "# light attenuation.\n";
  if (!normalised.empty()) out << "# note: " << normalised << "\n";
  if (!folded.empty()) out << "# note: " << folded << "\n";
  if (kd_map) {
    out << "# note: kd varies: map_Kd holds it, times Kd (the spec multiplies the two); the "
           "shared kd is "
        << FormatRgb(m.kd) << "\n";
  }
  if (ks_map) {
    out << "# note: ks varies: map_Ks holds it, times Ks; the shared ks is " << FormatRgb(m.ks)
        << "\n";
  }
  const bool ns_map = HasShininessTexture(textures);
  if (ns_map) {
    out << "# note: the shininess varies: map_Ns holds s/Ns (linear, 16-bit), times Ns; the "
           "shared s is "
        << FormatShortest(m.shininess) << "\n";
  }
  for (const std::string& w : warnings) out << "# warning: " << w << "\n";
  out << "newmtl " << options.name << "\n"
      << "Ka " << FormatRgb(m.ka) << "\n"
      << "Kd " << FormatRgb(kd) << "\n"
      << "Ks " << FormatRgb(ks) << "\n"
      << "Ns " << FormatShortest(ns_map ? textures->shininess_scale : m.shininess) << "\n"
      << "illum 2\n";
  if (kd_map) out << "map_Kd " << textures->kd << "\n";
  if (ks_map) out << "map_Ks " << textures->ks << "\n";
  if (ns_map) out << "map_Ns " << textures->shininess << "\n";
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

ExportResult ExportGltf(const Material& material, const ExportOptions& options,
                        const ExportTextures* textures) {
  const bool kd_map = HasKdTexture(textures), ks_map = HasKsTexture(textures);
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
  if (ks_map) {
    warnings.push_back(
        "ks per pixel is KHR_materials_specular's specularColorTexture, which glTF reads as the "
        "colour of a microfacet lobe's reflectance at normal incidence, not a Phong ks: the "
        "highlight's strength is not the fit's (the maps stay in the fit's OpenEXR files)");
  } else if (std::max({m.ks[0], m.ks[1], m.ks[2]}) > 0.0) {
    warnings.push_back(
        "glTF's metallic-roughness model has no specular colour: ks = " + FormatRgb(m.ks) +
        " is dropped (a dielectric reflects F0 = 0.04; kept in extras.phongfit.material)");
  }
  // The schema limits baseColorFactor to [0, 1].
  const double kd_factor = FoldedFactor(m.kd, material.kd);
  const Rgb kd = kd_map ? Rgb{kd_factor, kd_factor, kd_factor} : m.kd;
  Rgb base;
  for (int c = 0; c < 3; ++c) base[c] = std::clamp(kd[c], 0.0, 1.0);
  if (base != kd) {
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
  const bool roughness_map = HasRoughnessTexture(textures);
  if (textures != nullptr && (kd_map || ks_map || roughness_map)) {
    // The textures, in their order (kd, ks, roughness), each an image sampled linearly, clamped at
    // the edges of the preview quad or repeated over the scene's mesh (ExportMesh::repeat).
    nlohmann::json images = nlohmann::json::array(), texture_list = nlohmann::json::array();
    for (const std::string* file : {&textures->kd, &textures->ks, &textures->roughness}) {
      if (file->empty()) continue;
      images.push_back({{"uri", *file}});
      texture_list.push_back({{"source", texture_list.size()}, {"sampler", 0}});
    }
    constexpr int kLinear = 9729, kClampToEdge = 33071, kRepeat = 10497;
    ExportMesh quad;
    const ExportMesh& mesh = MeshOf(*textures, &quad);
    const int wrap = mesh.repeat ? kRepeat : kClampToEdge;
    gltf["images"] = images;
    gltf["textures"] = texture_list;
    gltf["samplers"] = {
        {{"magFilter", kLinear}, {"minFilter", kLinear}, {"wrapS", wrap}, {"wrapT", wrap}}};
    if (kd_map) gltf_material["pbrMetallicRoughness"]["baseColorTexture"] = {{"index", 0}};
    if (ks_map) {
      const double ks_factor = FoldedFactor(m.ks, material.ks);
      gltf_material["extensions"]["KHR_materials_specular"] = {
          {"specularColorTexture", {{"index", kd_map ? 1 : 0}}},
          {"specularColorFactor", {ks_factor, ks_factor, ks_factor}}};
      gltf["extensionsUsed"] = {"KHR_materials_specular"};
    }
    if (roughness_map) {
      // The texture's green channel is each pixel's roughness (ShininessToRoughness of its s),
      // times roughnessFactor.
      const int index = (kd_map ? 1 : 0) + (ks_map ? 1 : 0);
      gltf_material["pbrMetallicRoughness"]["metallicRoughnessTexture"] = {{"index", index}};
      gltf_material["pbrMetallicRoughness"]["roughnessFactor"] = 1.0;
    }
    extras["textures"] = {{"kd", textures->kd}, {"ks", textures->ks}};
    if (roughness_map) extras["textures"]["roughness"] = textures->roughness;
    AddTexturedMesh(mesh, options.name, &gltf);
  }
  gltf_material["extras"] = {{"phongfit", extras}};
  gltf["materials"] = nlohmann::json::array({gltf_material});
  result.text = gltf.dump(2) + "\n";
  return result;
}

ExportResult ExportMaterial(const Material& material, ExportFormat format,
                            const ExportOptions& options, const ExportTextures* textures) {
  switch (format) {
    case ExportFormat::kGl:
      return ExportGl(material, options);
    case ExportFormat::kGltf:
      return ExportGltf(material, options, textures);
    case ExportFormat::kMtl:
      break;
  }
  return ExportMtl(material, options, textures);
}

}  // namespace phongfit

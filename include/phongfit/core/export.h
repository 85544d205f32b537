// A fitted material in the formats renderers read: Wavefront MTL, OpenGL fixed-function calls and
// glTF 2.0. Each format holds less than the model (model.h) does, so each export returns, beside
// the text, the warnings that say where the file renders differently from the fit:
//
//  - MTL (illum 2): I = Ka·Ia + Σ_j Kd·(N·L_j)·I_j + Ks·(N·H_j)^Ns·I_j (the Alias|Wavefront File
//    Formats 4.2 spec). No attenuation, a half-vector highlight that is not gated by N·L, and
//    readers that clamp Ns to [0, 1000] and colours to [0, 1].
//  - OpenGL 1.x fixed function: Blinn-Phong with a per-light 1/(k_c + k_l·d + k_q·d²) and
//    GL_SHININESS limited to [0, 128] (glMaterialf rejects values outside it).
//  - glTF 2.0 metallic-roughness: a microfacet BRDF, so the highlight is mapped, not carried over:
//    the Blinn-Phong exponent s and the Beckmann width α are related by s = 2/α² − 2 (Walter,
//    Marschner, Li, Torrance, "Microfacet Models for Refraction through Rough Surfaces", EGSR 2007,
//    §5.2), and glTF's roughness r gives α = r² (glTF 2.0 specification, Appendix B), so
//    r = (2/(s + 2))^¼. The relation matches the lobes' widths, not their energy: ks has no
//    counterpart (a dielectric's F0 = 0.04) and is kept, with the whole material, in the glTF
//    material's extras.phongfit.material.
//
// A material whose kd or ks varies (material_maps.h) is exported with textures: the caller
// encodes them (image/material_maps_io.h, ExportWithMaps) and names them in ExportTextures; glTF
// then carries kd as baseColorTexture and ks as KHR_materials_specular's specularColorTexture, MTL
// as map_Kd and map_Ks, each on a mesh with UVs so that a viewer shows them (ExportPreviewObj for
// MTL, inside the glTF): the maps' pixel grid as one quad, or the scene's mesh for maps in its
// texture space.
//
// The functions are pure: Material in, text and warnings out; the caller writes the file.
#ifndef PHONGFIT_CORE_EXPORT_H_
#define PHONGFIT_CORE_EXPORT_H_

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "phongfit/core/model.h"

namespace phongfit {

enum class ExportFormat { kMtl, kGl, kGltf };

// "mtl", "gl", "gltf": the names used on the command line.
std::string_view ToString(ExportFormat format);
std::optional<ExportFormat> ParseExportFormat(std::string_view name);
// The file name ending of a format: ".mtl", ".gl.h", ".gltf".
std::string_view FileExtension(ExportFormat format);

struct ExportOptions {
  // The material's name (MTL newmtl, glTF material name, the GL functions' prefix): letters,
  // digits and '_' only, not starting with a digit, so that it is a valid C identifier and one
  // MTL token.
  std::string name = "phongfit";
  // Recorded in the output's header comment or glTF asset.generator.
  std::string generator = "phongfit";

  // Appends every problem to `errors`; returns true if there was none.
  bool Check(std::vector<std::string>* errors) const;
};

struct ExportResult {
  std::string text;
  // Where the exported material renders differently from the fit, one sentence each. Also in
  // `text` where the format has comments (MTL, GL) or extras (glTF).
  std::vector<std::string> warnings;
};

// The limits the formats put on the shininess.
constexpr double kMtlMaxShininess = 1000.0;  // the spec's "normally 0 to 1000"; readers clamp
constexpr double kGlMaxShininess = 128.0;    // GL_SHININESS outside [0, 128] is GL_INVALID_VALUE

// r = (2/(s + 2))^¼ and its inverse s = 2/r⁴ − 2 (see the file comment). s ≥ 0 maps into (0, 1].
double ShininessToRoughness(double shininess);
double RoughnessToShininess(double roughness);

// The mesh a material's textures are shown on: per vertex a position, a unit normal (empty:
// none, and a viewer shades the triangles flat) and a texture coordinate with (0, 0) at the
// image's top left (glTF's convention; OBJ's v runs the other way, ExportPreviewObj flips it);
// triangles of vertex indices, counter-clockwise seen from the side that faces out.
struct ExportMesh {
  std::string description;  // what it is, for the OBJ's comment
  std::vector<std::array<float, 3>> position;
  std::vector<std::array<float, 3>> normal;
  std::vector<std::array<float, 2>> uv;
  std::vector<std::array<uint32_t, 3>> triangle;
  // Texture coordinates outside [0, 1] repeat the texture (texture-space maps, as the fit reads
  // them: material_maps.h, TexelIndex); false: clamped to its edges (the preview quad).
  bool repeat = false;
};

// The preview mesh of pixel maps: the maps' pixel grid as a quad in the z = 0 plane facing +z,
// the longer side 1 long, centred on the origin, normals +z, the image's top row at the top.
// Counter-clockwise from the bottom left; two triangles (0, 1, 2) and (0, 2, 3).
ExportMesh MakePreviewQuad(int width, int height);

// The textures of a material with maps, as the exported file names them (relative to it): 8-bit
// sRGB PNGs of the maps' linear values clipped to [0, 1], `width` × `height` pixels, row 0 the
// top. An empty name: that colour is shared (the material's).
struct ExportTextures {
  std::string kd;
  std::string ks;
  int width = 0;
  int height = 0;
  // What they are shown on: for texture-space maps the scene's mesh (its UVs are the maps');
  // null: the preview quad (MakePreviewQuad).
  const ExportMesh* mesh = nullptr;
  // A varying shininess: for MTL a linear grey texture of s / shininess_scale (map_Ns, which
  // readers multiply by Ns = shininess_scale), for glTF a metallicRoughnessTexture whose green
  // channel is each pixel's roughness from its s (the uniform export's conversion,
  // ShininessToRoughness). Empty: s is shared.
  std::string shininess;
  double shininess_scale = 1.0;
  std::string roughness;
};

// `textures` (may be null: no maps) adds the maps to MTL and glTF; the OpenGL snippet has none.
ExportResult ExportMtl(const Material& material, const ExportOptions& options,
                       const ExportTextures* textures = nullptr);
ExportResult ExportGl(const Material& material, const ExportOptions& options);
ExportResult ExportGltf(const Material& material, const ExportOptions& options,
                        const ExportTextures* textures = nullptr);
ExportResult ExportMaterial(const Material& material, ExportFormat format,
                            const ExportOptions& options, const ExportTextures* textures = nullptr);

// The textures' mesh (ExportTextures::mesh, or the preview quad) as Wavefront OBJ, using
// `mtl_file` (the MTL beside it) and the material options.name.
std::string ExportPreviewObj(const ExportTextures& textures, const std::string& mtl_file,
                             const ExportOptions& options);

}  // namespace phongfit

#endif  // PHONGFIT_CORE_EXPORT_H_

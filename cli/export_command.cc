// phongfit export: writes a material.json as Wavefront MTL, an OpenGL snippet or glTF (export.h).
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "commands.h"
#include "file_util.h"
#include "phongfit/core/error.h"
#include "phongfit/core/export.h"
#include "phongfit/core/json_util.h"
#include "phongfit/core/material_io.h"
#include "phongfit/image/material_maps_io.h"
#include "phongfit/image/mesh.h"

#ifndef PHONGFIT_VERSION
#define PHONGFIT_VERSION "0.0.0"
#endif

namespace phongfit {
namespace {

struct ExportConfig {
  std::string material;
  std::string format = "mtl";
  std::string output = "-";
  bool quiet = false;
  std::string mesh;  // texture-space maps' mesh (OBJ or PLY with UVs); empty: a preview quad
  ExportOptions options;
};

// Why the fit that made `material` (material.json as fit writes it) is not usable; nullopt where
// it is, or where the file has no fit (a material written by hand). The reason is the file's
// fit.unusable_reason; a file from before that key names where to look.
std::optional<std::string> UnusableFit(const nlohmann::json& material) {
  const auto fit = material.find("fit");
  if (fit == material.end() || !fit->is_object()) return std::nullopt;
  const auto usable = fit->find("usable");
  if (usable == fit->end() || !usable->is_boolean() || usable->get<bool>()) return std::nullopt;
  const auto reason = fit->find("unusable_reason");
  if (reason != fit->end() && reason->is_string()) return reason->get<std::string>();
  return std::string("see its fit.warnings");
}

int RunExport(const ExportConfig& config) {
  ExportOptions options = config.options;
  options.generator = std::string("phongfit ") + PHONGFIT_VERSION;
  std::vector<std::string> errors;
  options.Check(&errors);
  if (!errors.empty()) throw InputError(JoinErrors(errors));
  const nlohmann::json json = ParseJsonFile(config.material);
  const Material material = MaterialFromJson(json, config.material);
  const std::optional<std::string> unusable = UnusableFit(json);
  // The maps it names (read here, so that they are inputs no texture may replace).
  const MaterialMaps maps = ReadMaterialMaps(config.material);
  // The mesh texture-space maps go on (their UVs are its).
  std::optional<TriangleMesh> mesh;
  if (!config.mesh.empty()) {
    NoteInput(config.mesh);
    if (maps.space != MapSpace::kTexels) {
      throw InputError("--mesh: " + config.material +
                       " has no texture-space maps (\"maps\": {\"space\": \"uv\"}) to put on it");
    }
    mesh = ReadMesh(config.mesh);
    if (!mesh->HasUvs()) {
      throw InputError("--mesh: " + config.mesh + ": the mesh has no UVs for the maps");
    }
  }
  OutputSet outputs;
  const std::vector<std::string> warnings =
      AddExport(material, *ParseExportFormat(config.format), options, config.output, "export (-o)",
                config.material, ExportFlags(), &outputs, &maps, mesh ? &*mesh : nullptr);
  outputs.Commit();
  if (!config.quiet) {
    // Exported as asked (the file is the user's), but not without a word: its values may be far
    // from the material's.
    if (unusable) {
      std::fprintf(stderr,
                   "phongfit: warning: %s: the fit that made this material is not usable (%s): "
                   "its values may be far from the material's\n",
                   config.material.c_str(), unusable->c_str());
    }
    for (const std::string& line : warnings) std::fprintf(stderr, "%s\n", line.c_str());
  }
  return kExitOk;
}

}  // namespace

std::vector<std::string> AddExport(const Material& material, ExportFormat format,
                                   const ExportOptions& options,
                                   const std::filesystem::path& output, const std::string& role,
                                   const std::string& label, const FlagTable& flags,
                                   OutputSet* outputs, const MaterialMaps* maps,
                                   const TriangleMesh* mesh) {
  ExportResult result;
  if (maps != nullptr && !maps->empty()) {
    if (output == "-") {
      throw InputError(label + ": the material varies per pixel: its " +
                       std::string(ToString(format)) +
                       " export writes textures beside the output: give -o FILE");
    }
    TexturedExport textured = ExportWithMaps(material, *maps, format, options, output, mesh);
    for (const MapFile& file : textured.files) {
      const std::string what = file.name == "obj" ? "preview mesh" : file.name + " texture";
      outputs->Add(
          file.path, [&](std::ostream& out) { out << file.bytes; }, what + " of the " + role);
    }
    result = std::move(textured.result);
  } else {
    result = ExportMaterial(material, format, options);
  }
  // By value: standard output ("-") is written at Commit, after this returns.
  outputs->Add(
      output, [text = result.text](std::ostream& out) { out << text; }, role);
  std::vector<std::string> lines;
  for (const std::string& warning : result.warnings) {
    lines.push_back("phongfit: warning: " + label + ": " + std::string(ToString(format)) + ": " +
                    ToFlags(warning, flags));
  }
  return lines;
}

Command AddExportCommand(CLI::App& parent) {
  auto config_ptr = std::make_shared<ExportConfig>();
  ExportConfig& config = *config_ptr;
  CLI::App* cmd = parent.add_subcommand(
      "export",
      "Write a material as Wavefront MTL, OpenGL fixed-function calls or glTF (a material with "
      "maps: its textures and a preview mesh beside the output)");
  cmd->add_option("material", config.material, "material.json (as fit writes it)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("-f,--format", config.format,
                  "mtl (Ka Kd Ks Ns, illum 2), gl (a C snippet of glMaterial/glLight calls) or "
                  "gltf (metallic-roughness, roughness from the shininess)")
      ->check(CLI::IsMember({"mtl", "gl", "gltf"}))
      ->capture_default_str();
  cmd->add_option("-o,--output", config.output, "file to write (- for standard output)")
      ->capture_default_str();
  cmd->add_option("--name", config.options.name,
                  "material name (MTL newmtl, glTF name, prefix of the GL functions)")
      ->capture_default_str();
  cmd->add_option("--mesh", config.mesh,
                  "texture-space maps (fit --vary --map-size): the mesh whose UVs they are in "
                  "(OBJ or PLY), written with them in place of the preview quad")
      ->check(CLI::ExistingFile);
  cmd->add_flag("-q,--quiet", config.quiet,
                "no warnings on standard error (they stay in the file's comments)");
  return {cmd, [config_ptr] { return RunExport(*config_ptr); }, &ExportFlags()};
}

}  // namespace phongfit

// phongfit import diligent DIR -o scene.json: writes an image scene for a DiLiGenT object
// directory (diligent.h); the scene names the images by path and copies none: it writes only the
// normal map converted from normal_gt.txt.
#include <cstdio>
#include <memory>
#include <string>

#include "commands.h"
#include "file_util.h"
#include "phongfit/core/error.h"
#include "phongfit/image/diligent.h"
#include "phongfit/image/image_io.h"

namespace phongfit {
namespace {

struct ImportConfig {
  std::string format = "diligent";
  std::string dir;
  std::string output;
  std::string views = "all";
  std::string geometry;  // "" : the data set's normals where it has them (diligent.h)
  std::string normals_out;
  std::string normals_file;  // "" : normal_gt.txt
};

int RunImport(const ImportConfig& config) {
  DiligentImportOptions options;
  options.views = config.views == "odd"    ? DiligentImportOptions::Views::kOdd
                  : config.views == "even" ? DiligentImportOptions::Views::kEven
                                           : DiligentImportOptions::Views::kAll;
  if (!config.geometry.empty()) {
    options.geometry = config.geometry == "sphere" ? DiligentImportOptions::Geometry::kSphere
                                                   : DiligentImportOptions::Geometry::kNormals;
  }
  if (!config.normals_out.empty()) {
    if (!IsExrPath(config.normals_out)) {
      throw InputError("--normals-out: " + config.normals_out + ": expected an .exr file");
    }
    if (options.geometry == DiligentImportOptions::Geometry::kSphere) {
      throw InputError("--normals-out is for --geometry normals, not sphere");
    }
    CheckNotSameFile(config.normals_out, config.output);
    options.normals_out = config.normals_out;
  }
  if (!config.normals_file.empty()) {
    const std::filesystem::path file = std::filesystem::path(config.dir) / config.normals_file;
    // Named, it must be there: falling back to Normal_gt.png would fit other normals silently.
    if (!std::filesystem::is_regular_file(file)) {
      throw InputError("--normals-file: " + file.string() + ": no such file");
    }
    if (options.geometry == DiligentImportOptions::Geometry::kSphere) {
      throw InputError("--normals-file is for --geometry normals, not sphere");
    }
    options.normals_file = config.normals_file;
  }
  const nlohmann::json scene = ImportDiligent(config.dir, config.output, options);
  const std::string text = scene.dump(2) + "\n";
  WriteFileAtomically(config.output, [&](std::ostream& out) { out << text; });
  std::fprintf(stderr, "wrote %s: %zu views\n", config.output.c_str(),
               scene["images"]["views"].size());
  return kExitOk;
}

}  // namespace

Command AddImportCommand(CLI::App& parent) {
  auto config_ptr = std::make_shared<ImportConfig>();
  ImportConfig& config = *config_ptr;
  CLI::App* cmd =
      parent.add_subcommand("import", "Write an image scene for a data set in a known layout");
  cmd->add_option("format", config.format, "the data set's layout")
      ->required()
      ->check(CLI::IsMember({"diligent"}));
  cmd->add_option("dir", config.dir, "its directory")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("-o,--output", config.output, "scene.json to write")->required();
  cmd->add_option("--views", config.views,
                  "which views by 1-based number: all, odd or even (cross-validation)")
      ->check(CLI::IsMember({"all", "odd", "even"}))
      ->capture_default_str();
  cmd->add_option("--geometry", config.geometry,
                  "normals: the data set's (normal_gt.txt or Normal_gt.png; the default where "
                  "the folder has them); sphere: one fitted to the mask, which must be a disc")
      ->check(CLI::IsMember({"normals", "sphere"}));
  cmd->add_option("--normals-out", config.normals_out,
                  "where to write normal_gt.txt as an OpenEXR normal map for the scene "
                  "(default: beside the scene, <stem>.normals.exr)");
  AddMaxPixelsOption(cmd);
  cmd->add_option("--normals-file", config.normals_file,
                  "the normals' text file in the folder, instead of normal_gt.txt (e.g. "
                  "normal_gt_odd.txt, estimated from the odd views only)");
  return {cmd, [config_ptr] { return RunImport(*config_ptr); }, &ImportFlags()};
}

}  // namespace phongfit

// phongfit import diligent DIR -o scene.json: writes an image scene for a DiLiGenT object
// directory (diligent.h); the scene names the images by path and copies none: it writes only the
// normal map converted from normal_gt.txt.
// phongfit import colmap SPARSE_DIR --images DIR --lights LIGHTS.json (--mesh M | --sphere … |
// --plane …) -o scene.json: an image scene for a COLMAP text model (colmap.h), every view with
// its own camera.
// phongfit import opencv CALIBRATION.yml (--image-list LIST.yml | --poses POSES.yml) [--images DIR]
// --lights LIGHTS.json (--mesh M | --sphere … | --plane …) -o scene.json: the same for OpenCV's
// calibration output (opencv_calibration.h).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "file_util.h"
#include "phongfit/core/error.h"
#include "phongfit/image/colmap.h"
#include "phongfit/image/diligent.h"
#include "phongfit/image/image_io.h"
#include "phongfit/image/opencv_calibration.h"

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
  // colmap and opencv
  std::string images;
  std::string lights;
  std::string mesh;
  std::vector<double> sphere;  // cx cy cz radius
  std::vector<double> plane;   // px py pz nx ny nz
  // opencv only
  std::string image_list;
  std::string poses;
  // Each format's own options, to refuse those of another (CLI11 cannot tie them to a value of
  // the positional format): diligent's, those of colmap and opencv, opencv's alone.
  std::vector<CLI::Option*> diligent_options, posed_options, opencv_options;
};

// The options colmap and opencv share: the lights and the geometry.
PosedImportOptions PosedOptions(const ImportConfig& config) {
  const std::string command = "import " + config.format;
  if (config.lights.empty()) {
    throw InputError(command + ": give --lights LIGHTS.json (which light lit each image)");
  }
  PosedImportOptions options;
  options.images_dir = config.images;
  options.lights = config.lights;
  const int geometries = !config.mesh.empty() + !config.sphere.empty() + !config.plane.empty();
  if (geometries != 1) {
    throw InputError(command + ": give the geometry, exactly one of --mesh, --sphere, --plane");
  }
  if (!config.mesh.empty()) {
    options.geometry = {{"mesh", config.mesh}};
  } else if (!config.sphere.empty()) {
    const std::vector<double>& s = config.sphere;
    if (!(s[3] > 0.0)) throw InputError("--sphere: the radius must be positive");
    options.geometry = {{"sphere", {{"center", {s[0], s[1], s[2]}}, {"radius", s[3]}}}};
  } else {
    const std::vector<double>& p = config.plane;
    options.geometry = {{"plane", {{"point", {p[0], p[1], p[2]}}, {"normal", {p[3], p[4], p[5]}}}}};
  }
  return options;
}

int WriteScene(const ImportConfig& config, const nlohmann::json& scene) {
  const std::string text = scene.dump(2) + "\n";
  WriteFileAtomically(config.output, [&](std::ostream& out) { out << text; });
  std::fprintf(stderr, "wrote %s: %zu views\n", config.output.c_str(),
               scene["images"]["views"].size());
  return kExitOk;
}

int RunImportColmap(const ImportConfig& config) {
  if (config.images.empty() || config.lights.empty()) {
    throw InputError(
        "import colmap: give --images DIR (where the images are) and --lights "
        "LIGHTS.json (which light lit each)");
  }
  return WriteScene(config, ImportColmap(config.dir, PosedOptions(config), config.output));
}

int RunImportOpenCv(const ImportConfig& config) {
  if (config.image_list.empty() == config.poses.empty()) {
    throw InputError(
        "import opencv: give the poses, exactly one of --image-list LIST.yml (paired by order "
        "with the calibration's extrinsic_parameters) and --poses POSES.yml");
  }
  OpenCvImportOptions options;
  static_cast<PosedImportOptions&>(options) = PosedOptions(config);
  // OpenCV's tools open the list's names as given: relative to the current directory.
  if (config.images.empty()) options.images_dir = ".";
  options.image_list = config.image_list;
  options.poses = config.poses;
  return WriteScene(config, ImportOpenCv(config.dir, options, config.output));
}

int RunImport(const ImportConfig& config) {
  const bool diligent = config.format == "diligent", opencv = config.format == "opencv";
  // The options of the other formats: diligent takes none of colmap's and opencv's, colmap none of
  // diligent's and opencv's own, opencv none of diligent's.
  std::vector<CLI::Option*> foreign = diligent ? config.posed_options : config.diligent_options;
  if (!opencv) {
    foreign.insert(foreign.end(), config.opencv_options.begin(), config.opencv_options.end());
  }
  for (CLI::Option* option : foreign) {
    if (option->count() > 0) {
      throw InputError(option->get_name() + " is not an option of import " + config.format);
    }
  }
  // opencv's is the calibration file, the others' a folder.
  if (opencv != std::filesystem::is_regular_file(config.dir)) {
    throw InputError("import " + config.format + ": " + config.dir + ": expected " +
                     (opencv ? "the calibration file" : "a directory"));
  }
  if (opencv) return RunImportOpenCv(config);
  if (!diligent) return RunImportColmap(config);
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
  return WriteScene(config, ImportDiligent(config.dir, config.output, options));
}

}  // namespace

Command AddImportCommand(CLI::App& parent) {
  auto config_ptr = std::make_shared<ImportConfig>();
  ImportConfig& config = *config_ptr;
  CLI::App* cmd =
      parent.add_subcommand("import", "Write an image scene for a data set in a known layout");
  cmd->add_option("format", config.format, "the data set's layout")
      ->required()
      ->check(CLI::IsMember({"diligent", "colmap", "opencv"}));
  cmd->add_option("dir", config.dir,
                  "its directory (colmap: the sparse model's, with cameras.txt and images.txt; "
                  "opencv: the calibration file, YAML, XML or JSON)")
      ->required()
      ->check(CLI::ExistingPath);
  cmd->add_option("-o,--output", config.output, "scene.json to write")->required();
  auto& posed = config.posed_options;
  posed.push_back(cmd->add_option("--images", config.images,
                                  "colmap, opencv: the folder the images' names are relative to "
                                  "(opencv: default the current directory)")
                      ->check(CLI::ExistingDirectory));
  posed.push_back(cmd->add_option("--lights", config.lights,
                                  "colmap, opencv: JSON of the lights and which lit each image "
                                  "(docs/colmap.md)")
                      ->check(CLI::ExistingFile));
  posed.push_back(
      cmd->add_option("--mesh", config.mesh, "colmap, opencv: the geometry, a mesh file"));
  posed.push_back(cmd->add_option("--sphere", config.sphere,
                                  "colmap, opencv: the geometry, a sphere: CX CY CZ RADIUS")
                      ->expected(4));
  posed.push_back(cmd->add_option("--plane", config.plane,
                                  "colmap, opencv: the geometry, a plane: PX PY PZ NX NY NZ")
                      ->expected(6));
  auto& opencv = config.opencv_options;
  opencv.push_back(cmd->add_option("--image-list", config.image_list,
                                   "opencv: imagelist_creator's list, paired by order with the "
                                   "calibration's extrinsic_parameters (docs/opencv.md)")
                       ->check(CLI::ExistingFile));
  opencv.push_back(cmd->add_option("--poses", config.poses,
                                   "opencv: per view its image, rvec and tvec (e.g. from "
                                   "solvePnP; docs/opencv.md)")
                       ->check(CLI::ExistingFile));
  auto& diligent = config.diligent_options;
  diligent.push_back(
      cmd->add_option("--views", config.views,
                      "which views by 1-based number: all, odd or even (cross-validation)")
          ->check(CLI::IsMember({"all", "odd", "even"}))
          ->capture_default_str());
  diligent.push_back(
      cmd->add_option("--geometry", config.geometry,
                      "normals: the data set's (normal_gt.txt or Normal_gt.png; the default where "
                      "the folder has them); sphere: one fitted to the mask, which must be a disc")
          ->check(CLI::IsMember({"normals", "sphere"})));
  diligent.push_back(cmd->add_option("--normals-out", config.normals_out,
                                     "where to write normal_gt.txt as an OpenEXR normal map for "
                                     "the scene (default: beside the scene, <stem>.normals.exr)"));
  AddMaxPixelsOption(cmd);
  diligent.push_back(cmd->add_option("--normals-file", config.normals_file,
                                     "the normals' text file in the folder, instead of "
                                     "normal_gt.txt (e.g. normal_gt_odd.txt, estimated from the "
                                     "odd views only)"));
  return {cmd, [config_ptr] { return RunImport(*config_ptr); }, &ImportFlags()};
}

}  // namespace phongfit

// phongfit render for an image scene: every view rendered with a material and written as the
// camera would have recorded it (image_render.h), to OUT_000.ext, OUT_001.ext, … or, with
// --into-scene, to the files the scene names (that is how data/images was made).
#include <cstdio>
#include <set>
#include <string>

#include "commands.h"
#include "file_util.h"
#include "phongfit/core/error.h"
#include "phongfit/image/image_render.h"
#include "phongfit/image/material_maps_io.h"

namespace phongfit {

namespace fs = std::filesystem;

std::string NumberedPath(const std::string& output, size_t index) {
  const fs::path path(output);
  char number[16];
  std::snprintf(number, sizeof(number), "_%03zu", index);
  fs::path numbered = path.parent_path() / (path.stem().string() + number);
  numbered += path.extension();
  return numbered.string();
}

std::string ViewNamedPath(const std::string& output, const ImageSetSpec& spec, size_t index) {
  std::set<std::string> stems;
  for (const ImageView& view : spec.views) stems.insert(view.file.stem().string());
  // Two views of one name (in two folders): only numbers tell them apart.
  if (stems.size() < spec.views.size()) return NumberedPath(output, index);
  const fs::path path(output);
  fs::path named =
      path.parent_path() / (path.stem().string() + "_" + spec.views[index].file.stem().string());
  named += path.extension();
  return named.string();
}

void CheckMapsFitViews(const Scene& scene, const MaterialMaps& maps, const std::string& material) {
  if (maps.empty()) return;
  int width = 0, height = 0;
  ResolveImageSize(*scene.images, &width, &height);
  CheckMapsSize(maps, width, height, material, scene.file.string() + "'s views");
}

int RenderImageViews(const Scene& scene, const Material& material, const MaterialMaps& maps,
                     const RenderImagesConfig& config) {
  const ImageSetSpec& spec = *scene.images;
  if (!config.into_scene) {
    const std::string ext = fs::path(config.output).extension().string();
    if (ext.empty()) {
      throw InputError(config.output + ": give the output an image extension (.exr, .png, .tif)");
    }
  }
  // Every name checked before the first view is rendered: none written where one is an input.
  std::vector<fs::path> paths;
  for (size_t v = 0; v < spec.views.size(); ++v) {
    paths.push_back(config.into_scene ? spec.views[v].file
                                      : fs::path(NumberedPath(config.output, v)));
    CheckNotAnInput(paths.back());
  }
  CheckMapsFitViews(scene, maps, config.material);
  int width = 0, height = 0;
  ResolveImageSize(spec, &width, &height);
  const ViewGeometry geometry = ComputeViewGeometry(scene, width, height);
  const std::vector<ImageRgb> views = PredictViews(scene, geometry, material, maps);
  for (size_t v = 0; v < views.size(); ++v) {
    WriteViewImage(paths[v], views[v], spec, spec.views[v], config.bits);
    std::fprintf(stderr, "wrote %s\n", paths[v].string().c_str());
  }
  return kExitOk;
}

}  // namespace phongfit

// phongfit render: re-renders a scene's samples with a material (or, for an image scene, its
// views as images: cli/render_images.cc).
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "commands.h"
#include "file_util.h"
#include "phongfit/core/error.h"
#include "phongfit/core/material_io.h"
#include "phongfit/core/shading.h"
#include "phongfit/image/material_maps_io.h"

namespace phongfit {
namespace {

struct RenderConfig {
  SceneArgument scene_argument;
  std::string scene;
  std::string samples;
  std::string material;
  std::string output;
  RenderImagesConfig images;
  bool quiet = false;
};

bool EndsWith(const std::string& text, const std::string& suffix) {
  return text.size() >= suffix.size() &&
         text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

int RunRender(const RenderConfig& config) {
  Scene scene = ReadScene(config.scene);
  const Material material = ReadMaterial(config.material);
  const MaterialMaps maps = ReadMaterialMaps(config.material);
  // An image scene renders its views as images (cli/render_images.cc), unless asked for samples.
  if (scene.images && config.samples.empty() && !EndsWith(config.output, ".csv")) {
    // The views are inputs (photographs) unless the run is to replace them.
    NoteSceneInputs(scene, /*views=*/!config.images.into_scene);
    return RenderImageViews(scene, material, maps, config.images);
  }
  if (!maps.empty()) {
    throw InputError(config.material +
                     ": maps: the material varies per pixel of an image scene's views, and "
                     "samples have no pixel: render the image scene instead");
  }
  if (config.images.into_scene) throw InputError("--into-scene: the scene lists no images");
  if (config.output.empty()) throw InputError("--output: required to render samples");
  SampleSet samples = ReadSceneSamples(&scene, config.samples, config.quiet);
  RenderSamples(scene, material, &samples);
  WriteSamples(config.output, samples);
  return kExitOk;
}

}  // namespace

Command AddRenderCommand(CLI::App& parent) {
  auto config_ptr = std::make_shared<RenderConfig>();
  RenderConfig& config = *config_ptr;
  CLI::App* cmd = parent.add_subcommand("render", "Render a scene's samples with a material");
  AddSceneArgument(cmd, &config.scene_argument, "scene.json naming the samples or images");
  cmd->add_option("--material,-m", config.material, "material.json")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option(
         "--samples", config.samples,
         "samples .csv or .npz, - for a CSV on standard input (instead of the one the scene names)")
      ->check(ExistingFileOrStandardInput());
  cmd->add_option("-o,--output", config.output,
                  "samples.csv to write; for an image scene OUT.exr or OUT.png: each view to "
                  "OUT_000.exr, OUT_001.exr, …");
  cmd->add_flag("--into-scene", config.images.into_scene,
                "image scene: write each view to the file the scene names for it");
  cmd->add_option("--bits", config.images.bits, "image scene: bits per channel of PNG / TIFF")
      ->check(CLI::IsMember({8, 16}))
      ->capture_default_str();
  cmd->add_flag("-q,--quiet", config.quiet, "print nothing but errors");
  AddMaxPixelsOption(cmd);
  return {cmd, [config_ptr] {
            RenderConfig& c = *config_ptr;
            c.scene = GivenScene(c.scene_argument);
            c.images.output = c.output;
            c.images.material = c.material;
            if (c.output.empty() == !c.images.into_scene) {
              throw InputError("render: give exactly one of --output, --into-scene");
            }
            return RunRender(c);
          }};
}

}  // namespace phongfit

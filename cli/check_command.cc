// phongfit check: reads a scene, its samples or images and optionally a material, and reports
// every input error as fit and render would, without fitting or writing anything.
#include <chrono>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "commands.h"
#include "phongfit/core/error.h"
#include "phongfit/core/material_io.h"
#include "phongfit/fit/fit_scene.h"
#include "phongfit/image/material_maps_io.h"
#include "progress.h"

namespace phongfit {
namespace {

struct CheckConfig {
  SceneArgument scene_argument;
  std::string scene;
  std::string samples;
  std::string material;
  bool quiet = false;
};

int RunCheck(const CheckConfig& config) {
  const auto start = std::chrono::steady_clock::now();
  Scene scene = ReadScene(config.scene);
  // The material and its maps read as render reads them (pixel maps the size of the views).
  if (!config.material.empty()) {
    ReadMaterial(config.material);
    const MaterialMaps maps = ReadMaterialMaps(config.material);
    if (scene.images) CheckMapsFitViews(scene, maps, config.material);
  }
  // The samples and the images (views, masks, geometry) read by fit's own code, so that check
  // finds whatever fit would, short of fitting; a scene that names neither is checked alone (a
  // scene for synth or render).
  size_t num_samples = 0;
  std::optional<ImageLoadStats> image_stats;
  if (scene.samples || scene.images || !config.samples.empty()) {
    SceneFitInputs inputs =
        ReadSceneFitInputs(&scene, config.samples, "-", config.quiet, ShadingModel::kBlinnPhong);
    num_samples = inputs.rows;
    ProgressBar views("decoding " + config.scene + "'s views", !config.quiet && scene.images,
                      ProgressUnit::kViews);
    image_stats = BuildSceneFitData(scene, std::move(inputs.data), ShadingModel::kBlinnPhong,
                                    /*num_threads=*/0, views.Callback())
                      .image_stats;
  }
  if (!config.quiet) {
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::fprintf(stderr, "%s: ok: %zu light(s)", config.scene.c_str(), scene.lights.size());
    if (scene.samples)
      std::fprintf(stderr, "; %s: %zu samples", scene.samples->c_str(), num_samples);
    if (image_stats) {
      std::fprintf(stderr, "; %zu view(s): %zu samples from images", image_stats->views,
                   image_stats->total.samples);
    }
    if (!config.material.empty()) std::fprintf(stderr, "; %s: ok", config.material.c_str());
    std::fprintf(stderr, " (%.3f s)\n", seconds);
  }
  return kExitOk;
}

}  // namespace

Command AddCheckCommand(CLI::App& parent) {
  auto config_ptr = std::make_shared<CheckConfig>();
  CheckConfig& config = *config_ptr;
  CLI::App* cmd = parent.add_subcommand(
      "check",
      "Read a scene, its samples or images and a material and report what is wrong with them");
  AddSceneArgument(cmd, &config.scene_argument, "scene.json");
  cmd->add_option(
         "--samples", config.samples,
         "samples .csv or .npz, - for a CSV on standard input (instead of the one the scene names)")
      ->check(ExistingFileOrStandardInput());
  cmd->add_option("--material,-m", config.material, "material.json")->check(CLI::ExistingFile);
  cmd->add_flag("-q,--quiet", config.quiet, "print nothing but errors");
  AddMaxPixelsOption(cmd);
  return {cmd, [config_ptr] {
            config_ptr->scene = GivenScene(config_ptr->scene_argument);
            return RunCheck(*config_ptr);
          }};
}

}  // namespace phongfit

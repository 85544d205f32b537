// phongfit compare: how well a material explains an image scene's views. Prints the prediction
// errors (prediction_error.h) over all views and per view, as JSON, and writes per view a picture
// input | fit | signed error with its colour scale (error_map.h) to OUT_000.png, OUT_001.png, …
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "file_util.h"
#include "phongfit/core/error.h"
#include "phongfit/core/material_io.h"
#include "phongfit/core/prediction_error.h"
#include "phongfit/image/error_map.h"
#include "phongfit/image/image_io.h"
#include "phongfit/image/image_render.h"
#include "phongfit/image/material_maps_io.h"
#include "progress.h"

namespace phongfit {
namespace {

struct CompareConfig {
  SceneArgument scene_argument;
  std::string scene;
  std::string material;
  std::string output;   // OUT.png; empty: no pictures
  std::string metrics;  // "": standard output where no pictures are asked for, else none
  ComparisonOptions picture;
  int num_threads = 0;
  bool quiet = false;
};

int RunCompare(CompareConfig config) {
  // The errors go to standard output only where nothing else is asked for: with -o the pictures
  // are the output, and 100 lines of JSON on the terminal would bury the one-line summary.
  if (config.metrics.empty() && config.output.empty()) config.metrics = "-";
  const Scene scene = ReadScene(config.scene);
  if (!scene.images) throw InputError(config.scene + ": images: the scene lists no images");
  const Material material = ReadMaterial(config.material);
  // Every output held against every input before anything is read into one.
  NoteSceneInputs(scene);
  if (!config.metrics.empty()) CheckNotAnInput(config.metrics);
  if (!config.output.empty()) {
    for (size_t v = 0; v < scene.images->views.size(); ++v) {
      CheckNotAnInput(ViewNamedPath(config.output, *scene.images, v));
    }
  }
  const MaterialMaps maps = ReadMaterialMaps(config.material);
  ImageLoadOptions load;
  load.num_threads = config.num_threads;
  // Texture-space maps: each row reads its texel, from its pixel's UV.
  const bool texels = !maps.empty() && maps.space == MapSpace::kTexels;
  if (texels) {
    load.texel_width = maps.width;
    load.texel_height = maps.height;
  }
  ImageSamples images;
  {
    ProgressBar views("decoding " + config.scene + "'s views", !config.quiet, ProgressUnit::kViews);
    load.progress = views.Callback();
    images = LoadImageSamples(scene, load);
  }
  const ImageSetSpec& spec = *scene.images;
  CheckMapsSize(maps, images.stats.width, images.stats.height, config.material,
                config.scene + "'s views");
  const std::vector<Rgb> predicted = PredictSamples(images.scene, images.samples, material, maps,
                                                    texels ? images.texel : images.pixel);

  const PredictionError total = ComputePredictionError(images.samples, predicted);
  nlohmann::json out;
  out["scene"] = config.scene;
  out["material"] = config.material;
  out["all"] = PredictionErrorToJson(total);
  out["images"] = ImageLoadStatsToJson(images.stats, spec);
  out["per_view"] = nlohmann::json::array();
  if (!config.quiet) {
    std::fprintf(stderr, "%s: %zu samples, rms %.6g, relative rms %.4f, median relative %.4f\n",
                 config.scene.c_str(), total.samples, total.rms, total.relative_rms,
                 total.median_relative);
  }

  ViewGeometry geometry;
  std::vector<ImageRgb> predicted_views;
  // The pictures and the metrics land together or not at all, and no two of them on one file.
  OutputSet outputs;
  if (!config.output.empty()) {
    geometry =
        ComputeViewGeometry(scene, images.stats.width, images.stats.height, config.num_threads);
    predicted_views = PredictViews(scene, geometry, material, maps);
  }
  for (size_t v = 0; v < spec.views.size(); ++v) {
    std::vector<uint8_t> include(images.samples.size(), 0);
    for (size_t i = 0; i < include.size(); ++i) include[i] = images.view[i] == static_cast<int>(v);
    const PredictionError error = ComputePredictionError(images.samples, predicted, include);
    nlohmann::json entry = PredictionErrorToJson(error);
    entry["file"] = spec.views[v].file.generic_string();
    if (!config.output.empty()) {
      const PixelGeometry& view_geometry = geometry.ForView(v);
      std::vector<uint8_t> status(view_geometry.width * static_cast<size_t>(view_geometry.height),
                                  kPixelUnused);
      for (int32_t pixel : view_geometry.pixel) status[pixel] = kPixelExcluded;
      for (size_t i = 0; i < include.size(); ++i) {
        if (include[i]) status[images.pixel[i]] = kPixelUsed;
      }
      const ImageRgb observed = ReadViewObserved(spec, v);
      ComparisonOptions picture_options = config.picture;
      picture_options.title =
          "view " + std::to_string(v) + " of " + std::to_string(spec.views.size()) + ": " +
          spec.views[v].file.filename().string() + ", light " + std::to_string(spec.views[v].light);
      const Comparison picture =
          ComposeComparison(observed, predicted_views[v], status, picture_options);
      const std::string path = ViewNamedPath(config.output, spec, v);
      const std::string bytes = EncodeIntegerImage(picture.image, 8, path);
      outputs.Add(
          path, [bytes](std::ostream& stream) { stream << bytes; },
          "picture of view " + std::to_string(v) + " (-o)");
      entry["picture"] = path;
      entry["error_range"] = picture.error_range;
    }
    out["per_view"].push_back(entry);
  }
  if (!config.metrics.empty()) {
    const std::string text = out.dump(2) + "\n";
    outputs.Add(
        config.metrics, [text](std::ostream& stream) { stream << text; }, "metrics (--metrics)");
  }
  outputs.Commit();
  return kExitOk;
}

}  // namespace

Command AddCompareCommand(CLI::App& parent) {
  auto config_ptr = std::make_shared<CompareConfig>();
  CompareConfig& config = *config_ptr;
  CLI::App* cmd = parent.add_subcommand(
      "compare", "Prediction errors of a material on an image scene, and error pictures");
  AddSceneArgument(cmd, &config.scene_argument, "scene.json listing images");
  cmd->add_option("--material,-m", config.material, "material.json (e.g. fit output)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option(
      "-o,--output", config.output,
      "OUT.png: per view, input | fit | error to OUT_<view>.png, named after the view's file "
      "(OUT_090.png for 090.png)");
  cmd->add_option("--metrics", config.metrics,
                  "JSON of the errors to write (- for standard output; the default without -o)");
  cmd->add_flag("--relative", config.picture.relative,
                "show the error relative to the input, (fit − input) / input");
  cmd->add_option("--error-range", config.picture.error_range,
                  "± end of the error colour scale (0: the 99th percentile of |error|)")
      ->check(NonNegative())
      ->capture_default_str();
  cmd->add_option("--exposure", config.picture.exposure,
                  "value shown white in input and fit (0: the 99.5th percentile of the input)")
      ->check(NonNegative())
      ->capture_default_str();
  cmd->add_flag("-q,--quiet", config.quiet, "print nothing but errors");
  cmd->add_option("--threads", config.num_threads, "threads decoding images (0: all cores)")
      ->check(NonNegative())
      ->capture_default_str();
  AddMaxPixelsOption(cmd);
  return {cmd, [config_ptr] {
            config_ptr->scene = GivenScene(config_ptr->scene_argument);
            return RunCompare(*config_ptr);
          }};
}

}  // namespace phongfit

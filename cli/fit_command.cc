// phongfit fit: fits a material to a scene's samples and writes material.json (several scenes:
// see fit_batch.h).
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "commands.h"
#include "error.h"
#include "file_util.h"
#include "fit.h"
#include "fit_batch.h"
#include "fit_data.h"
#include "material_io.h"

#ifndef PHONGFIT_VERSION
#define PHONGFIT_VERSION "0.0.0"
#endif

namespace phongfit {
namespace {

struct FitConfig {
  std::vector<std::string> scenes;  // one scene file, or several and folders (fit_batch.h)
  std::string samples;
  std::string output = "-";
  std::string model = "blinn-phong";
  std::vector<std::string> fix;
  std::string loss = "none";
  std::string truth;
  bool quiet = false;
  FitOptions options;
  // Several scenes (fit_batch.h).
  std::string output_dir;
  std::string summary;
  int jobs = 0;
  bool output_given = false;  // -o was on the command line
  // Formats written beside each material.json (export.h).
  std::vector<std::string> exports;
  std::string export_name = "phongfit";
};

void PrintComparison(const Material& truth, const Material& fitted) {
  std::fprintf(stderr, "%-22s %14s %14s %11s\n", "parameter", "truth", "fitted", "rel. error");
  auto row = [](const char* name, double t, double f) {
    const double rel = t != 0.0 ? std::abs(f - t) / std::abs(t) : std::abs(f - t);
    std::fprintf(stderr, "%-22s %14.8g %14.8g %11.2e\n", name, t, f, rel);
  };
  const char* channel[] = {"r", "g", "b"};
  for (int c = 0; c < 3; ++c)
    row(("ka." + std::string(channel[c])).c_str(), truth.ka[c], fitted.ka[c]);
  for (int c = 0; c < 3; ++c)
    row(("kd." + std::string(channel[c])).c_str(), truth.kd[c], fitted.kd[c]);
  for (int c = 0; c < 3; ++c)
    row(("ks." + std::string(channel[c])).c_str(), truth.ks[c], fitted.ks[c]);
  row("shininess", truth.shininess, fitted.shininess);
  row("attenuation.constant", truth.attenuation.constant, fitted.attenuation.constant);
  row("attenuation.linear", truth.attenuation.linear, fitted.attenuation.linear);
  row("attenuation.quadratic", truth.attenuation.quadratic, fitted.attenuation.quadratic);
}

bool IsFinite(const Material& m) {
  bool finite = std::isfinite(m.shininess) && std::isfinite(m.attenuation.constant) &&
                std::isfinite(m.attenuation.linear) && std::isfinite(m.attenuation.quadratic);
  for (int c = 0; c < 3; ++c) {
    finite = finite && std::isfinite(m.ka[c]) && std::isfinite(m.kd[c]) && std::isfinite(m.ks[c]);
  }
  return finite;
}

int RunFit(const FitConfig& config) {
  FitOptions options = config.options;
  std::vector<std::string> errors;
  options.loss = *ParseLossType(config.loss);
  options.trace = std::getenv("PHONGFIT_TRACE") != nullptr;  // diagnostics for developers
  for (const std::string& spec : config.fix) {
    std::string error;
    if (!ParseFixSpec(spec, &options, &error)) errors.push_back(error);
  }
  options.Check(&errors);
  std::vector<ExportFormat> exports;
  for (const std::string& name : config.exports) exports.push_back(*ParseExportFormat(name));
  ExportOptions export_options;
  export_options.name = config.export_name;
  export_options.generator = std::string("phongfit ") + PHONGFIT_VERSION;
  if (!exports.empty()) export_options.Check(&errors);

  const bool batch = config.scenes.size() > 1 || !config.output_dir.empty() ||
                     std::filesystem::is_directory(config.scenes[0]);
  if (batch) {
    if (config.output_dir.empty()) errors.push_back("several scenes need --output-dir");
    if (config.output_given) {
      errors.push_back("-o is for one scene; several write to --output-dir");
    }
    if (!config.samples.empty()) errors.push_back("--samples is for one scene");
    if (!config.truth.empty()) errors.push_back("--truth is for one scene");
  } else {
    if (!config.summary.empty()) errors.push_back("--summary is for several scenes");
    if (!exports.empty() && config.output == "-") {
      errors.push_back("--export writes beside the material: give -o FILE");
    }
  }
  if (!errors.empty()) throw InputError(JoinErrors(errors));
  if (batch) {
    BatchConfig batch_config;
    batch_config.inputs = config.scenes;
    batch_config.output_dir = config.output_dir;
    batch_config.summary = config.summary;
    batch_config.jobs = config.jobs;
    batch_config.model = *ParseShadingModel(config.model);
    batch_config.exports = exports;
    batch_config.export_options = export_options;
    batch_config.quiet = config.quiet;
    // A bar only where someone watches it: not in logs, pipes or CI.
    batch_config.progress = !config.quiet && ::isatty(STDERR_FILENO);
    return RunFitBatch(batch_config, options);
  }

  const std::string& scene_path = config.scenes[0];
  Scene scene = ReadScene(scene_path);
  std::optional<Material> truth;
  if (!config.truth.empty()) truth = ReadMaterial(config.truth);
  CheckNotSameFile(config.output, scene_path);
  if (!config.truth.empty()) CheckNotSameFile(config.output, config.truth);
  // Samples from the scene's CSV and/or its images; the image loader's exclusion counts go into
  // the output's fit block.
  std::optional<ImageLoadStats> image_stats;
  const FitData data = BuildSceneFitData(&scene, config.samples, *ParseShadingModel(config.model), config.output,
                                         options.num_threads, &image_stats);
  const FitResult result = FitMaterial(data, options);

  // No NaN or infinity leaves the tool (JSON would print them as null).
  if (!IsFinite(result.material)) {
    std::fprintf(stderr,
                 "phongfit: the fit is not usable: it ended at non-finite parameters (%s)\n",
                 result.termination.c_str());
    return kExitFitUnusable;
  }
  nlohmann::json output = FitResultToJson(result);
  if (image_stats) output["fit"]["images"] = ImageLoadStatsToJson(*image_stats, *scene.images);
  const std::string text = output.dump(2) + "\n";
  WriteFileAtomically(config.output, [&](std::ostream& out) { out << text; });
  for (ExportFormat format : exports) {
    const std::vector<std::string> warnings =
        WriteExport(result.material, format, export_options, ExportPathFor(config.output, format),
                    config.output);
    if (config.quiet) continue;
    for (const std::string& line : warnings) std::fprintf(stderr, "%s\n", line.c_str());
  }
  if (!config.quiet) {
    if (image_stats) {
      const ImageLoadStats& s = *image_stats;
      std::fprintf(stderr,
                   "%s: %zu views, %zu samples from images (excluded: %zu saturated, %zu dark, "
                   "%zu NaN; %zu pixels masked, %zu without geometry), read in %.3f s\n",
                   scene_path.c_str(), s.views, s.total.samples, s.total.saturated, s.total.dark,
                   s.total.nan, s.masked, s.no_geometry, s.seconds);
    }
    std::fprintf(stderr, "%s: %zu samples, %d iterations, %.3f s, rmse %.6g, %s\n",
                 scene_path.c_str(), result.samples, result.iterations, result.seconds, result.rmse,
                 result.converged ? "converged" : "NOT converged");
    for (const std::string& warning : result.warnings) {
      std::fprintf(stderr, "warning: %s\n", warning.c_str());
    }
    if (truth) PrintComparison(*truth, result.material);
  }
  if (!result.IsUsable()) {
    std::fprintf(stderr, "phongfit: the fit is not usable: %s\n", result.UnusableReason().c_str());
    return kExitFitUnusable;
  }
  return kExitOk;
}

}  // namespace

Command AddFitCommand(CLI::App& parent) {
  auto config_ptr = std::make_shared<FitConfig>();
  FitConfig& config = *config_ptr;
  CLI::App* cmd = parent.add_subcommand("fit", "Fit a material to a scene's samples or images");
  cmd->add_option("scene", config.scenes,
                  "scene.json naming the samples and/or images; several, or folders of them, "
                  "with --output-dir")
      ->required()
      ->check(CLI::ExistingPath);
  cmd->add_option("--samples", config.samples, "samples.csv (instead of the one the scene names)")
      ->check(CLI::ExistingFile);
  CLI::Option* output = cmd->add_option("-o,--output", config.output,
                                        "material.json to write (- for standard output)")
                            ->capture_default_str();
  cmd->add_option("--model", config.model, "shading model")
      ->check(CLI::IsMember(ShadingModelNames()))
      ->capture_default_str();
  cmd->add_option("--fix", config.fix,
                  "hold a parameter: NAME=VALUE with NAME ka, kd, ks (one value or r,g,b), "
                  "ka.r … ks.b, shininess, a, b, c; repeatable")
      // One NAME=VALUE per --fix, so that `--fix s=40 scene.json` leaves the scene positional.
      ->allow_extra_args(false);
  cmd->add_option("--loss", config.loss, "loss on each residual")
      ->check(CLI::IsMember({"none", "huber", "cauchy"}))
      ->capture_default_str();
  cmd->add_option("--loss-scale", config.options.loss_scale,
                  "scale of the robust loss in value units (0: from the data)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--max-iterations", config.options.max_iterations, "solver iterations at most")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  cmd->add_option("--threads", config.options.num_threads, "threads (0: all cores)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--truth", config.truth,
                  "material.json of the true material (synthetic data): print the errors")
      ->check(CLI::ExistingFile);
  cmd->add_flag("-q,--quiet", config.quiet, "print nothing but errors");
  cmd->add_option("--output-dir", config.output_dir,
                  "several scenes: write DIR/<scene-stem>.material.json for each");
  cmd->add_option("--summary", config.summary,
                  "several scenes: write a CSV with one row per scene (- for standard output)");
  cmd->add_option("-j,--jobs", config.jobs,
                  "several scenes: fitted at once (0: one per thread of --threads)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--export", config.exports,
                  "also write the material as mtl, gl or gltf beside each material.json "
                  "(out.json -> out.mtl, out.gl.h, out.gltf); repeatable")
      ->allow_extra_args(false)  // one format per flag: a scene after it is not taken for one
      ->check(CLI::IsMember({"mtl", "gl", "gltf"}));
  cmd->add_option("--export-name", config.export_name, "material name in the exported files")
      ->capture_default_str();
  return {cmd, [config_ptr, output] {
            config_ptr->output_given = output->count() > 0;
            return RunFit(*config_ptr);
          }};
}

}  // namespace phongfit

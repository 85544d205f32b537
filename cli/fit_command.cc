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
#include <utility>
#include <vector>

#include "commands.h"
#include "file_util.h"
#include "fit_batch.h"
#include "fit_output.h"
#include "fit_varying.h"
#include "phongfit/core/error.h"
#include "phongfit/core/material_io.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_scene.h"
#include "progress.h"
#include "util/format.h"

#ifndef PHONGFIT_VERSION
#define PHONGFIT_VERSION "0.0.0"
#endif

namespace phongfit {
namespace {

struct FitConfig {
  std::vector<std::string> scenes;       // one scene file, or several and folders (fit_batch.h)
  std::vector<std::string> scene_flags;  // --scene, the same as positional scenes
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
  std::string vary;         // parameters that vary per pixel (fit_varying.h); empty: none
  bool vary_given = false;  // --vary was on the command line (even empty: then an error)
  int map_size = 0;         // --vary: texture-space maps of map_size² texels; 0: the views' pixels
  // --vary: each pixel's kd (and ks) shrunk towards the shared material's by this many
  // pseudo-samples (VaryingParameters::shrink); 0: off.
  double shrink = 0.0;
};

// The fitted material beside the truth, with each parameter's standard error ("-" where the fit
// gives none: held, undetermined or on a bound, see material.json) and the error relative to the
// truth (absolute where the truth is 0).
void PrintComparison(const Material& truth, const FitResult& result) {
  const Material& fitted = result.material;
  const FitUncertainty& u = result.uncertainty;
  std::fprintf(stderr, "%-22s %14s %14s %11s %11s\n", "parameter", "truth", "fitted", "std. error",
               "rel. error");
  auto row = [&](int index, double t, double f) {
    const double rel = t != 0.0 ? std::abs(f - t) / std::abs(t) : std::abs(f - t);
    std::string se = "-";
    for (const auto& [i, value] : u.standard_error) {
      if (i != index) continue;
      char text[32];
      // The error of s itself, not of log s (the parameter fitted).
      std::snprintf(text, sizeof text, "%.2e",
                    i == kLogShininess ? u.shininess_standard_error : value);
      se = text;
    }
    std::fprintf(stderr, "%-22s %14.8g %14.8g %11s %11.2e\n", ParameterName(index).c_str(), t, f,
                 se.c_str(), rel);
  };
  for (int c = 0; c < 3; ++c) row(kKa + c, truth.ka[c], fitted.ka[c]);
  for (int c = 0; c < 3; ++c) row(kKd + c, truth.kd[c], fitted.kd[c]);
  for (int c = 0; c < 3; ++c) row(kKs + c, truth.ks[c], fitted.ks[c]);
  row(kLogShininess, truth.shininess, fitted.shininess);
  row(kAttConstant, truth.attenuation.constant, fitted.attenuation.constant);
  row(kAttLinear, truth.attenuation.linear, fitted.attenuation.linear);
  row(kAttQuadratic, truth.attenuation.quadratic, fitted.attenuation.quadratic);
}

// What the command line asks for, checked: the fit's options and what is written beside it.
struct FitPlan {
  ShadingModel model = ShadingModel::kBlinnPhong;
  FitOptions options;
  FitOutputOptions output;
  bool batch = false;  // several scenes (fit_batch.h)
};

// Every problem with the command line at once, as one InputError, before anything is read.
FitPlan CheckFitConfig(const FitConfig& config) {
  FitPlan plan;
  plan.options = config.options;
  std::vector<std::string> errors;
  plan.model = *ParseShadingModel(config.model);
  plan.options.loss = *ParseLossType(config.loss);
  plan.options.trace = std::getenv("PHONGFIT_TRACE") != nullptr;  // diagnostics for developers
  for (const std::string& spec : config.fix) {
    std::string error;
    if (!ParseFixSpec(spec, &plan.options, &error)) errors.push_back(error);
  }
  plan.options.Check(&errors);
  for (const std::string& name : config.exports) {
    plan.output.exports.push_back(*ParseExportFormat(name));
  }
  plan.output.export_options.name = config.export_name;
  plan.output.export_options.generator = std::string("phongfit ") + PHONGFIT_VERSION;
  plan.output.flags = &FitFlags();
  if (!plan.output.exports.empty()) plan.output.export_options.Check(&errors);

  plan.batch = config.scenes.size() > 1 || !config.output_dir.empty() ||
               std::filesystem::is_directory(config.scenes[0]);
  if (plan.batch) {
    if (config.output_dir.empty()) errors.push_back("several scenes need --output-dir");
    if (config.output_given) {
      errors.push_back("-o is for one scene; several write to --output-dir");
    }
    if (!config.samples.empty()) errors.push_back("--samples is for one scene");
    if (!config.truth.empty()) errors.push_back("--truth is for one scene");
  } else {
    if (!config.summary.empty()) errors.push_back("--summary is for several scenes");
    if (!plan.output.exports.empty() && config.output == "-") {
      errors.push_back("--export writes beside the material: give -o FILE");
    }
  }
  if (!errors.empty()) throw InputError(ToFlags(JoinErrors(errors), *plan.output.flags));
  return plan;
}

// The lines a person reads after one scene's fit: what the images gave, how the fit went, its
// warnings (PrintFitWarnings: less what `verdict` will say) and, with --truth, the errors of every
// parameter.
void PrintFitReport(const std::string& scene_path, const SceneFit& fit,
                    const std::optional<Material>& truth, const std::string& verdict,
                    const FlagTable& flags) {
  const FitResult& result = fit.result;
  if (fit.image_stats) {
    const ImageLoadStats& s = *fit.image_stats;
    std::fprintf(stderr,
                 "%s: %zu views, %zu samples from images (excluded: %zu saturated, %zu dark, "
                 "%zu NaN; %zu pixels masked, %zu without geometry), read in %.3f s\n",
                 scene_path.c_str(), s.views, s.total.samples, s.total.saturated, s.total.dark,
                 s.total.nan, s.masked, s.no_geometry, s.seconds);
    if (s.total.shadowed > 0) {
      std::fprintf(stderr,
                   "%s: %zu samples in the mesh's cast shadows (lit by the ambient alone)\n",
                   scene_path.c_str(), s.total.shadowed);
    }
  }
  std::fprintf(stderr, "%s: %zu samples, %d iterations, %.3f s, rmse %.6g, %s\n",
               scene_path.c_str(), result.samples, result.iterations, result.seconds, result.rmse,
               result.converged ? "converged" : "NOT converged");
  PrintFitWarnings(result.warnings, verdict, flags);
  if (truth) PrintComparison(*truth, result);
}

int RunFitOne(const FitConfig& config, const FitPlan& plan) {
  const std::string& scene_path = config.scenes[0];
  Scene scene = ReadScene(scene_path);
  std::optional<Material> truth;
  if (!config.truth.empty()) truth = ReadMaterial(config.truth);
  SceneFitInputs inputs = ReadSceneFitInputs(&scene, config.samples, config.output, config.quiet,
                                             plan.model, config.options.num_threads);
  CheckExportPaths(config.output, plan.output);
  SceneFit fit;
  {
    ProgressBar views("decoding " + scene_path + "'s views", !config.quiet && scene.images,
                      ProgressUnit::kViews);
    fit = FitScene(scene, std::move(inputs.data), plan.model, plan.options, views.Callback());
  }
  const WrittenFit written = WriteSceneFit(fit, scene, config.output, plan.output, config.output);
  if (!written.written) {
    std::fprintf(stderr, "phongfit: %s\n", written.message.c_str());
    return written.exit_code;
  }
  if (!config.quiet) {
    for (const std::string& line : written.export_warnings)
      std::fprintf(stderr, "%s\n", line.c_str());
    PrintFitReport(scene_path, fit, truth, written.message, *plan.output.flags);
  }
  if (written.exit_code != kExitOk) std::fprintf(stderr, "phongfit: %s\n", written.message.c_str());
  return written.exit_code;
}

// Several scenes (fit_batch.h).
BatchConfig BatchOf(const FitConfig& config, const FitPlan& plan) {
  BatchConfig batch;
  batch.inputs = config.scenes;
  batch.output_dir = config.output_dir;
  batch.summary = config.summary;
  batch.jobs = config.jobs;
  batch.model = plan.model;
  batch.output = plan.output;
  batch.quiet = config.quiet;
  // A bar only where someone watches it: not in logs, pipes or CI.
  batch.progress = !config.quiet && ::isatty(STDERR_FILENO);
  return batch;
}

// --vary: image scenes, no samples CSV; --export writes the maps as textures (mtl, gltf).
int RunFitVaryingScenes(const FitConfig& config, const FitPlan& plan) {
  std::vector<std::string> errors;
  if (!config.samples.empty()) errors.push_back("--vary fits the images; --samples has no pixels");
  if (!config.truth.empty()) errors.push_back("--truth is for a uniform material");
  VaryingParameters vary = ParseVaryingParameters(config.vary, "--vary");
  // CLI11 reads "nan" and "inf" as numbers: refused by the check, with negative ones.
  vary.shrink = config.shrink;
  vary.Check(&errors, "--vary", "--shrink");
  if (!errors.empty()) throw InputError(JoinErrors(errors));
  if (plan.batch) {
    BatchConfig batch = BatchOf(config, plan);
    batch.vary = vary;
    batch.map_size = config.map_size;
    return RunFitBatch(batch, plan.options);
  }
  VaryingFitConfig varying;
  varying.scene = config.scenes[0];
  varying.output = config.output;
  varying.model = plan.model;
  varying.options = plan.options;
  varying.vary = vary;
  varying.map_size = config.map_size;
  varying.exports = plan.output.exports;
  varying.export_options = plan.output.export_options;
  varying.quiet = config.quiet;
  varying.flags = plan.output.flags;
  return RunFitVarying(varying);
}

int RunFit(const FitConfig& config) {
  if (!config.vary_given && config.shrink != 0.0) {
    throw InputError("--shrink pulls per-pixel values towards the shared ones: it needs --vary");
  }
  const FitPlan plan = CheckFitConfig(config);
  if (config.vary_given) return RunFitVaryingScenes(config, plan);
  if (!plan.batch) return RunFitOne(config, plan);
  return RunFitBatch(BatchOf(config, plan), plan.options);
}

}  // namespace

Command AddFitCommand(CLI::App& parent) {
  auto config_ptr = std::make_shared<FitConfig>();
  FitConfig& config = *config_ptr;
  CLI::App* cmd = parent.add_subcommand("fit", "Fit a material to a scene's samples or images");
  cmd->add_option("scene", config.scenes,
                  "scene.json naming the samples and/or images; several, or folders of them, "
                  "with --output-dir (or give each with --scene)")
      ->check(CLI::ExistingPath);
  cmd->add_option("--scene", config.scene_flags, "a scene, as the positional arguments")
      ->allow_extra_args(false)
      ->check(CLI::ExistingPath);
  cmd->add_option(
         "--samples", config.samples,
         "samples .csv or .npz, - for a CSV on standard input (instead of the one the scene names)")
      ->check(ExistingFileOrStandardInput());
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
      ->check(NonNegative())
      ->capture_default_str();
  cmd->add_option("--max-iterations", config.options.max_iterations, "solver iterations at most")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  cmd->add_option("--threads", config.options.num_threads, "threads (0: all cores)")
      ->check(NonNegative())
      ->capture_default_str();
  cmd->add_option("--truth", config.truth,
                  "material.json of the true material (synthetic data): print the errors")
      ->check(CLI::ExistingFile);
  cmd->add_flag("-q,--quiet", config.quiet, "print nothing but errors");
  AddMaxPixelsOption(cmd);
  cmd->add_option("--output-dir", config.output_dir,
                  "several scenes: write DIR/<scene-stem>.material.json for each");
  cmd->add_option("--summary", config.summary,
                  "several scenes: write a CSV with one row per scene (- for standard output)");
  cmd->add_option("-j,--jobs", config.jobs,
                  "several scenes: fitted at once (0: one per thread of --threads)")
      ->check(NonNegative())
      ->capture_default_str();
  cmd->add_option("--export", config.exports,
                  "also write the material as mtl, gl or gltf beside each material.json "
                  "(out.json -> out.mtl, out.gl.h, out.gltf); repeatable")
      ->allow_extra_args(false)  // one format per flag: a scene after it is not taken for one
      ->check(CLI::IsMember({"mtl", "gl", "gltf"}));
  cmd->add_option("--export-name", config.export_name, "material name in the exported files")
      ->capture_default_str();
  CLI::Option* vary =
      cmd->add_option("--vary", config.vary,
                      "image scene: parameters fitted per pixel, the rest shared (kd, kd,ks or "
                      "kd,ks,shininess); "
                      "writes the maps as OpenEXR beside material.json");
  CLI::Option* map_size =
      cmd->add_option("--map-size", config.map_size,
                      "with --vary: maps in the surface's texture space, N x N texels, filled by "
                      "every view through its UVs (a mesh with UVs, or a UV map; views may have "
                      "cameras of their own); 0: the views' pixels")
          ->check(CLI::Range(0, kMaxMapSize))
          ->capture_default_str();
  // Checked in RunFitVaryingScenes (an InputError naming the flag, as every other value).
  cmd->add_option("--shrink", config.shrink,
                  "with --vary: shrink each pixel's kd (and ks) towards the shared material's "
                  "by this many pseudo-samples, each a typical sample (a pixel of n typical "
                  "samples moves by shrink/(n+shrink)); 0: off")
      ->capture_default_str();
  return {cmd,
          [config_ptr, output, vary, map_size] {
            FitConfig& c = *config_ptr;
            c.output_given = output->count() > 0;
            c.vary_given = vary->count() > 0;  // --vary "" is an error, not a uniform fit
            if (map_size->count() > 0 && !c.vary_given) {
              throw InputError("--map-size: the maps of a varying fit: give --vary too");
            }
            c.scenes.insert(c.scenes.end(), c.scene_flags.begin(), c.scene_flags.end());
            if (c.scenes.empty()) {
              throw InputError("no scene: give scene.json as an argument or with --scene");
            }
            return RunFit(*config_ptr);
          },
          &FitFlags()};
}

}  // namespace phongfit

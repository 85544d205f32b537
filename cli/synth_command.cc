// phongfit synth: draws samples on the scene's sphere and renders them with a material.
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
#include "phongfit/core/synth.h"
#include "progress.h"

namespace phongfit {
namespace {

struct SynthConfig {
  SceneArgument scene_argument;
  std::string scene;
  std::string material;
  std::string output;
  std::string noise_mode = "relative";
  SynthOptions options;
};

int RunSynth(const SynthConfig& config) {
  SynthOptions options = config.options;
  options.noise_mode =
      config.noise_mode == "absolute" ? NoiseMode::kAbsolute : NoiseMode::kRelative;
  std::vector<std::string> errors;
  if (!options.Check(&errors)) throw InputError(JoinErrors(errors));
  const Scene scene = ReadScene(config.scene);
  const Material material = ReadMaterial(config.material);
  // The scene and the material are inputs (ReadTextFile noted them); the samples CSV the scene
  // names is not: writing it is what synth is for.
  SampleSet samples;
  {
    ProgressBar progress("synthesising " + config.output, true, ProgressUnit::kSamples);
    options.progress = progress.Callback();
    samples = Synthesize(scene, material, options);
  }
  WriteSamples(config.output, samples);
  return kExitOk;
}

}  // namespace

Command AddSynthCommand(CLI::App& parent) {
  auto config_ptr = std::make_shared<SynthConfig>();
  SynthConfig& config = *config_ptr;
  CLI::App* cmd =
      parent.add_subcommand("synth", "Draw samples on the scene's sphere and render them");
  AddSceneArgument(cmd, &config.scene_argument, "scene.json (needs geometry.sphere)");
  cmd->add_option("--material,-m", config.material, "material.json to render")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("-n,--count", config.options.num_samples, "number of points drawn")
      ->check(CLI::Range(size_t{1}, size_t{1000000000}))
      ->capture_default_str();
  // The old name, kept working: --samples names a CSV file in every other command.
  cmd->add_option_function<size_t>(
         "--samples",
         [&config](const size_t& count) {
           std::fprintf(stderr,
                        "phongfit: warning: synth --samples is deprecated: it is -n, --count "
                        "(--samples names a CSV file in the other commands)\n");
           config.options.num_samples = count;
         },
         "deprecated: -n, --count")
      ->check(CLI::Range(size_t{1}, size_t{1000000000}))
      ->group("");  // not in --help
  cmd->add_option("--noise", config.options.noise,
                  "Gaussian noise: standard deviation (see --noise-mode)")
      ->check(NonNegative())
      ->capture_default_str();
  cmd->add_option("--noise-mode", config.noise_mode,
                  "relative: σ = noise·value; absolute: σ = noise")
      ->check(CLI::IsMember({"relative", "absolute"}))
      ->capture_default_str();
  cmd->add_option("--seed", config.options.seed, "random seed (same seed, same samples)")
      ->capture_default_str();
  cmd->add_option("-o,--output", config.output, "samples to write: .csv, or .npz (a NumPy archive)")
      ->required();
  return {cmd,
          [config_ptr] {
            config_ptr->scene = GivenScene(config_ptr->scene_argument);
            return RunSynth(*config_ptr);
          },
          &SynthFlags()};
}

}  // namespace phongfit

#include "commands.h"

#include <glog/logging.h>

#include <charconv>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <system_error>

#include "file_util.h"
#include "phongfit/core/error.h"
#include "phongfit/core/samples.h"
#include "phongfit/image/image_io.h"
#include "progress.h"

namespace phongfit {

CLI::Validator NonNegative() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        double value = 0.0;
        // What CLI11 cannot parse as the option's type it reports itself, after this check.
        if (!CLI::detail::lexical_cast(text, value) || value >= 0.0) return "";
        return "must be >= 0, got " + text;
      },
      "NONNEGATIVE");
}

void AddSceneArgument(CLI::App* command, SceneArgument* scene, const std::string& help) {
  command->add_option("scene", scene->positional, help + " (or give it with --scene)")
      ->check(CLI::ExistingFile);
  command->add_option("--scene", scene->flag, help + " (or give it as the first argument)")
      ->check(CLI::ExistingFile);
}

std::string GivenScene(const SceneArgument& scene) {
  if (scene.positional.empty() && scene.flag.empty()) {
    throw InputError("no scene: give scene.json as the first argument or with --scene");
  }
  if (!scene.positional.empty() && !scene.flag.empty() && scene.positional != scene.flag) {
    throw InputError("two scenes: " + scene.positional + " and --scene " + scene.flag +
                     " (give one)");
  }
  return scene.positional.empty() ? scene.flag : scene.positional;
}

void AddMaxPixelsOption(CLI::App* command) {
  command
      ->add_option_function<uint64_t>(
          "--max-pixels",
          [](const uint64_t& max_pixels) {
            ImageLimits limits = GetImageLimits();
            limits.max_pixels = max_pixels;
            SetImageLimits(limits);
          },
          "pixels (width x height) an image may have; a larger one is refused before it is "
          "decoded")
      ->check(CLI::Validator(
          [](std::string& text) -> std::string {
            // Parsed here, whole: CLI::PositiveNumber's message quoted the range of a double
            // (309 digits), and 2^64 passed it.
            uint64_t value = 0;
            const char* end = text.data() + text.size();
            const auto [stop, error] = std::from_chars(text.data(), end, value);
            if (error == std::errc() && stop == end && value >= 1) return "";
            return "expected a whole number from 1 to " +
                   std::to_string(std::numeric_limits<uint64_t>::max()) + ", got '" + text + "'";
          },
          "PIXELS"))
      ->default_str(std::to_string(ImageLimits().max_pixels));
}

CLI::Validator ExistingFileOrStandardInput() {
  return CLI::Validator(
      [](std::string& text) -> std::string { return text == "-" ? "" : CLI::ExistingFile(text); },
      "FILE or -");
}

std::string JoinErrors(const std::vector<std::string>& errors) {
  std::string out;
  for (const std::string& e : errors) out += (out.empty() ? "" : "\n  ") + e;
  return out;
}

// Reads a scene's samples: `override_path` if given, else the file the scene names.
size_t ReadSceneSamples(Scene* scene, const std::string& override_path, bool quiet,
                        SampleSink* sink, int num_threads) {
  if (!override_path.empty()) scene->samples = override_path;
  if (!scene->samples) {
    throw InputError(scene->file.string() +
                     ": samples: the scene names no samples file (give one with --samples)");
  }
  std::error_code ec;
  if (override_path.empty() && !std::filesystem::exists(*scene->samples, ec)) {
    // The example scene as shipped names a CSV that synth makes (README, step 1).
    throw InputError(scene->file.string() + ": samples: the file " + scene->samples->string() +
                     " does not exist: run phongfit synth first to make it, or pass --samples");
  }
  NoteInput(*scene->samples);
  ProgressBar progress("reading " + scene->samples->string(), !quiet);
  return ReadSamples(*scene->samples, scene->lights.size(), sink, progress.Callback(), num_threads);
}

void NoteSceneInputs(const Scene& scene, bool views) {
  NoteInput(scene.file);
  if (scene.samples) NoteInput(*scene.samples);
  if (!scene.images) return;
  const ImageSetSpec& spec = *scene.images;
  if (spec.mask) NoteInput(*spec.mask);
  if (spec.geometry.type == ImageGeometry::Type::kMaps) {
    NoteInput(spec.geometry.normal_map);
    if (spec.geometry.position_map) NoteInput(*spec.geometry.position_map);
    if (spec.geometry.uv_map) NoteInput(*spec.geometry.uv_map);
  }
  if (spec.geometry.type == ImageGeometry::Type::kMesh) NoteInput(spec.geometry.mesh);
  if (views) {
    for (const ImageView& view : spec.views) NoteInput(view.file);
  }
}

SampleSet ReadSceneSamples(Scene* scene, const std::string& override_path, bool quiet) {
  SampleSet samples;
  SampleSetSink sink(&samples);
  ReadSceneSamples(scene, override_path, quiet, &sink);
  return samples;
}

namespace {

// Reads the scene's samples file, if it has one, into `sink` and checks that `output` is none of
// the inputs; returns whether there was a file.
bool ReadInputs(Scene* scene, const std::string& samples_override, const std::string& output,
                bool quiet, int num_threads, SampleSink* sink, size_t* rows) {
  const bool csv = !samples_override.empty() || scene->samples.has_value();
  if (!csv && !scene->images) {
    throw InputError(scene->file.string() +
                     ": the scene names neither samples nor images (give --samples)");
  }
  if (csv) *rows = ReadSceneSamples(scene, samples_override, quiet, sink, num_threads);
  NoteSceneInputs(*scene);
  CheckNotAnInput(output);  // before the fit, not after it
  return csv;
}

}  // namespace

SceneFitInputs ReadSceneFitInputs(Scene* scene, const std::string& samples_override,
                                  const std::string& output, bool quiet, ShadingModel model,
                                  int num_threads) {
  SceneFitInputs out;
  FitDataBuilder builder(*scene, model);
  if (ReadInputs(scene, samples_override, output, quiet, num_threads, &builder, &out.rows)) {
    out.data = builder.Finish();
  }
  return out;
}

void SetLibraryLogLevel(const CLI::App& command) {
  const CLI::Option* quiet = command.get_option_no_throw("--quiet");
  FLAGS_minloglevel =
      quiet != nullptr && quiet->count() > 0 ? google::GLOG_FATAL : google::GLOG_ERROR;
}

}  // namespace phongfit

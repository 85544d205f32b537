#include "commands.h"

#include <filesystem>
#include <system_error>

#include "file_util.h"
#include "phongfit/core/error.h"
#include "phongfit/core/samples.h"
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
                        SampleSink* sink) {
  if (!override_path.empty()) scene->samples = override_path;
  if (!scene->samples) {
    throw InputError(scene->file.string() +
                     ": samples: the scene names no samples file (give one with --samples)");
  }
  std::error_code ec;
  if (override_path.empty() && !std::filesystem::exists(*scene->samples, ec)) {
    throw InputError(scene->file.string() + ": samples: the file " + scene->samples->string() +
                     " does not exist");
  }
  ProgressBar progress("reading " + scene->samples->string(), !quiet);
  return ReadSamples(*scene->samples, scene->lights.size(), sink, progress.Callback());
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
                bool quiet, SampleSink* sink, size_t* rows) {
  const bool csv = !samples_override.empty() || scene->samples.has_value();
  if (!csv && !scene->images) {
    throw InputError(scene->file.string() +
                     ": the scene names neither samples nor images (give --samples)");
  }
  if (csv) {
    *rows = ReadSceneSamples(scene, samples_override, quiet, sink);
    CheckNotSameFile(output, *scene->samples);
  }
  if (scene->images) {
    for (const ImageView& view : scene->images->views) CheckNotSameFile(output, view.file);
  }
  return csv;
}

}  // namespace

SceneFitInputs ReadSceneFitInputs(Scene* scene, const std::string& samples_override,
                                  const std::string& output, bool quiet, ShadingModel model) {
  SceneFitInputs out;
  FitDataBuilder builder(*scene, model);
  if (ReadInputs(scene, samples_override, output, quiet, &builder, &out.rows)) {
    out.data = builder.Finish();
  }
  return out;
}

}  // namespace phongfit

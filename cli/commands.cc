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

std::string JoinErrors(const std::vector<std::string>& errors) {
  std::string out;
  for (const std::string& e : errors) out += (out.empty() ? "" : "\n  ") + e;
  return out;
}

// Reads a scene's samples: `override_path` if given, else the file the scene names.
SampleSet ReadSceneSamples(Scene* scene, const std::string& override_path, bool quiet) {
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
  NoteInput(*scene->samples);
  ProgressBar progress("reading " + scene->samples->string(), !quiet);
  return ReadSamplesCsv(*scene->samples, scene->lights.size(), progress.Callback());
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
  }
  if (views) {
    for (const ImageView& view : spec.views) NoteInput(view.file);
  }
}

std::optional<SampleSet> ReadSceneInputs(Scene* scene, const std::string& samples_override,
                                         const std::string& output, bool quiet) {
  const bool csv = !samples_override.empty() || scene->samples.has_value();
  if (!csv && !scene->images) {
    throw InputError(scene->file.string() +
                     ": the scene names neither samples nor images (give --samples)");
  }
  std::optional<SampleSet> samples;
  if (csv) samples = ReadSceneSamples(scene, samples_override, quiet);
  NoteSceneInputs(*scene);
  CheckNotAnInput(output);  // before the fit, not after it
  return samples;
}

}  // namespace phongfit

// The command line's subcommands. Each is a config struct bound to CLI11 options by its Add*()
// function and a run function that parses nothing: it checks the config (every problem at once),
// reads, runs, writes and returns an exit code. User errors are thrown as InputError and caught
// once in main().
#ifndef PHONGFIT_CLI_COMMANDS_H_
#define PHONGFIT_CLI_COMMANDS_H_

#include <CLI/CLI.hpp>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "export.h"
#include "fit_data.h"
#include "image_scene.h"
#include "model.h"
#include "samples.h"
#include "scene.h"

namespace phongfit {

struct Command {
  CLI::App* app = nullptr;   // the subcommand, owned by its parent
  std::function<int()> run;  // called when the subcommand was given
};

Command AddSynthCommand(CLI::App& parent);
Command AddFitCommand(CLI::App& parent);
Command AddRenderCommand(CLI::App& parent);
Command AddExportCommand(CLI::App& parent);
Command AddCompareCommand(CLI::App& parent);
Command AddImportCommand(CLI::App& parent);
Command AddCheckCommand(CLI::App& parent);
Command AddGalleryCommand(CLI::App& parent);

// Helpers shared by the commands.
std::string JoinErrors(const std::vector<std::string>& errors);
// A scene's samples: `override_path` if given, else the file the scene names (which it records).
// Shows a progress bar while reading unless `quiet` (or standard error is not a terminal).
SampleSet ReadSceneSamples(Scene* scene, const std::string& override_path, bool quiet = false);
// Exports `material` to `output` atomically; returns the format's warnings as lines for standard
// error, each naming `label` (the file exported) and the format.
std::vector<std::string> WriteExport(const Material& material, ExportFormat format,
                                     const ExportOptions& options,
                                     const std::filesystem::path& output, const std::string& label);
// A scene's fit data: its samples CSV (`samples_override` if given) and its images, whichever it
// has; `image_stats` is set where it has images, `csv_rows` (if given) to the CSV's rows. Throws
// InputError where it has neither, or where `output` names one of the inputs. `check` calls it
// too, so that it reads a scene exactly as fit does. (cli/image_data.cc)
FitData BuildSceneFitData(Scene* scene, const std::string& samples_override, ShadingModel model,
                          const std::string& output, int num_threads,
                          std::optional<ImageLoadStats>* image_stats, size_t* csv_rows = nullptr,
                          bool quiet = false);
// render for an image scene: writes every view as OUT_NNN.ext (cli/render_images.cc).
struct RenderImagesConfig {
  std::string output;       // OUT.exr or OUT.png: the views go to OUT_000.exr, OUT_001.exr, …
  bool into_scene = false;  // write each view to the file the scene names for it instead
  int bits = 8;             // bits per channel of PNG / TIFF files
};
int RenderImageViews(const Scene& scene, const Material& material,
                     const RenderImagesConfig& config);
// OUT_NNN.ext for view `index` of output path OUT.ext.
std::string NumberedPath(const std::string& output, size_t index);

}  // namespace phongfit

#endif  // PHONGFIT_CLI_COMMANDS_H_

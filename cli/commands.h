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

#include "cli_flags.h"
#include "file_util.h"
#include "phongfit/core/export.h"
#include "phongfit/core/material_maps.h"
#include "phongfit/core/model.h"
#include "phongfit/core/samples.h"
#include "phongfit/core/scene.h"
#include "phongfit/fit/fit_data.h"
#include "phongfit/image/image_scene.h"

namespace phongfit {

struct Command {
  CLI::App* app = nullptr;   // the subcommand, owned by its parent
  std::function<int()> run;  // called when the subcommand was given
  // How the library's references to option fields read in this command's flags (cli_flags.h):
  // main() rewrites the messages of the errors `run` throws with it.
  const FlagTable* flags = &CommonFlags();
};

// Ceres' own log lines, by the command's -q: glog's ERROR ones still print without it (Ceres writes
// "Terminating: …" at ERROR whatever the solver's logging type; main() drops WARNING and below
// always), and with -q only FATAL ones do (a failed check, just before the abort): every outcome
// of a fit is in phongfit's own report, and -q means nothing but phongfit's errors.
void SetLibraryLogLevel(const CLI::App& command);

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

// A number >= 0, for ->check(): "--threads: must be >= 0, got -1". CLI11's NonNegativeNumber says
// "not in range 0.000000 to " and DBL_MAX written out in full, 300 digits.
CLI::Validator NonNegative();
// The scene, given as the first argument or with --scene: every command takes both.
struct SceneArgument {
  std::string positional;
  std::string flag;
};
void AddSceneArgument(CLI::App* command, SceneArgument* scene, const std::string& help);
// The scene given; throws InputError where none is, or two different ones.
std::string GivenScene(const SceneArgument& scene);

// --max-pixels, for the commands that read images: sets ImageLimits::max_pixels (image_io.h)
// for the run.
void AddMaxPixelsOption(CLI::App* command);
// An existing file, or "-" (standard input), for --samples.
CLI::Validator ExistingFileOrStandardInput();
// A scene's samples: `override_path` if given, else the file the scene names (which it records).
// Shows a progress bar while reading unless `quiet` (or standard error is not a terminal).
SampleSet ReadSceneSamples(Scene* scene, const std::string& override_path, bool quiet = false);
// The same, handing the rows to `sink` (a FitDataBuilder: the file straight into the fit's
// arrays); returns the number of rows.
size_t ReadSceneSamples(Scene* scene, const std::string& override_path, bool quiet,
                        SampleSink* sink, int num_threads = 0);
// Exports `material` to `output`, written when `outputs` commits; returns the format's warnings
// as lines for standard error, each naming `label` (the file exported) and the format, in
// `flags`' words. `role` names the export in OutputSet's refusal of two outputs of one file
// ("mtl export (--export mtl)"; its textures and mesh are "kd texture of the …"). With `maps` (not
// empty) the textures and their mesh go beside `output` (ExportWithMaps, image/material_maps_io.h:
// texture-space maps on `mesh` where given): standard output and the OpenGL snippet are then
// refused (InputError).
std::vector<std::string> AddExport(const Material& material, ExportFormat format,
                                   const ExportOptions& options,
                                   const std::filesystem::path& output, const std::string& role,
                                   const std::string& label, const FlagTable& flags,
                                   OutputSet* outputs, const MaterialMaps* maps = nullptr,
                                   const TriangleMesh* mesh = nullptr);
// Notes every file `scene` names as an input of the run (file_util.h: NoteInput), so that no
// output replaces one whether it is read or not: the scene file, its samples CSV and, for an image
// scene, the mask, the geometry maps and (unless `views` is false: render --into-scene writes
// them) the views.
void NoteSceneInputs(const Scene& scene, bool views = true);
// What fit and check read of a scene before the library builds its fit data (fit_scene.h): the
// samples CSV (`samples_override` if given, else the one the scene names; none where it names
// none), read by ReadSceneSamples; every file the scene names is noted as an input and `output`
// checked against them, before any fit. Throws InputError where the scene names neither samples
// nor images, or where `output` names an input.
// The samples are read straight into the fit's arrays for `model` (FitDataBuilder), so that they
// are never held twice: what fit and check pass to BuildSceneFitData / FitScene. The file is read
// on up to `num_threads` threads (0: every core); the rows' terms are computed on this one as the
// blocks arrive.
struct SceneFitInputs {
  std::optional<FitData> data;  // the samples file's rows; empty where the scene names none
  size_t rows = 0;              // rows read, before dropping any
};
SceneFitInputs ReadSceneFitInputs(Scene* scene, const std::string& samples_override,
                                  const std::string& output, bool quiet, ShadingModel model,
                                  int num_threads = 0);
// render for an image scene: writes every view as OUT_NNN.ext (cli/render_images.cc).
struct RenderImagesConfig {
  std::string output;       // OUT.exr or OUT.png: the views go to OUT_000.exr, OUT_001.exr, …
  bool into_scene = false;  // write each view to the file the scene names for it instead
  int bits = 8;             // bits per channel of PNG / TIFF files
  std::string material = "the material";  // the material's file, named in errors about its maps
};
// InputError unless the material's pixel maps (if any) are the size of the image scene's views,
// naming `material` (its file): render's check of the maps, which check -m makes too.
void CheckMapsFitViews(const Scene& scene, const MaterialMaps& maps, const std::string& material);
int RenderImageViews(const Scene& scene, const Material& material, const MaterialMaps& maps,
                     const RenderImagesConfig& config);
// OUT_NNN.ext for view `index` of output path OUT.ext.
std::string NumberedPath(const std::string& output, size_t index);
// OUT_<name>.ext for view `index` of output path OUT.ext, <name> the view file's stem (OUT_090.png
// for DiLiGenT's 090.png), so that outputs are numbered as their inputs; NumberedPath where two
// views' files share a stem.
std::string ViewNamedPath(const std::string& output, const ImageSetSpec& spec, size_t index);

}  // namespace phongfit

#endif  // PHONGFIT_CLI_COMMANDS_H_

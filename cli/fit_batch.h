// phongfit fit over several scenes: each scene is fitted on its own (one failing scene does not
// stop the others), several at a time, and written to <output-dir>/<scene-stem>.material.json; a
// summary table is printed and optionally written as CSV. The exit code is the worst of the
// scenes' (0 all fits usable, 1 some fit unusable, 2 some scene's input bad, 3 internal error).
//
// Threads: the --threads budget T is split between J = min(--jobs or T, scenes) concurrent fits
// of max(1, T/J) threads each. A fit's result does not depend on its thread count
// (util/parallel.h), so every material is the one `phongfit fit scene.json` writes alone.
#ifndef PHONGFIT_CLI_FIT_BATCH_H_
#define PHONGFIT_CLI_FIT_BATCH_H_

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "fit_output.h"
#include "phongfit/core/export.h"
#include "phongfit/core/material_maps.h"
#include "phongfit/core/model.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_options.h"

namespace phongfit {

struct BatchConfig {
  std::vector<std::string> inputs;  // scene files and folders of them
  std::filesystem::path output_dir;
  std::string summary;  // CSV to write; "" none, "-" standard output
  int jobs = 0;         // scenes fitted at once; 0: one per thread of the budget
  ShadingModel model = ShadingModel::kBlinnPhong;  // every scene's (--model)
  FitOutputOptions output;  // the exports beside each material.json, and the messages' words
  bool quiet = false;       // nothing but errors
  bool progress = false;    // draw a progress bar on standard error
  // --vary: the per-pixel fit of each (image) scene, its maps beside each material.json.
  std::optional<VaryingParameters> vary;
  int map_size = 0;  // with vary: texture-space maps (VaryingFitConfig::map_size)
};

// The scenes the inputs name, in order: a file is itself; a folder gives its *.json files
// (not recursing, sorted by name) except *.material.json, which is what fit writes. Throws
// InputError for a missing path or a folder without scenes.
std::vector<std::filesystem::path> ExpandSceneInputs(const std::vector<std::string>& inputs);

// <output_dir>/<stem>.material.json.
std::filesystem::path BatchOutputPath(const std::filesystem::path& output_dir,
                                      const std::filesystem::path& scene);

struct SceneOutcome {
  std::filesystem::path scene;
  std::filesystem::path output;
  int exit_code = 0;                  // as the process's (error.h)
  std::string message;                // why it failed; "" when usable
  std::vector<std::string> warnings;  // the exports\', as lines for standard error
  std::optional<FitResult> fit;       // absent when the scene could not be fitted
};

// "ok", "unusable", "bad input", "internal error".
std::string_view StatusName(int exit_code);

// One header line and one line per scene (RFC 4180 quoting).
std::string SummaryCsv(const std::vector<SceneOutcome>& outcomes);

// Fits every scene; returns the exit code.
int RunFitBatch(const BatchConfig& config, const FitOptions& options);

}  // namespace phongfit

#endif  // PHONGFIT_CLI_FIT_BATCH_H_

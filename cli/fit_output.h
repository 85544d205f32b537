// A scene's fit written as `phongfit fit` writes it, one function for one scene and for several
// (fit_batch.h): checked, material.json with the image statistics, the exports beside it.
#ifndef PHONGFIT_CLI_FIT_OUTPUT_H_
#define PHONGFIT_CLI_FIT_OUTPUT_H_

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "cli_flags.h"
#include "phongfit/core/export.h"
#include "phongfit/core/scene.h"
#include "phongfit/fit/fit_scene.h"

namespace phongfit {

struct FitOutputOptions {
  std::vector<ExportFormat> exports;  // written beside material.json (ExportPathFor)
  ExportOptions export_options;
  const FlagTable* flags = &FitFlags();  // the words of every message and of material.json
};

// The start of WrittenFit::message (and of the varying fit's).
inline constexpr std::string_view kNotUsable = "the fit is not usable: ";

struct WrittenFit {
  bool written = false;  // material.json (and the exports) written
  int exit_code = 0;     // kExitOk, or kExitFitUnusable (error.h)
  std::string message;   // why the fit is not usable, as kNotUsable + why; "" if it is
  std::vector<std::string> export_warnings;  // lines for standard error (AddExport)
};

// Writes `fit` of `scene` to `output` and each export beside it, all or none; `label` names the
// scene in the exports' warnings. A fit that ended at a non-finite parameter is refused before
// anything is written: JSON would print it as null, and no reader could tell a value from a hole.
// material.json's messages (warnings, reasons) are in the flags' words: whoever reads it ran the
// command line, and `FitOptions::fixed[attenuation.constant] = 0` means nothing there.
WrittenFit WriteSceneFit(const SceneFit& fit, const Scene& scene,
                         const std::filesystem::path& output, const FitOutputOptions& options,
                         const std::string& label);

// Throws InputError where the name of an export of `output` (ExportPathFor) is an input of the run
// (file_util.h: CheckNotAnInput): `fit in.gltf -o in.json --export gltf`, refused before the fit.
void CheckExportPaths(const std::filesystem::path& output, const FitOutputOptions& options);

// material.json's text order: model, ka, kd, ks, shininess, attenuation, maps, then the rest (fit).
nlohmann::ordered_json InReadingOrder(const nlohmann::json& json);

// The "warning: …" lines a person reads after a fit, in the flags' words, less those that say
// the fit's `verdict` (WrittenFit::message, "the fit is not usable: R", printed after them as the
// command's last line, which -q keeps): a warning that contains R would say it twice.
void PrintFitWarnings(const std::vector<std::string>& warnings, const std::string& verdict,
                      const FlagTable& flags);

// `output` with its extension replaced by the format's: out.json → out.mtl.
std::filesystem::path ExportPathFor(const std::filesystem::path& output, ExportFormat format);
// What fit calls that export in its messages (AddExport's role): "mtl export (--export mtl)".
std::string ExportRole(ExportFormat format);

}  // namespace phongfit

#endif  // PHONGFIT_CLI_FIT_OUTPUT_H_

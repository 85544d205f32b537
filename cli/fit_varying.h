// phongfit fit --vary: the per-pixel fit of an image scene (fit/varying_fit.h), written as
// material.json with its maps beside it, all or none; for one scene and for several (fit_batch.h).
#ifndef PHONGFIT_CLI_FIT_VARYING_H_
#define PHONGFIT_CLI_FIT_VARYING_H_

#include <filesystem>
#include <string>
#include <vector>

#include "cli_flags.h"
#include "phongfit/core/export.h"
#include "phongfit/core/material_maps.h"
#include "phongfit/core/model.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_options.h"
#include "phongfit/fit/fit_scene.h"

namespace phongfit {

struct VaryingFitConfig {
  std::string scene;
  std::string output;  // material.json; the maps go beside it
  ShadingModel model = ShadingModel::kBlinnPhong;
  FitOptions options;
  VaryingParameters vary;
  int map_size = 0;  // > 0: texture-space maps, map_size × map_size texels (FitSceneVarying)
  // Written beside material.json with the maps as textures (ExportWithMaps): mtl or gltf.
  std::vector<ExportFormat> exports;
  ExportOptions export_options;
  bool quiet = false;
  bool progress =
      true;  // the views' decoding shown (unless quiet); off in a batch, which has its own
  const FlagTable* flags = &FitFlags();
};

struct WrittenVaryingFit {
  SceneVaryingFit fit;
  int exit_code = 0;    // kExitOk, or kExitFitUnusable: the files are written all the same
  std::string message;  // "the fit is not usable: …" in the flags' words; "" if it is usable
  std::vector<std::string> export_warnings;  // lines for standard error (AddExport)
};

// Reads the scene, checks material.json and every map path against the run's inputs, fits and
// writes them all or none. Throws InputError for bad input (nothing is written then).
WrittenVaryingFit FitAndWriteVarying(const VaryingFitConfig& config);

// The shared material and the fit's figures as a FitResult, for the batch summary's row.
FitResult SummaryOf(const VaryingFitResult& fit);

// FitAndWriteVarying for one scene, with its report on standard error; returns the exit code.
int RunFitVarying(const VaryingFitConfig& config);

}  // namespace phongfit

#endif  // PHONGFIT_CLI_FIT_VARYING_H_

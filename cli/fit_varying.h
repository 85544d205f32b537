// phongfit fit --vary: the per-pixel fit of one image scene (fit/varying_fit.h), written as
// material.json with its maps beside it, all or none.
#ifndef PHONGFIT_CLI_FIT_VARYING_H_
#define PHONGFIT_CLI_FIT_VARYING_H_

#include <string>

#include "cli_flags.h"
#include "phongfit/core/material_maps.h"
#include "phongfit/core/model.h"
#include "phongfit/fit/fit_options.h"

namespace phongfit {

struct VaryingFitConfig {
  std::string scene;
  std::string output;  // material.json; the maps go beside it
  ShadingModel model = ShadingModel::kBlinnPhong;
  FitOptions options;
  VaryingParameters vary;
  bool quiet = false;
  const FlagTable* flags = &FitFlags();
};

// Fits, writes and reports; returns the exit code (kExitFitUnusable where the fit is not usable:
// the files are written all the same, saying why).
int RunFitVarying(const VaryingFitConfig& config);

}  // namespace phongfit

#endif  // PHONGFIT_CLI_FIT_VARYING_H_

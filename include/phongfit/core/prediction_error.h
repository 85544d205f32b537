// How well a material predicts measured samples (held-out images, say): with r_ic = I_c(sample i)
// − observed_ic over the N usable samples and 3 channels,
//   rms          = √(Σ r² / 3N)
//   relative_rms = √(Σ r² / Σ observed²)   (the error's share of the signal's energy)
//   median_relative = median_i ‖r_i‖ / ‖observed_i‖   (RGB norms; samples with ‖observed_i‖ = 0
//                                                       have no relative error and are skipped)
#ifndef PHONGFIT_CORE_PREDICTION_ERROR_H_
#define PHONGFIT_CORE_PREDICTION_ERROR_H_

#include <nlohmann/json.hpp>
#include <vector>

#include "phongfit/core/material_maps.h"
#include "phongfit/core/model.h"
#include "phongfit/core/samples.h"
#include "phongfit/core/scene.h"

namespace phongfit {

struct PredictionError {
  size_t samples = 0;
  double rms = 0.0;
  double relative_rms = 0.0;
  double median_relative = 0.0;
};

// The model's value for every sample (rows whose geometry is undefined get NaN and are left out
// of the errors below).
// With `maps`, row i takes the maps' values at pixel[i] (one entry per row, in the maps'
// coordinates).
std::vector<Rgb> PredictSamples(const Scene& scene, const SampleSet& samples,
                                const Material& material, const MaterialMaps& maps = MaterialMaps(),
                                const std::vector<int32_t>& pixel = {});

// The errors over the rows whose `include` entry is non-zero (empty: every row).
PredictionError ComputePredictionError(const SampleSet& samples, const std::vector<Rgb>& predicted,
                                       const std::vector<uint8_t>& include = {});

nlohmann::json PredictionErrorToJson(const PredictionError& error);

}  // namespace phongfit

#endif  // PHONGFIT_CORE_PREDICTION_ERROR_H_

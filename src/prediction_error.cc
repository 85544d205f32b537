#include "phongfit/core/prediction_error.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "phongfit/core/shading.h"

namespace phongfit {

std::vector<Rgb> PredictSamples(const Scene& scene, const SampleSet& samples,
                                const Material& material, const MaterialMaps& maps,
                                const std::vector<int32_t>& pixel) {
  std::vector<Rgb> predicted(samples.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (size_t i = 0; i < samples.size(); ++i) {
    SampleGeometry g;
    if (!ComputeSampleGeometry(scene, samples, i, material.model, &g)) {
      predicted[i] = {nan, nan, nan};  // left out below; never written
      continue;
    }
    const Material m = maps.empty() ? material : maps.At(material, pixel[i]);
    predicted[i] = Shade(m, g, LightingOf(scene, samples.light[i]));
  }
  return predicted;
}

PredictionError ComputePredictionError(const SampleSet& samples, const std::vector<Rgb>& predicted,
                                       const std::vector<uint8_t>& include) {
  PredictionError out;
  double sum_r2 = 0.0, sum_o2 = 0.0;
  std::vector<double> relative;
  relative.reserve(samples.size());
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!include.empty() && !include[i]) continue;
    const Rgb& p = predicted[i];
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) continue;
    double r2 = 0.0, o2 = 0.0;
    for (int c = 0; c < 3; ++c) {
      const double r = p[c] - samples.value[i][c];
      r2 += r * r;
      o2 += samples.value[i][c] * samples.value[i][c];
    }
    sum_r2 += r2;
    sum_o2 += o2;
    if (o2 > 0.0) relative.push_back(std::sqrt(r2 / o2));
    ++out.samples;
  }
  if (out.samples == 0) return out;
  out.rms = std::sqrt(sum_r2 / (3.0 * out.samples));
  // All-black observations have no relative error: report 0 rather than 0/0.
  out.relative_rms = sum_o2 > 0.0 ? std::sqrt(sum_r2 / sum_o2) : 0.0;
  if (!relative.empty()) {
    auto mid = relative.begin() + relative.size() / 2;
    std::nth_element(relative.begin(), mid, relative.end());
    out.median_relative = *mid;
  }
  return out;
}

nlohmann::json PredictionErrorToJson(const PredictionError& error) {
  return {{"samples", error.samples},
          {"rms", error.rms},
          {"relative_rms", error.relative_rms},
          {"median_relative", error.median_relative}};
}

}  // namespace phongfit

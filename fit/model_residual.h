// The residuals of a run of samples under any model, from its descriptor alone: √w·(I_c(θ) −
// observed_c) with I from Model::Shade<T>, differentiated by Ceres' Jets. Used by the generic fit
// (generic_fit.cc) and by the plain autodiff reference (autodiff_fit.cc).
#ifndef PHONGFIT_FIT_MODEL_RESIDUAL_H_
#define PHONGFIT_FIT_MODEL_RESIDUAL_H_

#include <ceres/ceres.h>

#include <cmath>

#include "phongfit/fit/fit_data.h"

namespace phongfit {

template <typename Model>
struct ModelBlockResidual {
  ModelBlockResidual(const FitData& data, size_t begin, size_t count)
      : data(data), begin(begin), count(count) {}

  template <typename T>
  bool operator()(const T* const* parameters, T* residuals) const {
    using std::isfinite;
    const T* theta = parameters[0];
    for (size_t k = 0; k < count; ++k) {
      const size_t i = begin + k;
      T rgb[3];
      Model::Shade(theta, data.Geometry(i), data.lighting[data.light[i]], rgb);
      const double sqrt_w = std::sqrt(data.Weight(i));
      for (int c = 0; c < 3; ++c) {
        // A pole of the model (an attenuation polynomial at 0 where a user held a = 0) is no
        // valid point: Ceres then shortens the step.
        if (!isfinite(rgb[c])) return false;
        residuals[3 * k + c] = sqrt_w * (rgb[c] - data.observed[i][c]);
      }
    }
    return true;
  }

  // θ as one block of Model::kNumParameters (the caller holds entries with a SubsetManifold).
  static ceres::CostFunction* Create(const FitData& data, size_t begin, size_t count) {
    auto* cost = new ceres::DynamicAutoDiffCostFunction<ModelBlockResidual, Model::kNumParameters>(
        new ModelBlockResidual(data, begin, count));
    cost->AddParameterBlock(Model::kNumParameters);
    cost->SetNumResiduals(static_cast<int>(3 * count));
    return cost;
  }

  const FitData& data;
  size_t begin, count;
};

}  // namespace phongfit

#endif  // PHONGFIT_FIT_MODEL_RESIDUAL_H_

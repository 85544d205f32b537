#include "autodiff_fit.h"

#include <ceres/ceres.h>

#include <cmath>
#include <vector>

#include "model_residual.h"
#include "phongfit/core/shading_models.h"
#include "solve.h"

namespace phongfit {

double FitMaterialAutodiff(const FitData& data, const ParameterPlan& plan,
                           const FitOptions& options, const AutodiffFitOptions& autodiff,
                           std::array<double, kNumParameters>* theta, int* iterations) {
  ceres::Problem problem;
  const size_t per_block = static_cast<size_t>(std::max(1, autodiff.samples_per_block));
  for (size_t begin = 0; begin < data.size(); begin += per_block) {
    const size_t count = std::min(per_block, data.size() - begin);
    ceres::CostFunction* cost = VisitModel(data.model, [&](auto descriptor) {
      return ModelBlockResidual<decltype(descriptor)>::Create(data, begin, count);
    });
    problem.AddResidualBlock(cost, nullptr, theta->data());
  }
  std::vector<int> constant;
  for (int i = 0; i < kNumParameters; ++i) {
    if (!plan.free[i]) {
      constant.push_back(i);
      (*theta)[i] = plan.theta[i];
    } else if (i == kLogShininess) {
      problem.SetParameterLowerBound(theta->data(), i, std::log(kMinShininess));
      problem.SetParameterUpperBound(theta->data(), i, std::log(kMaxShininess));
    } else {
      problem.SetParameterLowerBound(theta->data(), i, 0.0);
    }
  }
  if (!constant.empty()) {
    problem.SetManifold(theta->data(), new ceres::SubsetManifold(kNumParameters, constant));
  }
  ceres::Solver::Options solver_options;
  SetStoppingRules(options, &solver_options);
  solver_options.linear_solver_type = autodiff.linear_solver;
  solver_options.num_threads = autodiff.num_threads;
  solver_options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  if (iterations != nullptr) *iterations = static_cast<int>(summary.iterations.size()) - 1;
  return summary.final_cost;
}

}  // namespace phongfit

// The standard errors of a fit (estimate_uncertainty.h): UncertaintyAnalysis's steps in the order
// Run() takes them, each ending the analysis with a note where no standard error can be given.
#include "estimate_uncertainty.h"

#include <string_view>
#include <utility>
#include <vector>

#include "uncertainty_analysis.h"

namespace phongfit {

namespace uncertainty {

UncertaintyAnalysis::UncertaintyAnalysis(
    const FitData& data, const double* theta, const std::vector<int>& free,
    const ceres::LossFunction* loss, std::string_view loss_name, int residuals_per_sample,
    int num_threads, double null_direction_ratio, bool test_noise_model,
    const NormalEquations* sums_at_theta, std::vector<int> unconditional)
    : data_(data),
      theta_(theta),
      free_(free),
      loss_(loss),
      loss_name_(loss_name),
      residuals_per_sample_(residuals_per_sample),
      num_threads_(num_threads),
      null_direction_ratio_(null_direction_ratio),
      test_noise_model_(test_noise_model),
      sums_at_theta_(sums_at_theta),
      unconditional_(std::move(unconditional)) {}

FitUncertainty UncertaintyAnalysis::Run() {
  out_.parameters = free_.size();
  out_.residuals = static_cast<size_t>(residuals_per_sample_) * data_.size();
  if (free_.empty()) {
    out_.note = "every parameter is fixed";
    return out_;
  }
  if (!SumCurvature()) return out_;
  if (!FindActive()) return out_;
  AnalyseSpectrum();
  FindBounds();
  if (!EstimateSigma()) return out_;
  ChooseNoiseModel();
  ComputeCovariance();
  MeasureStopDistance();
  ReportStandardErrors();
  CheckOutlierShift();
  return out_;
}

}  // namespace uncertainty

FitUncertainty EstimateUncertainty(const FitData& data, const double* theta,
                                   const std::vector<int>& free, const ceres::LossFunction* loss,
                                   std::string_view loss_name, int residuals_per_sample,
                                   int num_threads, double null_direction_ratio,
                                   bool test_noise_model, const NormalEquations* sums_at_theta,
                                   const std::vector<int>& unconditional) {
  return uncertainty::UncertaintyAnalysis(data, theta, free, loss, loss_name, residuals_per_sample,
                                          num_threads, null_direction_ratio, test_noise_model,
                                          sums_at_theta, unconditional)
      .Run();
}

}  // namespace phongfit

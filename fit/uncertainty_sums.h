// The passes over the samples behind a fit's standard errors (estimate_uncertainty.h): the robust
// loss's matrices A, B and the kept residuals' least squares (AccumulateRobust), B alone for
// plain least squares (AccumulateMeat), and the sums that compare equal with relative noise
// (AccumulateNoiseModel). Each sums chunks in order: the same bits for any thread count.
#ifndef PHONGFIT_FIT_UNCERTAINTY_SUMS_H_
#define PHONGFIT_FIT_UNCERTAINTY_SUMS_H_

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <cstddef>

#include "phongfit/core/model.h"
#include "phongfit/fit/fit_data.h"

namespace phongfit::uncertainty {

using Matrix13 = Eigen::Matrix<double, kNumParameters, kNumParameters>;

// The robust loss's matrices over all 13 parameters (see the file comment of uncertainty.h).
struct RobustSums {
  Matrix13 hessian = Matrix13::Zero();  // A = Σ (ρ' + 2sρ'')·w·g gᵀ
  Matrix13 ceres = Matrix13::Zero();    // Σ ρ'·w·g gᵀ, what Ceres' solver used
  Matrix13 meat = Matrix13::Zero();     // B = Σ (ρ'·w·r)²·g gᵀ
  Eigen::Matrix<double, kNumParameters, 1> gradient =
      Eigen::Matrix<double, kNumParameters, 1>::Zero();  // Σ ρ'·w·r·g, the cost's gradient
  double cost = 0.0;                                     // ½Σρ(s)
  size_t downweighted = 0;                               // residuals with ρ' ≤ ½
  // Plain least squares over the residuals kept (ρ' > ½): Σ w·g gᵀ and Σ w·r·g.
  Matrix13 kept = Matrix13::Zero();
  Eigen::Matrix<double, kNumParameters, 1> kept_gradient =
      Eigen::Matrix<double, kNumParameters, 1>::Zero();

  RobustSums& operator+=(const RobustSums& other) {
    hessian += other.hessian;
    ceres += other.ceres;
    meat += other.meat;
    gradient += other.gradient;
    cost += other.cost;
    downweighted += other.downweighted;
    kept += other.kept;
    kept_gradient += other.kept_gradient;
    return *this;
  }
};

// The robust loss's sums at θ over every sample.
RobustSums AccumulateRobust(const FitData& data, const double* theta,
                            const ceres::LossFunction& loss, int num_threads);

// B = Σ (w·r)²·g gᵀ for plain least squares (sampled beyond 2^18 samples; uncertainty_sums.cc).
Matrix13 AccumulateMeat(const FitData& data, const double* theta, int num_threads);

// The sums that compare equal variance with relative noise (variance τ²μ², μ the prediction)
// over the weighted residuals e = √w·r of the first `channels` channels.
struct NoiseModelSums {
  double squares = 0.0;           // Σ e²
  double relative_squares = 0.0;  // Σ e²/μ²
  double log_prediction = 0.0;    // Σ log μ²
  size_t count = 0;

  NoiseModelSums& operator+=(const NoiseModelSums& other) {
    squares += other.squares;
    relative_squares += other.relative_squares;
    log_prediction += other.log_prediction;
    count += other.count;
    return *this;
  }
};

// The noise-model sums over the first `channels` channels (uncertainty_sums.cc).
NoiseModelSums AccumulateNoiseModel(const FitData& data, const double* theta, int channels,
                                    double min_prediction, int num_threads);

}  // namespace phongfit::uncertainty

#endif  // PHONGFIT_FIT_UNCERTAINTY_SUMS_H_

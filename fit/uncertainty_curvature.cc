// UncertaintyAnalysis's steps up to the noise model: the curvature A = Σ w·g gᵀ (a robust loss's
// A and B), the parameters the data constrain, whether the fitted highlight shows in enough
// samples, the spectrum of the scaled curvature S and its null space, the parameters at a bound,
// σ̂ from the cost over m − p degrees of freedom, and the choice between plain least squares and
// a sandwich P B P (relative noise, a robust loss).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "parameter_plan.h"
#include "phongfit/fit/fit_options.h"
#include "sample_cost.h"
#include "uncertainty_analysis.h"
#include "uncertainty_sums.h"
#include "util/format.h"
#include "util/parallel.h"

namespace phongfit::uncertainty {

bool UncertaintyAnalysis::SumCurvature() {
  if (loss_ == nullptr) {
    out_.method = "least squares";
    // The solve's last pass, where it was at θ, is this pass (sample_cost.h SumsAtTheta).
    NormalEquations sums;
    if (sums_at_theta_ != nullptr) {
      sums = *sums_at_theta_;
    } else {
      Accumulate(data_, theta_, nullptr, /*with_jacobian=*/true, num_threads_, &sums);
    }
    for (int a = 0; a < kNumParameters; ++a) {
      for (int b = 0; b < kNumParameters; ++b) curvature_(a, b) = sums.jtj[a][b];
      gradient_(a) = sums.jtr[a];
    }
    cost_ = sums.cost;
  } else {
    SumRobustCurvature();
  }
  if (!curvature_.allFinite() || !std::isfinite(cost_) ||
      (loss_ != nullptr && !meat_.allFinite())) {
    out_.note = "the Jacobian at the solution is not finite";
    return false;
  }
  return true;
}

void UncertaintyAnalysis::SumRobustCurvature() {
  out_.method = "sandwich (" + std::string(loss_name_) + ")";
  const RobustSums sums = AccumulateRobust(data_, theta_, *loss_, num_threads_);
  curvature_ = sums.hessian;
  meat_ = sums.meat;
  gradient_ = sums.gradient;
  kept_ = sums.kept;
  kept_gradient_ = sums.kept_gradient;
  cost_ = sums.cost;
  out_.downweighted_fraction = static_cast<double>(sums.downweighted) /
                               static_cast<double>(std::max<size_t>(out_.residuals, 1));
  if (out_.downweighted_fraction > kBreakdownFraction) {
    out_.untrustworthy =
        FormatShort(100.0 * out_.downweighted_fraction) +
        "% of the residuals are down-weighted by the " + std::string(loss_name_) +
        " loss (given at most half their least-squares weight): beyond " +
        FormatShort(100.0 * kBreakdownFraction) +
        "% the robust estimate may have broken down (its bias can exceed the standard errors "
        "many times); clean the outliers from the samples or fit them with FitOptions::fixed";
  }
  // A must be positive definite over the free parameters to be a Hessian at a minimum; Cauchy's
  // ρ'' < 0 can break that where many residuals are large. Ceres' form is then the safe choice.
  Eigen::MatrixXd free_block(free_.size(), free_.size());
  for (size_t a = 0; a < free_.size(); ++a) {
    for (size_t b = 0; b < free_.size(); ++b) free_block(a, b) = curvature_(free_[a], free_[b]);
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> check(free_block, Eigen::EigenvaluesOnly);
  if (!(check.eigenvalues().minCoeff() > 0.0)) {
    curvature_ = sums.ceres;
    out_.note =
        "the loss's Hessian is not positive definite at the solution: Ceres' "
        "ρ'-weighted Gauss-Newton matrix is used as the sandwich's bread";
  }
}

bool UncertaintyAnalysis::FindActive() {
  // Columns with no effect on any prediction (e.g. log s where ks = 0). For log s, whose unit
  // step is a factor e in s, "no effect" is one below 1e-9 of the values' norm: under float32
  // rounding (6e-8), so that a ks at rounding level (1e-16) does not pass for a measured
  // highlight.
  value_norm_ = std::sqrt(WeightedSquareSum(data_, num_threads_));
  for (int j : free_) {
    const bool no_effect = j == kLogShininess ? !(std::sqrt(curvature_(j, j)) > 1e-9 * value_norm_)
                                              : !(curvature_(j, j) > 0.0);
    if (!no_effect) {
      active_.push_back(j);
    } else if (j == kLogShininess) {
      out_.unconstrained.emplace_back(
          j, "ks ≈ 0 at the solution: no highlight is fitted, so the shininess changes no value");
    } else {
      out_.unconstrained.emplace_back(
          j, "changes no predicted value at the solution (its derivative is 0 for every sample)");
    }
  }
  CheckHighlightSamples();
  // Where the fitted highlight vanishes (log s changes no value), ks is not determined either:
  // a narrower lobe (a larger s, which the data cannot tell) hides any ks from every sample, so
  // ks ≈ 0 is one of many equally good answers, not a measurement of "no highlight". Those
  // channels get no standard error; the values predicted do not depend on which is chosen.
  no_highlight_ = std::any_of(out_.unconstrained.begin(), out_.unconstrained.end(),
                              [](const auto& u) { return u.first == kLogShininess; }) &&
                  !out_.ambiguous;
  if (no_highlight_) {
    std::vector<int> kept;
    for (int j : active_) {
      if (j >= kKs && j < kKs + 3) {
        out_.unconstrained.emplace_back(
            j,
            "no sample shows a highlight at the solution: a narrower lobe would hide any ks, "
            "so the data do not determine it");
      } else {
        kept.push_back(j);
      }
    }
    active_ = kept;
  }
  q_ = static_cast<int>(active_.size());
  if (q_ == 0) {
    out_.note = "no free parameter changes a predicted value";
    return false;
  }
  return true;
}

void UncertaintyAnalysis::CheckHighlightSamples() {
  const bool shininess_active =
      std::find(active_.begin(), active_.end(), kLogShininess) != active_.end();
  if (!shininess_active) return;
  const size_t showing = SamplesShowingHighlight(data_, theta_, kMinHighlightSamples);
  if (showing >= kMinHighlightSamples) return;
  active_.erase(std::find(active_.begin(), active_.end(), kLogShininess));
  if (showing == 0) {
    out_.unconstrained.emplace_back(
        kLogShininess, "ks ≈ 0 at the solution: no sample shows the fitted highlight above " +
                           FormatShort(kVisibleHighlight) +
                           " of its value, so the shininess changes no value");
  } else {
    out_.unconstrained.emplace_back(kLogShininess,
                                    "only " + std::to_string(showing) +
                                        " sample(s) show the fitted highlight above " +
                                        FormatShort(kVisibleHighlight) +
                                        " of their value: the highlight's width is not measured");
    out_.ambiguous = true;
    // What those samples say is then split between the lobe and the other terms at random:
    // the whole fit is biased, not ks and s alone (measured on a random noise-free scene, seed
    // 437000191203: kd 4.6× low, ka 0.04% off, neither named). Every fitted value is named.
    out_.untrustworthy += std::string(out_.untrustworthy.empty() ? "" : "; ") + "only " +
                          std::to_string(showing) +
                          " sample(s) show the fitted highlight, so its width is not measured";
  }
}

void UncertaintyAnalysis::AnalyseSpectrum() {
  const int q = q_;
  scale_.resize(q);
  for (int a = 0; a < q; ++a) scale_(a) = std::sqrt(curvature_(active_[a], active_[a]));
  s_.resize(q, q);
  for (int a = 0; a < q; ++a) {
    for (int b = 0; b < q; ++b) {
      s_(a, b) = curvature_(active_[a], active_[b]) / (scale_(a) * scale_(b));
    }
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(s_);
  const Eigen::VectorXd& lambda = eigen.eigenvalues();  // ascending
  const Eigen::MatrixXd& v = eigen.eigenvectors();
  const double lambda_max = std::max(lambda(q - 1), std::numeric_limits<double>::min());
  // Rounding in the sums cannot resolve eigenvalues below ε·λ_max: the floor keeps κ finite.
  const double lambda_floor = std::numeric_limits<double>::epsilon() * lambda_max;
  out_.condition_number = lambda_max / std::max(lambda(0), lambda_floor);

  // The null space: directions with λ below the threshold. A parameter is not constrained where
  // at least 10% of its unit vector lies in it (|component| ≥ 0.32): it can move that far along
  // directions the data do not see. Per parameter, not per direction: where several λ vanish,
  // the eigenvectors within the null space are arbitrary, their span is not.
  pseudo_inverse_ = Eigen::MatrixXd::Zero(q, q);
  Eigen::VectorXd null_weight = Eigen::VectorXd::Zero(q);
  double null_lambda = INFINITY;
  for (int k = 0; k < q; ++k) {
    if (lambda(k) >= null_direction_ratio_ * lambda_max) {
      pseudo_inverse_ += v.col(k) * v.col(k).transpose() / lambda(k);
    } else {
      null_weight += v.col(k).cwiseAbs2();
      null_lambda = std::min(null_lambda, std::max(lambda(k), 0.0) / lambda_max);
    }
  }
  constexpr double kInNullSpace = 0.1;
  in_null_.assign(q, 0);
  std::string names;
  for (int a = 0; a < q; ++a) {
    if (null_weight(a) < kInNullSpace) continue;
    in_null_[a] = 1;
    names += (names.empty() ? "" : ", ") + ParameterName(active_[a]);
  }
  for (int a = 0; a < q; ++a) {
    if (!in_null_[a]) continue;
    out_.unconstrained.emplace_back(
        active_[a],
        "the data do not separate " + names +
            " (a null direction of the Jacobian: λ/λ_max = " + FormatShort(null_lambda) + ")");
    out_.ambiguous = true;
  }
}

void UncertaintyAnalysis::FindBounds() {
  at_bound_.assign(q_, 0);
  for (int a = 0; a < q_; ++a) {
    if (in_null_[a]) continue;
    const int j = active_[a];
    // The pull, in units of the residuals' norm: |∂cost/∂θ_j| / √A_jj above rounding.
    const bool pulled_down = PullsAboveBound(-gradient_(j), scale_(a), value_norm_);
    const bool pulled_up = PullsAboveBound(gradient_(j), scale_(a), value_norm_);
    std::string why;
    if (j == kLogShininess) {
      if (theta_[j] <= std::log(kMinShininess) + 1e-9) {
        why = std::string("at its lower bound ") + FormatShort(kMinShininess) +
              (pulled_down ? ": the data pull it below" : "") +
              " (a lobe that broad is nearly constant: ks trades with ka and kd)";
      } else if (theta_[j] >= std::log(kMaxShininess) - 1e-9) {
        why = std::string("at its upper bound ") + FormatShort(kMaxShininess) +
              (pulled_up ? ": the data pull it above" : "") +
              " (a highlight narrower than the samples resolve: ks is not measured)";
      }
      if (!why.empty()) {
        out_.untrustworthy +=
            std::string(out_.untrustworthy.empty() ? "" : "; ") + "the shininess is " + why;
      }
    } else if (theta_[j] * scale_(a) <= 1e-9 * value_norm_) {
      why = std::string("at its lower bound 0") +
            (pulled_down ? ": the data pull it below" : ": the data agree with 0");
    }
    if (why.empty()) continue;
    at_bound_[a] = 1;
    out_.at_bound.emplace_back(j, why);
  }
}

bool UncertaintyAnalysis::EstimateSigma() {
  if (out_.residuals <= out_.parameters) {
    out_.note = "no residual degrees of freedom (" + std::to_string(out_.residuals) +
                " residuals for " + std::to_string(out_.parameters) +
                " parameters): standard errors cannot be estimated";
    return false;
  }
  dof_ = static_cast<double>(out_.residuals - out_.parameters);
  // No residual is known below the rounding of its own computation: a dozen or so operations,
  // each off by up to ε of the value (16ε·rms, rms the root mean square of √w·y). On exact data
  // σ̂ would otherwise be the rounding of one fit's sums, and the intervals would claim more
  // digits than double precision resolves along the worst-determined directions (measured: ks
  // 1e-5 off where a single sample sees a highlight of s ≈ 1e5, with intervals of 1e-9).
  const double rounding_sigma = RoundingSigma(value_norm_, out_.residuals);
  out_.residual_sigma = std::max(std::sqrt(2.0 * cost_ / dof_), rounding_sigma);
  return true;
}

void UncertaintyAnalysis::ChooseNoiseModel() {
  sandwich_ = loss_ != nullptr;
  if (loss_ == nullptr && test_noise_model_ &&
      out_.residual_sigma > 1e-9 * value_norm_ / std::sqrt(static_cast<double>(out_.residuals))) {
    // Predictions below 1e-6 of the values' rms are left out (AccumulateNoiseModel).
    const double min_prediction =
        1e-6 * value_norm_ / std::sqrt(static_cast<double>(out_.residuals));
    const NoiseModelSums noise =
        AccumulateNoiseModel(data_, theta_, residuals_per_sample_, min_prediction, num_threads_);
    out_.noise_model = "constant";
    if (noise.count > out_.parameters && noise.squares > 0.0) {
      const double n = static_cast<double>(noise.count);
      const double evidence =
          n * (std::log(noise.squares / n) - std::log(noise.relative_squares / n)) -
          noise.log_prediction;
      if (evidence > kRelativeNoiseEvidence) {
        out_.noise_model = "relative";
        out_.relative_sigma =
            std::sqrt(noise.relative_squares / (n - static_cast<double>(out_.parameters)));
        out_.method = "sandwich (relative noise)";
        meat_ = AccumulateMeat(data_, theta_, num_threads_);
        sandwich_ = meat_.allFinite();
      }
    }
  }
  b_scaled_.resize(q_, q_);
  if (sandwich_) {
    for (int a = 0; a < q_; ++a) {
      for (int b = 0; b < q_; ++b)
        b_scaled_(a, b) = meat_(active_[a], active_[b]) / (scale_(a) * scale_(b));
    }
  }
}

}  // namespace phongfit::uncertainty

// UncertaintyAnalysis's steps from the covariance on: Cov = σ̂²·P (least squares) or
// m/(m − p)·P B P (a sandwich), unconditional and conditional on the parameters at a bound, the
// distance from θ at which the solver stopped, the standard errors reported in θ's units, and
// how far a robust loss's outliers move the fit.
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

Eigen::MatrixXd UncertaintyAnalysis::CovarianceOf(const Eigen::MatrixXd& p,
                                                  const Eigen::MatrixXd& b) const {
  if (!sandwich_) return Eigen::MatrixXd(out_.residual_sigma * out_.residual_sigma * p);
  return Eigen::MatrixXd((static_cast<double>(out_.residuals) / dof_) * p * b * p);
}

void UncertaintyAnalysis::CovarianceOver(const std::vector<int>& kept, Eigen::MatrixXd* covariance,
                                         Eigen::MatrixXd* inverse) const {
  const int r = static_cast<int>(kept.size());
  Eigen::MatrixXd s_kept(r, r), b_kept = Eigen::MatrixXd::Zero(r, r);
  for (int a = 0; a < r; ++a) {
    for (int b = 0; b < r; ++b) {
      s_kept(a, b) = s_(kept[a], kept[b]);
      if (sandwich_) b_kept(a, b) = b_scaled_(kept[a], kept[b]);
    }
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen_kept(s_kept);
  const double kept_max =
      std::max(eigen_kept.eigenvalues()(r - 1), std::numeric_limits<double>::min());
  Eigen::MatrixXd p_kept = Eigen::MatrixXd::Zero(r, r);
  for (int k = 0; k < r; ++k) {
    const double lambda_k = eigen_kept.eigenvalues()(k);
    if (lambda_k < null_direction_ratio_ * kept_max) continue;
    p_kept +=
        eigen_kept.eigenvectors().col(k) * eigen_kept.eigenvectors().col(k).transpose() / lambda_k;
  }
  const Eigen::MatrixXd c_kept = CovarianceOf(p_kept, b_kept);
  *covariance = Eigen::MatrixXd::Zero(q_, q_);
  if (inverse != nullptr) *inverse = Eigen::MatrixXd::Zero(q_, q_);
  for (int a = 0; a < r; ++a) {
    for (int b = 0; b < r; ++b) {
      (*covariance)(kept[a], kept[b]) = c_kept(a, b);
      if (inverse != nullptr) (*inverse)(kept[a], kept[b]) = p_kept(a, b);
    }
  }
}

bool UncertaintyAnalysis::Unconditional(int j) const {
  return j == kAttLinear || j == kAttQuadratic ||
         std::find(unconditional_.begin(), unconditional_.end(), j) != unconditional_.end();
}

void UncertaintyAnalysis::ComputeCovariance() {
  covariance_ = CovarianceOf(pseudo_inverse_, b_scaled_);  // in scaled units
  // With parameters at a bound, the others' covariance is the one with those held there: over
  // the rows and columns of the rest, with the null directions of that block left out as in
  // AnalyseSpectrum.
  conditional_ = covariance_;
  rest_inverse_ = pseudo_inverse_;
  std::vector<int> kept;  // the rest, and the parameters at a bound that do not condition
  for (int a = 0; a < q_; ++a) {
    if (!at_bound_[a]) rest_.push_back(a);
    if (!at_bound_[a] || Unconditional(active_[a])) kept.push_back(a);
  }
  if (out_.at_bound.empty() || rest_.empty()) return;
  CovarianceOver(rest_, &conditional_, &rest_inverse_);
  if (kept.size() == rest_.size()) return;
  if (static_cast<int>(kept.size()) == q_) {
    conditional_ = covariance_;
  } else {
    CovarianceOver(kept, &conditional_, nullptr);
  }
}

void UncertaintyAnalysis::MeasureStopDistance() {
  if (loss_ != nullptr) return;
  Eigen::VectorXd g = Eigen::VectorXd::Zero(q_);
  for (int a : rest_) {
    if (!in_null_[a]) g(a) = gradient_(active_[a]) / scale_(a);
  }
  const double sigma = std::max(out_.residual_sigma,
                                kStopRoundingSlack * RoundingSigma(value_norm_, out_.residuals));
  const Eigen::VectorXd step = -(rest_inverse_ * g);  // in scaled units
  // P is positive semi-definite: a negative quadratic form is rounding.
  const double d2 = std::max(-g.dot(step), 0.0);
  out_.stop_distance = sigma > 0.0 ? std::sqrt(d2) / sigma : 0.0;
  // The step's largest change, judged as ProbeNonConvergence judges a probe's
  // (ChangeReference).
  for (int a : rest_) {
    const int j = active_[a];
    const double change = step(a) / scale_(a);
    const double relative = std::abs(change) / ChangeReference(theta_, j, theta_[j] + change);
    if (std::isfinite(relative)) out_.stop_step = std::max(out_.stop_step, relative);
  }
}

void UncertaintyAnalysis::ReportStandardErrors() {
  out_.available = true;
  for (int a = 0; a < q_; ++a) {
    if (in_null_[a]) continue;
    const int j = active_[a];
    if (at_bound_[a]) {
      // The one-sided limit from the unconditional standard error: were the truth beyond it, an
      // estimate this close to the bound would happen less than 5% of the time.
      const double se = std::sqrt(std::max(covariance_(a, a), 0.0)) / scale_(a);
      if (!std::isfinite(se)) continue;
      const bool upper = j == kLogShininess && theta_[j] >= std::log(kMaxShininess) - 1e-9;
      double limit = upper ? theta_[j] - 1.645 * se : theta_[j] + 1.645 * se;
      // A shininess limit beyond the fit's other bound excludes nothing the fit can give: that
      // bound is the limit (unclamped, a flat lobe at 1e-2 gave limits up to e^709 and beyond:
      // 1.4e147, or Inf, a JSON null).
      if (j == kLogShininess) {
        limit = std::clamp(limit, std::log(kMinShininess), std::log(kMaxShininess));
      }
      out_.bound_limit.emplace_back(j, limit);
      continue;
    }
    const double se = std::sqrt(std::max(conditional_(a, a), 0.0)) / scale_(a);
    if (!std::isfinite(se)) continue;
    if (j == kLogShininess && se > kMaxLogShininessError) {
      out_.unconstrained.emplace_back(
          j, "the highlight's width is not measured: the standard error of log s is " +
                 FormatShort(se) + " (s is not known to within a factor e)");
      out_.ambiguous = true;
      continue;
    }
    out_.standard_error.emplace_back(j, se);
    if (j == kLogShininess) {
      out_.shininess_standard_error = std::exp(theta_[j]) * se;
    } else if (theta_[j] > 0.0 && se > theta_[j]) {
      out_.warnings.push_back(ParameterName(j) + " is poorly determined: its standard error is " +
                              FormatShort(se / theta_[j]) + " times its value");
    }
  }
  // ks and s describe one highlight: where its width is not determined (s in a null direction,
  // or not measured), neither is any ks channel, whatever share of the null direction its
  // column carries: a change of s moves every channel's ks with it (measured on random scenes
  // where one or two samples see a narrow highlight: the null direction held ks.r and s, while
  // ks.g, with a larger column, stayed "determined" and 50× off).
  const bool width_unknown =
      std::any_of(out_.unconstrained.begin(), out_.unconstrained.end(),
                  [](const auto& u) { return u.first == kLogShininess; }) &&
      std::any_of(out_.standard_error.begin(), out_.standard_error.end(),
                  [](const auto& e) { return e.first >= kKs && e.first < kKs + 3; });
  if (width_unknown && !no_highlight_) {
    std::vector<std::pair<int, double>> kept;
    for (const auto& [j, se] : out_.standard_error) {
      if (j >= kKs && j < kKs + 3) {
        out_.unconstrained.emplace_back(
            j, "the highlight's width (shininess) is not determined, and ks changes with it");
        out_.ambiguous = true;
      } else {
        kept.emplace_back(j, se);
      }
    }
    out_.standard_error = kept;
  }
  std::sort(out_.standard_error.begin(), out_.standard_error.end());
}

void UncertaintyAnalysis::CheckOutlierShift() {
  if (loss_ == nullptr || rest_.empty()) return;
  std::vector<int> shown;  // positions in `active_` with a standard error
  for (int a : rest_) {
    if (!in_null_[a] && conditional_(a, a) > 0.0) shown.push_back(a);
  }
  const int r = static_cast<int>(shown.size());
  Eigen::MatrixXd k_scaled(r, r);
  Eigen::VectorXd g_scaled(r);
  for (int a = 0; a < r; ++a) {
    g_scaled(a) = kept_gradient_(active_[shown[a]]) / scale_(shown[a]);
    for (int b = 0; b < r; ++b) {
      k_scaled(a, b) =
          kept_(active_[shown[a]], active_[shown[b]]) / (scale_(shown[a]) * scale_(shown[b]));
    }
  }
  const Eigen::LDLT<Eigen::MatrixXd> solver(k_scaled);
  if (r > 0 && solver.info() == Eigen::Success && solver.isPositive()) {
    const Eigen::VectorXd step = -solver.solve(g_scaled);
    for (int a = 0; a < r; ++a) {
      const double z = std::abs(step(a)) / std::sqrt(conditional_(shown[a], shown[a]));
      if (std::isfinite(z) && z > out_.outlier_shift) {
        out_.outlier_shift = z;
        out_.outlier_shift_parameter = active_[shown[a]];
      }
    }
  }
  if (out_.outlier_shift > kOutlierShift) {
    out_.untrustworthy += std::string(out_.untrustworthy.empty() ? "" : "; ") +
                          "the residuals the " + std::string(loss_name_) +
                          " loss down-weights still move the fit: least squares on the others "
                          "moves " +
                          ParameterName(out_.outlier_shift_parameter) + " by " +
                          FormatShort(out_.outlier_shift) + " standard errors";
  }
}

}  // namespace phongfit::uncertainty

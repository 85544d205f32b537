// The steps of EstimateUncertainty (estimate_uncertainty.h) as one object over the state they
// share: the curvature and the gradient at θ, the parameters the data constrain, the spectrum of
// the scaled curvature and its null space, the parameters at a bound, σ̂, the noise model and
// the covariance (plain or a sandwich), and what is reported from it. Run() is the plan
// (estimate_uncertainty.cc); uncertainty_curvature.cc and uncertainty_covariance.cc its steps.
#ifndef PHONGFIT_FIT_UNCERTAINTY_ANALYSIS_H_
#define PHONGFIT_FIT_UNCERTAINTY_ANALYSIS_H_

#include <Eigen/Dense>
#include <cstdint>
#include <string_view>
#include <vector>

#include "estimate_uncertainty.h"
#include "uncertainty_sums.h"

namespace phongfit::uncertainty {

// EstimateUncertainty's steps, in the order Run() takes them, over the state they share. A step
// after which no standard error can be given says why in FitUncertainty::note and returns false.
class UncertaintyAnalysis {
 public:
  UncertaintyAnalysis(const FitData& data, const double* theta, const std::vector<int>& free,
                      const ceres::LossFunction* loss, std::string_view loss_name,
                      int residuals_per_sample, int num_threads, double null_direction_ratio,
                      bool test_noise_model, const NormalEquations* sums_at_theta,
                      std::vector<int> unconditional);

  FitUncertainty Run();

 private:
  // The curvature A (and for a robust loss B) over all 13 parameters; false where not finite.
  bool SumCurvature();

  // A robust loss: the sandwich's matrices, the down-weighted fraction (kBreakdownFraction), and
  // least squares over the residuals the loss keeps (RobustSums::kept).
  void SumRobustCurvature();

  // The free parameters that change some predicted value (`active_`); the others are
  // unconstrained. False where none is left.
  bool FindActive();

  // A highlight's width needs the highlight in several samples: one sample fixes only ks·spec^s
  // there (ks and s trade freely along it), two at nearly equal specular bases barely more.
  // Where fewer than kMinHighlightSamples show the fitted highlight above kVisibleHighlight of
  // their value, the width is not measured and neither is ks (measured on random noise-free
  // scenes with s ≈ 2e4 … 1e5: fits exact to 1e-14 with s 2× and ks 500× off the truth). None
  // at all is a fit without a highlight (FindActive); a few, a trade-off the data leave open.
  void CheckHighlightSamples();

  // The column-scaled S, its condition number and its null space.
  void AnalyseSpectrum();

  // Parameters at a bound of the fit, among those the data determine. Within rounding: a
  // reflectance or attenuation coefficient whose contribution to the predictions, θ_j·√A_jj, is
  // below 1e-9 of the values' norm (the rule for log s in FindActive), log s within 1e-9 (a
  // relative 1e-9 in s) of a shininess bound. The Karush-Kuhn-Tucker sign of ∂cost/∂θ_j says
  // whether the data pull it beyond the bound or only agree with it (a truth on the bound, exact
  // data).
  void FindBounds();

  // σ̂ over the residual degrees of freedom; false where there are none.
  bool EstimateSigma();

  // Least squares: equal variance or relative noise (kRelativeNoiseEvidence), judged where the
  // residuals are above rounding (σ̂ above 1e-9 of the values' rms, as for log s in FindActive).
  // With σ̂², τ̂² their maximum-likelihood values over the n residuals compared,
  //   2·(log L_relative − log L_equal) = n·(log σ̂² − log τ̂²) − Σ log μ².
  // Sets whether the covariance is a sandwich, and its meat B.
  void ChooseNoiseModel();

  // Cov = σ̂²·P (least squares) or m/(m − p)·P B P (a sandwich), P a pseudo-inverse of S.
  Eigen::MatrixXd CovarianceOf(const Eigen::MatrixXd& p, const Eigen::MatrixXd& b) const;

  // The covariance over the scaled block of `kept` (indices into the active parameters), with
  // the null directions of that block left out as in AnalyseSpectrum, into `*covariance` (0
  // outside the block), and the block's pseudo-inverse of S into `*inverse` (where not null).
  void CovarianceOver(const std::vector<int>& kept, Eigen::MatrixXd* covariance,
                      Eigen::MatrixXd* inverse) const;

  // Whether parameter j at a bound keeps its uncertainty in the others' covariance: those of
  // `unconditional_` (EstimateUncertainty), and b and c. An attenuation coefficient at 0 is
  // where the data put it, not a constraint of the model, and kd and ks trade with it through
  // f_att: conditional on it held there their errors are too narrow where its truth is above 0
  // (measured on random scenes of one or two point lights under 1% relative noise, with the
  // holds' errors made unconditional: kd 13–92 standard errors off where b ended at 0, the
  // intervals covering the truth 89% of the time). A reflectance on its bound is the model's
  // constraint, and the others' errors stay conditional on it.
  bool Unconditional(int j) const;

  // The covariance in scaled units, and the one conditional on the parameters at a bound (but
  // for the Unconditional ones, whose uncertainty the others' keep).
  void ComputeCovariance();

  // Least squares: how far θ is from the minimum of the fit's own linear model (FitUncertainty::
  // stop_distance), over the parameters determined and off their bounds (those on one are the
  // bound's answer, their gradient pointing out of it): √(gᵀP·g)/σ with P the pseudo-inverse of
  // the curvature there, σ = σ̂ but at least kStopRoundingSlack times its floor. At a minimum g is
  // the data's noise or rounding, and so is the distance; a solve stopped by a tolerance while
  // crawling along a curved valley has a linear model that still points far along it.
  void MeasureStopDistance();

  // Standard errors, one-sided limits at the bounds, and the width's verdict on ks.
  void ReportStandardErrors();

  // A robust loss: does what it down-weights still move the estimate? One Gauss-Newton step of
  // plain least squares over the residuals it keeps (ρ' > ½), Δ = −K⁻¹·Σ_kept w·r·g, measured in
  // standard errors: the robust and the trimmed fit should agree. Where outliers pull one way,
  // the loss's bounded but non-zero pull on each adds up (Huber) or the fit has settled between
  // inliers and outliers (Cauchy), and Δ is many standard errors (kOutlierShift).
  void CheckOutlierShift();

  // The inputs.
  const FitData& data_;
  const double* theta_;
  const std::vector<int>& free_;
  const ceres::LossFunction* loss_;
  std::string_view loss_name_;
  int residuals_per_sample_;
  int num_threads_;
  double null_direction_ratio_;
  bool test_noise_model_;
  const NormalEquations* sums_at_theta_;  // Accumulate's sums at θ (least squares), or null

  FitUncertainty out_;
  // SumCurvature: A, B (for a robust loss), ∂cost/∂θ and the cost; a robust loss's least squares
  // over the residuals it keeps (RobustSums::kept).
  Matrix13 curvature_ = Matrix13::Zero(), meat_ = Matrix13::Zero();
  Eigen::Matrix<double, kNumParameters, 1> gradient_ =
      Eigen::Matrix<double, kNumParameters, 1>::Zero();
  Matrix13 kept_ = Matrix13::Zero();
  Eigen::Matrix<double, kNumParameters, 1> kept_gradient_ =
      Eigen::Matrix<double, kNumParameters, 1>::Zero();
  double cost_ = 0.0;
  // FindActive: √Σw·|y|², the θ indices analysed and their count, whether no highlight is fitted.
  double value_norm_ = 0.0;
  std::vector<int> active_;
  int q_ = 0;
  bool no_highlight_ = false;
  // AnalyseSpectrum, per position in `active_`: √A_jj, S, S's pseudo-inverse over the directions
  // the data constrain, membership of the null space.
  Eigen::VectorXd scale_;
  Eigen::MatrixXd s_, pseudo_inverse_;
  std::vector<uint8_t> in_null_;
  std::vector<uint8_t> at_bound_;  // FindBounds
  double dof_ = 0.0;               // EstimateSigma: m − p
  // ChooseNoiseModel: whether the covariance is a sandwich, and B in scaled units.
  bool sandwich_ = false;
  Eigen::MatrixXd b_scaled_;
  // ComputeCovariance: in scaled units, unconditional and conditional on the parameters at a
  // bound; the positions in `active_` not at a bound.
  Eigen::MatrixXd covariance_, conditional_;
  std::vector<int> rest_;
  Eigen::MatrixXd rest_inverse_;          // the pseudo-inverse of S over `rest_` (0 elsewhere)
  const std::vector<int> unconditional_;  // θ indices (EstimateUncertainty)
};

}  // namespace phongfit::uncertainty

#endif  // PHONGFIT_FIT_UNCERTAINTY_ANALYSIS_H_

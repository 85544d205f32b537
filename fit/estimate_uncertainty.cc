#include "estimate_uncertainty.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "parameter_plan.h"
#include "phongfit/fit/fit_options.h"
#include "sample_cost.h"
#include "util/format.h"
#include "util/parallel.h"

namespace phongfit {

namespace {

// θ index of the k-th entry of ChannelPartials::d for channel c.
int PartialIndex(int c, int k) {
  static constexpr int kShared[4] = {kLogShininess, kAttConstant, kAttLinear, kAttQuadratic};
  return k == 0 ? kKa + c : k == 1 ? kKd + c : k == 2 ? kKs + c : kShared[k - 3];
}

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

// add(sums, begin, end) over the chunks of `size` samples, each chunk into its own Sums, the
// chunks then added in order (Sums::operator+=): the same bits for any thread count.
template <typename Sums, typename AddChunk>
Sums SumOverChunks(size_t size, int num_threads, const AddChunk& add) {
  std::vector<Sums> chunks((size + kSampleChunkSize - 1) / kSampleChunkSize);
  ForEachChunk(size, kSampleChunkSize, num_threads,
               [&](size_t k, size_t begin, size_t end) { add(chunks[k], begin, end); });
  Sums total;
  for (const Sums& chunk : chunks) total += chunk;
  return total;
}

RobustSums AccumulateRobust(const FitData& data, const double* theta,
                            const ceres::LossFunction& loss, int num_threads) {
  const double shininess = std::exp(theta[kLogShininess]);
  return SumOverChunks<RobustSums>(
      data.size(), num_threads, [&](RobustSums& sums, size_t begin, size_t end) {
        double rgb[3];
        ChannelPartials partials[3];
        for (size_t i = begin; i < end; ++i) {
          ShadeRgbWithPartials(theta, shininess, data.n_dot_l[i], data.spec_base[i],
                               data.log_spec[i], data.distance[i], data.Directional(i),
                               data.lighting[data.light[i]], rgb, partials);
          const double w = data.Weight(i);
          for (int c = 0; c < 3; ++c) {
            const double r = rgb[c] - data.observed[i][c];
            const double s = w * r * r;
            double rho[3];
            loss.Evaluate(s, rho);
            sums.cost += 0.5 * rho[0];
            const bool kept = rho[1] > 0.5;
            sums.downweighted += !kept;
            const double curvature = (rho[1] + 2.0 * s * rho[2]) * w;
            const double gradient = rho[1] * w * r;
            for (int a = 0; a < kChannelParameters; ++a) {
              const double ga = partials[c].d[a];
              if (ga == 0.0) continue;
              const int ia = PartialIndex(c, a);
              sums.gradient(ia) += gradient * ga;
              if (kept) sums.kept_gradient(ia) += w * r * ga;
              for (int b = 0; b < kChannelParameters; ++b) {
                const double gab = ga * partials[c].d[b];
                const int ib = PartialIndex(c, b);
                sums.hessian(ia, ib) += curvature * gab;
                sums.ceres(ia, ib) += rho[1] * w * gab;
                sums.meat(ia, ib) += gradient * gradient * gab;
                if (kept) sums.kept(ia, ib) += w * gab;
              }
            }
          }
        }
      });
}

}  // namespace

double RoundingSigma(double value_norm, size_t residuals) {
  return 16.0 * std::numeric_limits<double>::epsilon() * value_norm /
         std::sqrt(static_cast<double>(std::max<size_t>(residuals, 1)));
}

// Σ w·|y|² over the samples, in chunks reduced in order (reproducible bits).
double WeightedSquareSum(const FitData& data, int num_threads) {
  const size_t num_chunks = (data.size() + kSampleChunkSize - 1) / kSampleChunkSize;
  std::vector<double> chunks(num_chunks, 0.0);
  ForEachChunk(data.size(), kSampleChunkSize, num_threads, [&](size_t k, size_t begin, size_t end) {
    double sum = 0.0;
    const Rgb* y = data.observed.data();
    const double* w = data.weight.empty() ? nullptr : data.weight.data();
#pragma omp simd reduction(+ : sum)
    for (size_t i = begin; i < end; ++i) {
      sum +=
          (w != nullptr ? w[i] : 1.0) * (y[i][0] * y[i][0] + y[i][1] * y[i][1] + y[i][2] * y[i][2]);
    }
    chunks[k] = sum;
  });
  double total = 0.0;
  for (double sum : chunks) total += sum;
  return total;
}

// The samples whose fitted highlight, ks·Is·f_att·spec^s in some channel, exceeds
// kVisibleHighlight of the value predicted there, counted up to `enough` (the count is only
// compared with kMinHighlightSamples, and where the highlight is broad the first few samples
// show it: one pass over 1e6 samples would cost more than the rest of the analysis).
size_t SamplesShowingHighlight(const FitData& data, const double* theta, size_t enough) {
  const double shininess = std::exp(theta[kLogShininess]);
  size_t count = 0;
  double rgb[3];
  ChannelPartials partials[3];
  for (size_t i = 0; i < data.size() && count < enough; ++i) {
    if (!(data.spec_base[i] > 0.0)) continue;
    ShadeRgbWithPartials(theta, shininess, data.n_dot_l[i], data.spec_base[i], data.log_spec[i],
                         data.distance[i], data.Directional(i), data.lighting[data.light[i]], rgb,
                         partials);
    // ∂I_c/∂ks_c = f_att·Is_c·spec^s: the highlight is ks_c times it.
    for (int c = 0; c < 3; ++c) {
      if (theta[kKs + c] * partials[c].d[2] > kVisibleHighlight * std::abs(rgb[c])) {
        ++count;
        break;
      }
    }
  }
  return count;
}

namespace {

// The first multiple of `stride` at or after `begin`: strided passes visit the same samples
// whatever the chunks.
size_t FirstMultiple(size_t begin, size_t stride) { return (begin + stride - 1) / stride * stride; }

// B = Σ (w·r)²·g gᵀ alone: the sandwich's meat for plain least squares, in one pass that updates
// one matrix (AccumulateRobust updates five: 4× the time at 1e6 samples). Beyond 2^18 samples
// every stride-th is summed and the sum scaled by the count: B's relative error from the sample
// is about 2/√m (e² varies like χ²₁, g² besides), so at m ≥ 2^18 the standard errors move by
// ≤ 0.2%, against the ≥ 0.1% that their own estimate from 1e6 samples carries, for a quarter of
// the pass at 1e6 and a fortieth at 1e7.
Matrix13 AccumulateMeat(const FitData& data, const double* theta, int num_threads) {
  const size_t stride = std::max<size_t>(1, data.size() >> 18);
  struct Meat {
    Matrix13 sum = Matrix13::Zero();
    Meat& operator+=(const Meat& other) {
      sum += other.sum;
      return *this;
    }
  };
  const double shininess = std::exp(theta[kLogShininess]);
  Matrix13 meat =
      SumOverChunks<Meat>(data.size(), num_threads, [&](Meat& sums, size_t begin, size_t end) {
        double rgb[3];
        ChannelPartials partials[3];
        for (size_t i = FirstMultiple(begin, stride); i < end; i += stride) {
          ShadeRgbWithPartials(theta, shininess, data.n_dot_l[i], data.spec_base[i],
                               data.log_spec[i], data.distance[i], data.Directional(i),
                               data.lighting[data.light[i]], rgb, partials);
          const double w = data.Weight(i);
          for (int c = 0; c < 3; ++c) {
            const double e = w * (rgb[c] - data.observed[i][c]);
            const double e2 = e * e;
            for (int a = 0; a < kChannelParameters; ++a) {
              const double ga = partials[c].d[a];
              if (ga == 0.0) continue;
              const int ia = PartialIndex(c, a);
              for (int b = 0; b <= a; ++b) {
                sums.sum(ia, PartialIndex(c, b)) += e2 * ga * partials[c].d[b];
              }
            }
          }
        }
      }).sum;
  // Only the entries (ia, ib) with b ≤ a were summed; PartialIndex keeps a channel's order, and
  // the shared parameters (log s, a, b, c) come after every colour, so each pair sits on one side
  // of the diagonal: the matrix is its two triangles added, less the diagonal counted twice.
  const Matrix13 full = meat + meat.transpose();
  const double summed = static_cast<double>((data.size() + stride - 1) / stride);
  const double scale = static_cast<double>(data.size()) / std::max(summed, 1.0);
  return scale * (full - Matrix13(meat.diagonal().asDiagonal()));
}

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

// Residuals whose prediction is within `min_prediction` of 0 are left out: at μ = 0 the relative
// model has variance 0, a certainty about one value that no measurement supports.
// Beyond 2^17 samples every stride-th is used: the test's evidence grows with the count (±3000
// at 6000 residuals, against a threshold of 13.8), so a sample of 2^17 decides as surely as 1e7,
// for a fiftieth of the time at 1e6.
NoiseModelSums AccumulateNoiseModel(const FitData& data, const double* theta, int channels,
                                    double min_prediction, int num_threads) {
  const double shininess = std::exp(theta[kLogShininess]);
  const size_t stride = std::max<size_t>(1, data.size() >> 17);
  return SumOverChunks<NoiseModelSums>(
      data.size(), num_threads, [&](NoiseModelSums& sums, size_t begin, size_t end) {
        double rgb[3];
        for (size_t i = FirstMultiple(begin, stride); i < end; i += stride) {
          ShadeRgbWithPartials(theta, shininess, data.n_dot_l[i], data.spec_base[i],
                               data.log_spec[i], data.distance[i], data.Directional(i),
                               data.lighting[data.light[i]], rgb, nullptr);
          for (int c = 0; c < channels; ++c) {
            if (!(std::abs(rgb[c]) > min_prediction)) continue;
            const double e2 =
                data.Weight(i) * (rgb[c] - data.observed[i][c]) * (rgb[c] - data.observed[i][c]);
            const double mu2 = rgb[c] * rgb[c];
            sums.squares += e2;
            sums.relative_squares += e2 / mu2;
            sums.log_prediction += std::log(mu2);
            ++sums.count;
          }
        }
      });
}

// EstimateUncertainty's steps, in the order Run() takes them, over the state they share. A step
// after which no standard error can be given says why in FitUncertainty::note and returns false.
class UncertaintyAnalysis {
 public:
  UncertaintyAnalysis(const FitData& data, const double* theta, const std::vector<int>& free,
                      const ceres::LossFunction* loss, std::string_view loss_name,
                      int residuals_per_sample, int num_threads, double null_direction_ratio,
                      bool test_noise_model, const NormalEquations* sums_at_theta,
                      std::vector<int> unconditional)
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

  FitUncertainty Run() {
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

 private:
  // The curvature A (and for a robust loss B) over all 13 parameters; false where not finite.
  bool SumCurvature() {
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

  // A robust loss: the sandwich's matrices, the down-weighted fraction (kBreakdownFraction), and
  // least squares over the residuals the loss keeps (RobustSums::kept).
  void SumRobustCurvature() {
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

  // The free parameters that change some predicted value (`active_`); the others are
  // unconstrained. False where none is left.
  bool FindActive() {
    // Columns with no effect on any prediction (e.g. log s where ks = 0). For log s, whose unit
    // step is a factor e in s, "no effect" is one below 1e-9 of the values' norm: under float32
    // rounding (6e-8), so that a ks at rounding level (1e-16) does not pass for a measured
    // highlight.
    value_norm_ = std::sqrt(WeightedSquareSum(data_, num_threads_));
    for (int j : free_) {
      const bool no_effect = j == kLogShininess
                                 ? !(std::sqrt(curvature_(j, j)) > 1e-9 * value_norm_)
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

  // A highlight's width needs the highlight in several samples: one sample fixes only ks·spec^s
  // there (ks and s trade freely along it), two at nearly equal specular bases barely more.
  // Where fewer than kMinHighlightSamples show the fitted highlight above kVisibleHighlight of
  // their value, the width is not measured and neither is ks (measured on random noise-free
  // scenes with s ≈ 2e4 … 1e5: fits exact to 1e-14 with s 2× and ks 500× off the truth). None
  // at all is a fit without a highlight (FindActive); a few, a trade-off the data leave open.
  void CheckHighlightSamples() {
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

  // The column-scaled S, its condition number and its null space.
  void AnalyseSpectrum() {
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

  // Parameters at a bound of the fit, among those the data determine. Within rounding: a
  // reflectance or attenuation coefficient whose contribution to the predictions, θ_j·√A_jj, is
  // below 1e-9 of the values' norm (the rule for log s in FindActive), log s within 1e-9 (a
  // relative 1e-9 in s) of a shininess bound. The Karush-Kuhn-Tucker sign of ∂cost/∂θ_j says
  // whether the data pull it beyond the bound or only agree with it (a truth on the bound, exact
  // data).
  void FindBounds() {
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

  // σ̂ over the residual degrees of freedom; false where there are none.
  bool EstimateSigma() {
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

  // Least squares: equal variance or relative noise (kRelativeNoiseEvidence), judged where the
  // residuals are above rounding (σ̂ above 1e-9 of the values' rms, as for log s in FindActive).
  // With σ̂², τ̂² their maximum-likelihood values over the n residuals compared,
  //   2·(log L_relative − log L_equal) = n·(log σ̂² − log τ̂²) − Σ log μ².
  // Sets whether the covariance is a sandwich, and its meat B.
  void ChooseNoiseModel() {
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

  // Cov = σ̂²·P (least squares) or m/(m − p)·P B P (a sandwich), P a pseudo-inverse of S.
  Eigen::MatrixXd CovarianceOf(const Eigen::MatrixXd& p, const Eigen::MatrixXd& b) const {
    if (!sandwich_) return Eigen::MatrixXd(out_.residual_sigma * out_.residual_sigma * p);
    return Eigen::MatrixXd((static_cast<double>(out_.residuals) / dof_) * p * b * p);
  }

  // The covariance over the scaled block of `kept` (indices into the active parameters), with
  // the null directions of that block left out as in AnalyseSpectrum, into `*covariance` (0
  // outside the block), and the block's pseudo-inverse of S into `*inverse`.
  void CovarianceOver(const std::vector<int>& kept, Eigen::MatrixXd* covariance,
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
      p_kept += eigen_kept.eigenvectors().col(k) * eigen_kept.eigenvectors().col(k).transpose() /
                lambda_k;
    }
    const Eigen::MatrixXd c_kept = CovarianceOf(p_kept, b_kept);
    *covariance = Eigen::MatrixXd::Zero(q_, q_);
    *inverse = Eigen::MatrixXd::Zero(q_, q_);
    for (int a = 0; a < r; ++a) {
      for (int b = 0; b < r; ++b) {
        (*covariance)(kept[a], kept[b]) = c_kept(a, b);
        (*inverse)(kept[a], kept[b]) = p_kept(a, b);
      }
    }
  }

  // Whether parameter j at a bound keeps its uncertainty in the others' covariance: those of
  // `unconditional_` (EstimateUncertainty), and b and c. An attenuation coefficient at 0 is
  // where the data put it, not a constraint of the model, and kd and ks trade with it through
  // f_att: conditional on it held there their errors are too narrow where its truth is above 0
  // (measured on random scenes of one or two point lights under 1% relative noise, with the
  // holds' errors made unconditional: kd 13–92 standard errors off where b ended at 0, the
  // intervals covering the truth 89% of the time). A reflectance on its bound is the model's
  // constraint, and the others' errors stay conditional on it.
  bool Unconditional(int j) const {
    return j == kAttLinear || j == kAttQuadratic ||
           std::find(unconditional_.begin(), unconditional_.end(), j) != unconditional_.end();
  }

  // The covariance in scaled units, and the one conditional on the parameters at a bound (but
  // for the Unconditional ones, whose uncertainty the others' keep).
  void ComputeCovariance() {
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
    Eigen::MatrixXd unused;
    CovarianceOver(rest_, &conditional_, &rest_inverse_);
    if (kept.size() == rest_.size()) return;
    if (static_cast<int>(kept.size()) == q_) {
      conditional_ = covariance_;
    } else {
      CovarianceOver(kept, &conditional_, &unused);
    }
  }

  // Least squares: how far θ is from the minimum of the fit's own linear model (FitUncertainty::
  // stop_distance), over the parameters determined and off their bounds (those on one are the
  // bound's answer, their gradient pointing out of it): √(gᵀP·g)/σ with P the pseudo-inverse of
  // the curvature there, σ = σ̂ but at least kStopRoundingSlack times its floor. At a minimum g is
  // the data's noise or rounding, and so is the distance; a solve stopped by a tolerance while
  // crawling along a curved valley has a linear model that still points far along it.
  void MeasureStopDistance() {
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

  // Standard errors, one-sided limits at the bounds, and the width's verdict on ks.
  void ReportStandardErrors() {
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

  // A robust loss: does what it down-weights still move the estimate? One Gauss-Newton step of
  // plain least squares over the residuals it keeps (ρ' > ½), Δ = −K⁻¹·Σ_kept w·r·g, measured in
  // standard errors: the robust and the trimmed fit should agree. Where outliers pull one way,
  // the loss's bounded but non-zero pull on each adds up (Huber) or the fit has settled between
  // inliers and outliers (Cauchy), and Δ is many standard errors (kOutlierShift).
  void CheckOutlierShift() {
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

}  // namespace

FitUncertainty EstimateUncertainty(const FitData& data, const double* theta,
                                   const std::vector<int>& free, const ceres::LossFunction* loss,
                                   std::string_view loss_name, int residuals_per_sample,
                                   int num_threads, double null_direction_ratio,
                                   bool test_noise_model, const NormalEquations* sums_at_theta,
                                   const std::vector<int>& unconditional) {
  return UncertaintyAnalysis(data, theta, free, loss, loss_name, residuals_per_sample, num_threads,
                             null_direction_ratio, test_noise_model, sums_at_theta, unconditional)
      .Run();
}

}  // namespace phongfit

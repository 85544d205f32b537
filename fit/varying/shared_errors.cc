#include "varying/shared_errors.h"

#include <algorithm>
#include <cmath>

#include "estimate_uncertainty.h"
#include "parameter_plan.h"
#include "phong_kernel.h"
#include "util/format.h"
#include "varying/shared_solve.h"

namespace phongfit::varying {

namespace {

// The rows whose fitted highlight, ks·Is·f_att·spec^s in some channel with the pixel's own ks
// (and s) where it has one, exceeds kVisibleHighlight of the value predicted there, counted up to
// `enough` (as SamplesShowingHighlight counts the uniform fit's). Pixel by pixel, solved as
// ProjectAll would: where the highlight shows, the first few pixels that have one suffice.
size_t RowsShowingHighlight(const PixelFitData& input, const PixelIndex& index,
                            const std::array<double, kNumParameters>& theta,
                            const Projection& projection, size_t enough) {
  const FitData& data = input.data;
  size_t count = 0;
  const double shared_s = std::exp(theta[kLogShininess]);
  for (size_t k = 0; k < index.size() && count < enough; ++k) {
    // Solving the pixel is the cost; a pixel with its own ks or s is solved, one with θ's lobe
    // only where a row's highlight at θ's ks exceeds half kVisibleHighlight of its observed value
    // in some channel (the predicted one, which the test below uses, is the observed on exact
    // data; half leaves room for a misfit). A pixel the filter skips wrongly only lowers the
    // count, which can call a lobe unmeasured, never one measured that is not.
    if (!projection.OwnKs(k) && !projection.OwnS(k)) {
      bool candidate = false;
      for (size_t r = index.offset[k]; r < index.offset[k + 1] && !candidate; ++r) {
        const uint32_t i = index.rows[r];
        if (!(data.spec_base[i] > 0.0)) continue;
        const double lobe = std::exp(shared_s * data.log_spec[i]);
        const double d = data.distance[i];
        const double f_att = data.Directional(i)
                                 ? 1.0
                                 : 1.0 / (theta[kAttConstant] + theta[kAttLinear] * d +
                                          theta[kAttQuadratic] * d * d);
        const Rgb& specular = data.lighting[data.light[i]].specular;
        for (int c = 0; c < 3 && !candidate; ++c) {
          candidate = theta[kKs + c] * specular[c] * f_att * lobe >
                      0.5 * kVisibleHighlight * std::abs(data.observed[i][c]);
        }
      }
      if (!candidate) continue;
    }
    const PixelOutcome o = OutcomeOf(input, index, theta.data(), projection, k);
    // A pixel with its own lobe shows it at its own s.
    const double shininess = std::exp(o.own_s ? o.log_shininess : theta[kLogShininess]);
    std::array<double, kNumParameters> pixel_theta = theta;
    for (int c = 0; c < 3; ++c) {
      pixel_theta[kKd + c] = o.kd[c];
      pixel_theta[kKs + c] = o.ks[c];
    }
    for (size_t r = index.offset[k]; r < index.offset[k + 1] && count < enough; ++r) {
      const uint32_t i = index.rows[r];
      if (!(data.spec_base[i] > 0.0)) continue;
      double rgb[3];
      ChannelPartials partials[3];
      ShadeRgbWithPartials(pixel_theta.data(), shininess, data.n_dot_l[i], data.spec_base[i],
                           data.log_spec[i], data.distance[i], data.Directional(i),
                           data.lighting[data.light[i]], rgb, partials);
      for (int c = 0; c < 3; ++c) {
        // ∂I_c/∂ks_c = f_att·Is_c·spec^s: the highlight is ks_c times it.
        if (pixel_theta[kKs + c] * partials[c].d[2] > kVisibleHighlight * std::abs(rgb[c])) {
          ++count;
          break;
        }
      }
    }
  }
  return count;
}

}  // namespace

Eigen::MatrixXd CovarianceOf(const ProjectedSums& sums, const std::vector<int>& free, double sigma2,
                             std::string* undetermined_out) {
  Eigen::MatrixXd covariance = Eigen::MatrixXd::Zero(kNumParameters, kNumParameters);
  // A parameter of which the pixels' own values leave less than kNullDirectionRatio of its
  // curvature is one they take up: what it does, they do (a pixel's kd takes up its one lit
  // sample's highlight). Column scaling (below) would hide that, rounding's remainder scaled to
  // 1; it is named, and the rest judged without it.
  std::string undetermined;
  std::vector<int> kept;
  for (int k : free) {
    if (sums.jtj(k, k) > kNullDirectionRatio * sums.raw_diagonal(k)) {
      kept.push_back(k);
    } else {
      undetermined += (undetermined.empty() ? "" : ", ") + ParameterName(k);
    }
  }
  *undetermined_out = undetermined;
  const int p = static_cast<int>(kept.size());
  if (p == 0) return covariance;
  Eigen::MatrixXd h(p, p);
  for (int a = 0; a < p; ++a) {
    for (int b = 0; b < p; ++b) h(a, b) = sums.jtj(kept[a], kept[b]);
  }
  // Column-scaled, as the compressed residual judges directions (sample_cost.cc), so that the
  // verdict does not depend on the parameters' units.
  Eigen::VectorXd scale(p);
  for (int a = 0; a < p; ++a) scale(a) = h(a, a) > 0.0 ? std::sqrt(h(a, a)) : 1.0;
  const Eigen::MatrixXd m =
      scale.cwiseInverse().asDiagonal() * h * scale.cwiseInverse().asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(m);
  const Eigen::VectorXd& lambda = eigen.eigenvalues();
  const Eigen::MatrixXd& q = eigen.eigenvectors();
  // A direction whose curvature is below kNullDirectionRatio of the best-determined one's is a
  // null direction (the threshold of the uniform fit's analysis, estimate_uncertainty.h).
  const double floor = kNullDirectionRatio * std::max(lambda.maxCoeff(), 0.0);
  Eigen::MatrixXd inverse = Eigen::MatrixXd::Zero(p, p);
  for (int k = 0; k < p; ++k) {
    if (lambda(k) > floor && lambda(k) > 0.0) {
      inverse += q.col(k) * q.col(k).transpose() / lambda(k);
      continue;
    }
    // The parameters that move along the null direction (a component above 0.1 of the unit
    // eigenvector: the ones that trade with each other there).
    for (int a = 0; a < p; ++a) {
      if (std::abs(q(a, k)) > 0.1) {
        undetermined += (undetermined.empty() ? "" : ", ") + ParameterName(kept[a]);
      }
    }
  }
  *undetermined_out = undetermined;
  inverse = scale.cwiseInverse().asDiagonal() * inverse * scale.cwiseInverse().asDiagonal();
  for (int a = 0; a < p; ++a) {
    for (int b = 0; b < p; ++b) covariance(kept[a], kept[b]) = sigma2 * inverse(a, b);
  }
  return covariance;
}

double SharedSigma2(const ProjectedSums& sums, size_t free, size_t residuals, double value_norm) {
  const double dof = static_cast<double>(residuals) - static_cast<double>(free) -
                     static_cast<double>(sums.fitted_values);
  // σ̂ at least RoundingSigma: on exact data it would otherwise be the rounding of one pass's
  // sums, and the errors would claim digits double precision does not resolve. No degree of
  // freedom left (as many unknowns as values): σ̂ is unknown, reported as 0.
  const double rounding_sigma = RoundingSigma(value_norm, residuals);
  return dof > 0.0 ? std::max(2.0 * sums.cost / dof, rounding_sigma * rounding_sigma) : 0.0;
}

Eigen::MatrixXd SharedCovariance(const ProjectedSums& sums, const std::vector<int>& free,
                                 size_t residuals, double value_norm, VaryingFitResult* result) {
  const double sigma2 = SharedSigma2(sums, free.size(), residuals, value_norm);
  result->residual_sigma = std::sqrt(sigma2);
  std::string undetermined;
  Eigen::MatrixXd covariance = CovarianceOf(sums, free, sigma2, &undetermined);
  if (!undetermined.empty()) result->unusable_reason = "the data do not determine " + undetermined;
  return covariance;
}

double StopDistance(const ProjectedSums& sums, const std::vector<int>& determined,
                    const std::array<double, kNumParameters>& theta, double sigma2) {
  if (!(sigma2 > 0.0)) return 0.0;
  std::vector<int> interior;
  for (int k : determined) {
    if (!OnBound(k, theta)) interior.push_back(k);
  }
  std::string undetermined;  // named already by SharedCovariance where it matters
  const Eigen::MatrixXd covariance = CovarianceOf(sums, interior, sigma2, &undetermined);
  const Eigen::VectorXd g = sums.jtr;
  const double d2 = g.dot(covariance * g) / (sigma2 * sigma2);
  // The covariance is positive semi-definite: d2 < 0 is rounding.
  return std::sqrt(std::max(d2, 0.0));
}

void NameUnmeasuredHighlight(const PixelFitData& input, const PixelIndex& index,
                             const std::array<double, kNumParameters>& theta,
                             const Projection& projection, int num_threads,
                             const ProjectedSums& sums, double value_norm, std::vector<int>* free,
                             VaryingFitResult* result) {
  if (std::find(free->begin(), free->end(), kLogShininess) == free->end()) return;
  // The highlight as a whole: what the fit without one (ks = 0, every pixel's kd solved again)
  // loses. Below kVisibleHighlight² of Σ w·y², it is below kVisibleHighlight of the values
  // wherever it is, and no sample's highlight is measured, however many the fitted lobe reaches
  // (measured on random noise-free scenes: a highlight of 4e-9 of the values, s 1.7× off with an
  // error of 0.5%).
  // On a large set the share is taken over the multi-start's subset of whole pixels (a pass over
  // all of them cost 0.07 s on the DiLiGenT ball, where the highlight's share is 10 orders of
  // magnitude above the bound); on one of at most kMultiStartSamples, the subset is the set.
  PixelFitData storage;
  PixelIndex storage_index;
  const Subset part = PixelSubset(input, index, kMultiStartSamples, &storage, &storage_index);
  Projection with{projection.fallback, {}, {}, {}};
  if (!projection.own_ks.empty() || !projection.own_s.empty()) {
    // The subset's pixels keep their choice (looked up by pixel id).
    std::vector<uint8_t> own_ks(static_cast<size_t>(input.width) * input.height, 0);
    std::vector<uint8_t> own_s(own_ks.size(), 0);
    for (size_t k = 0; k < index.size(); ++k) {
      own_ks[index.pixel_id[k]] = projection.OwnKs(k);
      own_s[index.pixel_id[k]] = projection.OwnS(k);
    }
    for (size_t k = 0; k < part.index->size(); ++k) {
      with.own_ks.push_back(own_ks[part.index->pixel_id[k]]);
      with.own_s.push_back(own_s[part.index->pixel_id[k]]);
    }
  }
  std::array<double, kNumParameters> without = theta;
  for (int c = 0; c < 3; ++c) without[kKs + c] = 0.0;
  ProjectedSums with_highlight, no_highlight;
  ProjectAll(*part.data, *part.index, theta.data(), with, num_threads, &with_highlight, nullptr);
  ProjectAll(*part.data, *part.index, without.data(), Projection{projection.fallback, {}, {}, {}},
             num_threads, &no_highlight, nullptr);
  const double part_norm2 = WeightedSquareSum(part.data->data, num_threads);
  const bool invisible = !(no_highlight.cost - with_highlight.cost >
                           0.5 * kVisibleHighlight * kVisibleHighlight * part_norm2);
  const bool no_effect =
      invisible || !(std::sqrt(sums.jtj(kLogShininess, kLogShininess)) > 1e-9 * value_norm);
  const size_t showing =
      no_effect ? 0 : RowsShowingHighlight(input, index, theta, projection, kMinHighlightSamples);
  if (showing >= kMinHighlightSamples) return;
  if (showing > 0) {
    result->unusable_reason += std::string(result->unusable_reason.empty() ? "" : "; ") + "only " +
                               std::to_string(showing) +
                               " sample(s) show the fitted highlight above " +
                               FormatShort(kVisibleHighlight) +
                               " of their value: its width is not measured, and what they show is "
                               "split between the lobe and the other parameters";
    return;
  }
  std::vector<int> without_s;
  for (int k : *free) {
    if (k != kLogShininess) without_s.push_back(k);
  }
  result->unconstrained.emplace_back(kLogShininess,
                                     "no sample shows the fitted highlight above " +
                                         FormatShort(kVisibleHighlight) +
                                         " of its value, so the shininess changes no value");
  std::string undetermined;
  CovarianceOf(sums, without_s, 1.0, &undetermined);
  *free = without_s;
  if (!undetermined.empty()) return;
  std::vector<int> kept;
  for (int k : without_s) {
    if (k >= kKs && k < kKs + 3) {
      result->unconstrained.emplace_back(
          k,
          "no sample shows a highlight at the solution: a narrower lobe would hide any ks, so "
          "the data do not determine it");
    } else {
      kept.push_back(k);
    }
  }
  *free = kept;
}

}  // namespace phongfit::varying

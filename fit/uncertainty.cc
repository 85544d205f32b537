#include "uncertainty.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "fit_options.h"
#include "parallel.h"
#include "sample_cost.h"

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
  double cost = 0.0;                    // ½Σρ(s)
};

// Samples a chunk, as in sample_cost.cc: sums are reduced in chunk order (reproducible bits).
constexpr size_t kChunkSize = 16384;

RobustSums AccumulateRobust(const FitData& data, const double* theta,
                            const ceres::LossFunction& loss, int num_threads) {
  const double shininess = std::exp(theta[kLogShininess]);
  const size_t num_chunks = (data.size() + kChunkSize - 1) / kChunkSize;
  std::vector<RobustSums> chunks(num_chunks);
  ForEachChunk(data.size(), kChunkSize, num_threads, [&](size_t k, size_t begin, size_t end) {
    RobustSums& sums = chunks[k];
    double rgb[3];
    ChannelPartials partials[3];
    for (size_t i = begin; i < end; ++i) {
      ShadeRgbWithPartials(theta, shininess, data.n_dot_l[i], data.spec_base[i], data.log_spec[i],
                           data.distance[i], data.Directional(i), data.lighting[data.light[i]], rgb,
                           partials);
      const double w = data.Weight(i);
      for (int c = 0; c < 3; ++c) {
        const double r = rgb[c] - data.observed[i][c];
        const double s = w * r * r;
        double rho[3];
        loss.Evaluate(s, rho);
        sums.cost += 0.5 * rho[0];
        const double curvature = (rho[1] + 2.0 * s * rho[2]) * w;
        const double gradient = rho[1] * w * r;
        for (int a = 0; a < 7; ++a) {
          const double ga = partials[c].d[a];
          if (ga == 0.0) continue;
          const int ia = PartialIndex(c, a);
          for (int b = 0; b < 7; ++b) {
            const double gab = ga * partials[c].d[b];
            const int ib = PartialIndex(c, b);
            sums.hessian(ia, ib) += curvature * gab;
            sums.ceres(ia, ib) += rho[1] * w * gab;
            sums.meat(ia, ib) += gradient * gradient * gab;
          }
        }
      }
    }
  });
  RobustSums total;
  for (const RobustSums& chunk : chunks) {
    total.hessian += chunk.hessian;
    total.ceres += chunk.ceres;
    total.meat += chunk.meat;
    total.cost += chunk.cost;
  }
  return total;
}

// Σ w·|y|² over the samples, in chunks reduced in order (reproducible bits).
double WeightedSquareSum(const FitData& data, int num_threads) {
  const size_t num_chunks = (data.size() + kChunkSize - 1) / kChunkSize;
  std::vector<double> chunks(num_chunks, 0.0);
  ForEachChunk(data.size(), kChunkSize, num_threads, [&](size_t k, size_t begin, size_t end) {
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
// kVisibleHighlight of the value predicted there.
size_t SamplesShowingHighlight(const FitData& data, const double* theta) {
  const double shininess = std::exp(theta[kLogShininess]);
  size_t count = 0;
  for (size_t i = 0; i < data.size(); ++i) {
    if (!(data.spec_base[i] > 0.0)) continue;
    const double spec = std::exp(shininess * data.log_spec[i]);
    const double d = data.distance[i];
    const double f_att =
        data.Directional(i)
            ? 1.0
            : 1.0 / (theta[kAttConstant] + theta[kAttLinear] * d + theta[kAttQuadratic] * d * d);
    double rgb[3];
    ShadeRgbWithPartials(theta, shininess, data.n_dot_l[i], data.spec_base[i], data.log_spec[i],
                         d, data.Directional(i), data.lighting[data.light[i]], rgb, nullptr);
    for (int c = 0; c < 3; ++c) {
      const double highlight = theta[kKs + c] * data.lighting[data.light[i]].specular[c] * f_att * spec;
      if (highlight > kVisibleHighlight * std::abs(rgb[c])) {
        ++count;
        break;
      }
    }
  }
  return count;
}

}  // namespace

FitUncertainty EstimateUncertainty(const FitData& data, const double* theta,
                                   const std::vector<int>& free, const ceres::LossFunction* loss,
                                   std::string_view loss_name, int residuals_per_sample,
                                   int num_threads, double null_direction_ratio) {
  FitUncertainty out;
  out.parameters = free.size();
  out.residuals = static_cast<size_t>(residuals_per_sample) * data.size();
  if (free.empty()) {
    out.note = "every parameter is fixed";
    return out;
  }

  // The curvature A (and for a robust loss B) over all 13 parameters.
  Matrix13 curvature, meat;
  double cost = 0.0;
  if (loss == nullptr) {
    out.method = "least squares";
    NormalEquations sums;
    Accumulate(data, theta, nullptr, /*with_jacobian=*/true, num_threads, &sums);
    for (int a = 0; a < kNumParameters; ++a) {
      for (int b = 0; b < kNumParameters; ++b) curvature(a, b) = sums.jtj[a][b];
    }
    cost = sums.cost;
  } else {
    out.method = "sandwich (" + std::string(loss_name) + ")";
    const RobustSums sums = AccumulateRobust(data, theta, *loss, num_threads);
    curvature = sums.hessian;
    meat = sums.meat;
    cost = sums.cost;
    // A must be positive definite over the free parameters to be a Hessian at a minimum; Cauchy's
    // ρ'' < 0 can break that where many residuals are large. Ceres' form is then the safe choice.
    Eigen::MatrixXd free_block(free.size(), free.size());
    for (size_t a = 0; a < free.size(); ++a) {
      for (size_t b = 0; b < free.size(); ++b) free_block(a, b) = curvature(free[a], free[b]);
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> check(free_block, Eigen::EigenvaluesOnly);
    if (!(check.eigenvalues().minCoeff() > 0.0)) {
      curvature = sums.ceres;
      out.note =
          "the loss's Hessian is not positive definite at the solution: Ceres' "
          "ρ'-weighted Gauss-Newton matrix is used as the sandwich's bread";
    }
  }
  if (!curvature.allFinite() || !std::isfinite(cost) || (loss != nullptr && !meat.allFinite())) {
    out.note = "the Jacobian at the solution is not finite";
    return out;
  }

  // Columns with no effect on any prediction (e.g. log s where ks = 0). For log s, whose unit
  // step is a factor e in s, "no effect" is one below 1e-9 of the values' norm: under float32
  // rounding (6e-8), so that a ks at rounding level (1e-16) does not pass for a measured highlight.
  const double value_norm = std::sqrt(WeightedSquareSum(data, num_threads));
  std::vector<int> active;
  for (int j : free) {
    const bool no_effect = j == kLogShininess ? !(std::sqrt(curvature(j, j)) > 1e-9 * value_norm)
                                              : !(curvature(j, j) > 0.0);
    if (!no_effect) {
      active.push_back(j);
    } else if (j == kLogShininess) {
      out.unconstrained.emplace_back(
          j, "ks ≈ 0 at the solution: no highlight is fitted, so the shininess changes no value");
    } else {
      out.unconstrained.emplace_back(
          j, "changes no predicted value at the solution (its derivative is 0 for every sample)");
    }
  }
  // A highlight's width needs the highlight in several samples: one sample fixes only ks·spec^s
  // there (ks and s trade freely along it), two at nearly equal specular bases barely more.
  // Where fewer than kMinHighlightSamples show the fitted highlight above kVisibleHighlight of
  // their value, the width is not measured and neither is ks (measured on random noise-free
  // scenes with s ≈ 2e4 … 1e5: fits exact to 1e-14 with s 2× and ks 500× off the truth). None
  // at all is a fit without a highlight (below); a few, a trade-off the data leave open.
  const bool shininess_active = std::find(active.begin(), active.end(), kLogShininess) != active.end();
  if (shininess_active) {
    const size_t showing = SamplesShowingHighlight(data, theta);
    if (showing < kMinHighlightSamples) {
      active.erase(std::find(active.begin(), active.end(), kLogShininess));
      if (showing == 0) {
        out.unconstrained.emplace_back(
            kLogShininess, "ks ≈ 0 at the solution: no sample shows the fitted highlight above " +
                               FormatShort(kVisibleHighlight) +
                               " of its value, so the shininess changes no value");
      } else {
        out.unconstrained.emplace_back(
            kLogShininess, "only " + std::to_string(showing) +
                               " sample(s) show the fitted highlight above " +
                               FormatShort(kVisibleHighlight) +
                               " of their value: the highlight's width is not measured");
        out.ambiguous = true;
      }
    }
  }
  // Where the fitted highlight vanishes (log s changes no value), ks is not determined either:
  // a narrower lobe (a larger s, which the data cannot tell) hides any ks from every sample, so
  // ks ≈ 0 is one of many equally good answers, not a measurement of "no highlight". Those
  // channels get no standard error; the values predicted do not depend on which is chosen.
  const bool no_highlight =
      std::any_of(out.unconstrained.begin(), out.unconstrained.end(),
                  [](const auto& u) { return u.first == kLogShininess; }) &&
      !out.ambiguous;
  if (no_highlight) {
    std::vector<int> kept;
    for (int j : active) {
      if (j >= kKs && j < kKs + 3) {
        out.unconstrained.emplace_back(
            j, "no sample shows a highlight at the solution: a narrower lobe would hide any ks, "
               "so the data do not determine it");
      } else {
        kept.push_back(j);
      }
    }
    active = kept;
  }
  const int q = static_cast<int>(active.size());
  if (q == 0) {
    out.note = "no free parameter changes a predicted value";
    return out;
  }

  Eigen::VectorXd scale(q);
  for (int a = 0; a < q; ++a) scale(a) = std::sqrt(curvature(active[a], active[a]));
  Eigen::MatrixXd s(q, q), b_scaled(q, q);
  for (int a = 0; a < q; ++a) {
    for (int b = 0; b < q; ++b) {
      s(a, b) = curvature(active[a], active[b]) / (scale(a) * scale(b));
      if (loss != nullptr) b_scaled(a, b) = meat(active[a], active[b]) / (scale(a) * scale(b));
    }
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(s);
  const Eigen::VectorXd& lambda = eigen.eigenvalues();  // ascending
  const Eigen::MatrixXd& v = eigen.eigenvectors();
  const double lambda_max = std::max(lambda(q - 1), std::numeric_limits<double>::min());
  // Rounding in the sums cannot resolve eigenvalues below ε·λ_max: the floor keeps κ finite.
  const double lambda_floor = std::numeric_limits<double>::epsilon() * lambda_max;
  out.condition_number = lambda_max / std::max(lambda(0), lambda_floor);

  // The null space: directions with λ below the threshold. A parameter is not constrained where
  // at least 10% of its unit vector lies in it (|component| ≥ 0.32): it can move that far along
  // directions the data do not see. Per parameter, not per direction: where several λ vanish,
  // the eigenvectors within the null space are arbitrary, their span is not.
  Eigen::MatrixXd pseudo_inverse = Eigen::MatrixXd::Zero(q, q);
  Eigen::VectorXd null_weight = Eigen::VectorXd::Zero(q);
  double null_lambda = INFINITY;
  for (int k = 0; k < q; ++k) {
    if (lambda(k) >= null_direction_ratio * lambda_max) {
      pseudo_inverse += v.col(k) * v.col(k).transpose() / lambda(k);
    } else {
      null_weight += v.col(k).cwiseAbs2();
      null_lambda = std::min(null_lambda, std::max(lambda(k), 0.0) / lambda_max);
    }
  }
  constexpr double kInNullSpace = 0.1;
  std::vector<uint8_t> in_null(q, 0);
  std::string names;
  for (int a = 0; a < q; ++a) {
    if (null_weight(a) < kInNullSpace) continue;
    in_null[a] = 1;
    names += (names.empty() ? "" : ", ") + ParameterName(active[a]);
  }
  for (int a = 0; a < q; ++a) {
    if (!in_null[a]) continue;
    out.unconstrained.emplace_back(active[a], "the data do not separate " + names +
                                                  " (a null direction of the Jacobian: λ/λ_max = " +
                                                  FormatShort(null_lambda) + ")");
    out.ambiguous = true;
  }

  if (out.residuals <= out.parameters) {
    out.note = "no residual degrees of freedom (" + std::to_string(out.residuals) +
               " residuals for " + std::to_string(out.parameters) +
               " parameters): standard errors cannot be estimated";
    return out;
  }
  const double dof = static_cast<double>(out.residuals - out.parameters);
  // No residual is known below the rounding of its own computation: a dozen or so operations,
  // each off by up to ε of the value (16ε·rms, rms the root mean square of √w·y). On exact data
  // σ̂ would otherwise be the rounding of one fit's sums, and the intervals would claim more
  // digits than double precision resolves along the worst-determined directions (measured: ks
  // 1e-5 off where a single sample sees a highlight of s ≈ 1e5, with intervals of 1e-9).
  const double rounding_sigma = 16.0 * std::numeric_limits<double>::epsilon() * value_norm /
                                std::sqrt(static_cast<double>(out.residuals));
  out.residual_sigma = std::max(std::sqrt(2.0 * cost / dof), rounding_sigma);
  Eigen::MatrixXd covariance;  // in scaled units
  if (loss == nullptr) {
    covariance = out.residual_sigma * out.residual_sigma * pseudo_inverse;
  } else {
    covariance =
        (static_cast<double>(out.residuals) / dof) * pseudo_inverse * b_scaled * pseudo_inverse;
  }
  out.available = true;
  for (int a = 0; a < q; ++a) {
    if (in_null[a]) continue;
    const int j = active[a];
    const double se = std::sqrt(std::max(covariance(a, a), 0.0)) / scale(a);
    if (!std::isfinite(se)) continue;
    if (j == kLogShininess && se > kMaxLogShininessError) {
      out.unconstrained.emplace_back(
          j, "the highlight's width is not measured: the standard error of log s is " + FormatShort(se) +
                 " (s is not known to within a factor e)");
      out.ambiguous = true;
      continue;
    }
    out.standard_error.emplace_back(j, se);
    if (j == kLogShininess) {
      out.shininess_standard_error = std::exp(theta[j]) * se;
    } else if (theta[j] > 0.0 && se > theta[j]) {
      out.warnings.push_back(ParameterName(j) + " is poorly determined: its standard error is " +
                             FormatShort(se / theta[j]) + " times its value");
    }
  }
  // ks and s describe one highlight: where its width is not determined (s in a null direction,
  // or not measured), neither is any ks channel, whatever share of the null direction its column
  // carries: a change of s moves every channel's ks with it (measured on random scenes where one
  // or two samples see a narrow highlight: the null direction held ks.r and s, while ks.g, with
  // a larger column, stayed "determined" and 50× off).
  const bool width_unknown =
      std::any_of(out.unconstrained.begin(), out.unconstrained.end(),
                  [](const auto& u) { return u.first == kLogShininess; }) &&
      std::any_of(out.standard_error.begin(), out.standard_error.end(),
                  [](const auto& e) { return e.first >= kKs && e.first < kKs + 3; });
  if (width_unknown && !no_highlight) {
    std::vector<std::pair<int, double>> kept;
    for (const auto& [j, se] : out.standard_error) {
      if (j >= kKs && j < kKs + 3) {
        out.unconstrained.emplace_back(
            j, "the highlight's width (shininess) is not determined, and ks changes with it");
        out.ambiguous = true;
      } else {
        kept.emplace_back(j, se);
      }
    }
    out.standard_error = kept;
  }
  std::sort(out.standard_error.begin(), out.standard_error.end());
  return out;
}

}  // namespace phongfit

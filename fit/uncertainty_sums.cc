// The passes over the samples behind a fit's standard errors: the robust loss's sums, B for plain
// least squares, the noise-model sums (uncertainty_sums.h), and Σ w·|y|², the rounding floor of σ
// and the count of samples that show the fitted highlight (estimate_uncertainty.h).
#include "uncertainty_sums.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "estimate_uncertainty.h"
#include "parameter_plan.h"
#include "sample_cost.h"
#include "util/parallel.h"

namespace phongfit {

namespace uncertainty {

namespace {

// θ index of the k-th entry of ChannelPartials::d for channel c.
int PartialIndex(int c, int k) {
  static constexpr int kShared[4] = {kLogShininess, kAttConstant, kAttLinear, kAttQuadratic};
  return k == 0 ? kKa + c : k == 1 ? kKd + c : k == 2 ? kKs + c : kShared[k - 3];
}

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

}  // namespace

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

namespace {

// The first multiple of `stride` at or after `begin`: strided passes visit the same samples
// whatever the chunks.
size_t FirstMultiple(size_t begin, size_t stride) { return (begin + stride - 1) / stride * stride; }

}  // namespace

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

}  // namespace uncertainty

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

}  // namespace phongfit

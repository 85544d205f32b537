#include "sample_cost.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstring>

#include "util/parallel.h"

// The per-sample kernels are compiled twice on x86-64: for AVX2 + FMA (4-wide dot products, about
// half the instructions of the baseline) and for the baseline; Accumulate picks the one the
// processor runs. The body is one always-inlined function, so the two cannot drift apart.
#if defined(__x86_64__) && defined(__GNUC__)
#define PHONGFIT_HAVE_AVX2_KERNELS 1
#define PHONGFIT_KERNEL inline __attribute__((always_inline))
#else
#define PHONGFIT_HAVE_AVX2_KERNELS 0
#define PHONGFIT_KERNEL inline
#endif

namespace phongfit {

namespace {

// The sums of one chunk, per channel over the 7 parameters that channel depends on.
struct ChunkSums {
  double cost = 0.0;
  Eigen::Matrix<double, kChannelParameters, kChannelParameters> jtj[3];
  Eigen::Matrix<double, kChannelParameters, 1> jtr[3];
  // NormalEquations::second_order (plain least squares only), at full θ.
  double second_order[kNumParameters][kNumParameters] = {};
  void Clear() {
    cost = 0.0;
    std::fill(&second_order[0][0], &second_order[0][0] + kNumParameters * kNumParameters, 0.0);
    for (int c = 0; c < 3; ++c) {
      jtj[c].setZero();
      jtr[c].setZero();
    }
  }
};

// θ index of the k-th of the 7 parameters of channel c.
int ChannelParameter(int c, int k) {
  static constexpr int kShared[4] = {kLogShininess, kAttConstant, kAttLinear, kAttQuadratic};
  switch (k) {
    case 0:
      return kKa + c;
    case 1:
      return kKd + c;
    case 2:
      return kKs + c;
    default:
      return kShared[k - 3];
  }
}

// Σ_k x_k·y_k, vectorised: `omp simd` (with -fopenmp-simd, no OpenMP runtime) allows the
// reassociation that an FP reduction needs; the order is fixed by the code, so results stay
// reproducible from run to run.
PHONGFIT_KERNEL double Dot(const double* x, const double* y, int n) {
  double sum = 0.0;
#pragma omp simd reduction(+ : sum)
  for (int k = 0; k < n; ++k) sum += x[k] * y[k];
  return sum;
}
template <int kN>
PHONGFIT_KERNEL double Dot(const double* x, const double* y) {
  double sum = 0.0;
#pragma omp simd reduction(+ : sum)
  for (int k = 0; k < kN; ++k) sum += x[k] * y[k];
  return sum;
}

// Samples per block. Each block's partials are laid out parameter-major (one contiguous row of
// kBlock values per parameter and channel), so that every entry of JᵀJ is one vectorised dot
// product over the block: 28 per channel instead of 28 scattered updates per sample.
constexpr int kBlock = 64;

struct BlockBuffers {
  // √h·∂I_c/∂[ka_c, kd_c, ks_c, log s, a, b, c], h the curvature weight (AccumulateChunk)
  alignas(64) double partials[3][kChannelParameters][kBlock];
  alignas(64) double residual[3][kBlock];  // w·ρ'·r_c / √h
};

PHONGFIT_KERNEL void AccumulateChunk(const FitData& data, const double* theta, double shininess,
                                     double origin, const ceres::LossFunction* loss,
                                     bool with_jacobian, size_t begin, size_t end,
                                     ChunkSums* sums) {
  sums->Clear();
  // JᵀJ is symmetric: only its lower triangle is summed.
  double lower[3][kChannelParameters][kChannelParameters] = {};
  double jtr[3][kChannelParameters] = {};
  double cost = 0.0;
  double rgb[3];
  ChannelPartials partials[3];
  thread_local BlockBuffers buffers;
  for (size_t block = begin; block < end; block += kBlock) {
    const int count = static_cast<int>(std::min<size_t>(kBlock, end - block));
    for (int k = 0; k < count; ++k) {
      const size_t i = block + k;
      ShadeRgbWithPartials(theta, shininess, data.n_dot_l[i], data.spec_base[i], data.log_spec[i],
                           data.distance[i] - origin, data.Directional(i),
                           data.lighting[data.light[i]], rgb, with_jacobian ? partials : nullptr);
      const double w = data.Weight(i);
      for (int c = 0; c < 3; ++c) {
        const double r = rgb[c] - data.observed[i][c];
        const double sq = w * r * r;
        double gradient = w;   // the weight of r·∂I in Jᵀr: w·ρ'(s), the exact gradient
        double curvature = w;  // the weight of ∂I·∂Iᵀ in JᵀJ
        if (loss != nullptr) {
          double rho[3];
          loss->Evaluate(sq, rho);
          cost += rho[0];
          gradient *= rho[1];
          // The Gauss-Newton curvature of ρ(w·r²) is w·(ρ' + 2sρ'')·∂I∂Iᵀ. Weighting by ρ' alone
          // (what Ceres does for ρ'' ≤ 0) overstates it beyond the loss's scale (Huber: ρ' + 2sρ''
          // = 0 there), so every step falls short and Levenberg-Marquardt converges linearly
          // (measured on DiLiGenT with Huber: 100 iterations at step ratio 1.9, not converged).
          // Where ρ' + 2sρ'' is below 1e-3·ρ' (Huber's outliers, Cauchy's negative curvature) it
          // is held there: JᵀJ stays positive definite, so the gradient of a parameter that only
          // outliers see is still represented in the compressed residual, at a curvature
          // 1e-3 of ρ'-weighting's.
          curvature *= std::max(rho[1] + 2.0 * sq * rho[2], 1e-3 * rho[1]);
        } else {
          cost += sq;
        }
        if (!with_jacobian) continue;
        if (!(curvature > 0.0)) {  // ρ' = 0: the residual moves nothing
          for (int j = 0; j < kChannelParameters; ++j) buffers.partials[c][j][k] = 0.0;
          buffers.residual[c][k] = 0.0;
          continue;
        }
        const double root = curvature == 1.0 ? 1.0 : std::sqrt(curvature);
        for (int j = 0; j < kChannelParameters; ++j)
          buffers.partials[c][j][k] = root * partials[c].d[j];
        buffers.residual[c][k] = gradient * r / root;
      }
    }
    if (!with_jacobian) continue;
    for (int c = 0; c < 3; ++c) {
      for (int a = 0; a < kChannelParameters; ++a) {
        const double* ga = buffers.partials[c][a];
        jtr[c][a] += Dot(ga, buffers.residual[c], count);
        for (int b = 0; b <= a; ++b) lower[c][a][b] += Dot(ga, buffers.partials[c][b], count);
      }
    }
  }
  sums->cost = 0.5 * cost;
  if (!with_jacobian) return;
  for (int c = 0; c < 3; ++c) {
    for (int a = 0; a < kChannelParameters; ++a) {
      sums->jtr[c](a) = jtr[c][a];
      for (int b = 0; b <= a; ++b) sums->jtj[c](a, b) = sums->jtj[c](b, a) = lower[c][a][b];
    }
  }
}

// Plain least squares (no robust loss), through the colour-free basis of phong_kernel.h: per light
// run, Σ w·φφᵀ (55 products) and Σ w·φ·r_c (30) are summed once per sample, and turned into the
// per-channel JᵀJ and Jᵀr (T·M·Tᵀ, T·v) once per run. The samples are sorted by light
// (BuildFitData), so runs are long. AccumulateChunkPlain is one function of ~85 lines on purpose:
// it is the hot loop, compiled twice (baseline and AVX2) from this one always-inlined body, and its
// phases (the basis of a block, the sums of a run, a run's T·M·Tᵀ) share the block buffers and the
// run's state in registers; split, the two copies would have to be kept in step by hand.
// The second-order term S = Σ w·r·∇²I in the same basis. Within one light, with t = d − d₀,
// u = s·log spec, f = 1/(a_0 + a_1·t + a_2·t²) ((a_0, a_1, a_2) = (a, b, c)) and P = spec^s:
//   ∂²I_c/∂ks_c∂log s = Is_c·φ3,  ∂²I_c/∂(log s)² = ks_c·Is_c·φ3·(1 + u),
//   ∂²I_c/∂kd_c∂a_j = −Id_c·φ(4+2j),  ∂²I_c/∂ks_c∂a_j = −Is_c·φ(5+2j),
//   ∂²I_c/∂log s∂a_j = −ks_c·Is_c·f·φ3·tʲ,
//   ∂²I_c/∂a_j∂a_k = 2·f²·(kd_c·Id_c·φ1 + ks_c·Is_c·φ2)·t^(j+k),
// and 0 for every other pair (I is linear in ka, kd and ks). Summed against w·r_c over the
// channels, the entries with kd_c or ks_c alone need only the moments Σ w·φ·r_c the pass sums
// anyway; the others combine the channels' residuals before the sum, as
// ρ_s = Σ_c ks_c·Is_c·r_c and ρ_d = Σ_c kd_c·Id_c·r_c (constants of the light times r), so
//   S(log s, log s) gets Σ w·φ3·u·ρ_s,  S(log s, a_j) −Σ w·f·φ3·tʲ·ρ_s,
//   S(a_j, a_k) 2·Σ w·t^(j+k)·z,  z = f²·(φ1·ρ_d + φ2·ρ_s):
// 9 more dot products a block for a point light (1 for a directional light, whose I does not
// depend on the attenuation), against the pass's 85.
constexpr int kNumSecondMoments = 9;

// A sample's factors of the 9 moments (above): left[j]·ρ_s for j < 4 and left[j]·z for j ≥ 4,
// left = [φ3·u, f·φ3·t⁰…², t⁰…⁴]; only left[0] for a directional light.
PHONGFIT_KERNEL void SecondOrderFactors(const double* phi, double shininess, double log_spec,
                                        double t, double f_att, bool directional, double* left) {
  // log_spec is 0 where there is no highlight (φ3 = 0 there too), so the product is finite.
  left[0] = phi[3] * shininess * log_spec;
  if (directional) return;
  left[1] = phi[3] * f_att;
  left[2] = left[1] * t;
  left[3] = left[2] * t;
  left[4] = 1.0;
  for (int m = 5; m < kNumSecondMoments; ++m) left[m] = left[m - 1] * t;
}

// One light's run added to S (at full θ), from its moments Σ w·φ·r_c and the 9 above.
PHONGFIT_KERNEL void AddSecondOrder(const BasisCoefficients& coefficients,
                                    const double (&moments_r)[3][kNumBasis],
                                    const double (&moments)[kNumSecondMoments], bool directional,
                                    double (&s)[kNumParameters][kNumParameters]) {
  constexpr int kAtt[3] = {kAttConstant, kAttLinear, kAttQuadratic};
  s[kLogShininess][kLogShininess] += moments[0];
  for (int c = 0; c < 3; ++c) {
    const double is = coefficients.partial[c][2][2], ks_is = coefficients.value[c][2];
    s[kKs + c][kLogShininess] += is * moments_r[c][3];
    s[kLogShininess][kLogShininess] += ks_is * moments_r[c][3];
    if (directional) continue;
    const double id = coefficients.partial[c][1][1];
    for (int j = 0; j < 3; ++j) {
      s[kKd + c][kAtt[j]] -= id * moments_r[c][4 + 2 * j];
      s[kKs + c][kAtt[j]] -= is * moments_r[c][5 + 2 * j];
    }
  }
  if (directional) return;
  for (int j = 0; j < 3; ++j) {
    s[kLogShininess][kAtt[j]] -= moments[1 + j];
    for (int k = 0; k <= j; ++k) s[kAtt[j]][kAtt[k]] += 2.0 * moments[4 + j + k];
  }
}

struct BasisBuffers {
  alignas(64) double phi[kNumBasis][kBlock];           // √w·φ_j
  alignas(64) double left[kNumSecondMoments][kBlock];  // √w·left_j (SecondOrderFactors)
  alignas(64) double rho_s[kBlock];                    // √w·ρ_s
  alignas(64) double z[kBlock];                        // √w·z
  alignas(64) double residual[3][kBlock];              // √w·r_c
};

// kSecondOrder: S summed too. A template parameter, not a flag, so that the pass without S is
// compiled as it was before S existed (the same code, so the same bits of every fit that does
// not use S).
template <bool kSecondOrder>
PHONGFIT_KERNEL void AccumulateChunkPlain(const FitData& data, const double* theta,
                                          double shininess, double origin, bool with_jacobian,
                                          size_t begin, size_t end, ChunkSums* sums) {
  constexpr bool second_order = kSecondOrder;
  sums->Clear();
  const double att_a = theta[kAttConstant], att_b = theta[kAttLinear], att_c = theta[kAttQuadratic];
  double cost = 0.0;
  double moments[kNumBasis][kNumBasis] = {};  // lower triangle of Σ w·φφᵀ over the current run
  double moments_r[3][kNumBasis] = {};        // Σ w·φ·r_c over the current run
  double moments_s[kNumSecondMoments] = {};   // S's moments over the current run (above)
  BasisCoefficients coefficients;
  int32_t run_light = -1;
  bool run_directional = true;
  // Adds the current run's sums to the chunk's per-channel JᵀJ and Jᵀr.
  auto flush = [&] {
    if (run_light < 0 || !with_jacobian) return;
    for (int j = 0; j < kNumBasis; ++j) {
      for (int i = j + 1; i < kNumBasis; ++i) moments[j][i] = moments[i][j];
    }
    if constexpr (second_order) {
      AddSecondOrder(coefficients, moments_r, moments_s, run_directional, sums->second_order);
    }
    for (int c = 0; c < 3; ++c) {
      const double(&t)[kChannelParameters][kNumBasis] = coefficients.partial[c];
      double tm[kChannelParameters][kNumBasis];  // T·M
      for (int k = 0; k < kChannelParameters; ++k) {
        for (int j = 0; j < kNumBasis; ++j) {
          double sum = 0.0;
          for (int i = 0; i < kNumBasis; ++i) sum += t[k][i] * moments[i][j];
          tm[k][j] = sum;
        }
      }
      for (int k = 0; k < kChannelParameters; ++k) {
        sums->jtr[c](k) += Dot(t[k], moments_r[c], kNumBasis);
        for (int l = 0; l <= k; ++l) {
          const double x = Dot(tm[k], t[l], kNumBasis);
          sums->jtj[c](k, l) += x;
          if (l != k) sums->jtj[c](l, k) += x;
        }
      }
    }
    std::fill(&moments[0][0], &moments[0][0] + kNumBasis * kNumBasis, 0.0);
    std::fill(&moments_r[0][0], &moments_r[0][0] + 3 * kNumBasis, 0.0);
    std::fill(moments_s, moments_s + kNumSecondMoments, 0.0);
  };
  thread_local BasisBuffers buffers;
  double phi[kNumBasis], left[kNumSecondMoments];
  size_t i = begin;
  while (i < end) {
    if (data.light[i] != run_light) {
      flush();
      run_light = data.light[i];
      run_directional = data.light_directional[run_light] != 0;
      ComputeBasisCoefficients(theta, data.lighting[run_light], run_directional, &coefficients);
    }
    // A block: up to kBlock samples of this light.
    int count = 0;
    for (; count < kBlock && i + count < end && data.light[i + count] == run_light; ++count) {
      const size_t s = i + count;
      const double d = data.distance[s] - origin;
      const double f_att = run_directional ? 1.0 : 1.0 / (att_a + att_b * d + att_c * d * d);
      ColourFreeBasis(shininess, data.n_dot_l[s], data.spec_base[s], data.log_spec[s], d, f_att,
                      phi);
      const double root_w = data.weight.empty() ? 1.0 : std::sqrt(data.weight[s]);
      for (int c = 0; c < 3; ++c) {
        const double* v = coefficients.value[c];
        const double r = root_w * (v[0] + v[1] * phi[1] + v[2] * phi[2] - data.observed[s][c]);
        cost += r * r;
        buffers.residual[c][count] = r;
      }
      if (!with_jacobian) continue;
      for (int j = 0; j < kNumBasis; ++j) buffers.phi[j][count] = root_w * phi[j];
      if constexpr (!second_order) continue;
      SecondOrderFactors(phi, shininess, data.log_spec[s], d, f_att, run_directional, left);
      // √w·ρ: the residuals in `residual` carry √w.
      double rho_s = 0.0;
      for (int c = 0; c < 3; ++c) rho_s += coefficients.value[c][2] * buffers.residual[c][count];
      buffers.rho_s[count] = rho_s;
      buffers.left[0][count] = root_w * left[0];
      if (run_directional) continue;
      double rho_d = 0.0;
      for (int c = 0; c < 3; ++c) rho_d += coefficients.value[c][1] * buffers.residual[c][count];
      buffers.z[count] = f_att * f_att * (phi[1] * rho_d + phi[2] * rho_s);
      for (int j = 1; j < kNumSecondMoments; ++j) buffers.left[j][count] = root_w * left[j];
    }
    const int num_s = !second_order ? 0 : run_directional ? 1 : kNumSecondMoments;
    i += count;
    if (!with_jacobian) continue;
    if (count == kBlock) {
      // A full block: the trip count is a constant, so the dot products unroll completely.
      for (int j = 0; j < kNumBasis; ++j) {
        const double* pj = buffers.phi[j];
        for (int c = 0; c < 3; ++c) moments_r[c][j] += Dot<kBlock>(pj, buffers.residual[c]);
        for (int k = 0; k <= j; ++k) moments[j][k] += Dot<kBlock>(pj, buffers.phi[k]);
      }
      // (Two loops, each with one second operand: with the operand chosen per j, GCC left the
      // dot products scalar, which doubled the pass's time.)
      for (int j = 0; j < std::min(num_s, 4); ++j) {
        moments_s[j] += Dot<kBlock>(buffers.left[j], buffers.rho_s);
      }
      for (int j = 4; j < num_s; ++j) moments_s[j] += Dot<kBlock>(buffers.left[j], buffers.z);
      continue;
    }
    for (int j = 0; j < kNumBasis; ++j) {
      const double* pj = buffers.phi[j];
      for (int c = 0; c < 3; ++c) moments_r[c][j] += Dot(pj, buffers.residual[c], count);
      for (int k = 0; k <= j; ++k) moments[j][k] += Dot(pj, buffers.phi[k], count);
    }
    for (int j = 0; j < std::min(num_s, 4); ++j) {
      moments_s[j] += Dot(buffers.left[j], buffers.rho_s, count);
    }
    for (int j = 4; j < num_s; ++j) moments_s[j] += Dot(buffers.left[j], buffers.z, count);
  }
  flush();
  sums->cost = 0.5 * cost;
}

// One chunk, with the kernel for this loss, on the widest instruction set the processor has. The
// pass with S has functions of its own: compiled into the same function as the others, it
// changed how GCC compiled them, and so the last bits of fits that do not use S.
void AccumulateChunkBaseline(const FitData& data, const double* theta, double shininess,
                             double origin, const ceres::LossFunction* loss, bool with_jacobian,
                             size_t begin, size_t end, ChunkSums* sums) {
  if (loss == nullptr) {
    AccumulateChunkPlain<false>(data, theta, shininess, origin, with_jacobian, begin, end, sums);
  } else {
    AccumulateChunk(data, theta, shininess, origin, loss, with_jacobian, begin, end, sums);
  }
}
void AccumulateSecondOrderBaseline(const FitData& data, const double* theta, double shininess,
                                   double origin, size_t begin, size_t end, ChunkSums* sums) {
  AccumulateChunkPlain<true>(data, theta, shininess, origin, true, begin, end, sums);
}

#if PHONGFIT_HAVE_AVX2_KERNELS
__attribute__((target("avx2,fma"))) void AccumulateChunkAvx2(const FitData& data,
                                                             const double* theta, double shininess,
                                                             double origin,
                                                             const ceres::LossFunction* loss,
                                                             bool with_jacobian, size_t begin,
                                                             size_t end, ChunkSums* sums) {
  if (loss == nullptr) {
    AccumulateChunkPlain<false>(data, theta, shininess, origin, with_jacobian, begin, end, sums);
  } else {
    AccumulateChunk(data, theta, shininess, origin, loss, with_jacobian, begin, end, sums);
  }
}
__attribute__((target("avx2,fma"))) void AccumulateSecondOrderAvx2(const FitData& data,
                                                                   const double* theta,
                                                                   double shininess, double origin,
                                                                   size_t begin, size_t end,
                                                                   ChunkSums* sums) {
  AccumulateChunkPlain<true>(data, theta, shininess, origin, true, begin, end, sums);
}
#endif

// `second_order`: plain least squares with the Jacobian and S.
void AccumulateOneChunk(const FitData& data, const double* theta, double shininess, double origin,
                        const ceres::LossFunction* loss, bool with_jacobian, bool second_order,
                        size_t begin, size_t end, ChunkSums* sums) {
#if PHONGFIT_HAVE_AVX2_KERNELS
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  if (avx2) {
    if (second_order)
      return AccumulateSecondOrderAvx2(data, theta, shininess, origin, begin, end, sums);
    return AccumulateChunkAvx2(data, theta, shininess, origin, loss, with_jacobian, begin, end,
                               sums);
  }
#endif
  if (second_order)
    return AccumulateSecondOrderBaseline(data, theta, shininess, origin, begin, end, sums);
  AccumulateChunkBaseline(data, theta, shininess, origin, loss, with_jacobian, begin, end, sums);
}

}  // namespace

void Accumulate(const FitData& data, const double* theta, const ceres::LossFunction* loss,
                bool with_jacobian, int num_threads, NormalEquations* out) {
  Accumulate(data, theta, 0.0, loss, with_jacobian, num_threads, out);
}

void Accumulate(const FitData& data, const double* theta, double distance_origin,
                const ceres::LossFunction* loss, bool with_jacobian, int num_threads,
                NormalEquations* out, bool second_order) {
  const double shininess = std::exp(theta[kLogShininess]);
  const size_t num_chunks = (data.size() + kSampleChunkSize - 1) / kSampleChunkSize;
  std::vector<ChunkSums> chunks(num_chunks);
  const bool with_s = second_order && with_jacobian && loss == nullptr;
  ForEachChunk(data.size(), kSampleChunkSize, num_threads, [&](size_t k, size_t begin, size_t end) {
    AccumulateOneChunk(data, theta, shininess, distance_origin, loss, with_jacobian, with_s, begin,
                       end, &chunks[k]);
  });
  *out = NormalEquations();
  // Reduce in chunk order: the same sums, bit for bit, whatever the thread count.
  for (const ChunkSums& chunk : chunks) {
    out->cost += chunk.cost;
    if (!with_jacobian) continue;
    for (int a = 0; with_s && a < kNumParameters; ++a) {
      for (int b = 0; b < kNumParameters; ++b) out->second_order[a][b] += chunk.second_order[a][b];
    }
    for (int c = 0; c < 3; ++c) {
      for (int a = 0; a < kChannelParameters; ++a) {
        const int ia = ChannelParameter(c, a);
        out->jtr[ia] += chunk.jtr[c](a);
        for (int b = 0; b < kChannelParameters; ++b)
          out->jtj[ia][ChannelParameter(c, b)] += chunk.jtj[c](a, b);
      }
    }
  }
  // AddSecondOrder fills one of each pair's two entries: S is their sum, on both sides.
  for (int a = 0; with_s && a < kNumParameters; ++a) {
    for (int b = 0; b < a; ++b) {
      const double x = out->second_order[a][b] + out->second_order[b][a];
      out->second_order[a][b] = out->second_order[b][a] = x;
    }
  }
}

bool CompressNormalEquations(const Eigen::MatrixXd& jtj, const Eigen::VectorXd& jtr, double total,
                             double* residuals, double* jacobian_rows) {
  const int p = static_cast<int>(jtr.size());
  if (!jtj.allFinite() || !jtr.allFinite()) return false;
  // The decomposition runs on the column-scaled matrix M = D⁻¹·JᵀJ·D⁻¹, D = diag(JᵀJ)^½, so
  // that which directions count as determined does not depend on the parameters' units (kd of
  // 1e-6 under lights of 1e6 is the same problem as kd of 1 under lights of 1; unscaled, its
  // eigenvalues sat 1e24 below the attenuation's and were dropped as rounding). With
  // M = Q·Λ·Qᵀ the compressed rows are Λ^½·Qᵀ·D and r' = Λ^-½·Qᵀ·D⁻¹·Jᵀr: J'ᵀJ' = JᵀJ and
  // J'ᵀr' = Jᵀr on the directions kept. A column of zeros (a parameter no sample moves) keeps
  // D = 1: its row of M is zero and its direction is dropped.
  Eigen::VectorXd column_scale(p);
  for (int a = 0; a < p; ++a) {
    column_scale(a) = jtj(a, a) > 0.0 ? std::sqrt(jtj(a, a)) : 1.0;
  }
  const Eigen::MatrixXd scaled =
      column_scale.cwiseInverse().asDiagonal() * jtj * column_scale.cwiseInverse().asDiagonal();
  const Eigen::VectorXd scaled_jtr = jtr.cwiseQuotient(column_scale);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(scaled);
  const Eigen::VectorXd& lambda = eigen.eigenvalues();
  const Eigen::MatrixXd& q = eigen.eigenvectors();
  // Directions with eigenvalues below this fraction of the largest are at the rounding level of
  // the sums: they carry no curvature the data determines, and dividing by their root would only
  // amplify rounding. Their rows get zero (the gradient has no component there either). M's
  // diagonal is 1, so its largest eigenvalue lies in [1, p].
  const double floor = 1e-15 * std::max(lambda.maxCoeff(), 0.0);
  double explained = 0.0;
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> jacobian(
      jacobian_rows, p + 1, p);
  for (int k = 0; k < p; ++k) {
    if (lambda(k) > floor && lambda(k) > 0.0) {
      const double root = std::sqrt(lambda(k));
      residuals[k] = q.col(k).dot(scaled_jtr) / root;
      jacobian.row(k) = root * q.col(k).transpose().cwiseProduct(column_scale.transpose());
    } else {
      residuals[k] = 0.0;
      jacobian.row(k).setZero();
    }
    explained += residuals[k] * residuals[k];
  }
  // For least squares |r'|² ≤ |r|² exactly (r' is r's projection onto J's range), and rounding
  // can make the difference a few ulps negative. With a robust loss, r' = Λ^-½Qᵀg comes from a
  // curvature that is not the residuals' own, and gᵀH⁻¹g (twice the decrease the model predicts)
  // may exceed twice the cost. The cost must stay exact, so the model's curvature is then raised
  // to κH, κ = |r'|²/|r|²: rows ×√κ, r' ÷√κ keep J'ᵀr' = g and make |r'|² = |r|² (a more
  // cautious step, never a wrong cost).
  // (total > 0: a cost of exactly 0 means every r = 0, so g = 0 and nothing is explained.)
  if (explained > total && total > 0.0) {
    const double root_kappa = std::sqrt(explained / total);
    for (int k = 0; k < p; ++k) {
      residuals[k] /= root_kappa;
      jacobian.row(k) *= root_kappa;
    }
    explained = total;
  }
  residuals[p] = std::sqrt(std::max(total - explained, 0.0));
  jacobian.row(p).setZero();
  return true;
}

SampleCostFunction::SampleCostFunction(const FitData& data, const ParameterPlan& plan,
                                       const ceres::LossFunction* loss, int num_threads,
                                       double distance_origin, bool exact_hessian)
    : data_(data),
      plan_(plan),
      free_(plan.FreeIndices()),
      loss_(loss),
      num_threads_(num_threads),
      distance_origin_(distance_origin),
      exact_hessian_(exact_hessian && loss == nullptr),
      // With the attenuation held S costs one dot product a block (9% of a pass, DiLiGenT) and is
      // summed from the first pass; with it free, 9 (33% for point lights), so only once
      // Gauss-Newton's model has mispredicted a step (ChooseExactHessian), which for most fits it
      // never does.
      sum_second_order_(exact_hessian_ && std::none_of(free_.begin(), free_.end(), [](int k) {
                          return k >= kAttConstant && k <= kAttQuadratic;
                        })) {
  set_num_residuals(static_cast<int>(free_.size()) + 1);
  mutable_parameter_block_sizes()->push_back(static_cast<int>(free_.size()));
  double lo = INFINITY, hi = -INFINITY;
  for (size_t i = 0; i < data.size(); ++i) {
    if (data.Directional(i)) continue;
    lo = std::min(lo, data.distance[i] - distance_origin);
    hi = std::max(hi, data.distance[i] - distance_origin);
  }
  if (lo <= hi) min_offset_ = lo, max_offset_ = hi;
}

bool AttenuationPositiveOver(const double* theta, double min_offset, double max_offset) {
  if (min_offset > max_offset) return true;  // no point light: f_att is not evaluated
  const double a = theta[kAttConstant], b = theta[kAttLinear], c = theta[kAttQuadratic];
  auto g = [&](double t) { return a + b * t + c * t * t; };
  double lowest = std::min(g(min_offset), g(max_offset));
  // A convex polynomial's minimum may lie inside the range.
  if (c > 0.0) {
    const double vertex = -b / (2.0 * c);
    if (vertex > min_offset && vertex < max_offset) lowest = std::min(lowest, g(vertex));
  }
  return lowest > 0.0;
}

bool SumsAtTheta::At(const std::array<double, kNumParameters>& at) const {
  return std::memcmp(theta.data(), at.data(), sizeof(theta)) == 0;
}

bool SampleCostFunction::SumsAt(const double* x, SumsAtTheta* out) const {
  if (loss_ != nullptr || distance_origin_ != 0.0) return false;
  const int p = static_cast<int>(free_.size());
  for (const CachedPass& pass : cache_) {
    // The bits, not ==: the sums are handed on as those at exactly this θ. Not a pass that summed
    // S: that is another function (AccumulateChunkPlain<true>), compiled apart, whose JᵀJ may
    // differ from a plain pass's in the last bits.
    if (pass.second_order || pass.x.size() != static_cast<size_t>(p) ||
        std::memcmp(x, pass.x.data(), p * sizeof(double)) != 0) {
      continue;
    }
    out->theta = FullTheta(x);
    out->sums = pass.sums;
    return true;
  }
  return false;
}

bool SampleCostFunction::AttenuationPositive(const double* theta) const {
  return AttenuationPositiveOver(theta, min_offset_, max_offset_);
}

std::array<double, kNumParameters> SampleCostFunction::FullTheta(const double* x) const {
  std::array<double, kNumParameters> theta = plan_.theta;
  for (size_t k = 0; k < free_.size(); ++k) theta[free_[k]] = x[k];
  return theta;
}

// Ceres' entry (the compressed residual, sample_cost.h). One function of ~85 lines on purpose:
// its steps (the sums at x, cached; the free block of JᵀJ; its column-scaled eigen-decomposition;
// the compressed rows; the κ correction for robust losses) each read the previous one's locals,
// and the derivation in the comments reads top to bottom with the code.
bool SampleCostFunction::Evaluate(double const* const* parameters, double* residuals,
                                  double** jacobians) const {
  const std::array<double, kNumParameters> theta = FullTheta(parameters[0]);
  const bool with_jacobian = jacobians != nullptr && jacobians[0] != nullptr;
  // Where the polynomial has a root among the distances the model has a pole: no valid point.
  if (!AttenuationPositive(theta.data())) return false;
  const int p = static_cast<int>(free_.size());
  const double* x = parameters[0];
  const auto at_x = [&](const CachedPass& pass) {
    return std::equal(x, x + p, pass.x.begin(), pass.x.end());
  };
  if (!at_x(cache_[newest_])) {
    if (at_x(cache_[1 - newest_])) {
      newest_ = 1 - newest_;
    } else {
      CachedPass& oldest = cache_[1 - newest_];
      Accumulate(data_, theta.data(), distance_origin_, loss_, /*with_jacobian=*/true, num_threads_,
                 &oldest.sums, sum_second_order_);
      oldest.x.assign(x, x + p);
      oldest.second_order = sum_second_order_;
      newest_ = 1 - newest_;
    }
  }
  const NormalEquations& sums = cache_[newest_].sums;
  if (!std::isfinite(sums.cost)) return false;  // Ceres then shrinks the step

  const double total = 2.0 * sums.cost;  // |r|² of the full residual
  if (!with_jacobian) {
    // Only the cost is asked for: any residual of the right norm will do.
    residuals[0] = std::sqrt(total);
    for (int k = 1; k <= p; ++k) residuals[k] = 0.0;
    return true;
  }

  Eigen::MatrixXd jtj(p, p);
  Eigen::VectorXd jtr(p);
  for (int a = 0; a < p; ++a) {
    jtr(a) = sums.jtr[free_[a]];
    for (int b = 0; b < p; ++b) jtj(a, b) = sums.jtj[free_[a]][free_[b]];
  }
  if (!CompressNormalEquations(jtj, jtr, total, residuals, jacobians[0])) return false;
  if (!exact_hessian_) return true;
  // The share of the residuals Gauss-Newton's model explains, |r'|² / |r|² (kNewtonSwitch).
  double explained = 0.0;
  for (int k = 0; k < p; ++k) explained += residuals[k] * residuals[k];
  Eigen::MatrixXd hessian;
  if (!ChooseExactHessian(x, sums, cache_[newest_].second_order, jtj, jtr,
                          total > 0.0 ? explained / total : 1.0, &hessian)) {
    return true;  // Gauss-Newton's model, already written
  }
  return CompressNormalEquations(hessian, jtr, total, residuals, jacobians[0]);
}

bool SampleCostFunction::ChooseExactHessian(const double* x, const NormalEquations& sums,
                                            bool has_s, const Eigen::MatrixXd& jtj,
                                            const Eigen::VectorXd& jtr, double explained,
                                            Eigen::MatrixXd* hessian) const {
  const int p = static_cast<int>(free_.size());
  Eigen::MatrixXd s = Eigen::MatrixXd::Zero(p, p);
  for (int a = 0; has_s && a < p; ++a) {
    for (int b = 0; b < p; ++b) s(a, b) = sums.second_order[free_[a]][free_[b]];
  }
  // How the models at the last step's start predicted the change of the cost over it:
  // Gauss-Newton's gᵀδ + ½δᵀJᵀJδ, Newton's gᵀδ + ½δᵀ(JᵀJ + S)δ. Ceres asks for the Jacobian at
  // the start and at every point it accepts, so the last such point is the last step's start.
  // - Where Gauss-Newton's prediction is off by more than a tenth (Ceres' tr_ratio outside
  //   0.9…1.1: S is at least a tenth of JᵀJ along the step, and Gauss-Newton's rate near the
  //   minimum is at least that), S is summed from the next pass on, where it is not yet (the
  //   attenuation free: 33% more a pass). Steps that change the cost by less than 1e-9 of it do
  //   not count: they come within a few iterations of the function tolerance's stop (1e-12), too
  //   late for another model to save any, and their change is partly the sum's rounding.
  // - The next step takes the model that predicted this one better (NL2SOL's rule: Dennis, Gay
  //   and Welsch 1981). Where the residuals are large but S changes fast (a lobe far narrower
  //   or wider than the data's, in a basin that is not the minimum's), that is Gauss-Newton's.
  constexpr double kMispredicted = 0.1, kSignificantChange = 1e-9;
  const Eigen::Map<const Eigen::VectorXd> at(x, p);
  const bool moved = last_.x.size() == p && at != last_.x;
  if (moved) {
    const Eigen::VectorXd step = at - last_.x;
    const double gauss_newton = last_.g.dot(step) + 0.5 * step.dot(last_.a * step);
    const double actual = sums.cost - last_.cost;
    if (std::abs(gauss_newton) > kSignificantChange * last_.cost &&
        std::abs(actual - gauss_newton) > kMispredicted * std::abs(gauss_newton)) {
      sum_second_order_ = true;
    }
    if (last_.has_s) {
      const double newton = gauss_newton + 0.5 * step.dot(last_.s * step);
      newton_predicts_better_ = std::abs(newton - actual) < std::abs(gauss_newton - actual);
    }
  }
  if (moved || last_.x.size() != p) {
    last_ = {at, sums.cost, jtr, jtj, s, has_s};
  }
  if (explained >= kNewtonSwitch || !has_s || !newton_predicts_better_) return false;
  // H = JᵀJ + S, used where its curvature is at least kMinCurvatureShare of JᵀJ's in every
  // direction (the generalised eigenvalues μ of H·v = μ·JᵀJ·v, with JᵀJ's column scaling, so
  // that the test does not depend on the parameters' units). That makes H positive definite, and
  // keeps Newton's steps at most 1/kMinCurvatureShare times as long as Gauss-Newton's: where the
  // true curvature is all but 0 along some direction (a valley the data barely determine),
  // Newton's model would send the step far along it, where its second-order model no longer
  // holds (measured: a random scene's solve in a wrong basin crawled 100 iterations down such a
  // valley where Gauss-Newton stopped in 7). At the DiLiGenT ball's solution the smallest μ is
  // 0.54.
  constexpr double kMinCurvatureShare = 0.1;
  *hessian = jtj + s;
  Eigen::VectorXd inverse_scale(p);
  for (int a = 0; a < p; ++a) inverse_scale(a) = jtj(a, a) > 0.0 ? 1.0 / std::sqrt(jtj(a, a)) : 1.0;
  const Eigen::MatrixXd scaled_h =
      inverse_scale.asDiagonal() * *hessian * inverse_scale.asDiagonal();
  const Eigen::MatrixXd scaled_a = inverse_scale.asDiagonal() * jtj * inverse_scale.asDiagonal();
  if (!scaled_h.allFinite() || !scaled_a.allFinite()) return false;
  const Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> eigen(
      scaled_h, scaled_a, Eigen::EigenvaluesOnly | Eigen::Ax_lBx);
  // (JᵀJ not positive definite: its Cholesky factor fails, and Gauss-Newton's model stays.)
  return eigen.info() == Eigen::Success && eigen.eigenvalues().minCoeff() >= kMinCurvatureShare;
}

}  // namespace phongfit

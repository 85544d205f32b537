#include "varying/projection.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "phong_kernel.h"
#include "two_unknown_nnls.h"
#include "util/parallel.h"
#include "varying/lobe.h"

namespace phongfit::varying {

namespace {

// kd's and ks's places among a channel's 7 parameters (ChannelPartials).
constexpr int kChannelKd = 1;
constexpr int kChannelKs = 2;

// θ index of the k-th of the 7 parameters of channel c (the order of ChannelPartials).
int ChannelIndex(int c, int k) {
  static constexpr int kShared[4] = {kLogShininess, kAttConstant, kAttLinear, kAttQuadratic};
  if (k == 0) return kKa + c;
  if (k == 1) return kKd + c;
  if (k == 2) return kKs + c;
  return kShared[k - 3];
}

// A row's colour-free terms at θ, computed once per pass (ProjectPixel uses them twice).
struct RowTerms {
  double f_att;     // 1 for a directional light
  double lambert;   // N·L
  double spec_pow;  // spec^s
  double d_spec;    // ∂(spec^s)/∂(log s)
  double distance;  // 0 for a directional light
  bool directional;
  const SampleLighting* lighting;
};

// A pixel's sums over its rows at θ for the solve of its own values (ProjectPixel's first pass),
// per channel: Σw·u², Σw·u·(y − g) (g the value without kd's term; with an own ks, the ambient
// term alone), and for the ks column Σw·u·v, Σw·v², Σw·v·(y − ambient); where the pass keeps the
// pixel's outcome, Σ(w·u²)² and Σ(w·v²)² for a shrinkage's typical sample.
struct PixelSums {
  double a[3] = {0.0, 0.0, 0.0}, b[3] = {0.0, 0.0, 0.0};
  double a_uv[3] = {0.0, 0.0, 0.0}, a_vv[3] = {0.0, 0.0, 0.0}, b_v[3] = {0.0, 0.0, 0.0};
  double a_uu2[3] = {0.0, 0.0, 0.0}, a_vv2[3] = {0.0, 0.0, 0.0};
  int highlight_samples = 0;  // rows whose lobe is ≥ kHighlightLobe under a specular light
  int lit_samples = 0;        // rows with N·L > 0
  int lit_specular = 0;       // ... that could also show a highlight
};

// Each row's terms at θ into `terms` (one per row) and the pixel's sums (PixelSums).
void GatherRows(const FitData& data, const uint32_t* rows, size_t count, const double* theta,
                double shininess, bool own_ks, bool keep_information, RowTerms* terms,
                PixelSums* s) {
  const double att_a = theta[kAttConstant], att_b = theta[kAttLinear], att_c = theta[kAttQuadratic];
  for (size_t k = 0; k < count; ++k) {
    const uint32_t i = rows[k];
    RowTerms& t = terms[k];
    t.directional = data.Directional(i);
    t.distance = t.directional ? 0.0 : data.distance[i];
    t.f_att =
        t.directional ? 1.0 : 1.0 / (att_a + att_b * t.distance + att_c * t.distance * t.distance);
    t.lambert = data.n_dot_l[i];
    t.spec_pow = 0.0;
    t.d_spec = 0.0;
    if (data.spec_base[i] > 0.0) {
      t.spec_pow = std::exp(shininess * data.log_spec[i]);
      t.d_spec = t.spec_pow * data.log_spec[i] * shininess;
    }
    t.lighting = &data.lighting[data.light[i]];
    const Rgb& specular = t.lighting->specular;
    if (t.spec_pow >= kHighlightLobe && specular[0] + specular[1] + specular[2] > 0.0) {
      ++s->highlight_samples;
    }
    if (t.lambert > 0.0) {
      ++s->lit_samples;
      if (data.spec_base[i] > 0.0 && specular[0] + specular[1] + specular[2] > 0.0) {
        ++s->lit_specular;
      }
    }
    const double w = data.Weight(i);
    for (int c = 0; c < 3; ++c) {
      const double u = t.f_att * t.lighting->diffuse[c] * t.lambert;
      const double v = t.f_att * specular[c] * t.spec_pow;
      const double ambient = theta[kKa + c] * t.lighting->ambient[c];
      s->a[c] += w * u * u;
      s->a_uv[c] += w * u * v;
      s->a_vv[c] += w * v * v;
      if (keep_information) {
        s->a_uu2[c] += (w * u * u) * (w * u * u);
        s->a_vv2[c] += (w * v * v) * (w * v * v);
      }
      if (own_ks) {
        s->b[c] += w * u * (data.observed[i][c] - ambient);
        s->b_v[c] += w * v * (data.observed[i][c] - ambient);
      } else {
        const double g = ambient + t.f_att * theta[kKs + c] * specular[c] * t.spec_pow;
        s->b[c] += w * u * (data.observed[i][c] - g);
      }
    }
  }
}

// A pixel's own values at θ, per channel: the prior's weights, the regularised system and its
// solution, and which values are off their bound (eliminated from the shared problem).
struct PixelValues {
  double prior_kd[3] = {0.0, 0.0, 0.0}, prior_ks[3] = {0.0, 0.0, 0.0};
  double a_kd[3], a_ks[3], b_kd[3], b_ks[3];
  bool eliminate[3][2] = {{false, false}, {false, false}, {false, false}};
  double kd[3], ks[3];
};

PixelValues SolveValues(const PixelSums& s, const double* theta, const Rgb& fallback, bool own_ks,
                        const Shrinkage* shrink) {
  PixelValues v;
  // The prior's weight on each value (0 without shrinkage, and where no sample sees the value:
  // a zero diagonal keeps its fallback, and the fitted map its 0), λ·(a typical sample's w·u²),
  // and the regularised system: p on the diagonal, p·x0 on the right-hand side.
  for (int c = 0; c < 3; ++c) {
    if (shrink != nullptr) {
      if (s.a[c] > 0.0) v.prior_kd[c] = shrink->weight * shrink->kd_information[c];
      if (own_ks && s.a_vv[c] > 0.0) v.prior_ks[c] = shrink->weight * shrink->ks_information[c];
    }
    v.a_kd[c] = s.a[c] + v.prior_kd[c];
    v.a_ks[c] = s.a_vv[c] + v.prior_ks[c];
    v.b_kd[c] = shrink != nullptr ? s.b[c] + v.prior_kd[c] * shrink->kd[c] : s.b[c];
    v.b_ks[c] = shrink != nullptr ? s.b_v[c] + v.prior_ks[c] * shrink->ks[c] : s.b_v[c];
  }
  for (int c = 0; c < 3; ++c) {
    if (own_ks) {
      SolveKdKs(v.a_kd[c], s.a_uv[c], v.a_ks[c], v.b_kd[c], v.b_ks[c], fallback[c], theta[kKs + c],
                &v.kd[c], &v.ks[c], v.eliminate[c]);
      continue;
    }
    // The one-unknown least squares with kd ≥ 0: its unconstrained optimum, or the bound where
    // that is negative (exact for one unknown: the cost is a parabola in kd, with or without the
    // prior, whose kd0 ≥ 0).
    v.eliminate[c][0] = v.a_kd[c] > 0.0 && v.b_kd[c] > 0.0;
    v.kd[c] = v.a_kd[c] > 0.0 ? std::max(v.b_kd[c] / v.a_kd[c], 0.0) : fallback[c];
    v.ks[c] = theta[kKs + c];
  }
  return v;
}

// Per channel, the lower triangle of Σ w·∂I∂Iᵀ and Σ w·r·∂I over [ka, kd, ks, log s, a, b, c]
// at the pixel's values, and Σ w·r² (ProjectPixel's second pass).
struct ChannelNormals {
  double h[3][kChannelParameters][kChannelParameters] = {};
  double g[3][kChannelParameters] = {};
  double cost = 0.0;
};

void AccumulateNormals(const FitData& data, const uint32_t* rows, size_t count,
                       const RowTerms* terms, const double* theta, const PixelValues& v,
                       ChannelNormals* n) {
  for (size_t k = 0; k < count; ++k) {
    const uint32_t i = rows[k];
    const RowTerms& t = terms[k];
    const double w = data.Weight(i);
    for (int c = 0; c < 3; ++c) {
      const double id = t.lighting->diffuse[c], is = t.lighting->specular[c];
      const double direct = v.kd[c] * id * t.lambert + v.ks[c] * is * t.spec_pow;
      const double r =
          theta[kKa + c] * t.lighting->ambient[c] + t.f_att * direct - data.observed[i][c];
      n->cost += w * r * r;
      double d[kChannelParameters];
      d[0] = t.lighting->ambient[c];
      d[1] = t.f_att * id * t.lambert;
      d[2] = t.f_att * is * t.spec_pow;
      d[3] = t.f_att * v.ks[c] * is * t.d_spec;
      // ∂f/∂a = −f², ∂f/∂b = −f²·d, ∂f/∂c = −f²·d² (0 for a directional light: f = 1).
      const double d_f = t.directional ? 0.0 : -t.f_att * t.f_att * direct;
      d[4] = d_f;
      d[5] = d_f * t.distance;
      d[6] = d_f * t.distance * t.distance;
      for (int p = 0; p < kChannelParameters; ++p) {
        const double wd = w * d[p];
        n->g[c][p] += wd * r;
        for (int q = 0; q <= p; ++q) n->h[c][p][q] += wd * d[q];
      }
    }
  }
}

// The coupling of channel c's own values to its shared parameters, H_θl·H_ll⁻¹ (columns kd,
// ks), and H_ll⁻¹'s diagonal, for the standard errors.
struct Coupling {
  Eigen::Matrix<double, kChannelParameters, 2> columns =
      Eigen::Matrix<double, kChannelParameters, 2>::Zero();
  double local_inverse[2] = {0.0, 0.0};
};

// Channel c's block with its own values eliminated (the Schur complement, variable projection),
// added to `sums` at θ's indices; returns the coupling.
Coupling EliminateChannel(int c, const ChannelNormals& n, const PixelValues& v, bool own_ks,
                          const Shrinkage* shrink, ProjectedSums* sums) {
  // The channel's own values among its 7 parameters: kd, and ks where the pixel fits its own.
  auto is_local = [&](int p) { return p == kChannelKd || (own_ks && p == kChannelKs); };
  Eigen::Matrix<double, kChannelParameters, kChannelParameters> full;
  for (int p = 0; p < kChannelParameters; ++p) {
    for (int q = 0; q <= p; ++q) full(p, q) = full(q, p) = n.h[c][p][q];
  }
  Eigen::Matrix<double, kChannelParameters, 1> gc;
  for (int p = 0; p < kChannelParameters; ++p) gc(p) = n.g[c][p];
  for (int p = 0; p < kChannelParameters; ++p) {
    if (!is_local(p)) sums->raw_diagonal(ChannelIndex(c, p)) += full(p, p);
  }
  if (shrink != nullptr) {
    // The prior's curvature and gradient on the pixel's own values (0 on a shared ks).
    full(kChannelKd, kChannelKd) += v.prior_kd[c];
    gc(kChannelKd) += v.prior_kd[c] * (v.kd[c] - shrink->kd[c]);
    full(kChannelKs, kChannelKs) += v.prior_ks[c];
    gc(kChannelKs) += v.prior_ks[c] * (v.ks[c] - shrink->ks[c]);
  }
  Coupling coupling;
  if (v.eliminate[c][0] && v.eliminate[c][1]) {
    // The Schur complement of the 2×2 block of (kd_c, ks_c): H − H[:,l]·H_ll⁻¹·H[l,:], the
    // gradient likewise (H_ll⁻¹·g[l] is 0 up to rounding at their optimum).
    Eigen::Matrix<double, kChannelParameters, 2> columns;
    columns.col(0) = full.col(kChannelKd);
    columns.col(1) = full.col(kChannelKs);
    const Eigen::Matrix2d block = columns.middleRows<2>(kChannelKd);
    const Eigen::Matrix2d inverse = block.inverse();
    coupling.columns = columns * inverse;
    full -= coupling.columns * columns.transpose();
    gc -= coupling.columns * Eigen::Vector2d(gc(kChannelKd), gc(kChannelKs));
    coupling.local_inverse[0] = inverse(0, 0), coupling.local_inverse[1] = inverse(1, 1);
    sums->fitted_values += 2;
  } else {
    for (int j = 0; j < 2; ++j) {
      if (!v.eliminate[c][j]) continue;
      // The Schur complement of one value: the curvature of the shared parameters with it
      // following them (variable projection), H − H[:,l]·H[l,:]/H[l,l], the gradient likewise.
      const int l = j == 0 ? kChannelKd : kChannelKs;
      coupling.columns.col(j) = full.col(l) / full(l, l);
      full -= coupling.columns.col(j) * full.row(l);
      gc -= coupling.columns.col(j) * gc(l);
      ++sums->fitted_values;
    }
  }
  for (int p = 0; p < kChannelParameters; ++p) {
    if (is_local(p)) continue;
    const int ip = ChannelIndex(c, p);
    sums->jtr(ip) += gc(p);
    for (int q = 0; q < kChannelParameters; ++q) {
      if (!is_local(q)) sums->jtj(ip, ChannelIndex(c, q)) += full(p, q);
    }
  }
  return coupling;
}

// Channel c's standard errors of kd and of an own ks (PixelOutcome): σ̂²·[H_ll⁻¹]_jj + c_jᵀ·Σ·c_j.
void ChannelStandardErrors(int c, const PixelSums& s, const PixelValues& v,
                           const Coupling& coupling, bool own_ks, const SharedErrors& errors,
                           PixelOutcome* outcome) {
  auto is_local = [&](int p) { return p == kChannelKd || (own_ks && p == kChannelKs); };
  // The data's curvature (0: nothing seen, no error), and with the prior's (the regularised
  // estimate's: its block is H_ll + P, so its errors are those of the joint problem with the
  // pseudo-samples among the data).
  const double curvature[2] = {s.a[c], s.a_vv[c]};
  const double regularised[2] = {v.a_kd[c], v.a_ks[c]};
  double* standard_error[2] = {&outcome->kd_standard_error[c], &outcome->ks_standard_error[c]};
  for (int j = 0; j < (own_ks ? 2 : 1); ++j) {
    *standard_error[j] = 0.0;
    if (!(curvature[j] > 0.0)) continue;
    if (!v.eliminate[c][j]) {
      *standard_error[j] = std::sqrt(errors.sigma2 / regularised[j]);  // on its bound
      continue;
    }
    Eigen::Matrix<double, kNumParameters, 1> column =
        Eigen::Matrix<double, kNumParameters, 1>::Zero();
    for (int p = 0; p < kChannelParameters; ++p) {
      if (!is_local(p)) column(ChannelIndex(c, p)) = coupling.columns(p, j);
    }
    // One value alone: its block is its curvature Σw·u² itself.
    const double variance =
        (v.eliminate[c][1 - j] && own_ks ? errors.sigma2 * coupling.local_inverse[j]
                                         : errors.sigma2 / regularised[j]) +
        column.dot(*errors.covariance * column);
    *standard_error[j] = std::sqrt(std::max(variance, 0.0));
  }
}

// One pixel at θ: its kd solved exactly (per channel, Σ w·u·(y − g) / Σ w·u², u = ∂I/∂kd, g the
// value without the diffuse term, held at ≥ 0) or, where it fits its own ks, its (kd, ks)
// (SolveKdKs, v = ∂I/∂ks, g then the ambient term alone), then its residuals' normal equations
// with those eliminated, added to `sums`. The value and partials are ShadeRgbWithPartials'
// (phong_kernel.h), assembled from the row's terms (tests/varying_fit_test.cc holds the result
// against a dense solve). With `shrink` the pixel's values have its prior (varying_fit.h): p =
// λ·(a typical sample's w·u²) on each diagonal of their block, p·x0 on the right-hand side, in
// the solve, the elimination and the standard errors (and p·(x − x0) in the gradient: sums of
// the joint cost with p held, which no solve uses).
void ProjectPixel(const FitData& data, const uint32_t* rows, size_t count, const double* theta,
                  double shininess, const Rgb& fallback, bool own_ks, const Shrinkage* shrink,
                  const SharedErrors* errors, ProjectedSums* sums, PixelOutcome* outcome) {
  thread_local std::vector<RowTerms> terms;
  terms.resize(count);
  PixelSums s;
  GatherRows(data, rows, count, theta, shininess, own_ks, outcome != nullptr, terms.data(), &s);
  const PixelValues v = SolveValues(s, theta, fallback, own_ks, shrink);
  ChannelNormals n;
  AccumulateNormals(data, rows, count, terms.data(), theta, v, &n);
  sums->cost += 0.5 * n.cost;
  if (shrink != nullptr) {
    double prior_cost = 0.0;
    for (int c = 0; c < 3; ++c) {
      prior_cost += v.prior_kd[c] * (v.kd[c] - shrink->kd[c]) * (v.kd[c] - shrink->kd[c]);
      prior_cost += v.prior_ks[c] * (v.ks[c] - shrink->ks[c]) * (v.ks[c] - shrink->ks[c]);
    }
    sums->prior_cost += 0.5 * prior_cost;
  }
  for (int c = 0; c < 3; ++c) {
    const Coupling coupling = EliminateChannel(c, n, v, own_ks, shrink, sums);
    if (outcome == nullptr) continue;
    outcome->kd[c] = v.kd[c];
    outcome->ks[c] = v.ks[c];
    outcome->curvature[c] = s.a[c];
    outcome->ks_curvature[c] = s.a_vv[c];
    if (errors != nullptr) ChannelStandardErrors(c, s, v, coupling, own_ks, *errors, outcome);
  }
  if (outcome == nullptr) return;
  for (int c = 0; c < 3; ++c) {
    outcome->information2[c] = s.a_uu2[c];
    outcome->ks_information2[c] = s.a_vv2[c];
  }
  outcome->own_ks = own_ks;
  outcome->highlight_samples = s.highlight_samples;
  outcome->lone_lit_sample = s.lit_samples == 1 && s.lit_specular == 1;
  outcome->separation = 1.0;
  for (int c = 0; c < 3; ++c) {
    const double rho2 =
        s.a[c] > 0.0 && s.a_vv[c] > 0.0 ? s.a_uv[c] * s.a_uv[c] / (s.a[c] * s.a_vv[c]) : 1.0;
    outcome->separation = std::min(outcome->separation, 1.0 - rho2);
  }
}

// One pixel with its own lobe at θ (--vary kd,ks,shininess): its kd, ks and s at their optimum
// and its 13 × 13 block eliminated (SolveLobe, lobe.h), added to `sums` at θ's indices
// of ka and the attenuation; the shared s and ks do not reach it. Standard errors as
// ProjectPixel's: σ̂²·[H_ll⁻¹]_jj + c_jᵀ·Σ·c_j over the pixel's 7-value block. No shrinkage
// (refused with a varying s: CheckVaryingOptions).
void ProjectLobePixel(const FitData& data, const uint32_t* rows, size_t count, const double* theta,
                      const Rgb& fallback, const SharedErrors* errors, ProjectedSums* sums,
                      PixelOutcome* outcome) {
  const Rgb shared_ks{theta[kKs], theta[kKs + 1], theta[kKs + 2]};
  const LobeSolution lobe =
      SolveLobe(data, rows, count, theta, fallback, shared_ks, kHighlightLobe);
  sums->cost += lobe.cost;
  sums->fitted_values += static_cast<size_t>(lobe.eliminated_count);
  for (int a = 0; a < kLobeShared; ++a) {
    sums->jtr(LobeSharedIndex(a)) += lobe.jtr(a);
    for (int b = 0; b < kLobeShared; ++b) {
      sums->jtj(LobeSharedIndex(a), LobeSharedIndex(b)) += lobe.jtj(a, b);
    }
  }
  if (outcome == nullptr) return;
  outcome->kd = lobe.kd;
  outcome->ks = lobe.ks;
  outcome->curvature = lobe.curvature;
  outcome->ks_curvature = lobe.ks_curvature;
  outcome->own_ks = true;
  outcome->own_s = true;
  outcome->log_shininess = lobe.log_shininess;
  outcome->lobe_interior = lobe.interior;
  outcome->inflation = lobe.inflation;
  outcome->highlight_samples = lobe.highlight_samples;
  if (errors == nullptr) return;
  // Each own value's variance; one on its bound gets the one-unknown error without the bound, as
  // in ProjectPixel (0 where nothing is seen).
  double standard_error[kLobeLocals];
  for (int j = 0; j < kLobeLocals; ++j) {
    standard_error[j] = 0.0;
    if (!(lobe.h_diagonal[j] > 0.0)) continue;
    if (!lobe.eliminated[j]) {
      standard_error[j] = std::sqrt(errors->sigma2 / lobe.h_diagonal[j]);
      continue;
    }
    Eigen::Matrix<double, kNumParameters, 1> v = Eigen::Matrix<double, kNumParameters, 1>::Zero();
    for (int a = 0; a < kLobeShared; ++a) v(LobeSharedIndex(a)) = lobe.coupling(a, j);
    const double variance = errors->sigma2 * lobe.local_inverse[j] + v.dot(*errors->covariance * v);
    standard_error[j] = std::sqrt(std::max(variance, 0.0));
  }
  for (int c = 0; c < 3; ++c) {
    outcome->kd_standard_error[c] = lobe.curvature[c] > 0.0 ? standard_error[c] : 0.0;
    outcome->ks_standard_error[c] = lobe.ks_curvature[c] > 0.0 ? standard_error[3 + c] : 0.0;
  }
  // s = e^t: σ(s) = s·σ(t) to first order. A t held (on a bound) has no error of its own to give.
  outcome->shininess_standard_error =
      lobe.eliminated[kLobeT] ? std::exp(lobe.log_shininess) * standard_error[kLobeT] : 0.0;
}

}  // namespace

// One pass over every pixel at θ, in fixed chunks reduced in order (the same sums whatever the
// thread count). With `outcomes` (one per pixel of `index`), each pixel's result is kept, and
// with `errors` its standard errors.
void ProjectAll(const PixelFitData& input, const PixelIndex& index, const double* theta,
                const Projection& projection, int num_threads, ProjectedSums* out,
                std::vector<PixelOutcome>* outcomes, const SharedErrors* errors) {
  const double shininess = std::exp(theta[kLogShininess]);
  const Shrinkage* shrink = projection.shrink.weight > 0.0 ? &projection.shrink : nullptr;
  const size_t num_chunks = (index.size() + kPixelChunk - 1) / kPixelChunk;
  std::vector<ProjectedSums> chunks(num_chunks);
  ForEachChunk(index.size(), kPixelChunk, num_threads, [&](size_t k, size_t begin, size_t end) {
    for (size_t p = begin; p < end; ++p) {
      if (projection.OwnS(p)) {
        ProjectLobePixel(input.data, index.rows.data() + index.offset[p],
                         index.offset[p + 1] - index.offset[p], theta, projection.fallback, errors,
                         &chunks[k], outcomes != nullptr ? &(*outcomes)[p] : nullptr);
        continue;
      }
      ProjectPixel(input.data, index.rows.data() + index.offset[p],
                   index.offset[p + 1] - index.offset[p], theta, shininess, projection.fallback,
                   projection.OwnKs(p), shrink, errors, &chunks[k],
                   outcomes != nullptr ? &(*outcomes)[p] : nullptr);
    }
  });
  *out = ProjectedSums();
  for (const ProjectedSums& chunk : chunks) {
    out->cost += chunk.cost;
    out->prior_cost += chunk.prior_cost;
    out->jtj += chunk.jtj;
    out->jtr += chunk.jtr;
    out->raw_diagonal += chunk.raw_diagonal;
    out->fitted_values += chunk.fitted_values;
  }
}

// Pixel k of `index` at θ, as ProjectAll solves it.
PixelOutcome OutcomeOf(const PixelFitData& input, const PixelIndex& index, const double* theta,
                       const Projection& projection, size_t k) {
  PixelOutcome outcome;
  ProjectedSums scratch;
  const uint32_t* rows = index.rows.data() + index.offset[k];
  const size_t count = index.offset[k + 1] - index.offset[k];
  if (projection.OwnS(k)) {
    ProjectLobePixel(input.data, rows, count, theta, projection.fallback, nullptr, &scratch,
                     &outcome);
  } else {
    const Shrinkage* shrink = projection.shrink.weight > 0.0 ? &projection.shrink : nullptr;
    ProjectPixel(input.data, rows, count, theta, std::exp(theta[kLogShininess]),
                 projection.fallback, projection.OwnKs(k), shrink, nullptr, &scratch, &outcome);
  }
  return outcome;
}

}  // namespace phongfit::varying

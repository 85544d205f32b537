// A pixel's own lobe at fixed shared parameters: the 1-D projected cost in t = log s, its grid
// and safeguarded Gauss-Newton minimisation, and the 13 × 13 block eliminated at the optimum
// (varying/lobe.h).
#include "varying/lobe.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "parameter_plan.h"
#include "two_unknown_nnls.h"

namespace phongfit {

int LobeSharedIndex(int k) {
  static constexpr int kIndex[kLobeShared] = {kKa,          kKa + 1,    kKa + 2,
                                              kAttConstant, kAttLinear, kAttQuadratic};
  return kIndex[k];
}

namespace {

// A row's terms that do not depend on t (computed once per pixel and pass).
struct LobeRow {
  double w;
  double f_att;  // 1 for a directional light
  double lambert;
  double log_spec;  // log of N·H (R·V); used only where has_spec
  double distance;  // 0 for a directional light
  bool has_spec;
  bool directional;
  const SampleLighting* lighting;
  double target[3];  // y − ka·I_a: what kd and ks explain
};

// f(t) and what the iteration needs of it.
struct Evaluation {
  double t = 0.0;
  double cost = 0.0;       // ½Σw·r², kd and ks at their optimum for this t
  double gradient = 0.0;   // df/dt = Σw·r·∂r/∂t (kd and ks at their optimum: their own
                           // derivatives are 0, or they sit on a bound that does not move)
  double curvature = 0.0;  // Gauss-Newton d²f/dt²: H_tt with the free kd and ks eliminated
  double h_tt = 0.0;       // H_tt itself
  Rgb kd{}, ks{};
  bool free[3][2] = {};
  Rgb a_uu{}, a_vv{};
};

Evaluation Evaluate(const std::vector<LobeRow>& rows, double t, const Rgb& fallback_kd,
                    const Rgb& fallback_ks, std::vector<double>* spec_pow) {
  Evaluation e;
  e.t = t;
  const double s = std::exp(t);
  spec_pow->resize(rows.size());
  double a_uu[3] = {}, a_uv[3] = {}, a_vv[3] = {}, b_u[3] = {}, b_v[3] = {};
  for (size_t k = 0; k < rows.size(); ++k) {
    const LobeRow& row = rows[k];
    const double spec = row.has_spec ? std::exp(s * row.log_spec) : 0.0;
    (*spec_pow)[k] = spec;
    for (int c = 0; c < 3; ++c) {
      const double u = row.f_att * row.lighting->diffuse[c] * row.lambert;
      const double v = row.f_att * row.lighting->specular[c] * spec;
      a_uu[c] += row.w * u * u;
      a_uv[c] += row.w * u * v;
      a_vv[c] += row.w * v * v;
      b_u[c] += row.w * u * row.target[c];
      b_v[c] += row.w * v * row.target[c];
    }
  }
  for (int c = 0; c < 3; ++c) {
    SolveKdKs(a_uu[c], a_uv[c], a_vv[c], b_u[c], b_v[c], fallback_kd[c], fallback_ks[c], &e.kd[c],
              &e.ks[c], e.free[c]);
    e.a_uu[c] = a_uu[c];
    e.a_vv[c] = a_vv[c];
  }
  // The residuals from the values themselves, not from the quadratic form ½xᵀAx − bᵀx + ½Σw·y²,
  // which would cancel to rounding at a noise-free optimum and blur f where it is smallest.
  double h_tt[3] = {}, h_ut[3] = {}, h_vt[3] = {};
  double cost = 0.0, gradient = 0.0;
  for (size_t k = 0; k < rows.size(); ++k) {
    const LobeRow& row = rows[k];
    const double spec = (*spec_pow)[k];
    const double d_spec = spec * row.log_spec * s;  // ∂(spec^s)/∂t
    for (int c = 0; c < 3; ++c) {
      const double u = row.f_att * row.lighting->diffuse[c] * row.lambert;
      const double v = row.f_att * row.lighting->specular[c] * spec;
      const double dt = row.f_att * e.ks[c] * row.lighting->specular[c] * d_spec;
      const double r = e.kd[c] * u + e.ks[c] * v - row.target[c];
      cost += row.w * r * r;
      gradient += row.w * r * dt;
      h_tt[c] += row.w * dt * dt;
      h_ut[c] += row.w * u * dt;
      h_vt[c] += row.w * v * dt;
    }
  }
  e.cost = 0.5 * cost;
  e.gradient = gradient;
  for (int c = 0; c < 3; ++c) {
    e.h_tt += h_tt[c];
    double reduced = h_tt[c];
    if (e.free[c][0] && e.free[c][1]) {
      const double det = a_uu[c] * a_vv[c] - a_uv[c] * a_uv[c];
      reduced -= (a_vv[c] * h_ut[c] * h_ut[c] - 2.0 * a_uv[c] * h_ut[c] * h_vt[c] +
                  a_uu[c] * h_vt[c] * h_vt[c]) /
                 det;
    } else if (e.free[c][0]) {
      reduced -= h_ut[c] * h_ut[c] / a_uu[c];
    } else if (e.free[c][1]) {
      reduced -= h_vt[c] * h_vt[c] / a_vv[c];
    }
    // The Schur complement of a positive semi-definite matrix is ≥ 0; rounding can take a
    // vanishing one below.
    e.curvature += std::max(reduced, 0.0);
  }
  return e;
}

// The minimiser of f over [log kMinShininess, log kMaxShininess]: the grid's best point, then
// Gauss-Newton steps (bisections of the bracket where a step leaves it or has no curvature to
// take), each taken only if it does not raise f, until the step is below kStepTolerance.
Evaluation MinimiseLobe(const std::vector<LobeRow>& rows, const Rgb& fallback_kd,
                        const Rgb& fallback_ks, std::vector<double>* spec_pow) {
  const double t_min = std::log(kMinShininess), t_max = std::log(kMaxShininess);
  const int steps = static_cast<int>(std::ceil((t_max - t_min) / kLobeGridStep));
  auto grid = [&](int k) { return t_min + (t_max - t_min) * k / steps; };
  Evaluation best;
  int best_k = 0;
  for (int k = 0; k <= steps; ++k) {
    Evaluation e = Evaluate(rows, grid(k), fallback_kd, fallback_ks, spec_pow);
    // The first of equal costs: the choice is a function of the data alone.
    if (k == 0 || e.cost < best.cost) best = e, best_k = k;
  }
  double lo = grid(std::max(best_k - 1, 0)), hi = grid(std::min(best_k + 1, steps));
  // A step in t of 1e-12 is a relative change of 1e-12 in s: far below any error the data give.
  constexpr double kStepTolerance = 1e-12;
  constexpr int kMaxIterations = 200;  // bisection alone halves a 0.5-wide bracket to 1e-12 in 40
  Evaluation e = best;
  for (int iteration = 0; iteration < kMaxIterations; ++iteration) {
    double next;
    if (e.curvature > 0.0) {
      next = e.t - e.gradient / e.curvature;
    } else {
      next = e.gradient > 0.0 ? lo : hi;
    }
    if (!(next > lo && next < hi)) {
      // Outside the bracket (or no curvature): halve towards where f descends.
      next = 0.5 * (e.t + (e.gradient > 0.0 ? lo : hi));
    }
    if (!(std::abs(next - e.t) > kStepTolerance)) break;
    Evaluation trial = Evaluate(rows, next, fallback_kd, fallback_ks, spec_pow);
    if (trial.cost <= e.cost) {
      (next > e.t ? lo : hi) = e.t;
      e = trial;
    } else {
      (next > e.t ? hi : lo) = next;
    }
    if (!(hi - lo > kStepTolerance)) break;
  }
  return e;
}

// Each row's colour-free terms at θ (and its value less the ambient term) into `terms`.
void GatherLobeRows(const FitData& data, const uint32_t* rows, size_t count, const double* theta,
                    std::vector<LobeRow>* terms) {
  terms->resize(count);
  const double att_a = theta[kAttConstant], att_b = theta[kAttLinear], att_c = theta[kAttQuadratic];
  for (size_t k = 0; k < count; ++k) {
    const uint32_t i = rows[k];
    LobeRow& t = (*terms)[k];
    t.w = data.Weight(i);
    t.directional = data.Directional(i);
    t.distance = t.directional ? 0.0 : data.distance[i];
    t.f_att =
        t.directional ? 1.0 : 1.0 / (att_a + att_b * t.distance + att_c * t.distance * t.distance);
    t.lambert = data.n_dot_l[i];
    t.has_spec = data.spec_base[i] > 0.0;
    t.log_spec = t.has_spec ? data.log_spec[i] : 0.0;
    t.lighting = &data.lighting[data.light[i]];
    for (int c = 0; c < 3; ++c) {
      t.target[c] = data.observed[i][c] - theta[kKa + c] * t.lighting->ambient[c];
    }
  }
}

// The pixel's normal equations at the optimum `e` over [own values (7), shared (6)]: per channel
// its residual touches kd_c, ks_c, t, ka_c, a, b, c.
constexpr int kLobeSize = kLobeLocals + kLobeShared;
struct LobeNormals {
  Eigen::Matrix<double, kLobeSize, kLobeSize> h =
      Eigen::Matrix<double, kLobeSize, kLobeSize>::Zero();
  Eigen::Matrix<double, kLobeSize, 1> g = Eigen::Matrix<double, kLobeSize, 1>::Zero();
  double cost = 0.0;          // Σ w·r²
  int highlight_samples = 0;  // rows whose lobe is ≥ highlight_lobe under a specular light
};

LobeNormals NormalsAt(const std::vector<LobeRow>& terms, const Evaluation& e,
                      double highlight_lobe) {
  LobeNormals n;
  const double s = std::exp(e.t);
  for (const LobeRow& row : terms) {
    const double spec = row.has_spec ? std::exp(s * row.log_spec) : 0.0;
    const double d_spec = spec * row.log_spec * s;
    const Rgb& specular = row.lighting->specular;
    if (spec >= highlight_lobe && specular[0] + specular[1] + specular[2] > 0.0) {
      ++n.highlight_samples;
    }
    for (int c = 0; c < 3; ++c) {
      const double id = row.lighting->diffuse[c], is = specular[c];
      const double direct = e.kd[c] * id * row.lambert + e.ks[c] * is * spec;
      const double r = row.f_att * direct - row.target[c];
      n.cost += row.w * r * r;
      const int index[7] = {
          c, 3 + c, kLobeT, kLobeLocals + c, kLobeLocals + 3, kLobeLocals + 4, kLobeLocals + 5};
      double d[7];
      d[0] = row.f_att * id * row.lambert;
      d[1] = row.f_att * is * spec;
      d[2] = row.f_att * e.ks[c] * is * d_spec;
      d[3] = row.lighting->ambient[c];
      // ∂f/∂a = −f², ∂f/∂b = −f²·d, ∂f/∂c = −f²·d² (0 for a directional light: f = 1).
      const double d_f = row.directional ? 0.0 : -row.f_att * row.f_att * direct;
      d[4] = d_f;
      d[5] = d_f * row.distance;
      d[6] = d_f * row.distance * row.distance;
      for (int p = 0; p < 7; ++p) {
        const double wd = row.w * d[p];
        n.g(index[p]) += wd * r;
        for (int q = 0; q < 7; ++q) n.h(index[p], index[q]) += wd * d[q];
      }
    }
  }
  return n;
}

// The own values marked in out->eliminated eliminated from `n` (the Schur complement) into
// out's shared sums, coupling and H_ll⁻¹'s diagonal. Where kd, ks and t trade along a direction
// the samples do not see (H_ll not positive definite), t is held where it is and the rest
// eliminated (kd and ks alone always separate where SolveKdKs freed them both).
void EliminateLobe(const LobeNormals& n, LobeSolution* out) {
  const auto& h = n.h;
  const auto& g = n.g;
  for (;;) {
    std::vector<int> local;
    for (int j = 0; j < kLobeLocals; ++j) {
      if (out->eliminated[j]) local.push_back(j);
    }
    const int m = static_cast<int>(local.size());
    Eigen::MatrixXd h_ll(m, m), h_sl(kLobeShared, m);
    Eigen::VectorXd g_l(m);
    for (int a = 0; a < m; ++a) {
      g_l(a) = g(local[a]);
      for (int b = 0; b < m; ++b) h_ll(a, b) = h(local[a], local[b]);
      for (int k = 0; k < kLobeShared; ++k) h_sl(k, a) = h(kLobeLocals + k, local[a]);
    }
    const Eigen::LLT<Eigen::MatrixXd> llt(h_ll);
    if (m > 0 && llt.info() != Eigen::Success && out->eliminated[kLobeT]) {
      out->eliminated[kLobeT] = false;
      continue;
    }
    const Eigen::MatrixXd inverse =
        m > 0 ? Eigen::MatrixXd(llt.solve(Eigen::MatrixXd::Identity(m, m))) : Eigen::MatrixXd();
    const Eigen::MatrixXd coupling = m > 0 ? Eigen::MatrixXd(h_sl * inverse) : h_sl;
    out->jtj = h.bottomRightCorner<kLobeShared, kLobeShared>();
    out->jtr = g.tail<kLobeShared>();
    if (m > 0) {
      out->jtj -= coupling * h_sl.transpose();
      out->jtr -= coupling * g_l;
    }
    for (int a = 0; a < m; ++a) {
      out->local_inverse[local[a]] = inverse(a, a);
      out->coupling.col(local[a]) = coupling.col(a);
    }
    out->eliminated_count = m;
    return;
  }
}

}  // namespace

LobeSolution SolveLobe(const FitData& data, const uint32_t* rows, size_t count, const double* theta,
                       const Rgb& fallback_kd, const Rgb& fallback_ks, double highlight_lobe) {
  thread_local std::vector<LobeRow> terms;
  thread_local std::vector<double> spec_pow;
  GatherLobeRows(data, rows, count, theta, &terms);
  const Evaluation e = MinimiseLobe(terms, fallback_kd, fallback_ks, &spec_pow);
  LobeSolution out;
  out.kd = e.kd;
  out.ks = e.ks;
  out.log_shininess = e.t;
  out.curvature = e.a_uu;
  out.ks_curvature = e.a_vv;
  out.interior = e.t > std::log(kMinShininess) && e.t < std::log(kMaxShininess);
  out.inflation =
      e.curvature > 0.0 ? e.h_tt / e.curvature : std::numeric_limits<double>::infinity();
  // spec_pow holds the last evaluation's, not necessarily e's: the normal equations recompute.
  const LobeNormals n = NormalsAt(terms, e, highlight_lobe);
  out.highlight_samples = n.highlight_samples;
  out.cost = 0.5 * n.cost;
  for (int j = 0; j < kLobeLocals; ++j) out.h_diagonal[j] = n.h(j, j);
  for (int c = 0; c < 3; ++c) {
    out.eliminated[c] = e.free[c][0];
    out.eliminated[3 + c] = e.free[c][1];
  }
  out.eliminated[kLobeT] = out.interior && e.curvature > 0.0;
  EliminateLobe(n, &out);
  return out;
}

}  // namespace phongfit

#include "initialize.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <numeric>
#include <vector>

#include "phong_kernel.h"

namespace phongfit {

double SolveNonNegative3(const double m[3][3], const double v[3], int num_free, double x[3]) {
  double best = 0.0;  // the empty active set: x = 0
  for (int c = 0; c < 3; ++c) x[c] = 0.0;
  for (int mask = 1; mask < (1 << num_free); ++mask) {
    int idx[3], k = 0;
    for (int j = 0; j < num_free; ++j) {
      if (mask & (1 << j)) idx[k++] = j;
    }
    // Cholesky of the k×k submatrix; a pivot below this fraction of the diagonal means the
    // subset's columns are (numerically) dependent, and a smaller subset covers that solution.
    double l[3][3] = {};
    bool ok = true;
    for (int a = 0; a < k && ok; ++a) {
      for (int b = 0; b <= a; ++b) {
        double sum = m[idx[a]][idx[b]];
        for (int p = 0; p < b; ++p) sum -= l[a][p] * l[b][p];
        if (a == b) {
          if (!(sum > 1e-13 * m[idx[a]][idx[a]]) || !(sum > 0.0))
            ok = false;
          else
            l[a][a] = std::sqrt(sum);
        } else {
          l[a][b] = sum / l[b][b];
        }
      }
    }
    if (!ok) continue;
    double y[3], z[3];
    for (int a = 0; a < k; ++a) {
      double sum = v[idx[a]];
      for (int p = 0; p < a; ++p) sum -= l[a][p] * y[p];
      y[a] = sum / l[a][a];
    }
    for (int a = k - 1; a >= 0; --a) {
      double sum = y[a];
      for (int p = a + 1; p < k; ++p) sum -= l[p][a] * z[p];
      z[a] = sum / l[a][a];
    }
    bool feasible = true;
    double objective = 0.0;
    for (int a = 0; a < k; ++a) {
      feasible = feasible && z[a] >= 0.0;
      objective -= 0.5 * z[a] * v[idx[a]];  // ½zᵀMz − zᵀv = −½zᵀv where Mz = v
    }
    if (feasible && objective < best) {
      best = objective;
      for (int c = 0; c < 3; ++c) x[c] = 0.0;
      for (int a = 0; a < k; ++a) x[idx[a]] = z[a];
    }
  }
  return best;
}

namespace {

// A subset of the samples: all of them when there are at most highlight + spread; otherwise the
// `highlight` ones nearest a highlight (the highest specular bases, which decide the shininess)
// and an even spread of `spread` over the rest. `num_highlight` is set to how many of the result
// are highlight samples (they come first).
std::vector<size_t> ChooseSubset(const FitData& data, size_t highlight, size_t spread,
                                 size_t* num_highlight) {
  const size_t n = data.size();
  *num_highlight = 0;
  if (n <= highlight + spread) {
    std::vector<size_t> all(n);
    std::iota(all.begin(), all.end(), 0);
    return all;
  }
  // The `highlight` best samples, best = higher specular base, then lower index: one pass with a
  // heap whose top is the worst kept (almost every sample is rejected by one comparison with it).
  auto better = [&](size_t a, size_t b) {
    return data.spec_base[a] > data.spec_base[b] ||
           (data.spec_base[a] == data.spec_base[b] && a < b);
  };
  std::vector<size_t> chosen;
  chosen.reserve(highlight + spread);
  for (size_t i = 0; i < n; ++i) {
    if (chosen.size() < highlight) {
      chosen.push_back(i);
      std::push_heap(chosen.begin(), chosen.end(), better);
    } else if (highlight > 0 && better(i, chosen.front())) {
      std::pop_heap(chosen.begin(), chosen.end(), better);
      chosen.back() = i;
      std::push_heap(chosen.begin(), chosen.end(), better);
    }
  }
  std::sort(chosen.begin(), chosen.end());
  *num_highlight = chosen.size();
  for (size_t k = 0; k < spread; ++k) {
    const size_t i = k * n / spread;
    if (!std::binary_search(chosen.begin(), chosen.begin() + *num_highlight, i)) {
      chosen.push_back(i);
    }
  }
  return chosen;
}

// The linear sub-problem at one point of the search. The subset's samples are copied into
// contiguous arrays ordered by light; per light run, Solve sums the colour-free moments of
// (1, f·N·L, f·spec^s) (the first row's do not change with θ and are summed once), and turns them
// into each channel's 3×3 normal equations with that light's colours: 11 products a sample
// instead of 30.
class LinearSolver {
 public:
  LinearSolver(const FitData& data, const ParameterPlan& plan, std::vector<size_t> subset)
      : data_(data), plan_(plan) {
    std::stable_sort(subset.begin(), subset.end(),
                     [&](size_t a, size_t b) { return data.light[a] < data.light[b]; });
    const size_t n = subset.size();
    n_dot_l_.resize(n), log_spec_.resize(n), distance_.resize(n), weight_.resize(n);
    for (auto& y : observed_) y.resize(n);
    spec_pow_.assign(n, 0.0), f_att_.assign(n, 1.0);
    for (size_t k = 0; k < n; ++k) {
      const size_t i = subset[k];
      if (runs_.empty() || runs_.back().light != data.light[i]) {
        runs_.push_back(Run{data.light[i], k, k, {}});
      }
      Run& run = runs_.back();
      run.end = k + 1;
      n_dot_l_[k] = data.n_dot_l[i];
      // −∞ marks "no highlight possible": exp(s·−∞) = 0 for every s > 0.
      log_spec_[k] = data.spec_base[i] > 0.0 ? data.log_spec[i] : -INFINITY;
      distance_[k] = data.distance[i];
      weight_[k] = data.Weight(i);
      run.constant[0] += weight_[k];
      for (int c = 0; c < 3; ++c) {
        observed_[c][k] = data.observed[i][c];
        run.constant[1 + c] += weight_[k] * observed_[c][k];
        run.constant[4 + c] += weight_[k] * observed_[c][k] * observed_[c][k];
      }
    }
  }

  void SetShininess(double log_s) {
    const double s = std::exp(log_s);
    for (size_t k = 0; k < spec_pow_.size(); ++k) spec_pow_[k] = ExpOrUnderflow(s * log_spec_[k]);
  }

  void SetAttenuation(double a, double b, double c) {
    for (const Run& run : runs_) {
      const bool directional = data_.light_directional[run.light] != 0;
      for (size_t k = run.begin; k < run.end; ++k) {
        const double d = distance_[k];
        f_att_[k] = directional ? 1.0 : 1.0 / (a + b * d + c * d * d);
      }
    }
  }

  // Solves ka, kd, ks per channel at the current s and attenuation; returns the objective on the
  // subset and writes the colour parameters into theta.
  double Solve(double* theta) const {
    ChannelEquations equations[3] = {};
    SumNormalEquations(equations);
    double total = 0.0;
    for (int c = 0; c < 3; ++c) total += SolveChannel(c, &equations[c], theta);
    return total;
  }

  double MedianPointDistance() const {
    std::vector<double> d;
    for (const Run& run : runs_) {
      if (data_.light_directional[run.light] != 0) continue;
      d.insert(d.end(), distance_.begin() + run.begin, distance_.begin() + run.end);
    }
    if (d.empty()) return 1.0;
    std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
    return d[d.size() / 2];
  }

  // The attenuation search's distance units: MedianPointDistance, then each point light's own
  // median distance that lies more than a decade from every unit before it. Where the lights'
  // distances span decades, b·d and c·d² at one light's distance say nothing of their size at
  // another's, and a grid in one unit cannot start every light's fall-off near its value
  // (measured: a light 1e6 away beside one 2.2 away, noise-free, started where the far light
  // alone set the scale; b was held at 0 as inseparable there and kd came out 18% low, usable).
  std::vector<double> DistanceUnits() const {
    std::vector<double> units{MedianPointDistance()};
    std::map<int32_t, std::vector<double>> per_light;
    for (const Run& run : runs_) {
      if (data_.light_directional[run.light] != 0) continue;
      std::vector<double>& d = per_light[run.light];
      d.insert(d.end(), distance_.begin() + run.begin, distance_.begin() + run.end);
    }
    // A decade: the grid's own spacing in b·d (kUnits, three points a decade) covers a factor
    // of 10 either side of a unit, so a light within it is started as well as the median's.
    constexpr double kDistinctUnits = 10.0;
    for (auto& [light, d] : per_light) {
      std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
      const double median = d[d.size() / 2];
      const bool distinct = std::all_of(units.begin(), units.end(), [&](double u) {
        return median > kDistinctUnits * u || median * kDistinctUnits < u;
      });
      if (distinct) units.push_back(median);
    }
    return units;
  }

 private:
  // One channel's normal equations over (ka, kd, ks), the lower triangle of m summed, and Σw·y².
  struct ChannelEquations {
    double m[3][3];
    double v[3];
    double yy;
  };

  // The normal equations of every channel at the current s and attenuation.
  void SumNormalEquations(ChannelEquations equations[3]) const {
    for (const Run& run : runs_) {
      // Σw·λ, Σw·h, Σw·λ², Σw·λh, Σw·h², Σw·λ·y_c, Σw·h·y_c with λ = f·N·L, h = f·spec^s.
      double l = 0.0, h = 0.0, ll = 0.0, lh = 0.0, hh = 0.0, ly[3] = {}, hy[3] = {};
      const double* y0 = observed_[0].data();
      const double* y1 = observed_[1].data();
      const double* y2 = observed_[2].data();
#pragma omp simd reduction(+ : l, h, ll, lh, hh, ly[:3], hy[:3])
      for (size_t k = run.begin; k < run.end; ++k) {
        const double lambert = f_att_[k] * n_dot_l_[k], highlight = f_att_[k] * spec_pow_[k];
        const double wl = weight_[k] * lambert, wh = weight_[k] * highlight;
        l += wl, h += wh;
        ll += wl * lambert, lh += wl * highlight, hh += wh * highlight;
        ly[0] += wl * y0[k], ly[1] += wl * y1[k], ly[2] += wl * y2[k];
        hy[0] += wh * y0[k], hy[1] += wh * y1[k], hy[2] += wh * y2[k];
      }
      const SampleLighting& lighting = data_.lighting[run.light];
      for (int c = 0; c < 3; ++c) {
        const double la = lighting.ambient[c], id = lighting.diffuse[c], is = lighting.specular[c];
        ChannelEquations& e = equations[c];
        e.m[0][0] += la * la * run.constant[0];
        e.m[1][0] += la * id * l;
        e.m[2][0] += la * is * h;
        e.m[1][1] += id * id * ll;
        e.m[2][1] += id * is * lh;
        e.m[2][2] += is * is * hh;
        e.v[0] += la * run.constant[1 + c];
        e.v[1] += id * ly[c];
        e.v[2] += is * hy[c];
        e.yy += run.constant[4 + c];
      }
    }
  }

  // Channel c's ka, kd, ks into theta (the plan's values where held, the non-negative least
  // squares solution where free); returns the channel's objective.
  double SolveChannel(int c, ChannelEquations* e, double* theta) const {
    for (int a = 0; a < 3; ++a) {
      for (int b = a + 1; b < 3; ++b) e->m[a][b] = e->m[b][a];
    }
    const int index[3] = {kKa + c, kKd + c, kKs + c};
    // Move the fixed parameters' contribution to the right-hand side and the constant.
    int free[3], num_free = 0;
    double constant = 0.5 * e->yy;
    for (int a = 0; a < 3; ++a) {
      if (plan_.free[index[a]]) {
        free[num_free++] = a;
      } else {
        const double xa = plan_.theta[index[a]];
        constant -= e->v[a] * xa;
        for (int b = 0; b < 3; ++b) {
          if (!plan_.free[index[b]]) constant += 0.5 * xa * e->m[a][b] * plan_.theta[index[b]];
        }
      }
    }
    double mf[3][3] = {}, vf[3] = {}, x[3];
    for (int a = 0; a < num_free; ++a) {
      vf[a] = e->v[free[a]];
      for (int b = 0; b < 3; ++b) {
        if (!plan_.free[index[b]]) vf[a] -= e->m[free[a]][b] * plan_.theta[index[b]];
      }
      for (int b = 0; b < num_free; ++b) mf[a][b] = e->m[free[a]][free[b]];
    }
    const double objective = constant + SolveNonNegative3(mf, vf, num_free, x);
    for (int a = 0; a < 3; ++a) theta[index[a]] = plan_.theta[index[a]];
    for (int a = 0; a < num_free; ++a) theta[index[free[a]]] = x[a];
    return objective;
  }

  // Samples [begin, end) of one light; `constant`: Σw, Σw·y_c, Σw·y_c² (do not depend on θ).
  struct Run {
    int32_t light;
    size_t begin, end;
    std::array<double, 7> constant;
  };
  const FitData& data_;
  const ParameterPlan& plan_;
  std::vector<Run> runs_;
  std::vector<double> n_dot_l_, log_spec_, distance_, weight_;
  std::array<std::vector<double>, 3> observed_;
  std::vector<double> spec_pow_;
  std::vector<double> f_att_;
};

// Minimises f over ℝⁿ (n ≤ 4 here) by the Nelder-Mead simplex method from x0 with initial steps
// `step`, until the simplex's values agree to `tolerance` (relative) or `max_evaluations` are
// spent. Derivative-free, so the reduced problem's kinks (NNLS active-set changes) do not matter.
std::vector<double> NelderMead(const std::function<double(const std::vector<double>&)>& f,
                               const std::vector<double>& x0, const std::vector<double>& step,
                               int max_evaluations, double tolerance) {
  const size_t n = x0.size();
  std::vector<std::vector<double>> x(n + 1, x0);
  std::vector<double> fx(n + 1);
  for (size_t k = 0; k < n; ++k) x[k + 1][k] += step[k];
  int evaluations = 0;
  for (size_t k = 0; k <= n; ++k, ++evaluations) fx[k] = f(x[k]);
  std::vector<size_t> order(n + 1);
  auto point = [&](const std::vector<double>& centre, const std::vector<double>& from, double t) {
    std::vector<double> p(n);
    for (size_t j = 0; j < n; ++j) p[j] = centre[j] + t * (from[j] - centre[j]);
    return p;
  };
  while (evaluations < max_evaluations) {
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return fx[a] < fx[b]; });
    const size_t best = order.front(), worst = order.back(), second = order[n - 1];
    if (std::isfinite(fx[worst]) && fx[worst] - fx[best] <= tolerance * std::abs(fx[best])) break;
    std::vector<double> centre(n, 0.0);
    for (size_t k = 0; k <= n; ++k) {
      if (k == worst) continue;
      for (size_t j = 0; j < n; ++j) centre[j] += x[k][j] / n;
    }
    const std::vector<double> reflected = point(centre, x[worst], -1.0);
    const double f_reflected = f(reflected);
    ++evaluations;
    if (f_reflected < fx[best]) {
      const std::vector<double> expanded = point(centre, x[worst], -2.0);
      const double f_expanded = f(expanded);
      ++evaluations;
      if (f_expanded < f_reflected) {
        x[worst] = expanded, fx[worst] = f_expanded;
      } else {
        x[worst] = reflected, fx[worst] = f_reflected;
      }
    } else if (f_reflected < fx[second]) {
      x[worst] = reflected, fx[worst] = f_reflected;
    } else {
      const bool outside = f_reflected < fx[worst];
      const std::vector<double> contracted = point(centre, outside ? reflected : x[worst], 0.5);
      const double f_contracted = f(contracted);
      ++evaluations;
      if (f_contracted < std::min(f_reflected, fx[worst])) {
        x[worst] = contracted, fx[worst] = f_contracted;
      } else {
        // Shrink towards the best point.
        for (size_t k = 0; k <= n; ++k) {
          if (k == best) continue;
          x[k] = point(x[best], x[k], 0.5);
          fx[k] = f(x[k]);
          ++evaluations;
        }
      }
    }
  }
  size_t best = 0;
  for (size_t k = 1; k <= n; ++k) {
    if (fx[k] < fx[best]) best = k;
  }
  return x[best];
}

}  // namespace

FitData PresolveSubset(const FitData& data, size_t highlight, size_t spread) {
  size_t num_highlight;
  const std::vector<size_t> subset = ChooseSubset(data, highlight, spread, &num_highlight);
  FitData out;
  out.model = data.model;
  out.lighting = data.lighting;
  out.light_directional = data.light_directional;
  // Each spread sample stands for (n − highlight) / (number spread) samples of the rest, so the
  // subset's weighted cost estimates the full cost without bias.
  const double spread_weight =
      static_cast<double>(data.size() - num_highlight) / (subset.size() - num_highlight);
  for (size_t k = 0; k < subset.size(); ++k) {
    const size_t i = subset[k];
    SampleGeometry g;
    g.n_dot_l = data.n_dot_l[i];
    g.spec_base = data.spec_base[i];
    g.distance = data.distance[i];
    g.directional = data.Directional(i);
    out.Add(g, data.light[i], data.observed[i],
            data.Weight(i) * (k < num_highlight ? 1.0 : spread_weight));
  }
  out.SortByLight();
  return out;
}

namespace {

// The search's grid. Shininess: four points a decade over 0.1 … 1e6, which covers published fits
// of measured materials (about 1 to 1e5) with a margin. Attenuation: each free coefficient over
// {0, 0.03 … 100} in each of the distance `units` (LinearSolver::DistanceUnits: b·d̄, c·d̄²
// dimensionless), so the grid is independent of the scene's scale; their union, ascending. A
// parameter the plan holds has its held value alone.
struct SearchGrid {
  std::vector<double> log_s;
  std::vector<double> att[3];
};

SearchGrid MakeGrid(const ParameterPlan& plan, const std::vector<double>& units) {
  SearchGrid grid;
  if (plan.free[kLogShininess]) {
    for (int k = -4; k <= 24; ++k) grid.log_s.push_back(std::log(10.0) * k / 4.0);
  } else {
    grid.log_s.push_back(plan.theta[kLogShininess]);
  }
  const double kUnits[] = {0.0, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0};
  for (int k = 0; k < 3; ++k) {
    const int index = kAttConstant + k;
    if (plan.free[index]) {
      std::vector<double>& values = grid.att[k];
      for (double unit : units) {
        for (double u : kUnits) values.push_back(u / std::pow(unit, k));
      }
      // One unit gives kUnits in its order; more, the union in order (0 once).
      std::sort(values.begin(), values.end());
      values.erase(std::unique(values.begin(), values.end()), values.end());
    } else {
      grid.att[k].push_back(plan.theta[index]);
    }
  }
  return grid;
}

// Coordinate search: shininess, then attenuation, twice. s and the attenuation shape different
// features (the highlight's width, the fall-off over distance), so they barely interact. The best
// point goes to `best`; returns the cost over the shininess grid in the last sweep, at that
// sweep's attenuation.
std::vector<double> CoordinateSearch(const ParameterPlan& plan, const SearchGrid& grid,
                                     double d_ref, LinearSolver* solver, InitialGuess* best) {
  best->theta = plan.theta;
  best->subset_cost = std::numeric_limits<double>::infinity();
  std::array<double, kNumParameters> theta = plan.theta;
  // Start from OpenGL's default attenuation (1, 0, 0) where free, else the nearest valid point.
  double att[3];
  for (int k = 0; k < 3; ++k) {
    att[k] = plan.free[kAttConstant + k] ? (k == 0 ? 1.0 : 0.0) : plan.theta[kAttConstant + k];
  }
  if (!(att[0] > 0.0 || att[1] > 0.0 || att[2] > 0.0)) {
    for (int k = 1; k < 3 && !(att[1] > 0.0 || att[2] > 0.0); ++k) {
      if (plan.free[kAttConstant + k]) att[k] = 1.0 / std::pow(d_ref, k);
    }
  }
  double log_s = grid.log_s[grid.log_s.size() / 2];

  auto try_point = [&](double log_s_try, const double* att_try) {
    theta[kLogShininess] = log_s_try;
    for (int k = 0; k < 3; ++k) theta[kAttConstant + k] = att_try[k];
    const double cost = solver->Solve(theta.data());
    if (cost < best->subset_cost) {
      best->subset_cost = cost;
      best->theta = theta;
    }
    return cost;
  };

  const bool att_free = grid.att[0].size() * grid.att[1].size() * grid.att[2].size() > 1;
  std::vector<double> profile(grid.log_s.size());
  for (int round = 0; round < 2; ++round) {
    solver->SetAttenuation(att[0], att[1], att[2]);
    for (size_t k = 0; k < grid.log_s.size(); ++k) {
      solver->SetShininess(grid.log_s[k]);
      profile[k] = try_point(grid.log_s[k], att);
    }
    log_s = best->theta[kLogShininess];
    for (int k = 0; k < 3; ++k) att[k] = best->theta[kAttConstant + k];
    if (!att_free) break;
    solver->SetShininess(log_s);
    for (double a : grid.att[0]) {
      for (double b : grid.att[1]) {
        for (double c : grid.att[2]) {
          if (!(a > 0.0 || b > 0.0 || c > 0.0)) continue;  // f_att would be infinite
          const double candidate[3] = {a, b, c};
          solver->SetAttenuation(a, b, c);
          try_point(log_s, candidate);
        }
      }
    }
    for (int k = 0; k < 3; ++k) att[k] = best->theta[kAttConstant + k];
  }
  return profile;
}

// The starts of the shininess's refinement: the grid's best point and every local minimum of
// the grid's shininess profile, the best few by their grid cost. Where few samples see a narrow
// highlight, the grid point nearest the true s can cost more than a far one (a lobe too wide
// misfits the few highlight samples; a much narrower one with a larger ks fits the brightest
// alone), and refining only the grid's best point then starts the fit in the wrong basin
// (measured on random scenes: 1 in 30 noise-free fits ended at a wrong s).
std::vector<double> RefinementStarts(const std::vector<double>& log_s_grid,
                                     const std::vector<double>& profile, double best_log_s) {
  // A plateau, a run of grid points whose costs agree to rounding, is one point, its first (the
  // lowest s): where spec^s underflows for every sample the highlight is gone and the cost no
  // longer depends on s, and rounding noise along the run made several of its points local
  // minima that filled every slot below and crowded out a true basin (random_scenes_test's
  // seed 84904952006 with its lights ×7: starts s = 1e5 and 3.2e5, both on the plateau, and not
  // the basin near 1e4, so the fit was not usable; ×6.5 found it). 1e-9: far above a sum's
  // rounding (1e-13 relative); a basin whose grid costs differ from their neighbours' by less
  // is merged with them (the grid's best point is a start whatever its run).
  constexpr double kPlateau = 1e-9;
  auto same = [&](size_t i, size_t j) {
    return std::abs(profile[i] - profile[j]) <=
           kPlateau * std::max(std::abs(profile[i]), std::abs(profile[j]));
  };
  std::vector<size_t> first;  // each run's first point
  for (size_t k = 0; k < profile.size(); ++k) {
    if (k == 0 || !same(k, k - 1)) first.push_back(k);
  }
  std::vector<size_t> minima;
  for (size_t r = 0; r < first.size(); ++r) {
    const size_t k = first[r];
    const bool left = r == 0 || profile[k] <= profile[first[r - 1]];
    const bool right = r + 1 == first.size() || profile[k] <= profile[first[r + 1]];
    if (left && right && std::isfinite(profile[k])) minima.push_back(k);
  }
  std::sort(minima.begin(), minima.end(),
            [&](size_t i, size_t j) { return profile[i] < profile[j]; });
  constexpr size_t kMaxRefinedMinima = 3;
  if (minima.size() > kMaxRefinedMinima) minima.resize(kMaxRefinedMinima);
  std::vector<double> starts{best_log_s};
  for (size_t k : minima) {
    if (log_s_grid[k] != starts.front()) starts.push_back(log_s_grid[k]);
  }
  return starts;
}

// Refine the shininess: the grid's best point lies within a grid step of the reduced problem's
// optimum in log s (the cost with ka, kd, ks solved exactly). Nelder-Mead finds it on a weighted
// subset of up to 18432 samples, from each of RefinementStarts; the best refined point is the
// start, every refined one an alternative. The attenuation is left at the grid's point: where one
// light's distances span little, the split between a, b and c is barely determined, and the
// subset's noise alone carries a refinement far along that flat valley (b, c → ∞), from where the
// local solver crawls back; from the grid's point it needs far fewer iterations (measured: 6
// against 23 on the 1e6-sample benchmark).
void RefineShininess(const FitData& data, const ParameterPlan& plan, const SearchGrid& grid,
                     const std::vector<double>& profile, InitialGuess* best) {
  const std::vector<int> coordinates{kLogShininess};
  const FitData refine_data = PresolveSubset(data, 2048, 16384);
  std::vector<size_t> all(refine_data.size());
  std::iota(all.begin(), all.end(), 0);
  LinearSolver refine(refine_data, plan, all);
  std::array<double, kNumParameters> trial = best->theta;
  auto reduced_cost = [&](const std::vector<double>& x) {
    for (size_t k = 0; k < coordinates.size(); ++k) trial[coordinates[k]] = x[k];
    const double log_s_trial = trial[kLogShininess];
    const double* a = &trial[kAttConstant];
    if (log_s_trial < std::log(kMinShininess) || log_s_trial > std::log(kMaxShininess) ||
        !(a[0] > 0.0 || a[1] > 0.0 || a[2] > 0.0)) {
      return std::numeric_limits<double>::infinity();  // outside the bounds the fit keeps
    }
    for (int k = 0; k < 3; ++k) {
      // Within the grid's range: where one light's distances span little, the split between a, b
      // and c is barely determined, and the subset's noise alone could carry the simplex off
      // towards a → 0 (b, c → ∞), far from the full data's optimum. The local solver is not
      // bounded above and goes beyond the range where the data says so.
      if (a[k] < 0.0 || a[k] > grid.att[k].back()) return std::numeric_limits<double>::infinity();
    }
    refine.SetShininess(log_s_trial);
    refine.SetAttenuation(a[0], a[1], a[2]);
    return refine.Solve(trial.data());
  };
  const std::vector<double> starts =
      RefinementStarts(grid.log_s, profile, best->theta[kLogShininess]);
  const std::array<double, kNumParameters> grid_best = best->theta;
  double best_refined = std::numeric_limits<double>::infinity();
  for (double start : starts) {
    std::vector<double> x0{start};
    // Half a grid step in log s.
    const std::vector<double> step{std::log(10.0) / 8.0};
    trial = grid_best;
    // 1e-9: the subset's cost is known to far better than the full fit will move it.
    const std::vector<double> x = NelderMead(reduced_cost, x0, step, 400, 1e-9);
    const double cost = std::min(reduced_cost(x0), reduced_cost(x));
    reduced_cost(reduced_cost(x) <= reduced_cost(x0) ? x : x0);  // leaves `trial` there
    best->alternatives.push_back(trial);
    if (!(cost < best_refined)) continue;
    best_refined = cost;
    best->theta = trial;
  }
  // Starts a decade apart in s (1 … 1e5, the range of published fits), colours solved exactly at
  // the best attenuation, for the local solver to try (see InitialGuess::alternatives): a profile
  // taken at the grid's attenuation can miss the true s's basin altogether where the attenuation
  // is far from every grid point.
  for (int decade = 0; decade <= 5; ++decade) {
    trial = grid_best;
    const std::vector<double> x{std::log(10.0) * decade};
    if (std::isfinite(reduced_cost(x))) best->alternatives.push_back(trial);
  }
}

}  // namespace

InitialGuess FindInitialGuess(const FitData& data, const ParameterPlan& plan) {
  // All samples up to 8192, else 2048 near a highlight and 2048 spread.
  size_t num_highlight;
  LinearSolver solver(data, plan, ChooseSubset(data, 2048, 2048, &num_highlight));
  const std::vector<double> units = solver.DistanceUnits();
  const SearchGrid grid = MakeGrid(plan, units);
  InitialGuess best;
  const std::vector<double> profile = CoordinateSearch(plan, grid, units[0], &solver, &best);
  if (plan.free[kLogShininess]) RefineShininess(data, plan, grid, profile, &best);
  return best;
}

}  // namespace phongfit

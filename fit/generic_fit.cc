#include "generic_fit.h"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>
#include <optional>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "identifiability.h"
#include "model_residual.h"
#include "phongfit/core/error.h"
#include "phongfit/core/shading_models.h"
#include "solve.h"
#include "util/format.h"

namespace phongfit {

namespace {

static_assert(kPhongFamilyParameters[kLogShininess].lower == kMinShininess &&
                  kPhongFamilyParameters[kLogShininess].upper == kMaxShininess,
              "the descriptors' shininess bounds are the fit's");

// Samples per residual block: Ceres' per-block overhead is then negligible, and a block's
// Jacobian (3·64 rows) stays small.
constexpr size_t kBlockSamples = 64;

// θ's coordinate of a value in the parameter's own units.
double ToCoordinate(const ParameterInfo& info, double value) {
  return info.log_scaled ? std::log(value) : value;
}

template <typename Model>
using Theta = std::array<double, Model::kNumParameters>;

template <typename Model>
struct GenericPlan {
  Theta<Model> theta{};  // held values, and the start of the free entries
  std::array<bool, Model::kNumParameters> free{};
  std::vector<std::pair<int, std::string>> fixed;
  bool scale_pinned = true;  // false: nothing pins the gauge (see PlanGeneric)

  void Fix(int k, double value, std::string why) {
    if (!free[k]) return;
    free[k] = false;
    theta[k] = value;
    fixed.emplace_back(k, std::move(why));
  }
  std::vector<int> FreeIndices() const {
    std::vector<int> indices;
    for (int k = 0; k < Model::kNumParameters; ++k) {
      if (free[k]) indices.push_back(k);
    }
    return indices;
  }
};

// Σ over the samples of w·h·g·gᵀ (g = ∂I_c/∂θ over all of θ, h = ρ' with a loss, else 1) and the
// cost ½Σρ(w·r²), by Jets of the descriptor's Shade. Every `stride`-th sample.
template <typename Model>
Eigen::MatrixXd NormalMatrix(const FitData& data, const Theta<Model>& theta,
                             const ceres::LossFunction* loss, size_t stride, double* cost) {
  constexpr int kP = Model::kNumParameters;
  using Jet = ceres::Jet<double, kP>;
  Jet jet_theta[kP];
  for (int k = 0; k < kP; ++k) jet_theta[k] = Jet(theta[k], k);
  Eigen::Matrix<double, kP, kP> a = Eigen::Matrix<double, kP, kP>::Zero();
  double sum = 0.0;
  for (size_t i = 0; i < data.size(); i += stride) {
    Jet rgb[3];
    Model::Shade(jet_theta, data.Geometry(i), data.lighting[data.light[i]], rgb);
    const double w = data.Weight(i);
    for (int c = 0; c < 3; ++c) {
      const double r = rgb[c].a - data.observed[i][c];
      double weight = w;
      if (loss != nullptr) {
        double rho[3];
        loss->Evaluate(w * r * r, rho);
        sum += rho[0];
        weight *= rho[1];
      } else {
        sum += w * r * r;
      }
      a.noalias() += weight * rgb[c].v * rgb[c].v.transpose();
    }
  }
  if (cost != nullptr) *cost = 0.5 * sum;
  return a;
}

// The plan: user holds, the gauge, then the entries no sample depends on.
template <typename Model>
GenericPlan<Model> PlanGeneric(const FitData& data, const FitOptions& options) {
  constexpr int kP = Model::kNumParameters;
  GenericPlan<Model> plan;
  plan.free.fill(true);
  for (int k = 0; k < kP; ++k) {
    plan.theta[k] = ToCoordinate(Model::kParameters[k], Model::kParameters[k].start);
  }
  for (const auto& [index, value] : options.fixed) {
    if (index < 0 || index >= kP) {
      throw InputError("FitOptions::fixed: θ index " + std::to_string(index) + " is not one of " +
                       std::string(Model::kName) + "'s " + std::to_string(kP) + " parameters");
    }
    plan.Fix(index, ToCoordinate(Model::kParameters[index], value), "fixed by --fix");
  }
  bool user_pinned = false;
  for (int k : Model::kScaleParameters) {
    user_pinned = user_pinned || (!plan.free[k] && plan.theta[k] != 0.0);
  }
  if (!user_pinned) {
    if (plan.free[Model::kGaugeParameter]) {
      plan.Fix(Model::kGaugeParameter, Model::kGaugeValue,
               "gauge: scaling kd, ks and a, b, c together changes no value, so one coefficient "
               "is pinned (a = 1, OpenGL's default; pin another with --fix)");
    } else {
      // The user held the gauge entry at 0 and nothing else: nothing pins the scale, and the
      // others start where the gauge would have been, so that the start is not a pole.
      plan.scale_pinned = false;
      for (int k : Model::kScaleParameters) {
        if (plan.free[k]) plan.theta[k] = Model::kGaugeValue;
      }
    }
  }
  // A column of J that is zero at the descriptor's start (reflectances at 1, so that each one's
  // effect shows) is zero by the scene's structure: no value of the entry changes a prediction.
  Theta<Model> probe = plan.theta;
  for (int k = 0; k < kP; ++k) {
    if (plan.free[k] && Model::kParameters[k].linear) probe[k] = 1.0;
  }
  const Eigen::MatrixXd a = NormalMatrix<Model>(data, probe, nullptr, 1, nullptr);
  for (int k = 0; k < kP; ++k) {
    if (!plan.free[k] || a(k, k) != 0.0) continue;
    const ParameterInfo& info = Model::kParameters[k];
    // Held at its start, or at 0 for a linear entry (a reflectance nothing shows is reported 0).
    plan.Fix(k, info.linear ? 0.0 : ToCoordinate(info, info.start),
             "no sample's value depends on it (its column of the Jacobian is zero)");
  }
  return plan;
}

// min ½xᵀGx − hᵀx over x ≥ 0 (Lawson and Hanson's active set, on the normal equations: the
// problems here have at most 9 unknowns). Returns x.
Eigen::VectorXd SolveNonNegative(const Eigen::MatrixXd& g, const Eigen::VectorXd& h) {
  const int n = static_cast<int>(h.size());
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  std::vector<bool> active(n, false);  // in the passive set P (free of its bound)
  // A gradient entry below this is rounding: Σ over 4096 samples loses ~1e-13 of the largest.
  const double tolerance = 1e-12 * std::max(h.cwiseAbs().maxCoeff(), 1e-300);
  for (int outer = 0; outer < 3 * n + 3; ++outer) {
    const Eigen::VectorXd gradient = h - g * x;
    int best = -1;
    for (int j = 0; j < n; ++j) {
      if (!active[j] && gradient(j) > tolerance && (best < 0 || gradient(j) > gradient(best))) {
        best = j;
      }
    }
    if (best < 0) break;
    active[best] = true;
    for (int inner = 0; inner < n + 1; ++inner) {
      std::vector<int> p;
      for (int j = 0; j < n; ++j) {
        if (active[j]) p.push_back(j);
      }
      Eigen::MatrixXd gp(p.size(), p.size());
      Eigen::VectorXd hp(p.size());
      for (size_t a = 0; a < p.size(); ++a) {
        hp(a) = h(p[a]);
        for (size_t b = 0; b < p.size(); ++b) gp(a, b) = g(p[a], p[b]);
      }
      const Eigen::VectorXd zp = gp.ldlt().solve(hp);
      Eigen::VectorXd z = Eigen::VectorXd::Zero(n);
      for (size_t a = 0; a < p.size(); ++a) z(p[a]) = zp(a);
      bool feasible = zp.allFinite();
      for (size_t a = 0; a < p.size(); ++a) feasible = feasible && zp(a) > 0.0;
      if (feasible) {
        x = z;
        break;
      }
      // Step from x towards z as far as x stays non-negative; entries reaching 0 leave P.
      double alpha = 1.0;
      for (int j : p) {
        if (!(z(j) > 0.0) && x(j) - z(j) > 0.0) alpha = std::min(alpha, x(j) / (x(j) - z(j)));
      }
      if (!zp.allFinite()) alpha = 0.0;
      x += alpha * (z - x);
      for (int j : p) {
        if (!(x(j) > 0.0)) {
          x(j) = 0.0;
          active[j] = false;
        }
      }
    }
  }
  return x;
}

// The free linear entries of `theta` solved exactly on every `stride`-th sample (the others as
// they are); returns the cost ½Σw·r² there. The prediction is linear in them: it is the value at
// 0 plus Σ_k θ_k·(value at e_k − value at 0).
template <typename Model>
double SolveLinear(const FitData& data, const std::vector<int>& linear, size_t stride,
                   Theta<Model>* theta) {
  const int n = static_cast<int>(linear.size());
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd h = Eigen::VectorXd::Zero(n);
  Theta<Model> at = *theta;
  for (int k : linear) at[k] = 0.0;
  std::vector<Theta<Model>> unit(n, at);
  for (int j = 0; j < n; ++j) unit[j][linear[j]] = 1.0;
  Eigen::MatrixXd columns(3, n);
  for (size_t i = 0; i < data.size(); i += stride) {
    const SampleGeometry geometry = data.Geometry(i);
    const SampleLighting& lighting = data.lighting[data.light[i]];
    double base[3], rgb[3];
    Model::Shade(at.data(), geometry, lighting, base);
    for (int j = 0; j < n; ++j) {
      Model::Shade(unit[j].data(), geometry, lighting, rgb);
      for (int c = 0; c < 3; ++c) columns(c, j) = rgb[c] - base[c];
    }
    const double w = data.Weight(i);
    for (int c = 0; c < 3; ++c) {
      g.noalias() += w * columns.row(c).transpose() * columns.row(c);
      h.noalias() += w * (data.observed[i][c] - base[c]) * columns.row(c).transpose();
    }
  }
  if (n > 0) {
    const Eigen::VectorXd x = SolveNonNegative(g, h);
    for (int j = 0; j < n; ++j) (*theta)[linear[j]] = x(j);
  }
  double cost = 0.0;
  for (size_t i = 0; i < data.size(); i += stride) {
    double rgb[3];
    Model::Shade(theta->data(), data.Geometry(i), data.lighting[data.light[i]], rgb);
    for (int c = 0; c < 3; ++c) {
      const double r = rgb[c] - data.observed[i][c];
      cost += data.Weight(i) * r * r;
    }
  }
  return std::isfinite(cost) ? 0.5 * cost : std::numeric_limits<double>::infinity();
}

// The starts: the grid over the free log-scaled entries (every combination, kGenericGridPoints
// each), best first, at most one a basin (a grid point no better than a neighbour along some
// entry is not a basin's best).
template <typename Model>
std::vector<Theta<Model>> ChooseStarts(const FitData& data, const GenericPlan<Model>& plan) {
  std::vector<int> searched, linear;
  for (int k : plan.FreeIndices()) {
    if (Model::kParameters[k].log_scaled) searched.push_back(k);
    if (Model::kParameters[k].linear) linear.push_back(k);
  }
  const size_t stride = std::max<size_t>(1, data.size() / kGenericStartSamples);
  size_t points = 1;
  for (size_t d = 0; d < searched.size(); ++d) points *= kGenericGridPoints;
  std::vector<Theta<Model>> thetas(points, plan.theta);
  std::vector<double> costs(points);
  for (size_t p = 0; p < points; ++p) {
    size_t rest = p;
    for (int k : searched) {
      const ParameterInfo& info = Model::kParameters[k];
      const double t = static_cast<double>(rest % kGenericGridPoints) / (kGenericGridPoints - 1);
      rest /= kGenericGridPoints;
      thetas[p][k] = std::log(info.lower) + t * (std::log(info.upper) - std::log(info.lower));
    }
    costs[p] = SolveLinear<Model>(data, linear, stride, &thetas[p]);
  }
  // A basin's best: no neighbour along any searched entry is lower.
  std::vector<size_t> order;
  for (size_t p = 0; p < points; ++p) {
    bool lowest = true;
    size_t step = 1;
    for (size_t d = 0; d < searched.size(); ++d, step *= kGenericGridPoints) {
      const size_t index = (p / step) % kGenericGridPoints;
      if (index > 0 && costs[p - step] < costs[p]) lowest = false;
      if (index + 1 < kGenericGridPoints && costs[p + step] < costs[p]) lowest = false;
    }
    if (lowest) order.push_back(p);
  }
  if (order.empty()) order.push_back(0);  // every point ties with a lower one: a flat grid
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return costs[a] < costs[b]; });
  if (order.size() > static_cast<size_t>(kGenericStarts)) order.resize(kGenericStarts);
  std::vector<Theta<Model>> starts;
  for (size_t p : order) starts.push_back(thetas[p]);
  return starts;
}

struct SolveOutcome {
  std::vector<int> held_at_bound;  // entries the solve found beyond a bound and held on it
  double initial_cost = 0.0;
  double cost = 0.0;
  int iterations = 0;
  bool converged = false;
  std::string termination, brief_report;
};

// Levenberg-Marquardt from `theta` (updated in place) over the plan's free entries. With
// `bound_nonlinear` false the entries neither linear nor log-scaled (the attenuation's b, c) have
// no bounds in the solve (see SolveFromStart).
template <typename Model>
SolveOutcome SolveGeneric(const FitData& data, const GenericPlan<Model>& plan,
                          const ceres::LossFunction* loss, const FitOptions& options,
                          Theta<Model>* theta, bool bound_nonlinear = true) {
  constexpr int kP = Model::kNumParameters;
  SolveOutcome outcome;
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  for (size_t begin = 0; begin < data.size(); begin += kBlockSamples) {
    const size_t count = std::min(kBlockSamples, data.size() - begin);
    problem.AddResidualBlock(ModelBlockResidual<Model>::Create(data, begin, count),
                             const_cast<ceres::LossFunction*>(loss), theta->data());
  }
  std::vector<int> held;
  for (int k = 0; k < kP; ++k) {
    const ParameterInfo& info = Model::kParameters[k];
    if (!plan.free[k]) {
      (*theta)[k] = plan.theta[k];
      held.push_back(k);
      continue;
    }
    const double lower = ToCoordinate(info, info.lower), upper = ToCoordinate(info, info.upper);
    (*theta)[k] = std::clamp((*theta)[k], lower, upper);
    if (!info.linear && !info.log_scaled && !bound_nonlinear) continue;
    if (std::isfinite(lower)) problem.SetParameterLowerBound(theta->data(), k, lower);
    if (std::isfinite(upper)) problem.SetParameterUpperBound(theta->data(), k, upper);
  }
  if (static_cast<int>(held.size()) == kP) {
    outcome.termination = "every parameter is fixed: nothing to fit";
    outcome.converged = true;
    problem.Evaluate(ceres::Problem::EvaluateOptions(), &outcome.cost, nullptr, nullptr, nullptr);
    outcome.initial_cost = outcome.cost;
    return outcome;
  }
  if (!held.empty()) problem.SetManifold(theta->data(), new ceres::SubsetManifold(kP, held));
  ceres::Solver::Options solver_options;
  SetStoppingRules(options, &solver_options);
  solver_options.linear_solver_type = ceres::DENSE_QR;
  solver_options.num_threads =
      options.num_threads > 0 ? options.num_threads
                              : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  solver_options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  outcome.initial_cost = summary.initial_cost;
  outcome.cost = summary.final_cost;
  outcome.iterations = static_cast<int>(summary.iterations.size()) - 1;
  outcome.termination = summary.message;
  outcome.brief_report = summary.BriefReport();
  outcome.converged = summary.termination_type == ceres::CONVERGENCE && summary.IsSolutionUsable();
  return outcome;
}

// The solve from one start. A bound that cuts every step short makes Levenberg-Marquardt crawl
// along it (measured: one point light, b starting at its bound 0, 1000 iterations without
// converging, b stuck at 0 against a truth of 0.1; unbounded, 15), so the entries that are
// neither linear nor log-scaled are solved without bounds first; where one ends beyond its bound
// it is held there and the rest solved again, the constrained optimum's active set.
template <typename Model>
SolveOutcome SolveFromStart(const FitData& data, GenericPlan<Model> plan,
                            const ceres::LossFunction* loss, const FitOptions& options,
                            Theta<Model>* theta) {
  std::vector<int> held;
  int iterations = 0;
  double initial_cost = NAN;  // the start's, from the first round
  for (;;) {
    SolveOutcome outcome = SolveGeneric<Model>(data, plan, loss, options, theta, false);
    iterations += outcome.iterations;
    if (std::isnan(initial_cost)) initial_cost = outcome.initial_cost;
    bool beyond = false;
    for (int k : plan.FreeIndices()) {
      const ParameterInfo& info = Model::kParameters[k];
      const double lower = ToCoordinate(info, info.lower), upper = ToCoordinate(info, info.upper);
      if ((*theta)[k] >= lower && (*theta)[k] <= upper) continue;
      plan.Fix(k, std::clamp((*theta)[k], lower, upper), "");
      held.push_back(k);
      beyond = true;
    }
    // Each round holds one entry more, so this ends.
    if (!beyond) {
      outcome.iterations = iterations;
      outcome.initial_cost = initial_cost;
      outcome.held_at_bound = held;
      return outcome;
    }
    for (int k = 0; k < Model::kNumParameters; ++k)
      (*theta)[k] =
          std::clamp((*theta)[k], ToCoordinate(Model::kParameters[k], Model::kParameters[k].lower),
                     ToCoordinate(Model::kParameters[k], Model::kParameters[k].upper));
  }
}

// The loss's scale where options leave it 0: 1.345σ (Huber) or 2.385σ (Cauchy), σ =
// 1.4826·median|√w·r| at the start (95% efficiency under Gaussian noise, as the pipeline).
template <typename Model>
double ChooseLossScale(const FitData& data, const Theta<Model>& theta, LossType type) {
  std::vector<double> residuals;
  residuals.reserve(3 * data.size());
  double largest = 0.0;
  for (size_t i = 0; i < data.size(); ++i) {
    double rgb[3];
    Model::Shade(theta.data(), data.Geometry(i), data.lighting[data.light[i]], rgb);
    for (int c = 0; c < 3; ++c) {
      residuals.push_back(std::sqrt(data.Weight(i)) * std::abs(rgb[c] - data.observed[i][c]));
      largest = std::max(largest, std::abs(data.observed[i][c]));
    }
  }
  auto mid = residuals.begin() + residuals.size() / 2;
  std::nth_element(residuals.begin(), mid, residuals.end());
  // Noise-free data give σ = 0, a degenerate loss; a floor at the data's rounding keeps it valid.
  const double sigma = std::max(1.4826 * *mid, 1e-12 * std::max(largest, 1e-300));
  return (type == LossType::kHuber ? 1.345 : 2.385) * sigma;
}

// The eigen-analysis of S = D⁻¹AD⁻¹ over the `analysed` entries (see uncertainty.h): S's
// pseudo-inverse over the directions the data determine, D's diagonal in `scale`, the entries
// that make up a null direction (λ ≤ kNullDirectionRatio·λ_max) in `undetermined`, and the
// condition number.
Eigen::MatrixXd ScaledPseudoInverse(const Eigen::MatrixXd& a, const std::vector<int>& analysed,
                                    std::vector<bool>* undetermined, Eigen::VectorXd* scale,
                                    double* condition_number) {
  const int p = static_cast<int>(analysed.size());
  scale->resize(p);
  Eigen::MatrixXd s(p, p);
  for (int i = 0; i < p; ++i) (*scale)(i) = std::sqrt(a(analysed[i], analysed[i]));
  for (int i = 0; i < p; ++i) {
    for (int j = 0; j < p; ++j) {
      s(i, j) = a(analysed[i], analysed[j]) / ((*scale)(i) * (*scale)(j));
    }
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(s);
  const Eigen::VectorXd& lambda = eigen.eigenvalues();
  const Eigen::MatrixXd& q = eigen.eigenvectors();
  const double lambda_max = std::max(lambda.maxCoeff(), 0.0);
  // Eigenvalues floored at machine ε·λ_max, as in uncertainty.h: rounding resolves no less.
  const double epsilon = std::numeric_limits<double>::epsilon();
  *condition_number = lambda_max / std::max(lambda.minCoeff(), epsilon * lambda_max);
  undetermined->assign(p, false);
  Eigen::MatrixXd pseudo_inverse = Eigen::MatrixXd::Zero(p, p);
  for (int k = 0; k < p; ++k) {
    if (lambda(k) > kNullDirectionRatio * lambda_max) {
      pseudo_inverse += q.col(k) * q.col(k).transpose() / lambda(k);
      continue;
    }
    // The entries that make up the null direction (a tenth of its largest component or more:
    // smaller ones are along for rounding) trade off against each other.
    const double largest = q.col(k).cwiseAbs().maxCoeff();
    for (int i = 0; i < p; ++i) {
      if (std::abs(q(i, k)) >= 0.1 * largest) (*undetermined)[i] = true;
    }
  }
  return pseudo_inverse;
}

// Standard errors and what the data do not determine at θ̂ (see the header, step 4).
template <typename Model>
FitUncertainty AnalyseGeneric(const FitData& data, const GenericPlan<Model>& plan,
                              const Theta<Model>& theta, const ceres::LossFunction* loss,
                              std::string_view loss_name) {
  FitUncertainty u;
  // (Entries the solve held on a bound are free in `plan`: they are reported at_bound.)
  const std::vector<int> free = plan.FreeIndices();
  u.parameters = free.size();
  u.residuals = 3 * data.size();
  double cost = 0.0;
  const Eigen::MatrixXd a = NormalMatrix<Model>(data, theta, loss, 1, &cost);
  u.method = loss == nullptr ? "least squares"
                             : "loss-weighted least squares (" + std::string(loss_name) + ")";
  if (loss != nullptr) {
    u.note =
        "the generic fit's standard errors under a robust loss use the ρ'-weighted JᵀJ, not "
        "the sandwich: an approximation";
  }
  // On a bound (Ceres projects onto it exactly), or a zero column: no standard error.
  std::vector<int> analysed;
  for (int k : free) {
    const ParameterInfo& info = Model::kParameters[k];
    if (theta[k] <= ToCoordinate(info, info.lower) || theta[k] >= ToCoordinate(info, info.upper)) {
      const bool lower = theta[k] <= ToCoordinate(info, info.lower);
      u.at_bound.emplace_back(k,
                              std::string(lower ? "at its lower bound " : "at its upper bound ") +
                                  FormatShort(lower ? info.lower : info.upper));
    } else if (!(a(k, k) > 0.0)) {
      u.unconstrained.emplace_back(
          k, "no sample's value depends on it at the solution (its column of J is zero)");
    } else {
      analysed.push_back(k);
    }
  }
  const int p = static_cast<int>(analysed.size());
  if (p == 0) {
    u.note = "no free parameter off its bounds";
    return u;
  }
  std::vector<bool> undetermined;
  Eigen::VectorXd scale;
  const Eigen::MatrixXd pseudo_inverse =
      ScaledPseudoInverse(a, analysed, &undetermined, &scale, &u.condition_number);
  for (int i = 0; i < p; ++i) {
    if (!undetermined[i]) continue;
    std::string partners;
    for (int j = 0; j < p; ++j) {
      if (j != i && undetermined[j]) {
        partners += (partners.empty() ? "" : ", ") + ParameterName(analysed[j]);
      }
    }
    u.unconstrained.emplace_back(analysed[i], partners.empty()
                                                  ? "its effect on the predictions is too small "
                                                    "to measure"
                                                  : "it trades off with " + partners);
    u.ambiguous = true;  // it changes the predictions (its column is not zero)
  }
  if (u.residuals <= u.parameters) {
    u.note = "no residual degrees of freedom (" + std::to_string(u.residuals) + " residuals, " +
             std::to_string(u.parameters) + " parameters)";
    return u;
  }
  // σ̂² from the plain residuals whatever the loss (NormalMatrix's cost is ½Σρ with one).
  double plain_cost = cost;
  if (loss != nullptr) NormalMatrix<Model>(data, theta, nullptr, 1, &plain_cost);
  const double sigma2 = 2.0 * plain_cost / static_cast<double>(u.residuals - u.parameters);
  u.residual_sigma = std::sqrt(sigma2);
  u.available = true;
  for (int i = 0; i < p; ++i) {
    if (undetermined[i]) continue;
    const int k = analysed[i];
    const double se = std::sqrt(sigma2 * pseudo_inverse(i, i)) / scale(i);
    u.standard_error.emplace_back(k, se);
    if (k == kLogShininess) u.shininess_standard_error = std::exp(theta[k]) * se;
    // As a ratio, which has no units (θ here is in the data's).
    if (!Model::kParameters[k].log_scaled && se > std::abs(theta[k])) {
      u.warnings.push_back(ParameterName(k) + " is poorly determined: its standard error is " +
                           FormatShort(se / std::abs(theta[k])) + " times its value");
    }
  }
  return u;
}

// The fit of `data` and `options` in `units` (ChooseDataUnits), reported in the input's units, with
// the user's options (`input_options`).
template <typename Model>
FitResult FitWithDescriptor(const FitData& data, const FitOptions& options,
                            const FitOptions& input_options, const DataUnits& units) {
  static_assert(std::is_base_of_v<PhongFamilyLayout, Model>,
                "DataUnits (identifiability.h) converts the Phong family's θ; a model of another "
                "layout needs its own units");
  const auto start = std::chrono::steady_clock::now();
  FitResult result;
  result.options = input_options;
  result.samples = data.size();
  result.dropped = data.dropped;
  GenericPlan<Model> plan = PlanGeneric<Model>(data, options);
  result.fixed = plan.fixed;
  const std::vector<Theta<Model>> starts = ChooseStarts<Model>(data, plan);

  std::unique_ptr<ceres::LossFunction> loss;
  if (options.loss != LossType::kNone) {
    result.loss_scale = options.loss_scale > 0.0
                            ? options.loss_scale
                            : ChooseLossScale<Model>(data, starts.front(), options.loss);
    loss = MakeLoss(options.loss, result.loss_scale);
  }
  Theta<Model> theta = starts.front();
  SolveOutcome best;
  best.cost = std::numeric_limits<double>::infinity();
  for (const Theta<Model>& from : starts) {
    Theta<Model> candidate = from;
    const SolveOutcome outcome = SolveFromStart<Model>(data, plan, loss.get(), options, &candidate);
    result.iterations += outcome.iterations;
    if (outcome.cost < best.cost || !std::isfinite(best.cost)) {
      best = outcome;
      theta = candidate;
    }
  }
  result.initial_cost = units.CostInInputUnits(best.initial_cost, &result.warnings);
  result.cost = units.CostInInputUnits(best.cost, &result.warnings);
  result.converged = best.converged;
  result.termination = best.termination;
  result.brief_report = best.brief_report + " (generic fit of " + std::string(Model::kName) + ", " +
                        std::to_string(starts.size()) + " starts)";

  double plain_cost = 0.0, total_weight = 0.0;
  NormalMatrix<Model>(data, theta, nullptr, 1, &plain_cost);
  for (size_t i = 0; i < data.size(); ++i) total_weight += data.Weight(i);
  // Weights in the data's units cancel here; values are units.value times smaller.
  result.rmse = units.value * std::sqrt(2.0 * plain_cost / (3.0 * total_weight));

  result.uncertainty = AnalyseGeneric<Model>(data, plan, theta, loss.get(), ToString(options.loss));
  UncertaintyToInputUnits(units, &result.uncertainty);
  result.loss_scale *= units.ResidualScale();
  result.unconstrained = result.uncertainty.unconstrained;
  for (const auto& [index, why] : result.unconstrained) {
    result.warnings.push_back(ParameterName(index) + " is not determined by the data: " + why);
  }
  if (!plan.scale_pinned) {
    result.unpinned_scale =
        "no scale is pinned: a is held at 0 and none of a, b, c at a non-zero value, so scaling "
        "kd, ks and a, b, c together changes no value; hold one at a non-zero value, e.g. --fix "
        "c=1 (inverse-square fall-off)";
    result.warnings.push_back(result.unpinned_scale);
  }
  for (const auto& [index, why] : result.uncertainty.at_bound) {
    result.warnings.push_back(ParameterName(index) + " is " + why +
                              ": no symmetric interval is given (see fit.uncertainty.at_bound)");
  }
  for (const std::string& w : result.uncertainty.warnings) result.warnings.push_back(w);
  if (!result.uncertainty.note.empty()) {
    result.warnings.push_back("uncertainty: " + result.uncertainty.note);
  }

  units.Unscale(&theta);
  result.material = Model::FromTheta(theta.data());
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!std::isfinite(result.cost) || !std::isfinite(result.rmse)) {
    result.converged = false;
    result.termination += " (the final cost is not finite)";
  }
  result.usable = result.converged && !result.uncertainty.ambiguous && plan.scale_pinned;
  return result;
}

}  // namespace

bool HasFastKernel(ShadingModel model) {
  return VisitModel(model, [](auto descriptor) { return decltype(descriptor)::kHasFastKernel; });
}

FitResult FitGeneric(const FitData& data, const FitOptions& options) {
  std::vector<std::string> errors;
  if (!options.Check(&errors)) {
    std::string message = "invalid fit options:";
    for (const std::string& e : errors) message += "\n  " + e;
    throw InputError(message);
  }
  CheckHasSamples(data);
  // In the data's units, as the fast path (identifiability.h): values, distances, weights and
  // light colours far from unit scale are rescaled by powers of 2 (exact), so that the answer
  // does not depend on the input's units (measured before: values of 1e-12 gave kd 63% off,
  // usable; of 1e-300 every column of J underflowed to 0 and every parameter was "held"; of 1e160
  // the cost was Inf). Data near unit scale are fitted as they are, uncopied.
  const DataUnits units = ChooseDataUnits(data);
  std::optional<FitData> rescaled;
  FitOptions in_units = options;
  if (units.Rescaled()) {
    rescaled = InDataUnits(data, units);
    in_units = units.ScaledOptions(options);
    in_units.loss_scale /= units.ResidualScale();  // the loss compares √w·r with it
  }
  return VisitModel(data.model, [&](auto descriptor) {
    return FitWithDescriptor<decltype(descriptor)>(rescaled ? *rescaled : data, in_units, options,
                                                   units);
  });
}

}  // namespace phongfit

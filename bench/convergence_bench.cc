// Why Levenberg-Marquardt converges linearly on a scene's last iterations (issue 15), measured:
//   convergence_bench --scene ball.json [--model blinn-phong] [--threads N] [--repeats R]
//
// 1. The fit as `phongfit fit` runs it (FitMaterial on BuildSceneFitData), with Gauss-Newton's
//    model throughout (FitOptions::exact_hessian false) and as the fit runs it (true):
//    iterations, seconds.
// 2. Its final solve again, in the fit's own terms (PrepareFitData's units, the plan, the
//    multi-start's start, SampleCostFunction and the solver options of fit/solve.cc), with
//    Gauss-Newton's model and Ceres' per-iteration summary recorded: cost, |gradient|, |step|,
//    the ratio of successive steps and of successive gradients, Ceres' relative decrease
//    (tr_ratio) and trust-region radius.
// 3. At its solution x*: the Gauss-Newton matrix A = JᵀJ and the second-order term
//    S = Σ w·r·∇²I (Accumulate's, and as H − A with H by central differences of the analytic
//    gradient), and the generalised eigenvalues λ of S·v = λ·A·v. Gauss-Newton's error obeys
//    e ← −A⁻¹S·e near x*, so its steps shrink by |λ| per iteration along the dominant λ, and the
//    decrease it achieves is (1 − λ) times the one its model predicts (Ceres' tr_ratio).
//    The eigenvalues are those of A⁻¹H − I, which are invariant under a reparameterisation at a
//    stationary point: no choice of parameters (log s or s, Jacobi scaling) changes the rate.
// 4. The same solve as the fit runs it: the exact Hessian H = A + S in the model Ceres sees once
//    the residuals are large (SampleCostFunction with exact_hessian, kNewtonSwitch): its
//    iterations, seconds and where it ends against Gauss-Newton's end.
// 5. A control: Gauss-Newton-LM on the fit's own predictions at x* in place of the photographs
//    (r = 0 at x*, so S = 0): without the misfit the same solve converges quadratically.
// Only for plans with the attenuation held (directional lights, as DiLiGenT's): with it fitted
// the fit solves in the centred gauge (solve.cc), which SolveFrom does not reproduce.
#include <ceres/ceres.h>

#include <CLI/CLI.hpp>
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "bench_timing.h"
#include "identifiability.h"
#include "initialize.h"
#include "multi_start.h"
#include "parameter_plan.h"
#include "phong_kernel.h"
#include "phongfit/core/scene.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_scene.h"
#include "sample_cost.h"
#include "util/parallel.h"

namespace phongfit {
namespace {

using bench::Median;
using bench::Seconds;
using Matrix = Eigen::MatrixXd;
using Vector = Eigen::VectorXd;

struct FreeSums {
  double cost = 0.0;
  Matrix jtj;
  Vector jtr;
  Matrix s;  // the second-order term (NormalEquations)
};

FreeSums SumsAt(const FitData& data, const std::array<double, kNumParameters>& theta,
                const std::vector<int>& free, int num_threads) {
  NormalEquations sums;
  Accumulate(data, theta.data(), 0.0, nullptr, /*with_jacobian=*/true, num_threads, &sums,
             /*second_order=*/true);
  const int p = static_cast<int>(free.size());
  FreeSums out{sums.cost, Matrix(p, p), Vector(p), Matrix::Zero(p, p)};
  for (int a = 0; a < p; ++a) {
    out.jtr(a) = sums.jtr[free[a]];
    for (int b = 0; b < p; ++b) out.jtj(a, b) = sums.jtj[free[a]][free[b]];
  }
  for (int a = 0; a < p; ++a) {
    for (int b = 0; b < p; ++b) out.s(a, b) = sums.second_order[free[a]][free[b]];
  }
  return out;
}

class Recorder : public ceres::IterationCallback {
 public:
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& summary) override {
    rows.push_back(summary);
    return ceres::SOLVER_CONTINUE;
  }
  std::vector<ceres::IterationSummary> rows;
};

struct SolveRun {
  std::array<double, kNumParameters> theta{};
  ceres::Solver::Summary summary;
  std::vector<ceres::IterationSummary> rows;
  double seconds = 0.0;
};

// Levenberg-Marquardt with fit/solve.cc's options (SolveWithCeres, the bounds included), on
// the fit's cost function, with the exact Hessian where the residuals are large (`newton`,
// FitOptions::exact_hessian) or Gauss-Newton's model throughout.
SolveRun SolveFrom(const FitData& data, const ParameterPlan& plan, const FitOptions& options,
                   std::array<double, kNumParameters> start, bool newton, int num_threads) {
  const std::vector<int> free = plan.FreeIndices();
  std::vector<double> x(free.size());
  for (size_t k = 0; k < free.size(); ++k) x[k] = start[free[k]];
  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  SampleCostFunction cost(data, plan, nullptr, num_threads, 0.0, /*exact_hessian=*/newton);
  problem.AddResidualBlock(&cost, nullptr, x.data());
  for (size_t k = 0; k < free.size(); ++k) {
    if (free[k] == kLogShininess) {
      x[k] = std::clamp(x[k], std::log(kMinShininess), std::log(kMaxShininess));
      problem.SetParameterLowerBound(x.data(), k, std::log(kMinShininess));
      problem.SetParameterUpperBound(x.data(), k, std::log(kMaxShininess));
    } else {
      problem.SetParameterLowerBound(x.data(), k, 0.0);
    }
  }
  ceres::Solver::Options solver_options;
  solver_options.minimizer_type = ceres::TRUST_REGION;
  solver_options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.function_tolerance = options.function_tolerance;
  solver_options.parameter_tolerance = options.parameter_tolerance;
  solver_options.gradient_tolerance = options.gradient_tolerance;
  solver_options.linear_solver_type = ceres::DENSE_QR;
  solver_options.initial_trust_region_radius = 1e12;
  solver_options.num_threads = 1;
  solver_options.logging_type = ceres::SILENT;
  Recorder recorder;
  solver_options.callbacks.push_back(&recorder);
  SolveRun run;
  run.seconds = Seconds([&] { ceres::Solve(solver_options, &problem, &run.summary); });
  run.rows = recorder.rows;
  run.theta = cost.FullTheta(x.data());
  return run;
}

void PrintIterations(const SolveRun& run) {
  std::printf("%4s %15s %10s %10s %10s %10s %10s %9s %8s\n", "iter", "cost", "|gradient|", "|step|",
              "step/prev", "grad/prev", "tr_ratio", "radius", "seconds");
  const ceres::IterationSummary* previous = nullptr;
  for (const ceres::IterationSummary& row : run.rows) {
    double step_ratio = NAN, gradient_ratio = NAN;
    if (previous != nullptr && row.step_is_successful && previous->step_norm > 0.0) {
      step_ratio = row.step_norm / previous->step_norm;
      gradient_ratio = row.gradient_norm / previous->gradient_norm;
    }
    std::printf("%4d %15.9e %10.3e %10.3e %10.4f %10.4f %10.4f %9.2e %8.4f%s\n", row.iteration,
                row.cost, row.gradient_norm, row.step_norm, step_ratio, gradient_ratio,
                row.relative_decrease, row.trust_region_radius, row.iteration_time_in_seconds,
                row.step_is_successful ? "" : "  (rejected)");
    if (row.step_is_successful && row.iteration > 0) previous = &row;
    if (row.iteration == 0) previous = &row;
  }
  std::printf("%s\n", run.summary.BriefReport().c_str());
}

const char* Name(int index) {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (int k = 0; k < kNumParameters; ++k) n.push_back(ParameterName(k));
    return n;
  }();
  return names[index].c_str();
}

// The eigen-analysis at x* (step 3 of the file comment).
void AnalyseSolution(const FitData& data, const std::vector<int>& free,
                     const std::array<double, kNumParameters>& solution, int num_threads) {
  const int p = static_cast<int>(free.size());
  const FreeSums at = SumsAt(data, solution, free, num_threads);
  const Matrix& s = at.s;
  std::printf("\nat the solution: cost %.9e, |gradient| %.3e, %d free parameters\n", at.cost,
              at.jtr.norm(), p);
  // H by central differences of the analytic gradient, two step sizes to show they agree.
  for (double relative : {1e-4, 1e-5}) {
    Matrix hessian(p, p);
    for (int k = 0; k < p; ++k) {
      const double h = relative * std::max(std::abs(solution[free[k]]), 1e-3);
      std::array<double, kNumParameters> plus = solution, minus = solution;
      plus[free[k]] += h;
      minus[free[k]] -= h;
      hessian.col(k) =
          (SumsAt(data, plus, free, num_threads).jtr - SumsAt(data, minus, free, num_threads).jtr) /
          (2.0 * h);
    }
    const double asymmetry = (hessian - hessian.transpose()).norm() / hessian.norm();
    hessian = 0.5 * (hessian + hessian.transpose()).eval();
    const Matrix s_fd = hessian - at.jtj;
    std::printf(
        "H by central differences (step %.0e of each parameter): |(H − A) − S| / |S| = %.2e, "
        "|H − Hᵀ| / |H| = %.1e\n",
        relative, (s_fd - s).norm() / s.norm(), asymmetry);
  }
  // The generalised eigenproblem S·v = λ·A·v, in the column-scaled coordinates D·x
  // (D = diag(A)^½) that CompressNormalEquations uses, where A's diagonal is 1.
  const Vector d = at.jtj.diagonal().cwiseSqrt();
  const Matrix a_scaled = d.cwiseInverse().asDiagonal() * at.jtj * d.cwiseInverse().asDiagonal();
  const Matrix s_scaled = d.cwiseInverse().asDiagonal() * s * d.cwiseInverse().asDiagonal();
  const Eigen::GeneralizedSelfAdjointEigenSolver<Matrix> eigen(s_scaled, a_scaled);
  std::printf("eigenvalues λ of S·v = λ·A·v (Gauss-Newton's error map is −A⁻¹S):");
  for (int k = 0; k < p; ++k) std::printf(" %.4f", eigen.eigenvalues()(k));
  int dominant = 0;
  eigen.eigenvalues().cwiseAbs().maxCoeff(&dominant);
  const double lambda = eigen.eigenvalues()(dominant);
  std::printf(
      "\ndominant λ = %.4f: predicted step ratio |λ| = %.4f, cost-change ratio λ² = %.4f, "
      "tr_ratio 1 − λ = %.4f\n",
      lambda, std::abs(lambda), lambda * lambda, 1.0 - lambda);
  Vector v = eigen.eigenvectors().col(dominant);
  v /= v.norm();
  std::printf("its eigenvector (scaled coordinates, unit norm):");
  for (int k = 0; k < p; ++k) {
    std::printf(" %s %.3f", free[k] == kLogShininess ? "log s" : Name(free[k]), v(k));
  }
  std::printf("\n");
  // Curvature along log s alone: how much of the Gauss-Newton curvature the true one keeps.
  const auto it = std::find(free.begin(), free.end(), kLogShininess);
  if (it != free.end()) {
    const int k = static_cast<int>(it - free.begin());
    std::printf("log s alone: A = %.4e, S = %.4e, H/A = %.4f\n", at.jtj(k, k), s(k, k),
                (at.jtj(k, k) + s(k, k)) / at.jtj(k, k));
  }
}

int Run(int argc, char** argv) {
  CLI::App app{"Levenberg-Marquardt's convergence on a scene: Gauss-Newton's rate at the solution"};
  std::string scene_path, model_name = "blinn-phong";
  int threads = 0, repeats = 3;
  app.add_option("--scene", scene_path, "a scene (e.g. the DiLiGenT ball's)")->required();
  app.add_option("--model", model_name, "shading model")->capture_default_str();
  app.add_option("--threads", threads, "threads (0: all cores)")->capture_default_str();
  app.add_option("--repeats", repeats, "timed runs of each fit (medians)")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  const std::optional<ShadingModel> model = ParseShadingModel(model_name);
  if (!model) {
    std::fprintf(stderr, "unknown model %s\n", model_name.c_str());
    return 2;
  }
  const Scene scene = ReadScene(scene_path);
  const SceneFitData loaded = BuildSceneFitData(scene, nullptr, *model, threads);
  FitOptions options;
  options.num_threads = threads;
  const int num_threads = ResolveThreadCount(threads);

  // 1. The fit as the tool runs it, and with Gauss-Newton's model throughout: interleaved.
  std::vector<double> fit_seconds[2];
  FitResult fit, gauss_newton_fit;
  for (int r = 0; r < repeats; ++r) {
    for (const bool exact : {false, true}) {
      FitOptions o = options;
      o.exact_hessian = exact;
      fit_seconds[exact].push_back(
          Seconds([&] { (exact ? fit : gauss_newton_fit) = FitMaterial(loaded.data, o); }));
    }
  }
  for (const bool exact : {false, true}) {
    const FitResult& f = exact ? fit : gauss_newton_fit;
    std::printf(
        "FitMaterial (%s): %zu samples, %d iterations, median %.3f s of %d runs, fit.seconds %.3f "
        "(%s)\n",
        exact ? "as the fit runs, the exact Hessian where the residuals are large"
              : "Gauss-Newton's model throughout",
        f.samples, f.iterations, Median(fit_seconds[exact]), repeats, f.seconds,
        f.termination.c_str());
  }

  // 2. Its final solve in its own terms.
  const PreparedData prepared = PrepareFitData(loaded.data, options);
  const FitData& data = prepared.data();
  const FitOptions scaled = prepared.ScaledOptions(options);
  // The start of the fit with Gauss-Newton's model (so that step 2 reproduces it to the bit);
  // step 4 starts there too.
  FitOptions gauss_newton_scaled = scaled;
  gauss_newton_scaled.exact_hessian = false;
  ParameterPlan plan = PlanParameters(data, scaled);
  PlanObservability(data, &plan);
  if (prepared.tied()) TieChannels(&plan);
  for (int k = kAttConstant; k <= kAttQuadratic; ++k) {
    if (plan.free[k]) {
      std::fprintf(stderr, "the attenuation is fitted here: this analysis needs it held\n");
      return 2;
    }
  }
  const std::vector<int> free = plan.FreeIndices();
  const InitialGuess guess = FindInitialGuess(data, plan);
  const std::array<double, kNumParameters> start =
      ChooseStart(data, plan, guess, gauss_newton_scaled, num_threads);
  std::vector<double> gn_seconds, newton_seconds;
  SolveRun gn, newton;
  for (int r = 0; r < repeats; ++r) {
    gn = SolveFrom(data, plan, scaled, start, /*newton=*/false, num_threads);
    gn_seconds.push_back(gn.seconds);
  }
  // The largest relative difference of a solve's kd, ks and s from a fit's.
  const auto largest_difference = [&](std::array<double, kNumParameters> user,
                                      const Material& material) {
    prepared.Unscale(&user);
    double largest = std::abs(std::exp(user[kLogShininess]) / material.shininess - 1.0);
    for (int c = 0; c < 3; ++c) {
      largest = std::max({largest, std::abs(user[kKd + c] / material.kd[c] - 1.0),
                          std::abs(user[kKs + c] / material.ks[c] - 1.0)});
    }
    return largest;
  };
  std::printf(
      "\nthe final solve, Gauss-Newton-LM (largest relative difference from FitMaterial's "
      "material with Gauss-Newton's model: %.1e; s = %.2f):\n",
      largest_difference(gn.theta, gauss_newton_fit.material), std::exp(gn.theta[kLogShininess]));
  PrintIterations(gn);
  std::printf("median %.3f s of %d runs\n", Median(gn_seconds), repeats);

  // 3. Why.
  AnalyseSolution(data, free, gn.theta, num_threads);

  // 4. The exact Hessian where the residuals are large, as the fit runs it.
  for (int r = 0; r < repeats; ++r) {
    newton = SolveFrom(data, plan, scaled, start, /*newton=*/true, num_threads);
    newton_seconds.push_back(newton.seconds);
  }
  std::printf(
      "\nthe same solve as the fit runs it, from the same start (the exact Hessian once the "
      "residuals are large; largest relative difference from FitMaterial's material: %.1e):\n",
      largest_difference(newton.theta, fit.material));
  PrintIterations(newton);
  std::printf("median %.3f s of %d runs\n", Median(newton_seconds), repeats);
  const FreeSums gn_end = SumsAt(data, gn.theta, free, num_threads);
  const Matrix covariance = gn_end.jtj.inverse() * (2.0 * gn_end.cost / (3.0 * data.size()));
  double worst = 0.0;
  for (size_t k = 0; k < free.size(); ++k) {
    worst = std::max(
        worst, std::abs(newton.theta[free[k]] - gn.theta[free[k]]) / std::sqrt(covariance(k, k)));
  }
  std::printf(
      "Newton-LM against Gauss-Newton-LM at their ends: cost %.12e vs %.12e, largest parameter "
      "difference %.2e standard errors (σ̂² = 2·cost / 3N, (JᵀJ)⁻¹σ̂²)\n",
      newton.summary.final_cost, gn.summary.final_cost, worst);

  // 5. The control: the same samples with each observation replaced by the fit's own prediction
  // at x*, so that r = 0 and S = 0 there (a model that explains the data). Same plan, same start.
  FitData explained = data;
  double rgb[3];
  const double shininess = std::exp(gn.theta[kLogShininess]);
  for (size_t i = 0; i < explained.size(); ++i) {
    ShadeRgbWithPartials(gn.theta.data(), shininess, data.n_dot_l[i], data.spec_base[i],
                         data.log_spec[i], data.distance[i], data.Directional(i),
                         data.lighting[data.light[i]], rgb, nullptr);
    for (int c = 0; c < 3; ++c) explained.observed[i][c] = rgb[c];
  }
  const SolveRun control = SolveFrom(explained, plan, scaled, start, /*newton=*/false, num_threads);
  std::printf(
      "\ncontrol: Gauss-Newton-LM on the fit's own predictions at x* (zero residual there), from "
      "the same start:\n");
  PrintIterations(control);
  return 0;
}

}  // namespace
}  // namespace phongfit

int main(int argc, char** argv) { return phongfit::Run(argc, argv); }

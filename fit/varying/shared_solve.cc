#include "varying/shared_solve.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <utility>

#include "parameter_plan.h"
#include "sample_cost.h"
#include "solve.h"

namespace phongfit::varying {

namespace {

// The projected problem as one Ceres residual block (the compressed residual of sample_cost.h),
// over the free shared parameters.
class ProjectedCostFunction : public ceres::CostFunction {
 public:
  // With `offset` the parameters are the free entries' changes from `theta` (see SolveProjected),
  // else the entries themselves.
  ProjectedCostFunction(const PixelFitData& input, const PixelIndex& index,
                        const std::array<double, kNumParameters>& theta, std::vector<int> free,
                        const Projection& projection, int num_threads, bool offset)
      : input_(input),
        index_(index),
        theta_(theta),
        free_(std::move(free)),
        projection_(projection),
        num_threads_(num_threads),
        offset_(offset) {
    set_num_residuals(static_cast<int>(free_.size()) + 1);
    mutable_parameter_block_sizes()->push_back(static_cast<int>(free_.size()));
    double lo = INFINITY, hi = -INFINITY;
    for (size_t i = 0; i < input.data.size(); ++i) {
      if (input.data.Directional(i)) continue;
      lo = std::min(lo, input.data.distance[i]);
      hi = std::max(hi, input.data.distance[i]);
    }
    min_distance_ = lo;
    max_distance_ = hi;
  }

  std::array<double, kNumParameters> FullTheta(const double* x) const {
    std::array<double, kNumParameters> theta = theta_;
    for (size_t k = 0; k < free_.size(); ++k) {
      const int i = free_[k];
      // An offset's sum can round past the bound its change was held at: the bound is the value.
      theta[i] = offset_ ? std::max(theta_[i] + x[k], LowerBound(i)) : x[k];
    }
    return theta;
  }

  static double LowerBound(int i) {
    // Reflectances and attenuation coefficients are non-negative.
    return i == kLogShininess ? std::log(kMinShininess) : 0.0;
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const std::array<double, kNumParameters> theta = FullTheta(parameters[0]);
    if (!AttenuationPositiveOver(theta.data(), min_distance_, max_distance_)) return false;
    const int p = static_cast<int>(free_.size());
    const double* x = parameters[0];
    // Ceres asks for the cost at a trial point and then, where it takes the step, for the
    // Jacobian at the same point: one pass gives both, kept for the second call (as
    // SampleCostFunction does; Ceres calls from one thread).
    if (!std::equal(x, x + p, cached_x_.begin(), cached_x_.end())) {
      ProjectAll(input_, index_, theta.data(), projection_, num_threads_, &cached_sums_, nullptr);
      cached_x_.assign(x, x + p);
    }
    const ProjectedSums& sums = cached_sums_;
    if (!std::isfinite(sums.cost)) return false;
    const double total = 2.0 * sums.cost;
    if (jacobians == nullptr || jacobians[0] == nullptr) {
      residuals[0] = std::sqrt(total);
      for (int k = 1; k <= p; ++k) residuals[k] = 0.0;
      return true;
    }
    Eigen::MatrixXd jtj(p, p);
    Eigen::VectorXd jtr(p);
    for (int a = 0; a < p; ++a) {
      jtr(a) = sums.jtr(free_[a]);
      for (int b = 0; b < p; ++b) jtj(a, b) = sums.jtj(free_[a], free_[b]);
    }
    return CompressNormalEquations(jtj, jtr, total, residuals, jacobians[0]);
  }

 private:
  const PixelFitData& input_;
  const PixelIndex& index_;
  const std::array<double, kNumParameters> theta_;
  const std::vector<int> free_;
  const Projection& projection_;
  const int num_threads_;
  const bool offset_;
  double min_distance_ = 0.0, max_distance_ = -1.0;
  mutable std::vector<double> cached_x_;
  mutable ProjectedSums cached_sums_;
};

// One Levenberg-Marquardt solve of the projected cost from `theta` (updated in place), over the
// free entries or (`offset`) their changes from `theta`. Returns Ceres' summary.
ceres::Solver::Summary SolveOnce(const PixelFitData& input, const PixelIndex& index,
                                 const std::vector<int>& free, const Projection& projection,
                                 const FitOptions& options, int num_threads, bool offset,
                                 std::array<double, kNumParameters>* theta) {
  std::vector<double> x;
  for (int k : free) x.push_back(offset ? 0.0 : (*theta)[k]);
  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ProjectedCostFunction cost(input, index, *theta, free, projection, num_threads, offset);
  problem.AddResidualBlock(&cost, nullptr, x.data());
  for (size_t k = 0; k < free.size(); ++k) {
    const int i = free[k];
    const double from = offset ? (*theta)[i] : 0.0;
    problem.SetParameterLowerBound(x.data(), static_cast<int>(k),
                                   ProjectedCostFunction::LowerBound(i) - from);
    if (i == kLogShininess) {
      problem.SetParameterUpperBound(x.data(), static_cast<int>(k), std::log(kMaxShininess) - from);
    }
  }
  ceres::Solver::Options solver_options;
  SetStoppingRules(options, &solver_options);
  solver_options.num_threads = 1;  // the cost function runs its own threads
  solver_options.minimizer_progress_to_stdout = options.trace;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  *theta = cost.FullTheta(x.data());
  return summary;
}

// Levenberg-Marquardt on the projected cost from `theta` (updated in place) over the `free`
// entries, with Ceres' stops checked (below). Returns Ceres' last summary (with the first
// solve's initial cost); `*iterations` gets the iterations of every solve.
//
// Ceres stops on its gradient test where x − Π(x − g) is 0 in floating point: where the gradient
// is below the rounding of the parameters themselves, |g| < ε·|x|. On exact data the residuals,
// and so g, vanish near the solution, and along a weakly determined direction (a narrow highlight
// that few samples see) g is that small while the step H⁻¹g is not (measured on random noise-free
// scenes: s 3e-5 off, "Gradient max norm 0" after 2 iterations). Its step test is relative to
// |x| likewise: along such a direction LM's steps fall below 1e-12·|x| before the minimum
// (measured: 70 iterations, rmse 7e-8 of the values on exact data). Such a stop is then checked
// by a solve over the changes from where it stopped, whose tests see g and the step themselves: it
// goes on until a test that is not fooled (the cost's, or a step or gradient that is truly 0)
// ends it.
ceres::Solver::Summary SolveChecked(const PixelFitData& input, const PixelIndex& index,
                                    const std::vector<int>& free, const Projection& projection,
                                    const FitOptions& options, int num_threads,
                                    std::array<double, kNumParameters>* theta, int* iterations) {
  constexpr int kMaxRestarts = 3;  // each restart is a whole solve; one has sufficed where measured
  ceres::Solver::Summary summary =
      SolveOnce(input, index, free, projection, options, num_threads, /*offset=*/false, theta);
  const double initial_cost = summary.initial_cost;
  // Ceres lists the evaluation at the start as iteration 0 (none where the first one failed).
  *iterations = std::max(static_cast<int>(summary.iterations.size()) - 1, 0);
  for (int restart = 0; restart < kMaxRestarts && summary.termination_type == ceres::CONVERGENCE &&
                        (summary.message.rfind("Gradient tolerance", 0) == 0 ||
                         summary.message.rfind("Parameter tolerance", 0) == 0);
       ++restart) {
    const double before = summary.final_cost;
    summary =
        SolveOnce(input, index, free, projection, options, num_threads, /*offset=*/true, theta);
    const int more = std::max(static_cast<int>(summary.iterations.size()) - 1, 0);
    *iterations += more;
    // Done where the restart took no step, or none that changed the cost beyond the tolerance.
    if (more == 0 || !(before - summary.final_cost > options.function_tolerance * before)) break;
  }
  summary.initial_cost = initial_cost;
  return summary;
}

}  // namespace

bool OnBound(int i, const std::array<double, kNumParameters>& theta) {
  if (theta[i] <= ProjectedCostFunction::LowerBound(i)) return true;
  return i == kLogShininess && theta[i] >= std::log(kMaxShininess);
}

void SolveProjected(const PixelFitData& input, const PixelIndex& index,
                    const std::vector<int>& free, const Projection& projection,
                    const FitOptions& options, int num_threads, bool hold_bounds,
                    std::array<double, kNumParameters>* theta, SolveOutcome* result) {
  if (free.empty()) {
    result->converged = true;
    result->termination = "nothing shared to fit: every shared parameter is held";
    return;
  }
  // Each round is a whole solve; where measured one held set settled it.
  constexpr int kMaxActiveSetRounds = 2;
  int iterations = 0;
  ceres::Solver::Summary summary =
      SolveChecked(input, index, free, projection, options, num_threads, theta, &iterations);
  result->initial_cost = summary.initial_cost;
  for (int round = 0; hold_bounds && round < kMaxActiveSetRounds; ++round) {
    std::vector<int> interior;
    for (int k : free) {
      if (!OnBound(k, *theta)) interior.push_back(k);
    }
    if (interior.size() == free.size() || interior.empty()) break;
    int more = 0;
    const std::array<double, kNumParameters> before = *theta;
    const ceres::Solver::Summary held =
        SolveChecked(input, index, interior, projection, options, num_threads, theta, &more);
    iterations += more;
    if (held.termination_type == ceres::FAILURE || !(held.final_cost <= summary.final_cost)) {
      *theta = before;  // no lower with the bounds held: the first solve's end stands
      break;
    }
    summary = held;
    // Free again the held entries whose gradient now points into the box: the cost falls there.
    ProjectedSums sums;
    ProjectAll(input, index, theta->data(), projection, num_threads, &sums, nullptr);
    // Only where that decrease, g²/(2·H_kk) along the entry alone, is one the function tolerance
    // would not stop at: at the data's rounding the gradient's sign is noise.
    bool release = false;
    for (int k : free) {
      if (std::find(interior.begin(), interior.end(), k) != interior.end()) continue;
      const bool at_upper = k == kLogShininess && (*theta)[k] >= std::log(kMaxShininess);
      const double g = sums.jtr(k), h = sums.jtj(k, k);
      release = release || ((at_upper ? g > 0.0 : g < 0.0) && h > 0.0 &&
                            g * g / (2.0 * h) > options.function_tolerance * sums.cost);
    }
    if (!release) break;
    const double held_cost = summary.final_cost;
    summary = SolveChecked(input, index, free, projection, options, num_threads, theta, &more);
    iterations += more;
    // Freed, the solve took no step that lowered the cost beyond its tolerance: done.
    const bool moved = held_cost - summary.final_cost > options.function_tolerance * held_cost;
    if (!moved) break;
  }
  result->iterations = iterations;
  result->converged = summary.termination_type == ceres::CONVERGENCE;
  result->termination = summary.message;
}

}  // namespace phongfit::varying

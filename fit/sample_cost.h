// The whole sample set as one Ceres residual block.
//
// Ceres' Levenberg-Marquardt needs, at each point, the cost, the Gauss-Newton matrix JᵀJ and the
// gradient Jᵀr; it never needs J itself. With 13 parameters and up to 1e7 samples, storing J
// (3 rows a sample) would cost gigabytes and most of the time. So this cost function streams over
// the samples, accumulates JᵀJ, Jᵀr and Σr² directly (per channel, only the 7 parameters a channel
// depends on), and hands Ceres an equivalent residual of P+1 entries: with JᵀJ = QΛQᵀ,
//   J' = Λ^½Qᵀ,  r' = Λ^-½Qᵀ(Jᵀr),  and a last entry √(Σr² − |r'|²) with a zero Jacobian row,
// so that J'ᵀJ' = JᵀJ, J'ᵀr' = Jᵀr and ½|r'|² = ½Σr²: every quantity Levenberg-Marquardt uses is
// exactly that of the full problem. With a robust loss ρ the cost and gradient are exact and JᵀJ
// is the Gauss-Newton curvature Σ w·(ρ' + 2sρ'')·∂I∂Iᵀ, each term held at ≥ 1e-3·w·ρ' (see
// AccumulateChunk).
#ifndef PHONGFIT_FIT_SAMPLE_COST_H_
#define PHONGFIT_FIT_SAMPLE_COST_H_

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <memory>
#include <vector>

#include "parameter_plan.h"
#include "phong_kernel.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_data.h"

namespace phongfit {

// The sums a pass over the samples produces, at full θ (13 entries).
struct NormalEquations {
  double cost = 0.0;  // ½Σρ(w·r²)
  std::array<std::array<double, kNumParameters>, kNumParameters> jtj{};
  std::array<double, kNumParameters> jtr{};
  // The Hessian's second-order term S = Σ w·r·∇²I, so that H = JᵀJ + S (sample_cost.cc,
  // AddSecondOrder). Summed where Accumulate is asked to (0 otherwise).
  std::array<std::array<double, kNumParameters>, kNumParameters> second_order{};
};

// Whether the cost falls, beyond rounding, as a parameter rises: from its bound 0, the
// Karush-Kuhn-Tucker condition there fails. `gradient` is ∂cost/∂θ_k, `root_curvature`
// √(JᵀJ)_kk; −gradient/root_curvature is how much the residuals' norm can fall by moving θ_k
// alone, and at or below 1e-9 of the values' norm `value_norm` = √Σw·|y|² (the precision asked
// of an exact fit) it is rounding, of either sign. Exact data, whose truth is on the bound, give
// such a gradient: judged by its sign alone, the exact fit was rejected for a worse one (random
// scenes 755836804012 and 11000211). FitUncertainty::at_bound's "pulled" takes the same rule.
inline bool PullsAboveBound(double gradient, double root_curvature, double value_norm) {
  return -gradient > 1e-9 * value_norm * root_curvature;
}
// ... at the point `sums` were summed at.
inline bool PullsAboveBound(const NormalEquations& sums, int k, double value_norm) {
  return PullsAboveBound(sums.jtr[k], std::sqrt(sums.jtj[k][k]), value_norm);
}

// A pass's sums kept with the θ they were summed at (plain least squares, the attenuation in d:
// Accumulate(data, theta, nullptr, true, …)), so that a stage after the solve that needs the sums
// at the solution (the uncertainty's JᵀJ, the final cost) takes them instead of a pass of its
// own: the same function of the same θ, so the same bits.
struct SumsAtTheta {
  std::array<double, kNumParameters> theta{};
  NormalEquations sums;
  // Whether these are the sums at `at`: the same bits of every entry (−0 is not 0 here).
  bool At(const std::array<double, kNumParameters>& at) const;
};

// One pass over all samples at θ. `loss` may be null (plain least squares). With
// `with_jacobian` false only the cost is summed. Deterministic for any thread count.
void Accumulate(const FitData& data, const double* theta, const ceres::LossFunction* loss,
                bool with_jacobian, int num_threads, NormalEquations* out);
// The same with the attenuation polynomial in d − distance_origin instead of d for point lights:
// a + b·(d − d₀) + c·(d − d₀)². The fit runs in this centred gauge (see solve.cc). With
// `second_order` (and the Jacobian, and no loss) the pass sums NormalEquations' S entries too
// (9% more time for directional lights, 33% for point lights); they are 0 otherwise.
void Accumulate(const FitData& data, const double* theta, double distance_origin,
                const ceres::LossFunction* loss, bool with_jacobian, int num_threads,
                NormalEquations* out, bool second_order = false);

// Whether 1/f_att = a + b·t + c·t² is positive for every t in [min_offset, max_offset] (true for an
// empty range: min > max, no point light).
bool AttenuationPositiveOver(const double* theta, double min_offset, double max_offset);

// The compressed residual above, for the free block of the normal equations: `jtj` (p×p) and
// `jtr` of the free parameters and `total` = Σ w·r² (twice the cost). Writes p + 1 residuals and
// the (p + 1)×p Jacobian, row-major, to `jacobian_rows`. False where the sums are not finite
// (Ceres then shortens the step). Every cost function that sums its own normal equations hands
// them to Ceres through this.
bool CompressNormalEquations(const Eigen::MatrixXd& jtj, const Eigen::VectorXd& jtr, double total,
                             double* residuals, double* jacobian_rows);

// The first condition for the exact Hessian (FitOptions::exact_hessian; the others, and when S is
// summed at all: SampleCostFunction::ChooseExactHessian): the compressed residual's share of the
// cost, gᵀ(JᵀJ)⁻¹g / Σ w·r² (the fraction of the residuals Gauss-Newton's linearisation explains,
// 1 on exact data near the solution), is below this. A small share means the residuals that
// remain are misfit the model cannot remove: the point is near a minimum whose residuals are not
// 0, where Gauss-Newton converges linearly, at the rate of the second-order term (0.46 an
// iteration on the DiLiGenT ball), and Newton quadratically. 1e-3 lets every fit on exact or
// nearly exact data keep Gauss-Newton's steps (their share stays near 1), and switches a misfit
// only within a thousandth of its cost of the minimum, where its basin is decided.
constexpr double kNewtonSwitch = 1e-3;

class SampleCostFunction : public ceres::CostFunction {
 public:
  // The parameter block holds the free entries of θ, in plan.FreeIndices() order. The
  // attenuation is in d − distance_origin (see Accumulate); a θ whose attenuation polynomial is
  // not positive over the samples' distances is rejected (Evaluate returns false, and Ceres
  // shortens the step).
  // `exact_hessian`: FitOptions::exact_hessian (used where the loss is null).
  SampleCostFunction(const FitData& data, const ParameterPlan& plan,
                     const ceres::LossFunction* loss, int num_threads, double distance_origin = 0.0,
                     bool exact_hessian = false);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  // θ with the free entries taken from `x`.
  std::array<double, kNumParameters> FullTheta(const double* x) const;

  // The sums of the pass at x (p free entries), if one of the last two evaluations was at x and
  // they are reusable: plain least squares, the attenuation in d (distance_origin 0), a pass
  // without S; else false.
  bool SumsAt(const double* x, SumsAtTheta* out) const;

 private:
  bool AttenuationPositive(const double* theta) const;
  // Whether the step from x (its pass's `sums`, with S where `has_s`; the free block's JᵀJ and
  // Jᵀr; the share of the residuals Gauss-Newton's model explains) takes the exact Hessian, and
  // that Hessian where it does (sample_cost.cc). Keeps x's models for the next choice.
  bool ChooseExactHessian(const double* x, const NormalEquations& sums, bool has_s,
                          const Eigen::MatrixXd& jtj, const Eigen::VectorXd& jtr, double explained,
                          Eigen::MatrixXd* hessian) const;

  const FitData& data_;
  const ParameterPlan plan_;
  const std::vector<int> free_;
  const ceres::LossFunction* loss_;
  const int num_threads_;
  const double distance_origin_;
  const bool exact_hessian_;  // the exact Hessian where the residuals are large (kNewtonSwitch)
  mutable bool sum_second_order_;  // whether passes sum S (NormalEquations::second_order)
  // The models at the last point the Jacobian was asked for (ChooseExactHessian): over the free
  // parameters, the cost, gradient, JᵀJ and S.
  struct ModelAt {
    Eigen::VectorXd x;
    double cost = 0.0;
    Eigen::VectorXd g;
    Eigen::MatrixXd a, s;
    bool has_s = false;
  };
  mutable ModelAt last_;
  mutable bool newton_predicts_better_ = false;
  // The range of d − distance_origin over the point-light samples (empty: min > max).
  double min_offset_ = 0.0, max_offset_ = -1.0;
  // Ceres asks for the cost alone at a trial point and then, where it takes the step, for the
  // Jacobian at the same point. Steps are almost always taken near a solution, so every pass sums
  // the Jacobian too (1.7× the time of a cost-only pass, against 2.7× for the two passes) and
  // keeps the sums for the second call. Ceres evaluates from one thread (num_threads = 1, set and
  // asserted in solve.cc SolveWithCeres), so the cache needs no lock. Two points are kept, the
  // last and the one before: a solve that stops on the function tolerance returns the point
  // before its last trial (Ceres does not take that step), and SumsAt hands its sums on.
  struct CachedPass {
    std::vector<double> x;
    NormalEquations sums;
    bool second_order = false;  // whether `sums` hold S
  };
  mutable CachedPass cache_[2];
  mutable int newest_ = 0;  // the index in cache_ of the last pass
};

}  // namespace phongfit

#endif  // PHONGFIT_FIT_SAMPLE_COST_H_

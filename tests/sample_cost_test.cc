// The streaming cost function hands Ceres a compressed residual with exactly the cost, JᵀJ and
// Jᵀr of the full per-sample problem; and the fit reaches the minimum of a plain autodiff fit.
#include "sample_cost.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstring>
#include <optional>

#include "autodiff_fit.h"
#include "estimate_uncertainty.h"
#include "identifiability.h"
#include "initialize.h"
#include "parameter_plan.h"
#include "phongfit/core/synth.h"
#include "phongfit/fit/fit_data.h"
#include "random_trial.h"
#include "solve.h"
#include "test_util.h"

namespace phongfit {
namespace {

using testing::DirectionalLight;
using testing::MakeMaterial;
using testing::PointLight;
using testing::SphereScene;

FitData NoisyData(size_t n, uint64_t seed) {
  const Scene scene = SphereScene({PointLight(2, 3, 4), PointLight(-4, 1, 6, {0.9, 0.7, 0.5})});
  SynthOptions options;
  options.num_samples = n;
  options.noise = 0.02;
  options.seed = seed;
  const Material truth = MakeMaterial(40.0);
  FitData data = BuildFitData(scene, Synthesize(scene, truth, options), truth.model);
  // Unequal weights, so the weighting is checked too.
  data.weight.resize(data.size());
  for (size_t i = 0; i < data.size(); ++i) data.weight[i] = 0.5 + (i % 7) * 0.25;
  return data;
}

// JᵀJ, Jᵀr and the cost summed sample by sample with autodiff of the templated model.
void ReferenceSums(const FitData& data, const double* theta, NormalEquations* out) {
  using Jet = ceres::Jet<double, kNumParameters>;
  *out = NormalEquations();
  Jet jet_theta[kNumParameters];
  for (int k = 0; k < kNumParameters; ++k) jet_theta[k] = Jet(theta[k], k);
  for (size_t i = 0; i < data.size(); ++i) {
    SampleGeometry g{data.n_dot_l[i], data.spec_base[i], data.distance[i], data.Directional(i)};
    Jet rgb[3];
    ShadeRgb(jet_theta, g, data.lighting[data.light[i]], rgb);
    const double w = data.Weight(i);
    for (int c = 0; c < 3; ++c) {
      const double r = rgb[c].a - data.observed[i][c];
      out->cost += 0.5 * w * r * r;
      for (int a = 0; a < kNumParameters; ++a) {
        out->jtr[a] += w * rgb[c].v[a] * r;
        for (int b = 0; b < kNumParameters; ++b) out->jtj[a][b] += w * rgb[c].v[a] * rgb[c].v[b];
      }
    }
  }
}

// The compressed residual (p + 1 entries, its Jacobian row-major) has ½|r'|² = cost and
// J'ᵀr' = gradient (over the free parameters).
void ExpectCostAndGradient(const std::vector<double>& residuals,
                           const std::vector<double>& jacobian, double cost,
                           const std::vector<double>& gradient) {
  const int p = static_cast<int>(gradient.size());
  double norm = 0.0;
  for (double r : residuals) norm += r * r;
  EXPECT_NEAR(0.5 * norm, cost, 1e-12 * cost);
  for (int a = 0; a < p; ++a) {
    double jtr = 0.0;
    for (int k = 0; k <= p; ++k) jtr += jacobian[k * p + a] * residuals[k];
    EXPECT_NEAR(jtr, gradient[a], 1e-9 * (1.0 + std::abs(gradient[a]))) << "parameter " << a;
  }
}

TEST(SampleCostTest, AccumulateMatchesPerSampleAutodiff) {
  const FitData data = NoisyData(40000, 3);  // > 2 chunks
  const auto theta = MaterialToTheta(MakeMaterial(30.0, {1.0, 0.2, 0.03}));
  NormalEquations streamed, reference;
  Accumulate(data, theta.data(), nullptr, true, 2, &streamed);
  ReferenceSums(data, theta.data(), &reference);
  EXPECT_NEAR(streamed.cost, reference.cost, 1e-12 * reference.cost);
  for (int a = 0; a < kNumParameters; ++a) {
    EXPECT_NEAR(streamed.jtr[a], reference.jtr[a], 1e-10 * (1.0 + std::abs(reference.jtr[a])));
    for (int b = 0; b < kNumParameters; ++b) {
      const double scale = std::sqrt(reference.jtj[a][a] * reference.jtj[b][b]);
      EXPECT_NEAR(streamed.jtj[a][b], reference.jtj[a][b], 1e-12 * scale) << a << "," << b;
    }
  }
}

TEST(SampleCostTest, CompressedResidualIsEquivalent) {
  const FitData data = NoisyData(5000, 4);
  FitOptions options;
  const ParameterPlan plan = PlanParameters(data, options);
  const std::vector<int> free = plan.FreeIndices();
  const int p = static_cast<int>(free.size());
  const SampleCostFunction cost(data, plan, nullptr, 1);
  ASSERT_EQ(cost.num_residuals(), p + 1);

  const auto theta = MaterialToTheta(MakeMaterial(30.0, {1.0, 0.2, 0.03}));
  std::vector<double> x(p);
  for (int k = 0; k < p; ++k) x[k] = theta[free[k]];
  std::vector<double> residuals(p + 1), jacobian((p + 1) * p);
  const double* parameters[] = {x.data()};
  double* jacobians[] = {jacobian.data()};
  ASSERT_TRUE(cost.Evaluate(parameters, residuals.data(), jacobians));

  NormalEquations reference;
  ReferenceSums(data, cost.FullTheta(x.data()).data(), &reference);
  double norm = 0.0;
  for (double r : residuals) norm += r * r;
  EXPECT_NEAR(0.5 * norm, reference.cost, 1e-12 * reference.cost);
  for (int a = 0; a < p; ++a) {
    double jtr = 0.0;
    for (int k = 0; k <= p; ++k) jtr += jacobian[k * p + a] * residuals[k];
    EXPECT_NEAR(jtr, reference.jtr[free[a]], 1e-9 * (1.0 + std::abs(reference.jtr[free[a]])));
    for (int b = 0; b < p; ++b) {
      double jtj = 0.0;
      for (int k = 0; k <= p; ++k) jtj += jacobian[k * p + a] * jacobian[k * p + b];
      const double scale =
          std::sqrt(reference.jtj[free[a]][free[a]] * reference.jtj[free[b]][free[b]]);
      EXPECT_NEAR(jtj, reference.jtj[free[a]][free[b]], 1e-10 * scale);
    }
  }

  // Without a Jacobian only the cost has to be right.
  ASSERT_TRUE(cost.Evaluate(parameters, residuals.data(), nullptr));
  norm = 0.0;
  for (double r : residuals) norm += r * r;
  EXPECT_NEAR(0.5 * norm, reference.cost, 1e-12 * reference.cost);
}

TEST(SampleCostTest, SameMinimumAsPlainAutodiffFit) {
  const FitData data = NoisyData(3000, 5);
  FitOptions options;
  const FitResult streamed = FitMaterial(data, options);
  ASSERT_TRUE(streamed.converged);

  // The plain fit, started elsewhere (at the truth, not at the streamed fit's search result):
  // both must reach the same minimum.
  const ParameterPlan plan = PlanParameters(data, options);
  auto theta = MaterialToTheta(MakeMaterial(40.0));
  int iterations = 0;
  const double cost =
      FitMaterialAutodiff(data, plan, options, AutodiffFitOptions(), &theta, &iterations);
  EXPECT_NEAR(streamed.cost, cost, 1e-9 * cost);
  const auto fitted = MaterialToTheta(streamed.material);
  for (int i = 0; i < kNumParameters; ++i) {
    EXPECT_NEAR(fitted[i], theta[i], 1e-5 * (1.0 + std::abs(theta[i]))) << ParameterName(i);
  }
}

// NormalEquations' second-order term against the Hessian by central differences of the analytic
// gradient: H − JᵀJ = S over all 13 parameters (0 between ka, kd and ks, in which I is linear).
// Point lights, weights, θ off the data's minimum (so that the residuals are large), with the
// attenuation in d and in the centred d − d₀.
TEST(SampleCostTest, SecondOrderTermIsTheHessianLessJtJ) {
  const FitData data = NoisyData(20000, 10);
  const auto theta = MaterialToTheta(MakeMaterial(28.0, {1.3, 0.15, 0.04}));
  for (const double origin : {0.0, 5.25}) {
    SCOPED_TRACE("distance origin " + std::to_string(origin));
    NormalEquations at, without;
    Accumulate(data, theta.data(), origin, nullptr, true, 2, &at, /*second_order=*/true);
    Accumulate(data, theta.data(), origin, nullptr, true, 2, &without);
    const auto& s = at.second_order;
    EXPECT_EQ(without.second_order[kLogShininess][kLogShininess], 0.0);  // only where asked for
    // Not vacuous: the entries that involve the attenuation and log s are well above the
    // differences' error.
    ASSERT_GT(std::abs(s[kLogShininess][kLogShininess]),
              1e-3 * at.jtj[kLogShininess][kLogShininess]);
    ASSERT_GT(std::abs(s[kAttLinear][kAttLinear]), 1e-3 * at.jtj[kAttLinear][kAttLinear]);
    for (int b = 0; b < kNumParameters; ++b) {
      const double h = 1e-5 * (1.0 + std::abs(theta[b]));
      auto plus = theta, minus = theta;
      plus[b] += h;
      minus[b] -= h;
      NormalEquations up, down;
      Accumulate(data, plus.data(), origin, nullptr, true, 2, &up);
      Accumulate(data, minus.data(), origin, nullptr, true, 2, &down);
      for (int a = 0; a < kNumParameters; ++a) {
        const double hessian = (up.jtr[a] - down.jtr[a]) / (2.0 * h);
        const double scale = std::sqrt(at.jtj[a][a] * at.jtj[b][b]);
        EXPECT_NEAR(hessian - at.jtj[a][b], s[a][b], 1e-7 * scale)
            << ParameterName(a) << ", " << ParameterName(b);
      }
    }
  }
}

// A misfit: a sharp and a broad highlight summed, fitted with one lobe (as the DiLiGenT ball's
// highlight, which one lobe cannot follow). Gauss-Newton converges only linearly there; with
// the exact Hessian (FitOptions::exact_hessian) the fit reaches the same minimum in fewer
// iterations. Under directional lights (the attenuation held: S from the first pass) and point
// lights (the attenuation fitted: S once the residuals have turned out large).
TEST(SampleCostTest, ExactHessianReachesTheMisfitsMinimumSooner) {
  for (const bool point : {false, true}) {
    SCOPED_TRACE(point ? "point lights" : "directional lights");
    const Scene scene =
        point ? SphereScene({PointLight(1, 2, 4), PointLight(-3, 1, 3, {0.9, 0.7, 0.5})})
              : SphereScene({DirectionalLight(1, 2, 4), DirectionalLight(-3, 1, 3)});
    Material sharp = MakeMaterial(300.0, point ? Attenuation{1.0, 0.1, 0.05} : Attenuation{});
    Material broad = sharp;
    broad.ka = broad.kd = {0.0, 0.0, 0.0};
    broad.ks = {0.2, 0.25, 0.15};
    broad.shininess = 30.0;
    SynthOptions synth;
    synth.num_samples = 20000;
    synth.noise = 0.01;
    synth.seed = 11;
    SampleSet samples = Synthesize(scene, sharp, synth);
    synth.noise = 0.0;
    const SampleSet second = Synthesize(scene, broad, synth);
    ASSERT_EQ(samples.size(), second.size());
    for (size_t i = 0; i < samples.size(); ++i) {
      ASSERT_EQ(samples.position[i], second.position[i]);
      for (int c = 0; c < 3; ++c) samples.value[i][c] += second.value[i][c];
    }
    const FitData data = BuildFitData(scene, samples, ShadingModel::kBlinnPhong);
    FitOptions options;
    options.num_threads = 1;
    options.exact_hessian = false;
    const FitResult gauss_newton = FitMaterial(data, options);
    options.exact_hessian = true;
    const FitResult newton = FitMaterial(data, options);
    ASSERT_TRUE(gauss_newton.converged && newton.converged);
    EXPECT_LT(newton.iterations, gauss_newton.iterations);
    // Both stop on the function tolerance (1e-12 of the cost), so their costs agree to it.
    EXPECT_NEAR(newton.cost, gauss_newton.cost, 1e-11 * gauss_newton.cost);
    const auto a = MaterialToTheta(gauss_newton.material), b = MaterialToTheta(newton.material);
    for (int k = 0; k < kNumParameters; ++k) {
      EXPECT_NEAR(a[k], b[k], 1e-5 * (1.0 + std::abs(a[k]))) << ParameterName(k);
    }
    std::printf("misfit, %s: %d iterations (Gauss-Newton), %d (exact Hessian)\n",
                point ? "point lights" : "directional lights", gauss_newton.iterations,
                newton.iterations);
  }
}

TEST(SampleCostTest, NonFiniteCostIsRejected) {
  FitData data = NoisyData(100, 6);
  data.observed[3][1] = std::numeric_limits<double>::infinity();
  const ParameterPlan plan = PlanParameters(data, FitOptions());
  const SampleCostFunction cost(data, plan, nullptr, 1);
  std::vector<double> x(plan.FreeIndices().size(), 0.5);
  std::vector<double> residuals(x.size() + 1);
  const double* parameters[] = {x.data()};
  EXPECT_FALSE(cost.Evaluate(parameters, residuals.data(), nullptr));
}

TEST(SampleCostTest, DistanceOriginShiftsTheAttenuationPolynomial) {
  const FitData data = NoisyData(40000, 7);
  const double origin = 5.25;
  FitData shifted = data;
  for (size_t i = 0; i < shifted.size(); ++i) {
    if (!shifted.Directional(i)) shifted.distance[i] -= origin;
  }
  // A centred θ: g(d) = 1 + 0.3·(d − d₀) + 0.02·(d − d₀)² is positive over the distances.
  auto theta = MaterialToTheta(MakeMaterial(30.0, {1.0, 0.3, 0.02}));
  const ceres::HuberLoss huber(0.01);
  for (const ceres::LossFunction* loss : {static_cast<const ceres::LossFunction*>(nullptr),
                                          static_cast<const ceres::LossFunction*>(&huber)}) {
    NormalEquations with_origin, reference;
    Accumulate(data, theta.data(), origin, loss, true, 2, &with_origin);
    Accumulate(shifted, theta.data(), loss, true, 2, &reference);
    // The kernels compute d − d₀ exactly as the shifted copy holds it: the same bits.
    EXPECT_EQ(with_origin.cost, reference.cost);
    for (int a = 0; a < kNumParameters; ++a) {
      EXPECT_EQ(with_origin.jtr[a], reference.jtr[a]) << a;
      for (int b = 0; b < kNumParameters; ++b)
        EXPECT_EQ(with_origin.jtj[a][b], reference.jtj[a][b]);
    }
  }
}

TEST(SampleCostTest, PoleAmongTheDistancesIsRejected) {
  const FitData data = NoisyData(2000, 8);
  double d_min = INFINITY, d_max = 0.0;
  for (size_t i = 0; i < data.size(); ++i) {
    d_min = std::min(d_min, data.distance[i]);
    d_max = std::max(d_max, data.distance[i]);
  }
  FitOptions options;
  const ParameterPlan plan = PlanParameters(data, options);
  const std::vector<int> free = plan.FreeIndices();
  std::vector<double> residuals(free.size() + 1);
  auto evaluate = [&](const SampleCostFunction& cost, double b, double c) {
    auto theta = MaterialToTheta(MakeMaterial(30.0, {1.0, b, c}));
    std::vector<double> x;
    for (int index : free) x.push_back(theta[index]);
    const double* parameters[] = {x.data()};
    return cost.Evaluate(parameters, residuals.data(), nullptr);
  };
  const double mid = 0.5 * (d_min + d_max);
  const SampleCostFunction user(data, plan, nullptr, 1);
  EXPECT_TRUE(evaluate(user, 0.1, 0.05));
  // 1 − d/mid vanishes at mid; 1 + b·d + c·d² with its minimum, −0.5, inside the range.
  EXPECT_FALSE(evaluate(user, -1.0 / mid, 0.0));
  EXPECT_FALSE(evaluate(user, -3.0 / mid, 1.5 / (mid * mid)));
  // Negative coefficients that stay positive over the distances are valid points.
  EXPECT_TRUE(evaluate(user, -0.5 / d_max, 0.0));
  // Centred at mid: 1 + β·t has its root at t = −1/β.
  const SampleCostFunction centred(data, plan, nullptr, 1, mid);
  EXPECT_TRUE(evaluate(centred, 0.1, 0.0));
  EXPECT_FALSE(evaluate(centred, 2.0 / (mid - d_min), 0.0));
}

TEST(SampleCostTest, RobustCostStaysExactWhereTheModelWouldOvershoot) {
  // A Huber scale far below every residual: each is beyond it, where the curvature is held at
  // 1e-3·ρ', and the model's predicted decrease gᵀH⁻¹g/2 exceeds the cost itself. The residual
  // handed to Ceres must still have exactly the cost and the gradient.
  const FitData data = NoisyData(3000, 10);
  const ParameterPlan plan = PlanParameters(data, FitOptions());
  const std::vector<int> free = plan.FreeIndices();
  const int p = static_cast<int>(free.size());
  const ceres::HuberLoss huber(1e-6);
  const auto theta = MaterialToTheta(MakeMaterial(30.0, {1.0, 0.2, 0.03}));
  NormalEquations sums;
  Accumulate(data, theta.data(), &huber, true, 1, &sums);
  Eigen::MatrixXd h(p, p);
  Eigen::VectorXd g(p);
  for (int a = 0; a < p; ++a) {
    g(a) = sums.jtr[free[a]];
    for (int b = 0; b < p; ++b) h(a, b) = sums.jtj[free[a]][free[b]];
  }
  ASSERT_GT(g.dot(h.ldlt().solve(g)), 2.0 * sums.cost);  // the case this test is about

  const SampleCostFunction cost(data, plan, &huber, 1);
  std::vector<double> x;
  for (int index : free) x.push_back(theta[index]);
  std::vector<double> residuals(p + 1), jacobian((p + 1) * p);
  const double* parameters[] = {x.data()};
  double* jacobians[] = {jacobian.data()};
  ASSERT_TRUE(cost.Evaluate(parameters, residuals.data(), jacobians));
  ExpectCostAndGradient(residuals, jacobian, sums.cost, std::vector<double>(g.begin(), g.end()));
}

TEST(SampleCostTest, CachedSumsFollowTheParameters) {
  const FitData data = NoisyData(3000, 9);
  const ParameterPlan plan = PlanParameters(data, FitOptions());
  const std::vector<int> free = plan.FreeIndices();
  const int p = static_cast<int>(free.size());
  const SampleCostFunction cost(data, plan, nullptr, 1);
  auto point = [&](double s) {
    const auto theta = MaterialToTheta(MakeMaterial(s, {1.0, 0.2, 0.03}));
    std::vector<double> x;
    for (int index : free) x.push_back(theta[index]);
    return x;
  };
  const std::vector<double> x1 = point(30.0), x2 = point(35.0);
  std::vector<double> residuals(p + 1), jacobian((p + 1) * p);
  double* jacobians[] = {jacobian.data()};
  // Cost-only at x1 (filling the cache), then the Jacobian at x2, at x1, and the cost at x2.
  for (const auto& [x, with_jacobian] :
       {std::pair{x1, false}, std::pair{x2, true}, std::pair{x1, true}, std::pair{x2, false}}) {
    const double* parameters[] = {x.data()};
    ASSERT_TRUE(cost.Evaluate(parameters, residuals.data(), with_jacobian ? jacobians : nullptr));
    NormalEquations reference;
    ReferenceSums(data, cost.FullTheta(x.data()).data(), &reference);
    double norm = 0.0;
    for (double r : residuals) norm += r * r;
    EXPECT_NEAR(0.5 * norm, reference.cost, 1e-12 * reference.cost);
    if (!with_jacobian) continue;
    std::vector<double> gradient;
    for (int index : free) gradient.push_back(reference.jtr[index]);
    ExpectCostAndGradient(residuals, jacobian, reference.cost, gradient);
  }
}

// Equal to the last bit (memcmp: −0 and 0 differ).
template <typename T>
bool SameBitsOf(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

// The solve hands on the sums of its last pass where that pass was at the θ it returns (plain
// least squares, not centred): they are a pass's own at that θ to the bit, the cost is a
// cost-only pass's, and the uncertainty from them is the one from its own pass. Random trials
// (random_trial.h), the seeds printed.
TEST(SampleCostTest, SolveHandsOnTheSumsAtItsSolution) {
  const uint64_t base = testing::BaseSeed("sums at the solution");
  int tried = 0, with_sums = 0;
  for (uint64_t seed = base; tried < 30 && seed < base + 300; ++seed) {
    testing::Trial trial;
    if (!testing::MakeTrial(seed, 2000, &trial)) continue;
    ++tried;
    SCOPED_TRACE("seed " + std::to_string(seed) + ": " + trial.description);
    const FitData input = BuildFitData(trial.scene, trial.samples, trial.truth.model);
    const PreparedData prepared = PrepareFitData(input, FitOptions());
    const FitData& data = prepared.data();
    const FitOptions options = prepared.ScaledOptions(FitOptions());
    const ParameterPlan plan = PlanParameters(data, options);
    std::array<double, kNumParameters> theta = FindInitialGuess(data, plan).theta;
    FitResult result;
    result.initial_cost = NAN;
    std::optional<SumsAtTheta> sums;
    Solve(data, plan, nullptr, options, 2, &theta, &result, /*search_on_bounds=*/true, &sums);
    if (!sums) continue;  // centred, or the last pass was elsewhere: the stages sum their own
    ++with_sums;
    ASSERT_TRUE(sums->At(theta));
    NormalEquations again, cost_only;
    Accumulate(data, theta.data(), nullptr, /*with_jacobian=*/true, 1, &again);
    Accumulate(data, theta.data(), nullptr, /*with_jacobian=*/false, 3, &cost_only);
    EXPECT_TRUE(SameBitsOf(sums->sums.cost, again.cost));
    EXPECT_TRUE(SameBitsOf(sums->sums.jtj, again.jtj));
    EXPECT_TRUE(SameBitsOf(sums->sums.jtr, again.jtr));
    EXPECT_TRUE(SameBitsOf(sums->sums.cost, cost_only.cost));
    const std::vector<int> free = plan.FreeIndices();
    FitResult own, reused;
    own.uncertainty = EstimateUncertainty(data, theta.data(), free, nullptr, "none", 3, 2);
    reused.uncertainty = EstimateUncertainty(data, theta.data(), free, nullptr, "none", 3, 2,
                                             kNullDirectionRatio, true, &sums->sums);
    EXPECT_EQ(FitResultToJson(reused)["fit"]["uncertainty"],
              FitResultToJson(own)["fit"]["uncertainty"]);
    EXPECT_EQ(reused.uncertainty.standard_error, own.uncertainty.standard_error);
    EXPECT_TRUE(SameBitsOf(reused.uncertainty.residual_sigma, own.uncertainty.residual_sigma));
    EXPECT_TRUE(SameBitsOf(reused.uncertainty.condition_number, own.uncertainty.condition_number));
  }
  EXPECT_EQ(tried, 30);
  EXPECT_GT(with_sums, 5);  // most trials have a directional light: not centred, sums handed on
}

}  // namespace
}  // namespace phongfit

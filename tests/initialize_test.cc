#include "initialize.h"

#include <gtest/gtest.h>

#include <cmath>

#include "parameter_plan.h"
#include "phongfit/core/synth.h"
#include "phongfit/fit/fit_data.h"
#include "test_util.h"

namespace phongfit {
namespace {

using testing::MakeMaterial;
using testing::PointLight;
using testing::SphereScene;

// Karush-Kuhn-Tucker conditions of min ½xᵀMx − xᵀv, x ≥ 0: x ≥ 0, g = Mx − v ≥ 0, x·g = 0,
// to rounding: g is a sum of terms of size |v| + Σ|M||x|, each with relative error ~1e-16 and
// amplified by M's condition (random matrices reach ~1e4), hence 1e-11 of that size.
void ExpectKkt(const double m[3][3], const double v[3], int n, const double x[3]) {
  for (int a = 0; a < n; ++a) {
    double g = -v[a], size = std::abs(v[a]);
    for (int b = 0; b < n; ++b) {
      g += m[a][b] * x[b];
      size += std::abs(m[a][b] * x[b]);
    }
    EXPECT_GE(x[a], 0.0);
    EXPECT_GE(g, -1e-11 * size);
    if (x[a] > 0.0) EXPECT_NEAR(g, 0.0, 1e-11 * size);
  }
}

TEST(InitializeTest, NonNegativeLeastSquaresSatisfiesKkt) {
  Random random(3);
  for (int trial = 0; trial < 500; ++trial) {
    // M = AᵀA from a random 3×3 A: positive definite (almost surely).
    double a[3][3], m[3][3] = {}, v[3];
    for (auto& row : a) {
      for (double& x : row) x = 2.0 * random.Uniform() - 1.0;
    }
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        for (int k = 0; k < 3; ++k) m[i][j] += a[k][i] * a[k][j];
      }
      v[i] = 2.0 * random.Uniform() - 1.0;
    }
    const int n = 1 + trial % 3;
    double x[3];
    const double objective = SolveNonNegative3(m, v, n, x);
    ExpectKkt(m, v, n, x);
    double expected = 0.0;
    for (int i = 0; i < n; ++i) {
      expected -= x[i] * v[i];
      for (int j = 0; j < n; ++j) expected += 0.5 * x[i] * m[i][j] * x[j];
    }
    EXPECT_NEAR(objective, expected, 1e-12 * (1.0 + std::abs(expected)));
  }
}

TEST(InitializeTest, NonNegativeLeastSquaresKnownCases) {
  const double m[3][3] = {{2, 0, 0}, {0, 1, 0}, {0, 0, 4}};
  const double v[3] = {2, -1, 2};  // unconstrained: (1, −1, 0.5) → clamp the middle
  double x[3];
  SolveNonNegative3(m, v, 3, x);
  EXPECT_DOUBLE_EQ(x[0], 1.0);
  EXPECT_DOUBLE_EQ(x[1], 0.0);
  EXPECT_DOUBLE_EQ(x[2], 0.5);
  // A singular M (two identical columns) still gives a feasible optimum.
  const double singular[3][3] = {{1, 1, 0}, {1, 1, 0}, {0, 0, 1}};
  const double w[3] = {1, 1, 1};
  const double objective = SolveNonNegative3(singular, w, 3, x);
  EXPECT_NEAR(x[0] + x[1], 1.0, 1e-12);
  EXPECT_NEAR(objective, -1.0, 1e-12);
}

// The search lands within a grid step of the true shininess over five orders of magnitude, and
// the linear parameters it solves are then nearly exact.
TEST(InitializeTest, StartIsInTheRightBasinAcrossShininess) {
  const Scene scene = SphereScene({PointLight(2, 3, 4), PointLight(-4, 1, 6)});
  for (double s : {1.0, 7.0, 40.0, 300.0, 1e3, 1e4, 1e5}) {
    const Material truth = MakeMaterial(s, {1.0, 0.1, 0.05});
    SynthOptions options;
    options.num_samples = s >= 1e4 ? 200000 : 20000;
    const FitData data = BuildFitData(scene, Synthesize(scene, truth, options), truth.model);
    const ParameterPlan plan = PlanParameters(data, FitOptions());
    const InitialGuess guess = FindInitialGuess(data, plan);
    // Four grid points a decade: the best is within one step (0.25 decades) of the truth.
    EXPECT_NEAR(guess.theta[kLogShininess] / std::log(10.0), std::log10(s), 0.25) << "s = " << s;
  }
}

}  // namespace
}  // namespace phongfit

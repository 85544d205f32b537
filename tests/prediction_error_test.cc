// Tests of src/prediction_error: the three error measures on hand-computed values.
#include "phongfit/core/prediction_error.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace phongfit {
namespace {

SampleSet Observed(const std::vector<Rgb>& values) {
  SampleSet s;
  for (const Rgb& v : values) {
    s.light.push_back(0);
    s.position.push_back({0, 0, 0});
    s.normal.push_back({0, 0, 1});
    s.value.push_back(v);
  }
  return s;
}

TEST(PredictionErrorTest, HandComputedValues) {
  const SampleSet observed = Observed({{1, 1, 1}, {2, 0, 0}, {0, 0, 0}});
  const std::vector<Rgb> predicted = {{1.1, 1, 1}, {2, 0, 0.4}, {0.3, 0, 0}};
  const PredictionError e = ComputePredictionError(observed, predicted);
  EXPECT_EQ(e.samples, 3u);
  const double sum_r2 = 0.01 + 0.16 + 0.09;
  EXPECT_NEAR(e.rms, std::sqrt(sum_r2 / 9.0), 1e-15);
  EXPECT_NEAR(e.relative_rms, std::sqrt(sum_r2 / (3.0 + 4.0)), 1e-15);
  // Per-sample relative errors 0.1/√3 and 0.4/2; the black sample has none. Median of two: the
  // upper one.
  EXPECT_NEAR(e.median_relative, 0.2, 1e-15);
}

TEST(PredictionErrorTest, IncludeSelectsRowsAndNanPredictionsAreLeftOut) {
  const SampleSet observed = Observed({{1, 1, 1}, {2, 2, 2}, {3, 3, 3}});
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Rgb> predicted = {{2, 2, 2}, {2, 2, 2}, {nan, nan, nan}};
  const PredictionError all = ComputePredictionError(observed, predicted);
  EXPECT_EQ(all.samples, 2u);
  EXPECT_NEAR(all.rms, std::sqrt(3.0 / 6.0), 1e-15);
  const PredictionError second = ComputePredictionError(observed, predicted, {0, 1, 1});
  EXPECT_EQ(second.samples, 1u);
  EXPECT_EQ(second.rms, 0.0);
  EXPECT_EQ(second.relative_rms, 0.0);
}

TEST(PredictionErrorTest, ScaleInvariance) {
  // Relative errors do not change when observed and predicted are scaled together.
  const SampleSet a = Observed({{1, 2, 3}, {0.5, 0.1, 0.2}});
  const SampleSet b = Observed({{10, 20, 30}, {5, 1, 2}});
  const PredictionError ea = ComputePredictionError(a, {{1.1, 2, 2.8}, {0.4, 0.1, 0.25}});
  const PredictionError eb = ComputePredictionError(b, {{11, 20, 28}, {4, 1, 2.5}});
  EXPECT_NEAR(ea.relative_rms, eb.relative_rms, 1e-14);
  EXPECT_NEAR(ea.median_relative, eb.median_relative, 1e-14);
  EXPECT_NEAR(10.0 * ea.rms, eb.rms, 1e-13);
}

}  // namespace
}  // namespace phongfit

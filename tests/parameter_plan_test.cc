// The rules of what is fitted (fit/parameter_plan.h), each on a hand-made FitData: the gauge, the
// user's pin, one distance, the positive attenuation coefficient, the likelihood-ratio rule.
#include "parameter_plan.h"

#include <gtest/gtest.h>

#include <array>
#include <string>

#include "phongfit/core/error.h"
#include "phongfit/fit/fit_data.h"
#include "phongfit/fit/fit_options.h"

namespace phongfit {
namespace {

// Samples of one point light (unless `directional`) at the given distances, lit and near a
// highlight, in a scene with ambient light.
FitData Samples(const std::vector<double>& distances, bool directional = false) {
  FitData data;
  SampleLighting lighting;
  lighting.ambient = {0.1, 0.1, 0.1};
  data.lighting.push_back(lighting);
  data.light_directional.push_back(directional ? 1 : 0);
  for (double d : distances) {
    SampleGeometry g;
    g.n_dot_l = 0.8;
    g.spec_base = 0.9;
    g.distance = d;
    g.directional = directional;
    data.Add(g, 0, {0.5, 0.5, 0.5}, 1.0);
  }
  return data;
}

std::string Reason(const ParameterPlan& plan, int index) {
  for (const auto& [k, why] : plan.fixed) {
    if (k == index) return why;
  }
  return "";
}

TEST(ParameterPlanTest, NoSamplesIsAnInputError) {
  const FitData empty = Samples({});
  EXPECT_THROW(CheckHasSamples(empty), InputError);
  EXPECT_THROW(PlanParameters(empty, FitOptions()), InputError);
}

TEST(ParameterPlanTest, TheGaugeHoldsTheConstantAttenuationAtOne) {
  const ParameterPlan plan = PlanParameters(Samples({2.0, 3.0, 4.0}), FitOptions());
  EXPECT_FALSE(plan.free[kAttConstant]);
  EXPECT_EQ(plan.theta[kAttConstant], 1.0);
  EXPECT_NE(Reason(plan, kAttConstant).find("FitOptions::fixed"), std::string::npos);
  EXPECT_TRUE(plan.free[kAttLinear] && plan.free[kAttQuadratic]);
  EXPECT_TRUE(plan.scale_pinned);
}

TEST(ParameterPlanTest, AUserHoldAtANonZeroValuePinsTheScale) {
  FitOptions options;
  options.fixed[kAttConstant] = 0.0;
  options.fixed[kAttQuadratic] = 1.0;
  const ParameterPlan plan = PlanParameters(Samples({2.0, 3.0, 4.0}), options);
  EXPECT_EQ(Reason(plan, kAttConstant), "fixed by FitOptions::fixed");
  EXPECT_TRUE(plan.free[kAttLinear]);
  EXPECT_TRUE(plan.scale_pinned);
}

TEST(ParameterPlanTest, AHoldAtZeroAlonePinsNothing) {
  FitOptions options;
  options.fixed[kAttConstant] = 0.0;
  const ParameterPlan plan = PlanParameters(Samples({2.0, 3.0, 4.0}), options);
  EXPECT_FALSE(plan.scale_pinned);
}

TEST(ParameterPlanTest, OneDistanceKeepsOnePositiveCoefficient) {
  FitOptions options;
  options.fixed[kAttConstant] = 0.0;
  options.fixed[kAttLinear] = 0.0;  // the gauge then holds nothing, and c must stay positive
  const ParameterPlan plan = PlanParameters(Samples({3.0, 3.0, 3.0}), options);
  EXPECT_FALSE(plan.free[kAttQuadratic]);
  EXPECT_EQ(plan.theta[kAttQuadratic], 1.0);
  EXPECT_TRUE(AttenuationKeptPositive(plan, -1));
}

TEST(ParameterPlanTest, DirectionalLightsHoldEveryAttenuationCoefficient) {
  const ParameterPlan plan =
      PlanParameters(Samples({0.0, 0.0}, /*directional=*/true), FitOptions());
  for (int k = kAttConstant; k <= kAttQuadratic; ++k) EXPECT_FALSE(plan.free[k]);
  EXPECT_EQ(plan.theta[kAttConstant], 1.0);
}

TEST(ParameterPlanTest, AttenuationKeptPositiveCountsHeldAndStartValues) {
  ParameterPlan plan;
  plan.free.fill(true);
  EXPECT_FALSE(AttenuationKeptPositive(plan, -1));
  std::array<double, kNumParameters> start{};
  start[kAttLinear] = 0.5;
  EXPECT_TRUE(AttenuationKeptPositive(plan, -1, &start));
  EXPECT_FALSE(AttenuationKeptPositive(plan, kAttLinear, &start));  // the one excepted
  plan.Fix(kAttConstant, 1.0, "");
  EXPECT_TRUE(AttenuationKeptPositive(plan, kAttLinear));
  EXPECT_FALSE(AttenuationKeptPositive(plan, kAttConstant));
}

TEST(ParameterPlanTest, FixKeepsTheFirstReasonAndReleaseRemovesIt) {
  ParameterPlan plan;
  plan.free.fill(true);
  plan.Fix(kKd, 0.5, "first");
  plan.Fix(kKd, 0.7, "second");
  EXPECT_EQ(plan.theta[kKd], 0.5);
  EXPECT_EQ(Reason(plan, kKd), "first");
  plan.Release(kKd);
  EXPECT_TRUE(plan.free[kKd]);
  EXPECT_TRUE(plan.fixed.empty());
  EXPECT_EQ(plan.FreeIndices().size(), static_cast<size_t>(kNumParameters));
}

TEST(ParameterPlanTest, HoldRejectedIsTheLikelihoodRatioTest) {
  // 2Δcost against kHoldRejected·σ̂².
  EXPECT_TRUE(HoldRejected(10.0 + 0.5 * kHoldRejected + 0.01, 10.0, 1.0));
  EXPECT_FALSE(HoldRejected(10.0 + 0.5 * kHoldRejected - 0.01, 10.0, 1.0));
  EXPECT_FALSE(HoldRejected(9.0, 10.0, 0.0));  // a lower cost with the hold
  EXPECT_TRUE(HoldRejected(10.0 + 1e-9, 10.0, 0.0));
}

TEST(ParameterPlanTest, TiedChannelsCopyChannelZero) {
  ParameterPlan plan;
  plan.free.fill(true);
  plan.Fix(kKa, 0.2, "held");
  TieChannels(&plan);
  EXPECT_FALSE(plan.free[kKa + 1]);
  EXPECT_EQ(plan.theta[kKa + 2], 0.2);
  EXPECT_EQ(Reason(plan, kKa + 1), "held");
  EXPECT_FALSE(plan.free[kKd + 1]);  // a copy of kd.r, not a hold with a reason
  EXPECT_EQ(Reason(plan, kKd + 1), "");
  std::array<double, kNumParameters> theta{};
  theta[kKd] = 0.6;
  CopyTiedChannels(&theta);
  EXPECT_EQ(theta[kKd + 1], 0.6);
  EXPECT_EQ(theta[kKd + 2], 0.6);
}

}  // namespace
}  // namespace phongfit

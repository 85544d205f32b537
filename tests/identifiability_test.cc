// What the fit leaves out before it starts: uninformative samples, tied channels, missing light,
// invisible highlights and attenuation coefficients the distances cannot separate.
#include "identifiability.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "phongfit/core/error.h"
#include "phongfit/core/shading.h"
#include "phongfit/core/synth.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_data.h"
#include "random_trial.h"
#include "test_util.h"

namespace phongfit {
namespace {

using testing::DirectionalLight;
using testing::ExpectSameData;
using testing::MakeMaterial;
using testing::PointLight;
using testing::SphereScene;
using testing::SynthFitData;

const std::string* ReasonFixed(const FitResult& result, int index) {
  for (const auto& [i, why] : result.fixed) {
    if (i == index) return &why;
  }
  return nullptr;
}

Material Grey(Material m) {
  m.ka = {0.1, 0.1, 0.1};
  m.kd = {0.5, 0.5, 0.5};
  m.ks = {0.4, 0.4, 0.4};
  return m;
}

TEST(IdentifiabilityTest, GreyInputIsFittedAsOneChannel) {
  const Scene scene = SphereScene({PointLight(2, 3, 4)}, {0.2, 0.2, 0.2});
  const Material truth = Grey(MakeMaterial(40.0));
  const FitData data = SynthFitData(scene, truth, 4000);
  ASSERT_TRUE(ChannelsAreTied(data, FitOptions()));
  const FitResult result = FitMaterial(data, FitOptions());
  ASSERT_TRUE(result.usable) << result.UnusableReason();
  ASSERT_EQ(result.skipped.size(), 1u);
  EXPECT_EQ(result.skipped[0].first, "channels g, b");
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(result.material.kd[c], 0.5, 1e-7);
    EXPECT_NEAR(result.material.ks[c], 0.4, 1e-7);
    EXPECT_NEAR(result.material.ka[c], 0.1, 1e-7);
  }
  EXPECT_NEAR(result.material.shininess, 40.0, 40.0 * 1e-7);
  // Only the gauge is fixed: the copies are not "fixed".
  ASSERT_EQ(result.fixed.size(), 1u);
  EXPECT_EQ(result.fixed[0].first, kAttConstant);
  // The objective is the three-channel one: it equals an untied evaluation (≈ 0 here), and the
  // degrees of freedom count one residual a sample.
  EXPECT_EQ(result.uncertainty.residuals, data.size());
  const nlohmann::json json = FitResultToJson(result);
  EXPECT_TRUE(json["fit"]["skipped"].contains("channels g, b"));
  EXPECT_TRUE(json["fit"]["uncertainty"]["standard_error"].contains("kd.b"));
}

TEST(IdentifiabilityTest, TiedCostEqualsUntiedCost) {
  // With noise, the tied fit's cost and rmse are those of the three-channel objective.
  const Scene scene = SphereScene({DirectionalLight(2, 3, 4)}, {0.2, 0.2, 0.2});
  const Material truth = Grey(MakeMaterial(20.0, {1.0, 0.0, 0.0}));
  SynthOptions synth;
  synth.num_samples = 3000;
  synth.noise = 0.01;
  SampleSet samples = Synthesize(scene, truth, synth);
  for (Rgb& v : samples.value) v[1] = v[2] = v[0];  // a grey camera
  const FitData data = BuildFitData(scene, samples, truth.model);
  const FitResult tied = FitMaterial(data, FitOptions());
  ASSERT_TRUE(tied.usable);
  ASSERT_EQ(tied.skipped.size(), 1u);
  // The same problem, untied by a colour the fit cannot use (a fixed ka.g equal to the others is
  // still tied; an unequal channel of the light is not): compare against a manual evaluation.
  double sum = 0.0;
  for (size_t i = 0; i < data.size(); ++i) {
    const SampleLighting& lighting = data.lighting[data.light[i]];
    SampleGeometry g;
    g.n_dot_l = data.n_dot_l[i];
    g.spec_base = data.spec_base[i];
    g.directional = true;
    const Rgb predicted = Shade(tied.material, g, lighting);
    for (int c = 0; c < 3; ++c) sum += std::pow(predicted[c] - data.observed[i][c], 2);
  }
  EXPECT_NEAR(tied.cost, 0.5 * sum, 1e-9 * sum);
  EXPECT_NEAR(tied.rmse, std::sqrt(sum / (3.0 * data.size())), 1e-9);
}

TEST(IdentifiabilityTest, ColouredLightOrPerChannelFixPreventsTying) {
  const Scene grey = SphereScene({PointLight(2, 3, 4)}, {0.2, 0.2, 0.2});
  const FitData data = SynthFitData(grey, Grey(MakeMaterial(40.0)), 500);
  FitOptions options;
  options.fixed[kKa] = 0.1;  // ka.r only
  EXPECT_FALSE(ChannelsAreTied(data, options));
  options.fixed[kKa + 1] = options.fixed[kKa + 2] = 0.1;
  EXPECT_TRUE(ChannelsAreTied(data, options));
  const Scene coloured = SphereScene({PointLight(2, 3, 4, {1.0, 0.9, 0.8})}, {0.2, 0.2, 0.2});
  EXPECT_FALSE(
      ChannelsAreTied(SynthFitData(coloured, Grey(MakeMaterial(40.0)), 500), FitOptions()));
}

TEST(IdentifiabilityTest, SamplesLitFromBehindWithoutAmbientAreDropped) {
  const Scene scene = SphereScene({DirectionalLight(1, 1, 2)}, {0.0, 0.0, 0.0});
  Material truth = MakeMaterial(40.0, {1.0, 0.0, 0.0});
  truth.ka = {0.0, 0.0, 0.0};
  FitData data = SynthFitData(scene, truth, 2000);
  SampleGeometry behind;  // N·L ≤ 0: ComputeGeometry gives zeros
  for (int i = 0; i < 300; ++i) data.Add(behind, 0, {0.01, 0.02, 0.03}, 1.0);
  const FitResult result = FitMaterial(data, FitOptions());
  ASSERT_TRUE(result.usable) << result.UnusableReason();
  EXPECT_EQ(result.samples, 2000u);
  ASSERT_EQ(result.skipped.size(), 1u);
  EXPECT_EQ(result.skipped[0].first, "samples");
  EXPECT_NE(result.skipped[0].second.find("300"), std::string::npos);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(result.material.kd[c], truth.kd[c], 1e-7);
}

TEST(IdentifiabilityTest, OnlySamplesLitFromBehindIsAnError) {
  FitData data;
  data.lighting.push_back(SampleLighting{});
  data.light_directional.push_back(1);
  for (int i = 0; i < 10; ++i) data.Add(SampleGeometry{}, 0, {0.1, 0.1, 0.1}, 1.0);
  try {
    FitMaterial(data, FitOptions());
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no sample carries information"), std::string::npos);
  }
}

TEST(IdentifiabilityTest, UnlitSamplesWithAmbientFitOnlyKa) {
  FitData data;
  SampleLighting lighting;
  lighting.ambient = {0.5, 0.4, 0.3};
  data.lighting.push_back(lighting);
  data.light_directional.push_back(1);
  for (int i = 0; i < 10; ++i) data.Add(SampleGeometry{}, 0, {0.1, 0.08, 0.06}, 1.0);
  const FitResult result = FitMaterial(data, FitOptions());
  ASSERT_TRUE(result.usable) << result.UnusableReason();
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(result.material.ka[c], 0.2, 1e-12);
  ASSERT_NE(ReasonFixed(result, kKd), nullptr);
  EXPECT_NE(ReasonFixed(result, kKd)->find("no sample is lit"), std::string::npos);
  EXPECT_NE(ReasonFixed(result, kLogShininess), nullptr);
}

TEST(IdentifiabilityTest, LowSpecularBaseFixesKsAndShininess) {
  // Phong, viewer far from every mirror direction: R·V ≤ 5e-4 at every sample.
  FitData data;
  data.model = ShadingModel::kPhong;
  SampleLighting lighting;
  data.lighting.push_back(lighting);
  data.light_directional.push_back(1);
  for (int i = 0; i < 200; ++i) {
    SampleGeometry g;
    g.n_dot_l = 0.1 + 0.004 * i;
    g.spec_base = 5e-4 * i / 200.0;
    const double v = 0.6 * g.n_dot_l + 0.3 * std::pow(g.spec_base, 20.0);
    data.Add(g, 0, {v, v, v}, 1.0);
  }
  const FitResult result = FitMaterial(data, FitOptions());
  ASSERT_TRUE(result.usable) << result.UnusableReason();
  ASSERT_NE(ReasonFixed(result, kKs), nullptr);
  EXPECT_NE(ReasonFixed(result, kKs)->find("no sample is near a highlight"), std::string::npos);
  EXPECT_NE(ReasonFixed(result, kLogShininess), nullptr);
  EXPECT_EQ(result.material.ks[0], 0.0);
  EXPECT_NEAR(result.material.kd[0], 0.6, 1e-9);
}

TEST(IdentifiabilityTest, MissingLightColourFixesItsTerm) {
  Light light = PointLight(2, 3, 4);
  light.specular = {1.0, 0.0, 1.0};  // no specular green
  light.diffuse = {0.0, 1.0, 1.0};   // no diffuse red
  const Scene scene = SphereScene({light}, {0.1, 0.1, 0.1});
  const FitResult result = FitMaterial(SynthFitData(scene, MakeMaterial(40.0), 4000), FitOptions());
  ASSERT_NE(ReasonFixed(result, kKs + 1), nullptr);
  EXPECT_NE(ReasonFixed(result, kKs + 1)->find("Is = 0"), std::string::npos);
  ASSERT_NE(ReasonFixed(result, kKd + 0), nullptr);
  EXPECT_NE(ReasonFixed(result, kKd + 0)->find("Id = 0"), std::string::npos);
  EXPECT_TRUE(result.usable) << result.UnusableReason();
}

// A sphere of radius 1 seen by a light at distance D: the relative spread of d is ~1/D.
FitData FarLight(double distance, const Material& truth) {
  const Scene scene = SphereScene({PointLight(0.3 * distance, 0.4 * distance, 0.866 * distance)});
  return SynthFitData(scene, truth, 4000);
}

TEST(IdentifiabilityTest, NarrowDistanceRangeFixesQuadraticAttenuation) {
  // Light at 100 radii: d spans 99 … 100 (±0.5%). With kd's scale, f_att over that range has two
  // measurable shapes (level and slope), not three: the start's JᵀJ has a null direction
  // (λ/λ_max ~ 2e-13 < 1e-12), so one of b and c is held at 0: c, which the truth lacks (the search
  // fits the samples better without c than without b); b is still measured.
  const double d = 100.0;
  const FitData data = FarLight(d, MakeMaterial(40.0, {1.0, 1.0 / d, 0.0}));
  const FitResult result = FitMaterial(data, FitOptions());
  ASSERT_TRUE(result.usable) << result.UnusableReason();
  const std::string* why = ReasonFixed(result, kAttQuadratic);
  ASSERT_NE(why, nullptr);
  EXPECT_NE(why->find("cannot separate"), std::string::npos) << *why;
  EXPECT_EQ(result.material.attenuation.quadratic, 0.0);
  EXPECT_EQ(ReasonFixed(result, kAttLinear), nullptr) << *ReasonFixed(result, kAttLinear);
  // Noise-free: b to the accuracy the conditioning allows (κ ~ 3e7, so ~1e-8 of 1e-16·κ).
  EXPECT_NEAR(result.material.attenuation.linear, 1.0 / d, 1e-6 / d);
}

TEST(IdentifiabilityTest, NarrowDistanceRangeFixesTheCoefficientTheTruthLacks) {
  // A light 19.3 radii away (d over ±2.6%), the fall-off in c and none in b, 2.7% noise: the
  // start cannot separate a, b and c, but the samples clearly prefer c to b. b is held (holding c
  // by rule, as before, costs 2Δcost ≈ 270 σ̂², measured).
  const double d = 19.3;
  const Scene scene = SphereScene({PointLight(0.3 * d, 0.4 * d, 0.866 * d)});
  const FitData data =
      SynthFitData(scene, MakeMaterial(30.0, {1.0, 0.0, 0.036}), 13000, 0.027, /*seed=*/1);
  const FitResult result = FitMaterial(data, FitOptions());
  ASSERT_TRUE(result.usable) << result.UnusableReason();
  const std::string* why = ReasonFixed(result, kAttLinear);
  ASSERT_NE(why, nullptr);
  EXPECT_NE(why->find("cannot separate"), std::string::npos) << *why;
  EXPECT_EQ(ReasonFixed(result, kAttQuadratic), nullptr) << *ReasonFixed(result, kAttQuadratic);
  FitOptions without_c;
  without_c.fixed = {{kAttConstant, 1.0}, {kAttQuadratic, 0.0}};
  const double sigma = result.uncertainty.residual_sigma;
  EXPECT_LT(result.cost, FitMaterial(data, without_c).cost - sigma * sigma);
}

TEST(IdentifiabilityTest, VeryNarrowDistanceRangeFixesBothCoefficients) {
  // At 1e5 radii (±5e-6) even the slope is a null direction (λ/λ_max ~ 1e-13): only the gauge's
  // a remains, and kd, ks absorb the constant 1/(1 + b·d) of the truth. Under noise (here 1e-4
  // relative, far above the slope's 5e-6 effect) the samples cannot reject the holds.
  const double d = 1e5;
  const Material truth = MakeMaterial(40.0, {1.0, 1.0 / d, 0.0});
  const Scene scene = SphereScene({PointLight(0.3 * d, 0.4 * d, 0.866 * d)});
  const FitResult result = FitMaterial(SynthFitData(scene, truth, 4000, 1e-4), FitOptions());
  ASSERT_NE(ReasonFixed(result, kAttLinear), nullptr);
  ASSERT_NE(ReasonFixed(result, kAttQuadratic), nullptr);
  ASSERT_TRUE(result.usable) << result.UnusableReason();
  // f_att ≈ 1/2 over the range: the fitted kd is half the truth's, to the spread of f (±5e-6)
  // and the noise (1e-4 over 4000 samples).
  EXPECT_NEAR(result.material.kd[0], 0.5 * truth.kd[0], 1e-4 * truth.kd[0]);
}

TEST(IdentifiabilityTest, VeryNarrowDistanceRangeOnExactDataSaysTheSlopeIsNotDetermined) {
  // The same on exact data: there the samples reject holding b at 0 (its slope of 5e-6 is far
  // above their rounding), so b is freed, and freed it trades with kd and ks along a direction
  // double precision does not resolve: the fit says so instead of returning the held answer.
  const double d = 1e5;
  const Material truth = MakeMaterial(40.0, {1.0, 1.0 / d, 0.0});
  const FitResult result = FitMaterial(FarLight(d, truth), FitOptions());
  EXPECT_FALSE(result.usable);
  bool named = false;
  for (const auto& [index, why] : result.unconstrained) named = named || index == kAttLinear;
  EXPECT_TRUE(named) << result.UnusableReason();
}

TEST(IdentifiabilityTest, WideDistanceRangeKeepsEveryCoefficient) {
  const FitData data = FarLight(5.0, MakeMaterial(40.0, {1.0, 0.1, 0.05}));
  const FitResult result = FitMaterial(data, FitOptions());
  EXPECT_EQ(ReasonFixed(result, kAttLinear), nullptr);
  EXPECT_EQ(ReasonFixed(result, kAttQuadratic), nullptr);
}

// The fit data of a random trial (random_trial.h: lights and weights of any scale, ambient light
// or none, so samples dropped or not), made grey (one channel fitted) where `grey`.
FitData TrialData(const testing::Trial& trial, bool grey) {
  FitData data = BuildFitData(trial.scene, trial.samples, trial.truth.model);
  if (grey) {
    for (SampleLighting& l : data.lighting) {
      for (Rgb* rgb : {&l.ambient, &l.diffuse, &l.specular}) (*rgb)[1] = (*rgb)[2] = (*rgb)[0];
    }
    for (Rgb& v : data.observed) v[1] = v[2] = v[0];
  }
  return data;
}

// A fit given its data to keep prepares them in place: the same rows, units and verdicts as the
// copy, to the bit, and the same fit.
TEST(IdentifiabilityTest, PreparedInPlaceIsTheCopyToTheBit) {
  const uint64_t base = testing::BaseSeed("prepared in place");
  int compared = 0, reduced = 0;
  for (uint64_t seed = base; compared < 40 && seed < base + 400; ++seed) {
    testing::Trial trial;
    if (!testing::MakeTrial(seed, 2000, &trial)) continue;
    const bool grey = compared % 4 == 3;
    SCOPED_TRACE("seed " + std::to_string(seed) + (grey ? " (grey)" : "") + ": " +
                 trial.description);
    const FitData data = TrialData(trial, grey);
    const PreparedData copy = PrepareFitData(data, FitOptions());
    FitData owned = data;
    const PreparedData in_place = PrepareFitData(std::move(owned), FitOptions());
    ExpectSameData(in_place.data(), copy.data());
    EXPECT_EQ(in_place.tied(), copy.tied());
    EXPECT_EQ(in_place.skipped(), copy.skipped());
    EXPECT_EQ(in_place.warnings(), copy.warnings());
    EXPECT_EQ(in_place.value_scale(), copy.value_scale());
    EXPECT_EQ(in_place.distance_scale(), copy.distance_scale());
    EXPECT_EQ(in_place.weight_scale(), copy.weight_scale());
    reduced += &copy.data() != &data;  // rows dropped, units changed or channels tied
    if (compared % 8 == 0) {
      // The whole fit, for a few (a fit costs more than the preparation).
      const FitResult kept = FitMaterial(FitData(data), FitOptions());
      nlohmann::json a = FitResultToJson(kept),
                     b = FitResultToJson(FitMaterial(data, FitOptions()));
      a["fit"].erase("seconds");
      b["fit"].erase("seconds");
      EXPECT_EQ(a, b);
    }
    ++compared;
  }
  EXPECT_EQ(compared, 40);
  EXPECT_GT(reduced, 10);  // the in-place path changed the rows in many
}

}  // namespace
}  // namespace phongfit

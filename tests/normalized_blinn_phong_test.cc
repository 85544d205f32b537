#include "phongfit/core/normalized_blinn_phong.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <glm/geometric.hpp>

#include "file_util.h"
#include "phongfit/core/export.h"
#include "phongfit/core/json_util.h"
#include "phongfit/core/material_io.h"
#include "phongfit/core/samples.h"
#include "phongfit/core/shading_models.h"
#include "process_util.h"

namespace phongfit {
namespace {

Material Example() {
  Material m;
  m.model = ShadingModel::kNormalizedBlinnPhong;
  m.ka = {0.2, 0.15, 0.1};
  m.kd = {0.6, 0.4, 0.3};
  m.ks = {0.5, 0.5, 0.45};
  m.shininess = 40.0;
  m.attenuation = {1.0, 0.1, 0.05};
  return m;
}

// The descriptor's Shade against the equation worked by hand: N = z, L at 60° from N in the xz
// plane, V = N, so H is at 30° and N·H = cos 30°; a point light at d = 2.
TEST(NormalizedBlinnPhongTest, ShadeMatchesHandComputation) {
  const glm::dvec3 n(0, 0, 1), v(0, 0, 1);
  const glm::dvec3 l(std::sin(M_PI / 3), 0.0, std::cos(M_PI / 3));
  const SampleGeometry g = ComputeGeometry(ShadingModel::kNormalizedBlinnPhong, n, l, v, 2.0,
                                           /*directional=*/false);
  EXPECT_NEAR(g.n_dot_l, 0.5, 1e-15);
  EXPECT_NEAR(g.spec_base, std::cos(M_PI / 6), 1e-15);
  const SampleLighting lighting{{0.1, 0.2, 0.3}, {1.0, 0.8, 0.6}, {0.9, 0.7, 0.5}};
  const Material m = Example();
  const double f_att = 1.0 / (1.0 + 0.1 * 2.0 + 0.05 * 4.0);  // 1/1.4
  const double lobe = (40.0 + 8.0) / (8.0 * M_PI) * std::pow(std::cos(M_PI / 6), 40.0);
  const Rgb rgb = Shade(m, g, lighting);
  for (int c = 0; c < 3; ++c) {
    const double expected =
        m.ka[c] * lighting.ambient[c] +
        f_att * (m.kd[c] * lighting.diffuse[c] * 0.5 + m.ks[c] * lighting.specular[c] * lobe);
    EXPECT_NEAR(rgb[c], expected, 1e-15 * expected) << "channel " << c;
  }
}

// At a fixed s the model is Blinn-Phong with ks·(s + 8)/(8π): the export's folding is exact.
TEST(NormalizedBlinnPhongTest, EqualsBlinnPhongWithScaledKs) {
  const Material m = Example();
  const Material plain = NormalizedBlinnPhongModel::ToBlinnPhong(m);
  EXPECT_EQ(plain.model, ShadingModel::kBlinnPhong);
  const SampleLighting lighting{{0.1, 0.1, 0.1}, {1, 1, 1}, {1, 1, 1}};
  for (int i = 0; i < 50; ++i) {
    const double t = 1.5 * i / 49.0;
    const glm::dvec3 l(std::sin(t), 0.0, std::cos(t));
    const SampleGeometry g =
        ComputeGeometry(m.model, {0, 0, 1}, l, glm::normalize(glm::dvec3(-0.2, 0, 1)), 3.0, false);
    const Rgb a = Shade(m, g, lighting), b = Shade(plain, g, lighting);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(a[c], b[c], 1e-14 * std::max(1.0, a[c]));
  }
}

// The point of the normalisation: the lobe's energy, ∫ (s+8)/(8π)·(N·H)^s·cos θ_l dω over the
// hemisphere of light directions (V = N), stays within a factor ~1.3 from s = 1 to 1e3, where
// the plain lobe's falls by a factor of ~100.
TEST(NormalizedBlinnPhongTest, LobeEnergyNearlyIndependentOfShininess) {
  auto energy = [](double s, bool normalised) {
    constexpr int kSteps = 4000;
    double sum = 0.0;
    for (int k = 0; k < kSteps; ++k) {
      const double theta = (k + 0.5) * (M_PI / 2) / kSteps;  // L at θ from N, V = N: N·H = cos θ/2
      const double lobe = std::pow(std::cos(theta / 2), s) *
                          (normalised ? NormalizedBlinnPhongModel::Normalisation(s) : 1.0);
      sum += lobe * std::cos(theta) * std::sin(theta) * 2.0 * M_PI * (M_PI / 2) / kSteps;
    }
    return sum;
  };
  const double low = energy(1.0, true), high = energy(1e3, true);
  EXPECT_LT(std::max(low, high) / std::min(low, high), 1.3);
  EXPECT_GT(energy(1.0, false) / energy(1e3, false), 50.0);
}

TEST(NormalizedBlinnPhongTest, NameInFilesAndDescriptorAgree) {
  EXPECT_EQ(ParseShadingModel("normalized-blinn-phong"), ShadingModel::kNormalizedBlinnPhong);
  EXPECT_EQ(ToString(ShadingModel::kNormalizedBlinnPhong), "normalized-blinn-phong");
  const Material back = MaterialFromJson(MaterialToJson(Example()), "m.json");
  EXPECT_EQ(back.model, ShadingModel::kNormalizedBlinnPhong);
  EXPECT_FALSE(NormalizedBlinnPhongModel::kHasFastKernel);
}

TEST(NormalizedBlinnPhongTest, MtlExportFoldsTheNormalisationIntoKs) {
  Material m = Example();
  m.attenuation = {};  // nothing else to warn about
  const ExportResult mtl = ExportMtl(m, ExportOptions());
  const Material plain = NormalizedBlinnPhongModel::ToBlinnPhong(m);
  const size_t at = mtl.text.find("\nKs ");
  ASSERT_NE(at, std::string::npos) << mtl.text;
  Rgb ks{};
  ASSERT_EQ(std::sscanf(mtl.text.c_str() + at, "\nKs %lf %lf %lf", &ks[0], &ks[1], &ks[2]), 3);
  EXPECT_EQ(ks, plain.ks);  // written as the shortest decimal that reads back exactly
  EXPECT_NE(mtl.text.find("folded into the specular colour"), std::string::npos) << mtl.text;
  EXPECT_NE(mtl.text.find("normalized-blinn-phong material"), std::string::npos) << mtl.text;
  EXPECT_NE(mtl.text.find("Ns 40\n"), std::string::npos) << mtl.text;
  EXPECT_TRUE(mtl.warnings.empty());
}

// End to end through the command line: synth and render produce the model from its material
// file, fit --model recovers it, the output and the MTL export name it.
TEST(NormalizedBlinnPhongTest, CommandLineRoundTrip) {
  const testing::ScratchDir dir;
  Material truth = Example();
  nlohmann::json material = MaterialToJson(truth);
  WriteFileAtomically(dir / "truth.json",
                      [&](std::ostream& out) { out << material.dump(2) << "\n"; });
  const std::string scene = PHONGFIT_SOURCE_DIR "/data/example/scene.json";
  testing::RunResult run = testing::RunPhongfitShell(
      dir.path(),
      "synth --scene " + scene + " -m truth.json -n 4000 --noise 0 --seed 2 -o samples.csv");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  run = testing::RunPhongfitShell(
      dir.path(),
      "render --scene " + scene + " -m truth.json --samples samples.csv -o rendered.csv");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const SampleSet synthesized = ReadSamplesCsv(dir / "samples.csv", 2);
  const SampleSet rendered = ReadSamplesCsv(dir / "rendered.csv", 2);
  ASSERT_EQ(rendered.size(), synthesized.size());
  for (size_t i = 0; i < rendered.size(); ++i) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(rendered.value[i][c], synthesized.value[i][c], 1e-12) << "row " << i;
    }
  }
  run = testing::RunPhongfitShell(dir.path(),
                                  "fit " + scene +
                                      " --samples samples.csv --model normalized-blinn-phong -o "
                                      "fit.json --export mtl -q");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json fit = ParseJsonFile(dir / "fit.json");
  EXPECT_EQ(fit["model"], "normalized-blinn-phong");
  EXPECT_EQ(fit["fit"]["options"]["model"], "normalized-blinn-phong");
  const Material fitted = MaterialFromJson(fit, "fit.json");
  EXPECT_NEAR(fitted.shininess, truth.shininess, 1e-6 * truth.shininess);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(fitted.ks[c], truth.ks[c], 1e-6 * truth.ks[c]);
  EXPECT_NE(ReadTextFile(dir / "fit.mtl").find("folded into the specular colour"),
            std::string::npos);
  // A name no descriptor has is refused as usage (exit 2), naming the choices.
  run = testing::RunPhongfitShell(dir.path(),
                                  "fit " + scene + " --samples samples.csv --model ward -o x.json");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("normalized-blinn-phong"), std::string::npos) << run.err;
}

}  // namespace
}  // namespace phongfit

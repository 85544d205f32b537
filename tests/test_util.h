// Helpers shared by the tests: small scenes and materials built in code.
#ifndef PHONGFIT_TESTS_TEST_UTIL_H_
#define PHONGFIT_TESTS_TEST_UTIL_H_

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "phongfit/core/model.h"
#include "phongfit/core/scene.h"
#include "phongfit/core/synth.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_data.h"
#include "phongfit/image/image_io.h"

namespace phongfit::testing {

// The path of every null in `j` (a NaN or Inf the writer replaced, fit_report.cc): a result's
// JSON should have none.
inline void FindNulls(const nlohmann::json& j, const std::string& path,
                      std::vector<std::string>* out) {
  if (j.is_null()) out->push_back(path);
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it)
      FindNulls(it.value(), path + "." + it.key(), out);
  } else if (j.is_array()) {
    for (size_t i = 0; i < j.size(); ++i)
      FindNulls(j[i], path + "[" + std::to_string(i) + "]", out);
  }
}

inline void ExpectNoNull(const nlohmann::json& j) {
  std::vector<std::string> nulls;
  FindNulls(j, "", &nulls);
  for (const std::string& path : nulls) ADD_FAILURE() << path << " is null";
}

// Equal to the last bit (memcmp: -0 and 0 differ), as a round trip or a second path must be.
template <typename T, typename A, typename B>
bool SameBits(const std::vector<T, A>& a, const std::vector<T, B>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

// Two fit data sets equal to the last bit, row by row and light by light.
inline void ExpectSameData(const FitData& a, const FitData& b) {
  EXPECT_TRUE(SameBits(a.n_dot_l, b.n_dot_l));
  EXPECT_TRUE(SameBits(a.spec_base, b.spec_base));
  EXPECT_TRUE(SameBits(a.log_spec, b.log_spec));
  EXPECT_TRUE(SameBits(a.distance, b.distance));
  EXPECT_TRUE(SameBits(a.light, b.light));
  EXPECT_TRUE(SameBits(a.observed, b.observed));
  EXPECT_TRUE(SameBits(a.weight, b.weight));
  EXPECT_EQ(a.dropped, b.dropped);
  EXPECT_EQ(a.model, b.model);
  EXPECT_TRUE(SameBits(a.light_directional, b.light_directional));
  EXPECT_TRUE(SameBits(a.lighting, b.lighting));
}

inline Light PointLight(double x, double y, double z, Rgb colour = {1.0, 1.0, 1.0}) {
  Light light;
  light.position = {x, y, z, 1.0};
  light.diffuse = colour;
  light.specular = colour;
  return light;
}

inline Light DirectionalLight(double x, double y, double z, Rgb colour = {1.0, 1.0, 1.0}) {
  Light light = PointLight(x, y, z, colour);
  light.position.w = 0.0;
  return light;
}

// A unit sphere at the origin seen from (0, 0, 5).
inline Scene SphereScene(std::vector<Light> lights, Rgb ambient = {0.1, 0.1, 0.1}) {
  Scene scene;
  scene.ambient = ambient;
  scene.lights = std::move(lights);
  scene.viewer.position = {0.0, 0.0, 5.0, 1.0};
  scene.sphere = SphereGeometry{};
  return scene;
}

// Samples built by hand (FitData::Add) under one directional light of white colour and the given
// ambient light.
inline FitData DirectionalLightData(Rgb ambient) {
  FitData data;
  SampleLighting lighting;
  lighting.ambient = ambient;
  data.lighting.push_back(lighting);
  data.light_directional.push_back(1);
  return data;
}

// Every parameter of `fitted` within `rel` of `truth`'s, relative (the constant attenuation is
// the gauge, 1 in both).
inline void ExpectMaterialNear(const Material& truth, const Material& fitted, double rel) {
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(fitted.ka[c], truth.ka[c], rel * truth.ka[c]) << "ka " << c;
    EXPECT_NEAR(fitted.kd[c], truth.kd[c], rel * truth.kd[c]) << "kd " << c;
    EXPECT_NEAR(fitted.ks[c], truth.ks[c], rel * truth.ks[c]) << "ks " << c;
  }
  EXPECT_NEAR(fitted.shininess, truth.shininess, rel * truth.shininess);
  EXPECT_NEAR(fitted.attenuation.linear, truth.attenuation.linear, rel * truth.attenuation.linear);
  EXPECT_NEAR(fitted.attenuation.quadratic, truth.attenuation.quadratic,
              rel * truth.attenuation.quadratic);
}

inline Material MakeMaterial(double shininess, Attenuation att = {1.0, 0.1, 0.05},
                             ShadingModel model = ShadingModel::kBlinnPhong) {
  Material m;
  m.model = model;
  m.ka = {0.2, 0.15, 0.1};
  m.kd = {0.6, 0.4, 0.3};
  m.ks = {0.5, 0.5, 0.45};
  m.shininess = shininess;
  m.attenuation = att;
  return m;
}

// n samples of `truth` in `scene` as the fit sees them, with `noise` (relative by default; 0:
// exact values).
inline FitData SynthFitData(const Scene& scene, const Material& truth, size_t n, double noise = 0.0,
                            uint64_t seed = 1, NoiseMode mode = NoiseMode::kRelative) {
  SynthOptions options;
  options.num_samples = n;
  options.noise = noise;
  options.noise_mode = mode;
  options.seed = seed;
  return BuildFitData(scene, Synthesize(scene, truth, options), truth.model);
}

// Writes a DiLiGenT folder of one view lit from the camera in `dir` (created, emptied first):
// its text files and a 64×64 mask.png, true where `mask(row, col)`. Not the view itself: the
// import reads only the text files, the mask and the normals.
inline void WriteDiligentFolder(const std::filesystem::path& dir,
                                const std::function<bool(int row, int col)>& mask) {
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "filenames.txt") << "001.png\n";
  std::ofstream(dir / "light_directions.txt") << "0 0 1\n";
  std::ofstream(dir / "light_intensities.txt") << "1 1 1\n";
  ImageRgb image;
  image.Resize(64, 64);
  for (int row = 0; row < 64; ++row) {
    for (int col = 0; col < 64; ++col) {
      if (!mask(row, col)) continue;
      float* p = image.Pixel(static_cast<size_t>(row) * 64 + col);
      p[0] = p[1] = p[2] = 1.0f;
    }
  }
  WriteIntegerImage(dir / "mask.png", image, 8);
}

// How often the 95% interval θ̂ ± 1.96·SE covers the truth over noisy replicates of one scene.
struct Coverage {
  std::map<int, int> covered, seen;  // θ index → replicates covering / giving a standard error
  int pooled_covered = 0, pooled_seen = 0;
  int replicates = 0, converged = 0, available = 0;
  int relative_noise = 0;  // replicates whose noise model was found relative
  int usable = 0;

  double Pooled() const { return pooled_seen > 0 ? double(pooled_covered) / pooled_seen : 0.0; }
};

// Fits `replicates` data sets of n samples of `truth` with `noise` (`mode`), seeds first_seed,
// first_seed + 1, …, and counts the intervals of the parameters given a standard error.
inline Coverage MeasureCoverage(const Scene& scene, const Material& truth, size_t n, double noise,
                                NoiseMode mode, const FitOptions& options, int replicates,
                                uint64_t first_seed) {
  Coverage coverage;
  coverage.replicates = replicates;
  const auto theta = MaterialToTheta(truth);
  for (int r = 0; r < replicates; ++r) {
    const FitData data = SynthFitData(scene, truth, n, noise, first_seed + r, mode);
    const FitResult result = FitMaterial(data, options);
    coverage.converged += result.converged;
    coverage.available += result.uncertainty.available;
    coverage.relative_noise += result.uncertainty.noise_model == "relative";
    coverage.usable += result.usable;
    const auto fitted = MaterialToTheta(result.material);
    for (const auto& [index, se] : result.uncertainty.standard_error) {
      const bool in = std::abs(fitted[index] - theta[index]) <= 1.96 * se;
      coverage.covered[index] += in;
      ++coverage.seen[index];
      coverage.pooled_covered += in;
      ++coverage.pooled_seen;
    }
  }
  return coverage;
}

}  // namespace phongfit::testing

#endif  // PHONGFIT_TESTS_TEST_UTIL_H_

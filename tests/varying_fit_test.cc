// The per-pixel fit (include/phongfit/fit/varying_fit.h): kd per pixel, the rest shared, on image
// sets built by hand: a grid of pixels on a sphere seen from above, each pixel lit by every light,
// its kd from a pattern.
#include "phongfit/fit/varying_fit.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <glm/geometric.hpp>
#include <limits>
#include <map>
#include <numeric>
#include <random>

#include "phong_kernel.h"
#include "phongfit/core/error.h"
#include "phongfit/core/shading.h"
#include "test_util.h"
#include "two_unknown_nnls.h"
#include "varying/pixel_index.h"
#include "varying/projection.h"

namespace phongfit {
namespace {

using testing::MakeMaterial;
using testing::PointLight;
using testing::SphereScene;

struct PixelSet {
  SampleSet samples;
  std::vector<int32_t> pixel;
  std::vector<Rgb> kd;            // per pixel (width·height), the truth
  std::vector<Rgb> ks;            // likewise, where ks varies
  std::vector<double> shininess;  // likewise, where the shininess varies
  int width = 0, height = 0;
};

using PixelPattern = std::function<Rgb(int, int)>;
using ShininessPattern = std::function<double(int, int)>;

// A width × height grid over the sphere's upper cap (pixels beyond radius 0.95 have no sample),
// every pixel once under each light, with kd from `pattern`, ks from `ks_pattern` (if given) and
// the rest of `truth`, and the shininess from `s_pattern` (if given, with ks_pattern). Values are
// ShadeRgb's, assembled from the model's linearity in kd and ks: I = I(kd = ks = 0) +
// Σ_c kd_c·∂I/∂kd_c + ks_c·∂I/∂ks_c, each part rendered by the library (RenderSamples; ∂I/∂ks once
// per shininess the pattern takes).
PixelSet MakePixelSet(const Scene& scene, const Material& truth, int width, int height,
                      const PixelPattern& pattern, const PixelPattern& ks_pattern = nullptr,
                      const ShininessPattern& s_pattern = nullptr) {
  PixelSet out;
  out.width = width;
  out.height = height;
  out.kd.assign(static_cast<size_t>(width) * height, Rgb{0.0, 0.0, 0.0});
  if (ks_pattern) out.ks.assign(out.kd.size(), Rgb{0.0, 0.0, 0.0});
  if (s_pattern) out.shininess.assign(out.kd.size(), truth.shininess);
  SampleSet& s = out.samples;
  for (size_t l = 0; l < scene.lights.size(); ++l) {
    for (int y = 0; y < height; ++y) {
      for (int x = 0; x < width; ++x) {
        const double u = 2.0 * (x + 0.5) / width - 1.0, v = 2.0 * (y + 0.5) / height - 1.0;
        if (u * u + v * v > 0.95 * 0.95) continue;
        const glm::dvec3 p(u, v, std::sqrt(1.0 - u * u - v * v));
        const int32_t id = y * width + x;
        out.kd[id] = pattern(x, y);
        if (ks_pattern) out.ks[id] = ks_pattern(x, y);
        if (s_pattern) out.shininess[id] = s_pattern(x, y);
        s.light.push_back(static_cast<int32_t>(l));
        s.position.push_back(p);
        s.normal.push_back(p);
        s.value.push_back({0.0, 0.0, 0.0});
        out.pixel.push_back(id);
      }
    }
  }
  Material rest = truth;
  rest.kd = {0.0, 0.0, 0.0};
  Material diffuse = truth;
  diffuse.ka = diffuse.ks = {0.0, 0.0, 0.0};
  diffuse.kd = {1.0, 1.0, 1.0};
  SampleSet lambert = s;
  SampleSet specular = s;
  if (ks_pattern) rest.ks = {0.0, 0.0, 0.0};
  RenderSamples(scene, rest, &s);
  RenderSamples(scene, diffuse, &lambert);
  Material highlight = diffuse;
  highlight.kd = {0.0, 0.0, 0.0};
  highlight.ks = {1.0, 1.0, 1.0};
  if (ks_pattern && !s_pattern) RenderSamples(scene, highlight, &specular);
  std::map<double, SampleSet> lobes;  // ∂I/∂ks at each shininess of the pattern
  for (double shininess : out.shininess) {
    if (lobes.count(shininess)) continue;
    highlight.shininess = shininess;
    RenderSamples(scene, highlight, &(lobes[shininess] = s));
  }
  for (size_t i = 0; i < s.size(); ++i) {
    const SampleSet& lobe = s_pattern ? lobes[out.shininess[out.pixel[i]]] : specular;
    for (int c = 0; c < 3; ++c) {
      s.value[i][c] += out.kd[out.pixel[i]][c] * lambert.value[i][c];
      if (ks_pattern) s.value[i][c] += out.ks[out.pixel[i]][c] * lobe.value[i][c];
    }
  }
  return out;
}

Scene ThreeLights() {
  return SphereScene({PointLight(2, 3, 4), PointLight(-4, 1, 6, {0.9, 0.7, 0.5}),
                      PointLight(1, -3, 5, {0.6, 0.8, 1.0}), PointLight(0, 0.5, 7)});
}

// A checker of two colours and a smooth ramp: kd varies in every channel.
Rgb Pattern(int x, int y) {
  const bool odd = ((x / 4) + (y / 4)) % 2 == 1;
  const double ramp = 0.1 + 0.8 * x / 40.0;
  return odd ? Rgb{0.7, 0.2 + 0.3 * ramp, 0.1} : Rgb{0.15, 0.5, 0.3 + 0.5 * ramp};
}

VaryingFitResult Fit(const Scene& scene, const PixelSet& set, FitOptions options = {},
                     bool vary_ks = false, double shrink = 0.0) {
  options.num_threads = 2;
  const PixelFitData data = BuildPixelFitData(scene, set.samples, set.pixel, set.width, set.height,
                                              ShadingModel::kBlinnPhong);
  VaryingParameters vary;
  vary.kd = true;
  vary.ks = vary_ks;
  vary.shrink = shrink;
  return FitVaryingMaterial(data, options, vary);
}

VaryingFitResult FitKdKs(const Scene& scene, const PixelSet& set, FitOptions options = {}) {
  return Fit(scene, set, options, true);
}

// --vary kd,ks,shininess.
VaryingFitResult FitLobes(const Scene& scene, const PixelSet& set, FitOptions options = {}) {
  options.num_threads = 2;
  const PixelFitData data = BuildPixelFitData(scene, set.samples, set.pixel, set.width, set.height,
                                              ShadingModel::kBlinnPhong);
  VaryingParameters vary;
  vary.kd = vary.ks = vary.shininess = true;
  return FitVaryingMaterial(data, options, vary);
}

double RelativeError(double fitted, double truth) {
  return std::abs(fitted - truth) / std::max(std::abs(truth), 1e-300);
}

// Every shared parameter of `fit` (ka, ks, s, b, c; a is the gauge) to 1e-6 of `truth`.
void ExpectSharedRecovered(const VaryingFitResult& fit, const Material& truth) {
  for (int c = 0; c < 3; ++c) {
    EXPECT_LT(RelativeError(fit.material.ka[c], truth.ka[c]), 1e-6) << c;
    EXPECT_LT(RelativeError(fit.material.ks[c], truth.ks[c]), 1e-6) << c;
  }
  EXPECT_LT(RelativeError(fit.material.shininess, truth.shininess), 1e-6);
  EXPECT_LT(RelativeError(fit.material.attenuation.linear, truth.attenuation.linear), 1e-6);
  EXPECT_LT(RelativeError(fit.material.attenuation.quadratic, truth.attenuation.quadratic), 1e-6);
}

// The per-pixel build writes each row straight to where a stable sort by light puts it
// (PlacesInLightOrder): its data are BuildFitData's of the same rows, bit for bit, and each row
// keeps its own pixel, on any number of threads. The rows are shuffled, so that the light order is
// not the rows' order, and some have weight 0 (dropped, as BuildFitData drops them).
TEST(PixelFitData, RowsInStableLightOrderKeepTheirPixels) {
  const Scene scene = ThreeLights();
  const PixelSet set = MakePixelSet(scene, MakeMaterial(40.0), 16, 16, Pattern);
  const unsigned seed = std::random_device{}();
  std::printf("seed %u\n", seed);
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  std::vector<size_t> order(set.samples.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::shuffle(order.begin(), order.end(), rng);
  SampleSet rows;
  std::vector<int32_t> pixel;
  for (size_t i : order) {
    rows.light.push_back(set.samples.light[i]);
    rows.position.push_back(set.samples.position[i]);
    rows.normal.push_back(set.samples.normal[i]);
    rows.value.push_back(set.samples.value[i]);
    rows.weight.push_back(rng() % 7 == 0 ? 0.0 : 0.5 + (rng() % 100) / 100.0);
    pixel.push_back(set.pixel[i]);
  }
  // The usable rows in a stable order by light: the pixels the data must carry.
  std::vector<size_t> kept;
  for (size_t i = 0; i < rows.size(); ++i) {
    if (rows.weight[i] != 0.0) kept.push_back(i);
  }
  std::stable_sort(kept.begin(), kept.end(),
                   [&](size_t a, size_t b) { return rows.light[a] < rows.light[b]; });
  const FitData expected = BuildFitData(scene, rows, ShadingModel::kBlinnPhong, 1);
  ASSERT_EQ(expected.size(), kept.size());
  for (int threads : {1, 2, 3}) {
    SCOPED_TRACE(std::to_string(threads) + " threads");
    const PixelFitData built =
        BuildPixelFitData(scene, rows, pixel, 16, 16, ShadingModel::kBlinnPhong, threads);
    const FitData& data = built.data;
    ASSERT_EQ(data.size(), kept.size());
    ASSERT_EQ(built.pixel.size(), kept.size());
    EXPECT_EQ(data.dropped, expected.dropped);
    for (size_t k = 0; k < kept.size(); ++k) {
      ASSERT_EQ(built.pixel[k], pixel[kept[k]]) << "row " << k;
      ASSERT_EQ(data.light[k], expected.light[k]) << "row " << k;
      // Bits, not values: every term as BuildFitData computes it.
      ASSERT_EQ(std::memcmp(&data.n_dot_l[k], &expected.n_dot_l[k], 8), 0) << "row " << k;
      ASSERT_EQ(std::memcmp(&data.spec_base[k], &expected.spec_base[k], 8), 0) << "row " << k;
      ASSERT_EQ(std::memcmp(&data.log_spec[k], &expected.log_spec[k], 8), 0) << "row " << k;
      ASSERT_EQ(std::memcmp(&data.distance[k], &expected.distance[k], 8), 0) << "row " << k;
      ASSERT_EQ(std::memcmp(&data.observed[k], &expected.observed[k], sizeof(Rgb)), 0) << k;
      ASSERT_EQ(std::memcmp(&data.weight[k], &expected.weight[k], 8), 0) << "row " << k;
    }
  }
}

TEST(VaryingFit, RecoversEveryPixelOnExactData) {
  const Scene scene = ThreeLights();
  const Material truth = MakeMaterial(40.0);
  const PixelSet set = MakePixelSet(scene, truth, 40, 40, Pattern);
  const VaryingFitResult fit = Fit(scene, set);
  ASSERT_TRUE(fit.usable) << fit.unusable_reason;
  EXPECT_GT(fit.pixels_fitted, 1000u);
  EXPECT_EQ(fit.pixels_fitted, fit.pixels);
  // The uniform fit cannot explain a checker: the per-pixel one must do far better.
  EXPECT_LT(fit.cost, 1e-12 * fit.uniform_cost);
  EXPECT_EQ(fit.uniform.cost, fit.uniform_cost);  // 1444 pixels × 4 lights: no subset
  double worst = 0.0;
  for (size_t p = 0; p < set.kd.size(); ++p) {
    if (!fit.maps.fitted[p]) continue;
    for (int c = 0; c < 3; ++c)
      worst = std::max(worst, RelativeError(fit.maps.kd[p][c], set.kd[p][c]));
  }
  EXPECT_LT(worst, 1e-6);
  ExpectSharedRecovered(fit, truth);
}

// The standard errors are the joint problem's Gauss-Newton ones: σ̂²·(JᵀJ)⁻¹ over every kd (and
// own ks) of every pixel and the shared parameters at once, which the fit never forms. Here it
// is formed, densely, from the analytic partials (phong_kernel.h), and inverted. With shrinkage
// (fit.vary.shrink = λ > 0) the pixels' errors are those of JᵀJ + P, P the prior's weight on each
// pixel's value, λ·Σ(w·d²)²/Σw·d² per channel over the rows of every pixel with such a value (d
// its partial), added to its diagonal here; the shared parameters' reported errors are then the
// fit's without the prior (θ is fitted so), and are not compared.
void ExpectJointStandardErrors(const Scene& scene, const PixelSet& set,
                               const VaryingFitResult& fit) {
  ASSERT_TRUE(fit.usable) << fit.unusable_reason;
  const bool vary_ks = fit.vary.ks;
  // The joint parameters: kd (and ks) per (pixel, channel), then the free shared ones.
  std::vector<int> shared;
  for (int i = 0; i < kNumParameters; ++i) {
    if (i >= kKd && i < kKd + 3) continue;
    bool held = false;
    for (const auto& entry : fit.fixed) held = held || entry.first == i;
    if (!held) shared.push_back(i);
  }
  const PixelFitData data = BuildPixelFitData(scene, set.samples, set.pixel, set.width, set.height,
                                              ShadingModel::kBlinnPhong);
  auto own_ks = [&](size_t p) { return (fit.maps.fitted[p] & MaterialMaps::kFittedKs) != 0; };
  // A pixel's own s has the column after its ks (its log s: the fit's unknown).
  auto own_s = [&](size_t p) { return (fit.maps.fitted[p] & MaterialMaps::kFittedShininess) != 0; };
  std::vector<int> column_of_pixel(set.kd.size(), -1);
  int columns = 0;
  for (size_t p = 0; p < set.kd.size(); ++p) {
    if (fit.maps.fitted[p]) {
      column_of_pixel[p] = columns, columns += (own_ks(p) ? 6 : 3) + (own_s(p) ? 1 : 0);
    }
  }
  const int first_shared = columns;
  columns += static_cast<int>(shared.size());
  Eigen::MatrixXd jtj = Eigen::MatrixXd::Zero(columns, columns);
  // Per pixel column Σ w·d², and per channel of kd (0–2) and ks (3–5) Σ w·d² and Σ (w·d²)², for
  // the prior's weight.
  std::vector<double> information(columns, 0.0);
  double channel_information[6] = {}, channel_information2[6] = {};
  for (size_t i = 0; i < data.data.size(); ++i) {
    const int32_t p = data.pixel[i];
    double theta[kNumParameters];
    const Material m = fit.maps.At(fit.material, p);
    for (int c = 0; c < 3; ++c) {
      theta[kKa + c] = m.ka[c];
      theta[kKd + c] = m.kd[c];
      theta[kKs + c] = m.ks[c];
    }
    theta[kLogShininess] = std::log(m.shininess);
    theta[kAttConstant] = fit.material.attenuation.constant;
    theta[kAttLinear] = fit.material.attenuation.linear;
    theta[kAttQuadratic] = fit.material.attenuation.quadratic;
    double rgb[3];
    ChannelPartials partials[3];
    const FitData& d = data.data;
    ShadeRgbWithPartials(theta, m.shininess, d.n_dot_l[i], d.spec_base[i], d.log_spec[i],
                         d.distance[i], d.Directional(i), d.lighting[d.light[i]], rgb, partials);
    for (int c = 0; c < 3; ++c) {
      Eigen::VectorXd row = Eigen::VectorXd::Zero(columns);
      // A pixel no sample lights (a thin one, ShrunkKdIsTheClosedForm) has no column of its own:
      // its rows inform only the shared parameters (its kd's partial is 0).
      const bool fitted = column_of_pixel[p] >= 0;
      if (fitted) row(column_of_pixel[p] + c) = partials[c].d[1];
      if (fitted && own_ks(p)) row(column_of_pixel[p] + 3 + c) = partials[c].d[2];
      if (fitted && own_s(p)) row(column_of_pixel[p] + 6) = partials[c].d[3];
      const int channel_index[7] = {kKa + c,      kKd + c,    kKs + c,      kLogShininess,
                                    kAttConstant, kAttLinear, kAttQuadratic};
      for (size_t k = 0; k < shared.size(); ++k) {
        for (int j = 0; j < 7; ++j) {
          if (j == 2 && own_ks(p)) continue;  // the pixel's own ks, not the shared one
          if (j == 3 && own_s(p)) continue;   // and its own s
          if (channel_index[j] == shared[k]) row(first_shared + k) = partials[c].d[j];
        }
      }
      jtj += row * row.transpose();
      if (!fitted) continue;
      for (int j = 0; j < (own_ks(p) ? 6 : 3); ++j) {
        const int k = column_of_pixel[p] + j;
        const double wd2 = data.data.Weight(i) * row(k) * row(k);
        information[k] += wd2;
        channel_information[j] += wd2;
        channel_information2[j] += wd2 * wd2;
      }
    }
  }
  for (size_t p = 0; p < set.kd.size(); ++p) {
    if (column_of_pixel[p] < 0) continue;
    for (int j = 0; j < (own_ks(p) ? 6 : 3); ++j) {
      const int k = column_of_pixel[p] + j;
      if (information[k] > 0.0) {
        jtj(k, k) += fit.vary.shrink * channel_information2[j] / channel_information[j];
      }
    }
  }
  const Eigen::MatrixXd covariance = fit.residual_sigma * fit.residual_sigma * jtj.inverse();
  size_t own = 0, own_lobes = 0;
  for (size_t p = 0; p < set.kd.size(); ++p) {
    if (!fit.maps.fitted[p]) continue;
    for (int c = 0; c < 3; ++c) {
      const double dense = std::sqrt(covariance(column_of_pixel[p] + c, column_of_pixel[p] + c));
      EXPECT_LT(RelativeError(fit.maps.kd_standard_error[p][c], dense), 1e-6) << p << " " << c;
      if (!own_ks(p)) continue;
      const int k = column_of_pixel[p] + 3 + c;
      EXPECT_LT(RelativeError(fit.maps.ks_standard_error[p][c], std::sqrt(covariance(k, k))), 1e-6)
          << p << " " << c;
    }
    own += own_ks(p);
    if (!own_s(p)) continue;
    // σ(s) = s·σ(log s).
    const int k = column_of_pixel[p] + 6;
    EXPECT_LT(RelativeError(fit.maps.shininess_standard_error[p],
                            fit.maps.shininess[p] * std::sqrt(covariance(k, k))),
              1e-6)
        << p;
    ++own_lobes;
  }
  if (fit.vary.shininess) EXPECT_GT(own_lobes, 5u);
  if (vary_ks) EXPECT_GT(own, 10u);
  if (fit.vary.shrink > 0.0) return;
  for (size_t k = 0; k < shared.size(); ++k) {
    double dense = std::sqrt(covariance(first_shared + k, first_shared + k));
    if (shared[k] == kLogShininess) dense *= fit.material.shininess;
    EXPECT_LT(RelativeError(fit.standard_error[shared[k]], dense), 1e-6)
        << ParameterName(shared[k]);
  }
}

// Gaussian noise of standard deviation `sigma` on every value, from a printed seed; each Draw
// continues the stream.
class Noise {
 public:
  Noise(uint64_t seed, double sigma) : rng_(seed), normal_(0.0, sigma) {
    std::printf("seed %llu\n", static_cast<unsigned long long>(seed));
  }
  PixelSet Draw(PixelSet set) {
    for (Rgb& v : set.samples.value) {
      for (double& x : v) x += normal_(rng_);
    }
    return set;
  }

 private:
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_;
};

TEST(VaryingFit, StandardErrorsAreThoseOfTheJointProblem) {
  const Scene scene = ThreeLights();
  const Material truth = MakeMaterial(40.0);
  const PixelSet set = Noise(20261215, 0.005).Draw(MakePixelSet(scene, truth, 8, 8, Pattern));
  ExpectJointStandardErrors(scene, set, Fit(scene, set));
}

// Over repeated noise draws, each pixel's kd lies within 1.96 standard errors of the truth 95% of
// the time. (Within one draw the pixels share the shared parameters' error, so coverage is
// counted over draws.)
TEST(VaryingFit, PixelErrorsMatchTheirStandardErrors) {
  // Lights at distances 2 to 9, so that the noise leaves a, b, c well apart (at 5 to 7, as in
  // ThreeLights, some draws wander along the valley where a = 1 no longer pins the scale, and
  // are rightly not usable).
  const Scene scene = SphereScene({PointLight(1.5, 0.5, 1.5), PointLight(-4, 1, 6, {0.9, 0.7, 0.5}),
                                   PointLight(1, -3, 3, {0.6, 0.8, 1.0}), PointLight(0, 0.5, 9)});
  // Broad highlights on a 12 × 12 grid: every draw determines s (with s = 40 on 8 × 8 a few
  // draws saw too little of the highlights and were, rightly, not usable).
  const Material truth = MakeMaterial(15.0);
  const PixelSet exact = MakePixelSet(scene, truth, 12, 12, Pattern);
  Noise noise(1215, 0.005);
  size_t inside = 0, total = 0;
  for (int draw = 0; draw < 100; ++draw) {
    const PixelSet set = noise.Draw(exact);
    const VaryingFitResult fit = Fit(scene, set);
    ASSERT_TRUE(fit.usable) << draw << ": " << fit.unusable_reason << " s "
                            << fit.material.shininess << " ks " << fit.material.ks[0] << " b "
                            << fit.material.attenuation.linear << " c "
                            << fit.material.attenuation.quadratic << " it " << fit.iterations << " "
                            << fit.termination << " uniform s " << fit.uniform.material.shininess;
    for (size_t p = 0; p < set.kd.size(); ++p) {
      if (!fit.maps.fitted[p]) continue;
      for (int c = 0; c < 3; ++c) {
        ++total;
        if (std::abs(fit.maps.kd[p][c] - set.kd[p][c]) < 1.96 * fit.maps.kd_standard_error[p][c]) {
          ++inside;
        }
      }
    }
  }
  const double coverage = static_cast<double>(inside) / total;
  std::printf("coverage %.4f of %zu\n", coverage, total);
  // The draws' shared errors make the count vary more than a binomial's: ±3% holds it at about
  // 4σ of what 100 draws of a design like this one show.
  EXPECT_GT(coverage, 0.92);
  EXPECT_LT(coverage, 0.98);
}

// Pixels that no light reaches keep the shared kd and are marked as not fitted.
TEST(VaryingFit, UnlitPixelsAreNotInvented) {
  // Both lights low on the +x side: the -x edge of the cap faces away from them.
  const Scene scene = SphereScene({PointLight(6, 0, 0.5), PointLight(5, 2, 0.3)});
  const Material truth = MakeMaterial(20.0);
  const PixelSet set = MakePixelSet(scene, truth, 30, 30, Pattern);
  const VaryingFitResult fit = Fit(scene, set);
  ASSERT_GT(fit.pixels, fit.pixels_fitted);
  size_t unlit = 0;
  for (size_t p = 0; p < set.kd.size(); ++p) {
    if (fit.maps.fitted[p]) continue;
    ++unlit;
    for (int c = 0; c < 3; ++c) {
      EXPECT_EQ(fit.maps.kd[p][c], fit.material.kd[c]);
      EXPECT_EQ(fit.maps.kd_standard_error[p][c], 0.0);
    }
  }
  EXPECT_GT(unlit, 0u);
  bool warned = false;
  for (const std::string& w : fit.warnings)
    warned = warned || w.find("no lit sample") != std::string::npos;
  EXPECT_TRUE(warned);
}

// A pixel lit only by a light without a diffuse blue part has no kd.b of its own: it is not
// called fitted (issue 28, item 9: such pixels were marked fitted with the shared kd.b and a
// standard error of 0), and the fit counts them. Every pixel it calls fitted is exact.
TEST(VaryingFit, AChannelNoLightReachesIsNotCalledFitted) {
  // The +x side of the cap faces the yellow light alone (N·L of the white ones ≤ 0 there); the
  // rest sees two white lights, which measure kd.b and ks.b.
  const Scene scene = SphereScene(
      {PointLight(6, 0, 3, {1.0, 1.0, 0.0}), PointLight(-6, 0, 3), PointLight(-4, 3, 4)});
  const Material truth = MakeMaterial(20.0);
  const PixelSet set = MakePixelSet(scene, truth, 24, 24, [](int x, int y) {
    return Rgb{0.3 + 0.02 * x, 0.5, 0.9 - 0.01 * y};
  });
  const VaryingFitResult fit = Fit(scene, set);
  ASSERT_TRUE(fit.usable) << fit.unusable_reason;
  EXPECT_GT(fit.pixels_partly_lit, 0u);
  EXPECT_EQ(fit.pixels_fitted + fit.pixels_partly_lit + fit.pixels_unlit + fit.pixels_lone_lit,
            fit.pixels);
  size_t fitted = 0;
  for (size_t p = 0; p < set.kd.size(); ++p) {
    if (!(fit.maps.fitted[p] & MaterialMaps::kFittedKd)) continue;
    ++fitted;
    for (int c = 0; c < 3; ++c) {
      EXPECT_LT(RelativeError(fit.maps.kd[p][c], set.kd[p][c]), 1e-6) << p << " " << c;
    }
  }
  EXPECT_EQ(fitted, fit.pixels_fitted);
  bool warned = false;
  for (const std::string& w : fit.warnings) {
    warned = warned || w.find(std::to_string(fit.pixels_partly_lit) +
                              " pixels are lit in some channels only") != std::string::npos;
  }
  EXPECT_TRUE(warned);
}

// Where every pixel's kd rests on one lit sample and no highlight is measured (ks = 0, one light),
// the fit says so and counts only the pixels without a lit sample as such (issue 28, item 14:
// "64 pixels' kd rest on one lit sample" beside "64 of 64 pixels have no lit sample").
TEST(VaryingFit, LoneLitPixelsAreNotCalledUnlit) {
  const Scene scene = SphereScene({PointLight(6, 0, 1)});
  Material truth = MakeMaterial(20.0);
  truth.ks = {0.0, 0.0, 0.0};
  const PixelSet set = MakePixelSet(scene, truth, 16, 16, Pattern);
  const VaryingFitResult fit = Fit(scene, set);
  // The pixels whose one sample the light does not reach.
  size_t unlit = 0;
  for (size_t i = 0; i < set.samples.size(); ++i) {
    SampleGeometry g;
    if (ComputeSampleGeometry(scene, set.samples, i, ShadingModel::kBlinnPhong, &g) &&
        !(g.n_dot_l > 0.0)) {
      ++unlit;
    }
  }
  ASSERT_GT(unlit, 0u);
  ASSERT_GT(fit.pixels_lone_lit, 0u);
  EXPECT_EQ(fit.pixels_unlit, unlit);
  EXPECT_EQ(fit.pixels_lone_lit + fit.pixels_unlit + fit.pixels_fitted + fit.pixels_partly_lit,
            fit.pixels);
  for (const std::string& w : fit.warnings) {
    if (w.find("have no lit sample") == std::string::npos) continue;
    EXPECT_EQ(w.rfind(std::to_string(unlit) + " of " + std::to_string(fit.pixels) + " pixels", 0),
              0u)
        << w;
  }
}

// Lights K times brighter give kd and ks K times smaller, to rounding (the answer has no units).
TEST(VaryingFit, ScalingTheLightsScalesTheMaps) {
  const Material truth = MakeMaterial(40.0);
  Scene scene = ThreeLights();
  PixelSet set = MakePixelSet(scene, truth, 24, 24, Pattern);
  const VaryingFitResult base = Fit(scene, set);
  ASSERT_TRUE(base.usable) << base.unusable_reason;
  for (double k : {1e-6, 1e6}) {
    Scene scaled = scene;
    for (Light& light : scaled.lights) {
      for (int c = 0; c < 3; ++c) light.diffuse[c] *= k, light.specular[c] *= k;
    }
    scaled.ambient = {scene.ambient[0] * k, scene.ambient[1] * k, scene.ambient[2] * k};
    const VaryingFitResult fit = Fit(scaled, set);
    ASSERT_TRUE(fit.usable) << k << ": " << fit.unusable_reason;
    for (size_t p = 0; p < set.kd.size(); ++p) {
      if (!base.maps.fitted[p]) continue;
      for (int c = 0; c < 3; ++c) {
        EXPECT_LT(RelativeError(fit.maps.kd[p][c] * k, base.maps.kd[p][c]), 1e-9) << k;
      }
    }
    for (int c = 0; c < 3; ++c) {
      EXPECT_LT(RelativeError(fit.material.ks[c] * k, base.material.ks[c]), 1e-9) << k;
    }
    EXPECT_LT(RelativeError(fit.material.shininess, base.material.shininess), 1e-9) << k;
  }
}

// 24 point lights in three rings of 8 around the view axis (15°, 40° and 65° from it, at
// distances 4 to 6), so that much of the cap shows its highlight under several of them; their
// colours differ, so that kd and ks separate in every channel.
Scene RingLights() {
  std::vector<Light> lights;
  const Rgb colours[3] = {{1.0, 1.0, 1.0}, {0.9, 0.7, 0.5}, {0.6, 0.8, 1.0}};
  for (int ring = 0; ring < 3; ++ring) {
    const double polar = (15.0 + 25.0 * ring) * M_PI / 180.0, r = 4.0 + ring;
    for (int k = 0; k < 8; ++k) {
      const double azimuth = (k + 0.5 * ring) * M_PI / 4.0;
      lights.push_back(PointLight(r * std::sin(polar) * std::cos(azimuth),
                                  r * std::sin(polar) * std::sin(azimuth), r * std::cos(polar),
                                  colours[(k + ring) % 3]));
    }
  }
  return SphereScene(lights);
}

// Per pixel: whether at least 3 of its samples show its highlight, the lobe (N·H)^s at least 0.1
// of its peak (the rule varying_fit.h documents for a pixel to fit its own ks), from the samples'
// geometry.
std::vector<int> HighlightSamples(const Scene& scene, const PixelSet& set, double shininess) {
  std::vector<int> count(set.kd.size(), 0);
  const SampleSet& s = set.samples;
  const glm::dvec3 viewer(scene.viewer.position);
  for (size_t i = 0; i < s.size(); ++i) {
    const glm::dvec3 light(scene.lights[s.light[i]].position);
    const glm::dvec3 n = s.normal[i], l = glm::normalize(light - s.position[i]),
                     v = glm::normalize(viewer - s.position[i]);
    if (!(glm::dot(n, l) > 0.0)) continue;
    const double n_dot_h = std::max(glm::dot(n, glm::normalize(l + v)), 0.0);
    if (std::pow(n_dot_h, shininess) >= 0.1) ++count[set.pixel[i]];
  }
  return count;
}

std::vector<uint8_t> PixelsShowingHighlight(const Scene& scene, const PixelSet& set,
                                            double shininess) {
  const std::vector<int> count = HighlightSamples(scene, set, shininess);
  std::vector<uint8_t> shows(count.size());
  for (size_t p = 0; p < count.size(); ++p) shows[p] = count[p] >= 3;
  return shows;
}

// kd and ks per pixel on exact data: the pixels that show their highlight in 3 samples get a
// checker ks, the others the shared one; every pixel's kd and ks, and the shared parameters,
// come back to 1e-6, and the pixels without a highlight keep the shared ks and are marked.
// The relative error or, where the truth is 0 (on its bound), the absolute error in units of
// 1e-6 (so that the round trip's 1e-6 asks for |fitted| < 1e-12 there).
double RoundTripError(double fitted, double truth) {
  return truth == 0.0 ? std::abs(fitted) / 1e-6 : RelativeError(fitted, truth);
}

// Exact data from `kd_pattern` and, on the pixels that show their highlight in 3 samples, ks from
// `own_ks` (the shared ks elsewhere): every kd and ks, and the shared parameters, come back to
// 1e-6, and the pixels without a highlight keep the shared ks and are marked. Returns how many
// fitted values are exactly 0 (held on their bound).
size_t ExpectKdKsRoundTrip(const PixelPattern& kd_pattern, const PixelPattern& own_ks) {
  const Scene scene = RingLights();
  const Material truth = MakeMaterial(10.0);
  const int size = 24;
  const std::vector<uint8_t> shows =
      PixelsShowingHighlight(scene, MakePixelSet(scene, truth, size, size, kd_pattern), 10.0);
  const PixelSet set = MakePixelSet(scene, truth, size, size, kd_pattern, [&](int x, int y) {
    return shows[y * size + x] ? own_ks(x, y) : truth.ks;
  });
  const VaryingFitResult fit = FitKdKs(scene, set);
  EXPECT_TRUE(fit.usable) << fit.unusable_reason;
  if (!fit.usable) return 0;
  EXPECT_LT(fit.cost, 1e-12 * fit.uniform_cost);
  size_t own = 0, kept = 0, on_bound = 0;
  double worst = 0.0;
  for (size_t p = 0; p < set.kd.size(); ++p) {
    if (!(fit.maps.fitted[p] & MaterialMaps::kFittedKd)) continue;
    for (int c = 0; c < 3; ++c)
      worst = std::max(worst, RoundTripError(fit.maps.kd[p][c], set.kd[p][c]));
    for (int c = 0; c < 3; ++c) on_bound += fit.maps.kd[p][c] == 0.0;
    const bool fitted_ks = (fit.maps.fitted[p] & MaterialMaps::kFittedKs) != 0;
    EXPECT_EQ(fitted_ks, shows[p] != 0) << p;
    if (!fitted_ks) {
      ++kept;
      for (int c = 0; c < 3; ++c) {
        EXPECT_EQ(fit.maps.ks[p][c], fit.material.ks[c]) << p;
        EXPECT_EQ(fit.maps.ks_standard_error[p][c], 0.0) << p;
      }
      continue;
    }
    ++own;
    for (int c = 0; c < 3; ++c)
      worst = std::max(worst, RoundTripError(fit.maps.ks[p][c], set.ks[p][c]));
    for (int c = 0; c < 3; ++c) on_bound += fit.maps.ks[p][c] == 0.0;
  }
  std::printf("%zu pixels fit their own ks, %zu keep the shared one\n", own, kept);
  EXPECT_GT(own, 50u);
  EXPECT_GT(kept, 20u);
  EXPECT_EQ(own, fit.pixels_fitted_ks);
  EXPECT_LT(worst, 1e-6);
  ExpectSharedRecovered(fit, truth);
  bool warned = false;
  for (const std::string& w : fit.warnings)
    warned = warned || w.find("keep the shared ks") != std::string::npos;
  EXPECT_TRUE(warned);
  return on_bound;
}

TEST(VaryingFit, RecoversKdAndKsOnExactData) {
  ExpectKdKsRoundTrip(Pattern, [](int x, int y) {
    return ((x / 3) + (y / 3)) % 2 == 1 ? Rgb{0.8, 0.6, 0.3} : Rgb{0.2, 0.35, 0.5};
  });
}

// Values on their bound 0 in every combination (kd alone, ks alone, both): the two-unknown
// non-negative least squares' faces, exact as its interior. (Where the unconstrained optimum of a
// zero lands at +1e-17 the interior holds it; many land below and take a face, exactly 0.)
TEST(VaryingFit, RecoversKdAndKsOnTheirBounds) {
  const auto square = [](int x, int y) { return ((x / 3) + 2 * (y / 3)) % 4; };
  const size_t on_bound = ExpectKdKsRoundTrip(
      [&](int x, int y) {
        return square(x, y) % 2 == 1 ? Rgb{0.0, 0.0, 0.0} : Pattern(x, y);
      },
      [&](int x, int y) {
        return square(x, y) >= 2 ? Rgb{0.0, 0.0, 0.0} : Rgb{0.8, 0.6, 0.3};
      });
  std::printf("%zu values held at 0\n", on_bound);
  EXPECT_GT(on_bound, 50u);
}

TEST(VaryingFit, KsStandardErrorsAreThoseOfTheJointProblem) {
  const Scene scene = RingLights();
  const PixelSet set =
      Noise(20261216, 0.005).Draw(MakePixelSet(scene, MakeMaterial(10.0), 8, 8, Pattern));
  ExpectJointStandardErrors(scene, set, FitKdKs(scene, set));
}

// 40 noise draws (from `seed`, σ 0.005) of the 12 × 12 checker-kd set under the ring lights with
// MakeMaterial(10)'s one ks and s, each fitted by `fit` from near the truth (the multi-starts,
// uniform and per-pixel, are other tests' business and would take most of the time here) and
// handed to `count` with the truth.
void ForEachNoiseDraw(
    uint64_t seed,
    const std::function<VaryingFitResult(const Scene&, const PixelSet&, const FitOptions&)>& fit,
    const std::function<void(const VaryingFitResult&, const Material&)>& count) {
  const Scene scene = RingLights();
  const Material truth = MakeMaterial(10.0);
  const PixelSet exact = MakePixelSet(scene, truth, 12, 12, Pattern);
  Noise noise(seed, 0.005);
  FitOptions options;
  options.multi_start = false;
  for (int draw = 0; draw < 40; ++draw) {
    const VaryingFitResult result = fit(scene, noise.Draw(exact), options);
    ASSERT_TRUE(result.usable) << draw << ": " << result.unusable_reason;
    count(result, truth);
  }
}

// The fraction of a fit's values within 1.96 standard errors of the truth.
struct Coverage {
  size_t inside = 0, total = 0;
  void Add(double value, double truth, double standard_error) {
    ++total;
    inside += std::abs(value - truth) < 1.96 * standard_error;
  }
  double Fraction() const { return static_cast<double>(inside) / total; }
};

// Over noise draws each own ks lies within 1.96 standard errors of the truth 95% of the time.
// The true ks is one colour here, so that whichever pixels a draw's fit lets fit their own, the
// model holds; kd is the checker.
TEST(VaryingFit, PixelKsErrorsMatchTheirStandardErrors) {
  Coverage ks;
  ForEachNoiseDraw(
      1216,
      [](const Scene& scene, const PixelSet& set, const FitOptions& options) {
        return FitKdKs(scene, set, options);
      },
      [&](const VaryingFitResult& fit, const Material& truth) {
        for (size_t p = 0; p < fit.maps.NumPixels(); ++p) {
          if (!(fit.maps.fitted[p] & MaterialMaps::kFittedKs)) continue;
          for (int c = 0; c < 3; ++c) {
            ks.Add(fit.maps.ks[p][c], truth.ks[c], fit.maps.ks_standard_error[p][c]);
          }
        }
      });
  std::printf("ks coverage %.4f of %zu\n", ks.Fraction(), ks.total);
  EXPECT_GT(ks.total, 2000u);
  EXPECT_GT(ks.Fraction(), 0.92);
  EXPECT_LT(ks.Fraction(), 0.98);
}

// The shininess per pixel (--vary kd,ks,shininess).

// A set whose pixels fit their own lobe where the rules let them (fit/varying/pixel_choice.h): a
// pixel that shows its highlight in 3 samples at the shared s fits its own ks (a checker), and one
// of those that shows its lobe in 4 samples at its own s its own s: a checker of 20 and 200 where
// the pixel shows that lobe in 4 samples, the shared s elsewhere (which it then fits as its own
// where it shows that lobe in 4 samples). The others keep the shared ks and s of `truth`.
// `own_s` (per pixel) says which pixels fit their own s, `patterned` which have the checker's.
struct LobeSet {
  PixelSet set;
  std::vector<uint8_t> own_ks, own_s, patterned;
};

double LobeShininess(int x, int y) { return ((x / 3) + (y / 3)) % 2 == 1 ? 20.0 : 200.0; }
Rgb LobeKs(int x, int y) {
  return ((x / 2) + (y / 3)) % 2 == 1 ? Rgb{0.8, 0.6, 0.3} : Rgb{0.2, 0.35, 0.5};
}

LobeSet MakeLobeSet(const Scene& scene, const Material& truth, int size) {
  LobeSet out;
  const PixelSet plain = MakePixelSet(scene, truth, size, size, Pattern);
  out.own_ks = PixelsShowingHighlight(scene, plain, truth.shininess);
  const std::vector<int> at20 = HighlightSamples(scene, plain, 20.0);
  const std::vector<int> at200 = HighlightSamples(scene, plain, 200.0);
  const std::vector<int> at_shared = HighlightSamples(scene, plain, truth.shininess);
  out.own_s.assign(out.own_ks.size(), 0);
  out.patterned.assign(out.own_ks.size(), 0);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      const int p = y * size + x;
      out.patterned[p] = out.own_ks[p] && (LobeShininess(x, y) == 20.0 ? at20[p] : at200[p]) >= 4;
      out.own_s[p] = out.patterned[p] || (out.own_ks[p] && at_shared[p] >= 4);
    }
  }
  out.set = MakePixelSet(
      scene, truth, size, size, Pattern,
      [&](int x, int y) { return out.own_ks[y * size + x] ? LobeKs(x, y) : truth.ks; },
      [&](int x, int y) {
        return out.patterned[y * size + x] ? LobeShininess(x, y) : truth.shininess;
      });
  return out;
}

// Exact data: every determined pixel's kd, ks and s, and the shared parameters, to 1e-6; the
// fitted map's bits are the rules' choice, and the pixels that keep the shared s hold it.
TEST(VaryingShininess, RecoversKdKsAndShininessOnExactData) {
  const Scene scene = RingLights();
  const Material truth = MakeMaterial(10.0);
  const LobeSet lobes = MakeLobeSet(scene, truth, 24);
  const PixelSet& set = lobes.set;
  const VaryingFitResult fit = FitLobes(scene, set);
  ASSERT_TRUE(fit.usable) << fit.unusable_reason;
  EXPECT_LT(fit.cost, 1e-12 * fit.uniform_cost);
  size_t own_s = 0, kept = 0;
  double worst = 0.0;
  for (size_t p = 0; p < set.kd.size(); ++p) {
    if (!(fit.maps.fitted[p] & MaterialMaps::kFittedKd)) continue;
    const bool fitted_ks = (fit.maps.fitted[p] & MaterialMaps::kFittedKs) != 0;
    const bool fitted_s = (fit.maps.fitted[p] & MaterialMaps::kFittedShininess) != 0;
    EXPECT_EQ(fitted_ks, lobes.own_ks[p] != 0) << p;
    EXPECT_EQ(fitted_s, lobes.own_s[p] != 0) << p;
    for (int c = 0; c < 3; ++c) {
      worst = std::max(worst, RoundTripError(fit.maps.kd[p][c], set.kd[p][c]));
      if (fitted_ks) worst = std::max(worst, RoundTripError(fit.maps.ks[p][c], set.ks[p][c]));
    }
    if (fitted_s) {
      ++own_s;
      worst = std::max(worst, RelativeError(fit.maps.shininess[p], set.shininess[p]));
      EXPECT_GT(fit.maps.shininess_standard_error[p], 0.0) << p;
    } else {
      ++kept;
      EXPECT_EQ(fit.maps.shininess[p], fit.material.shininess) << p;
      EXPECT_EQ(fit.maps.shininess_standard_error[p], 0.0) << p;
    }
  }
  size_t patterned = 0;
  for (uint8_t p : lobes.patterned) patterned += p;
  std::printf(
      "%zu pixels fit their own s (%zu of them 20 or 200), %zu keep the shared one; "
      "worst %.3g\n",
      own_s, patterned, kept, worst);
  EXPECT_GT(patterned, 30u);
  EXPECT_EQ(own_s, fit.pixels_fitted_shininess);
  EXPECT_LT(worst, 1e-6);
  ExpectSharedRecovered(fit, truth);
  const nlohmann::json json = VaryingFitToJson(fit, {});
  EXPECT_EQ(json["fit"]["varying"], nlohmann::json({"kd", "ks", "shininess"}));
  EXPECT_EQ(json["fit"]["pixels_fitted_shininess"], own_s);
  EXPECT_TRUE(json["fit"]["shininess_over_pixels"].contains("median"));
}

// The standard errors of every own kd, ks and s and of the shared parameters are the dense
// joint problem's (its JᵀJ over every pixel's own values and the shared ones, inverted).
TEST(VaryingShininess, StandardErrorsAreThoseOfTheJointProblem) {
  const Scene scene = RingLights();
  LobeSet lobes = MakeLobeSet(scene, MakeMaterial(10.0), 10);
  const PixelSet set = Noise(20261219, 0.005).Draw(lobes.set);
  ExpectJointStandardErrors(scene, set, FitLobes(scene, set));
}

// Over noise draws each own s lies within 1.96 standard errors of the truth 95% of the time, and
// so does the ks of those pixels. The true s is the shared one on every pixel here (as the ks
// test's true ks), so that whichever pixels a draw's fit lets fit their own lobe, the model
// holds; kd is the checker.
TEST(VaryingShininess, PixelShininessErrorsMatchTheirStandardErrors) {
  Coverage s, ks;
  ForEachNoiseDraw(
      1219,
      [](const Scene& scene, const PixelSet& set, const FitOptions& options) {
        return FitLobes(scene, set, options);
      },
      [&](const VaryingFitResult& fit, const Material& truth) {
        for (size_t p = 0; p < fit.maps.NumPixels(); ++p) {
          if (!(fit.maps.fitted[p] & MaterialMaps::kFittedShininess)) continue;
          s.Add(fit.maps.shininess[p], truth.shininess, fit.maps.shininess_standard_error[p]);
          for (int c = 0; c < 3; ++c) {
            ks.Add(fit.maps.ks[p][c], truth.ks[c], fit.maps.ks_standard_error[p][c]);
          }
        }
      });
  std::printf("s coverage %.4f of %zu, ks of those pixels %.4f of %zu\n", s.Fraction(), s.total,
              ks.Fraction(), ks.total);
  EXPECT_GT(s.total, 1000u);
  EXPECT_GT(s.Fraction(), 0.93);
  EXPECT_LT(s.Fraction(), 0.97);
  EXPECT_GT(ks.Fraction(), 0.93);
  EXPECT_LT(ks.Fraction(), 0.97);
}

// Lights k times brighter give kd and ks maps k times smaller and the same s, the same pixels
// fitting their own lobe: nothing in the rules has units. On noisy data, so that the optimum is
// not the exact truth whatever the units.
TEST(VaryingShininess, ScalingTheLightsScalesTheMapsAndKeepsS) {
  Scene scene = RingLights();
  const PixelSet set = Noise(20261220, 0.002).Draw(MakeLobeSet(scene, MakeMaterial(10.0), 16).set);
  const VaryingFitResult base = FitLobes(scene, set);
  ASSERT_TRUE(base.usable) << base.unusable_reason;
  EXPECT_GT(base.pixels_fitted_shininess, 20u);
  for (double k : {1e-6, 1e6}) {
    Scene scaled = scene;
    for (Light& light : scaled.lights) {
      for (int c = 0; c < 3; ++c) light.diffuse[c] *= k, light.specular[c] *= k;
    }
    scaled.ambient = {scene.ambient[0] * k, scene.ambient[1] * k, scene.ambient[2] * k};
    const VaryingFitResult fit = FitLobes(scaled, set);
    ASSERT_TRUE(fit.usable) << k << ": " << fit.unusable_reason;
    // The two fits stop where the solver's tolerance says (their paths differ in rounding): each
    // value's difference in units of its standard error, and relative.
    double worst = 0.0, worst_relative = 0.0;
    auto compare = [&](double scaled_value, double value, double standard_error) {
      worst = std::max(worst, std::abs(scaled_value - value) / standard_error);
      worst_relative = std::max(worst_relative, RelativeError(scaled_value, value));
    };
    for (size_t p = 0; p < set.kd.size(); ++p) {
      EXPECT_EQ(fit.maps.fitted[p], base.maps.fitted[p]) << k << " " << p;
      if (!(base.maps.fitted[p] & MaterialMaps::kFittedKs)) continue;
      for (int c = 0; c < 3; ++c) {
        compare(fit.maps.kd[p][c] * k, base.maps.kd[p][c], base.maps.kd_standard_error[p][c]);
        compare(fit.maps.ks[p][c] * k, base.maps.ks[p][c], base.maps.ks_standard_error[p][c]);
      }
      if (!(base.maps.fitted[p] & MaterialMaps::kFittedShininess)) continue;
      compare(fit.maps.shininess[p], base.maps.shininess[p], base.maps.shininess_standard_error[p]);
      EXPECT_LT(RelativeError(fit.maps.shininess_standard_error[p],
                              base.maps.shininess_standard_error[p]),
                1e-6);
    }
    std::printf("k = %g: worst difference %.3g standard errors, %.3g relative\n", k, worst,
                worst_relative);
    EXPECT_LT(worst, 1e-5) << k;
    EXPECT_LT(RelativeError(fit.material.shininess, base.material.shininess), 1e-7) << k;
  }
}

// Shrinkage (VaryingParameters::shrink, varying_fit.h).

// `set` with thin pixels: of each pixel that `keep` gives a count for (> 0), only its rows under
// the first `keep` lights stay; the others keep every row.
PixelSet Thin(const PixelSet& set, const std::function<int(int32_t)>& keep) {
  PixelSet out = set;
  SampleSet& s = out.samples;
  s = SampleSet();
  out.pixel.clear();
  const SampleSet& in = set.samples;
  for (size_t i = 0; i < in.size(); ++i) {
    const int k = keep(set.pixel[i]);
    if (k > 0 && in.light[i] >= k) continue;
    s.light.push_back(in.light[i]);
    s.position.push_back(in.position[i]);
    s.normal.push_back(in.normal[i]);
    s.value.push_back(in.value[i]);
    if (!in.weight.empty()) s.weight.push_back(in.weight[i]);
    out.pixel.push_back(set.pixel[i]);
  }
  return out;
}

// A third of the pixels keep 1 or 2 of their rows.
int ThinPixels(int32_t id) {
  if (id % 3 != 0) return 0;
  return 1 + (id / 3) % 2;
}

// Every shrunk value of `fit` against the closed form, computed here from the pixel's rows at
// the fit's shared parameters: per channel a = Σw·u², b = Σw·u·(y − g) and p = λ·ā, ā = Σ(w·u²)²
// / Σw·u² over every row (a typical row's w·u²; for ks over the rows of the pixels with their
// own); a pixel with kd alone has kd = max((b + p·kd0)/(a + p), 0); one with its own ks meets the
// two-unknown problem's optimality (KKT) conditions with p_u, p_v on the diagonal and p·x0 on the
// right-hand side. kd0 is the λ = 0 fit's (`without`) kd averaged with each pixel's a, ks0 its
// shared ks. The prior's cost ½Σ p·(x − x0)² is the fit's.
void ExpectShrunkClosedForm(const Scene& scene, const PixelSet& set, const VaryingFitResult& fit,
                            const VaryingFitResult& without) {
  const double lambda = fit.vary.shrink;
  ASSERT_GT(lambda, 0.0);
  const PixelFitData data = BuildPixelFitData(scene, set.samples, set.pixel, set.width, set.height,
                                              ShadingModel::kBlinnPhong);
  struct Sums {
    double a[3] = {}, b[3] = {}, a2[3] = {}, a_uv[3] = {}, a_vv[3] = {}, b_v[3] = {}, a_vv2[3] = {};
  };
  std::vector<Sums> sums(set.kd.size());
  auto own_ks = [&](size_t p) { return (fit.maps.fitted[p] & MaterialMaps::kFittedKs) != 0; };
  const FitData& d = data.data;
  for (size_t i = 0; i < d.size(); ++i) {
    const int32_t p = data.pixel[i];
    // The value without the pixel's own terms: kd = 0, and ks = 0 where it has its own.
    double theta[kNumParameters];
    for (int c = 0; c < 3; ++c) {
      theta[kKa + c] = fit.material.ka[c];
      theta[kKd + c] = 0.0;
      theta[kKs + c] = own_ks(p) ? 0.0 : fit.material.ks[c];
    }
    theta[kLogShininess] = std::log(fit.material.shininess);
    theta[kAttConstant] = fit.material.attenuation.constant;
    theta[kAttLinear] = fit.material.attenuation.linear;
    theta[kAttQuadratic] = fit.material.attenuation.quadratic;
    double g[3];
    ChannelPartials partials[3];
    ShadeRgbWithPartials(theta, fit.material.shininess, d.n_dot_l[i], d.spec_base[i], d.log_spec[i],
                         d.distance[i], d.Directional(i), d.lighting[d.light[i]], g, partials);
    const double w = d.Weight(i);
    Sums& s = sums[p];
    for (int c = 0; c < 3; ++c) {
      const double u = partials[c].d[1], v = partials[c].d[2], y = d.observed[i][c];
      s.a[c] += w * u * u;
      s.b[c] += w * u * (y - g[c]);
      s.a2[c] += (w * u * u) * (w * u * u);
      s.a_uv[c] += w * u * v;
      s.a_vv[c] += w * v * v;
      s.b_v[c] += w * v * (y - g[c]);
      s.a_vv2[c] += (w * v * v) * (w * v * v);
    }
  }
  Rgb kd0{0.0, 0.0, 0.0}, information{0.0, 0.0, 0.0};
  for (size_t p = 0; p < set.kd.size(); ++p) {
    for (int c = 0; c < 3; ++c) {
      kd0[c] += sums[p].a[c] * without.maps.kd[p][c];
      information[c] += sums[p].a[c];
    }
  }
  double typical[2][3] = {}, typical_sum[2][3] = {};  // ā of kd and ks: Σ(w·u²)², then / Σw·u²
  for (size_t p = 0; p < set.kd.size(); ++p) {
    for (int c = 0; c < 3; ++c) {
      typical[0][c] += sums[p].a2[c];
      typical_sum[0][c] += sums[p].a[c];
      if (!own_ks(p)) continue;
      typical[1][c] += sums[p].a_vv2[c];
      typical_sum[1][c] += sums[p].a_vv[c];
    }
  }
  for (int c = 0; c < 3; ++c) {
    for (int j = 0; j < 2; ++j) {
      if (typical_sum[j][c] > 0.0) typical[j][c] /= typical_sum[j][c];
    }
    kd0[c] /= information[c];
    EXPECT_LT(RelativeError(fit.shrink_kd[c], kd0[c]), 1e-12) << c;
    EXPECT_EQ(fit.shrink_ks[c], without.material.ks[c]) << c;
  }
  double prior_cost = 0.0, worst = 0.0;
  size_t checked = 0, own = 0;
  for (size_t p = 0; p < set.kd.size(); ++p) {
    if (!fit.maps.fitted[p]) continue;
    const Sums& s = sums[p];
    own += own_ks(p);
    for (int c = 0; c < 3; ++c) {
      if (!(s.a[c] > 0.0)) continue;
      const double p_u = lambda * typical[0][c];
      const double kd = fit.maps.kd[p][c];
      ++checked;
      if (!own_ks(p)) {
        const double expected = std::max((s.b[c] + p_u * kd0[c]) / (s.a[c] + p_u), 0.0);
        worst = std::max(worst, std::abs(kd - expected) / std::max(expected, 1e-3));
        prior_cost += 0.5 * p_u * (kd - kd0[c]) * (kd - kd0[c]);
        continue;
      }
      const double p_v = lambda * typical[1][c];
      const double ks0 = fit.shrink_ks[c], ks = fit.maps.ks[p][c];
      const double a_uu = s.a[c] + p_u, a_vv = s.a_vv[c] + p_v;
      const double grad[2] = {a_uu * kd + s.a_uv[c] * ks - (s.b[c] + p_u * kd0[c]),
                              s.a_uv[c] * kd + a_vv * ks - (s.b_v[c] + p_v * ks0)};
      const double x[2] = {kd, ks}, scale[2] = {std::abs(s.b[c]) + std::abs(p_u * kd0[c]),
                                                std::abs(s.b_v[c]) + std::abs(p_v * ks0)};
      for (int j = 0; j < 2; ++j) {
        EXPECT_GE(x[j], 0.0);
        // Zero where the value is off its bound, non-negative on it (to rounding).
        if (x[j] > 0.0) {
          worst = std::max(worst, std::abs(grad[j]) / scale[j]);
        } else {
          EXPECT_GT(grad[j], -1e-12 * scale[j]) << p << " " << c << " " << j;
        }
      }
      prior_cost += 0.5 * (p_u * (kd - kd0[c]) * (kd - kd0[c]) + p_v * (ks - ks0) * (ks - ks0));
    }
  }
  std::printf("%zu values (%zu pixels with their own ks): worst relative difference %.3g\n",
              checked, own, worst);
  EXPECT_GT(checked, 100u);
  EXPECT_LT(worst, 1e-12);
  EXPECT_LT(RelativeError(fit.prior_cost, prior_cost), 1e-10);
}

// The shared material: the λ = 0 fit's, bit for bit (θ is fitted without the prior); the data
// cost of the λ = 0 maps is the λ = 0 fit's.
void ExpectSharedAsWithout(const VaryingFitResult& shrunk, const VaryingFitResult& without) {
  const std::array<double, kNumParameters> a = MaterialToTheta(shrunk.material),
                                           b = MaterialToTheta(without.material);
  for (int i = 0; i < kNumParameters; ++i) EXPECT_EQ(a[i], b[i]) << ParameterName(i);
  EXPECT_EQ(shrunk.unshrunk_cost, without.cost);
  EXPECT_EQ(shrunk.residual_sigma, without.residual_sigma);
  EXPECT_GE(shrunk.cost, without.cost);  // the data cost of the maps, which the prior moved
  EXPECT_GT(shrunk.prior_cost, 0.0);
  EXPECT_EQ(without.prior_cost, 0.0);
}

TEST(VaryingFit, ShrunkKdIsTheClosedForm) {
  const Scene scene = ThreeLights();
  const PixelSet set =
      Thin(Noise(20260313, 0.005).Draw(MakePixelSet(scene, MakeMaterial(40.0), 16, 16, Pattern)),
           ThinPixels);
  const VaryingFitResult without = Fit(scene, set);
  const VaryingFitResult fit = Fit(scene, set, {}, false, 2.5);
  ASSERT_TRUE(fit.usable) << fit.unusable_reason;
  ExpectSharedAsWithout(fit, without);
  ExpectShrunkClosedForm(scene, set, fit, without);
  // The errors of the regularised estimate: the joint problem's with the pseudo-samples among
  // the data (σ̂²·(JᵀJ + P)⁻¹), formed densely.
  ExpectJointStandardErrors(scene, set, fit);
  // Smaller than without the prior, most of all where the data are thin.
  for (size_t p = 0; p < set.kd.size(); ++p) {
    if (!fit.maps.fitted[p]) continue;
    for (int c = 0; c < 3; ++c) {
      EXPECT_LT(fit.maps.kd_standard_error[p][c], without.maps.kd_standard_error[p][c]) << p;
    }
  }
  // In material.json: the weight and what the pixels are pulled towards; none without.
  const nlohmann::json json = VaryingFitToJson(fit, {});
  EXPECT_EQ(json["fit"]["shrinkage"]["weight"].get<double>(), 2.5);
  EXPECT_EQ(json["fit"]["shrinkage"]["towards"]["kd"].get<Rgb>(), fit.shrink_kd);
  EXPECT_FALSE(json["fit"]["shrinkage"]["towards"].contains("ks"));  // ks is shared here
  EXPECT_EQ(json["fit"]["shrinkage"]["prior_cost"].get<double>(), fit.prior_cost);
  EXPECT_EQ(json["fit"]["shrinkage"]["cost_without"].get<double>(), without.cost);
  EXPECT_EQ(json["fit"]["cost"].get<double>(), fit.cost);
  EXPECT_FALSE(VaryingFitToJson(without, {})["fit"].contains("shrinkage"));
}

TEST(VaryingFit, ShrunkKdKsIsTheClosedForm) {
  const Scene scene = RingLights();
  const PixelSet set =
      Noise(20260314, 0.005).Draw(MakePixelSet(scene, MakeMaterial(10.0), 10, 10, Pattern));
  FitOptions options;
  options.multi_start = false;  // near the truth from the uniform fit; the start is not tested
  const VaryingFitResult without = FitKdKs(scene, set, options);
  const VaryingFitResult fit = Fit(scene, set, options, true, 4.0);
  ASSERT_TRUE(fit.usable) << fit.unusable_reason;
  EXPECT_GT(fit.pixels_fitted_ks, 10u);
  EXPECT_EQ(fit.maps.fitted, without.maps.fitted);  // the prior changes no pixel's choice
  ExpectSharedAsWithout(fit, without);
  ExpectShrunkClosedForm(scene, set, fit, without);
  ExpectJointStandardErrors(scene, set, fit);
  const nlohmann::json json = VaryingFitToJson(fit, {});
  EXPECT_EQ(json["fit"]["shrinkage"]["towards"]["ks"].get<Rgb>(), fit.material.ks);
}

// The prior has no units: lights k times brighter give every shrunk kd, kd0 and standard error
// k times smaller, and weights k times larger change nothing, to rounding. (The shared parameters
// are held, at the truth scaled likewise, so that the solver's tolerance does not enter: the
// maps are then closed forms of the data alone.)
TEST(VaryingFit, ShrinkageHasNoUnits) {
  const Material truth = MakeMaterial(40.0);
  const Scene scene = ThreeLights();
  const PixelSet set =
      Thin(Noise(20260315, 0.005).Draw(MakePixelSet(scene, truth, 16, 16, Pattern)), ThinPixels);
  auto held_at = [&](double k) {
    FitOptions options;
    for (int c = 0; c < 3; ++c) {
      options.fixed[kKa + c] = truth.ka[c] / k;
      options.fixed[kKs + c] = truth.ks[c] / k;
    }
    options.fixed[kLogShininess] = truth.shininess;
    options.fixed[kAttConstant] = truth.attenuation.constant;
    options.fixed[kAttLinear] = truth.attenuation.linear;
    options.fixed[kAttQuadratic] = truth.attenuation.quadratic;
    return options;
  };
  const double lambda = 3.0;
  const VaryingFitResult base = Fit(scene, set, held_at(1.0), false, lambda);
  ASSERT_TRUE(base.usable) << base.unusable_reason;
  ASSERT_GT(base.prior_cost, 0.0);
  auto expect_scaled = [&](const VaryingFitResult& fit, double k, const char* what) {
    double worst = 0.0;
    for (size_t p = 0; p < set.kd.size(); ++p) {
      if (!base.maps.fitted[p]) continue;
      for (int c = 0; c < 3; ++c) {
        worst = std::max(worst, RelativeError(fit.maps.kd[p][c] * k, base.maps.kd[p][c]));
        worst = std::max(worst, RelativeError(fit.maps.kd_standard_error[p][c] * k,
                                              base.maps.kd_standard_error[p][c]));
      }
    }
    for (int c = 0; c < 3; ++c) {
      worst = std::max(worst, RelativeError(fit.shrink_kd[c] * k, base.shrink_kd[c]));
    }
    std::printf("%s %g: worst relative difference %.3g\n", what, k, worst);
    EXPECT_LT(worst, 1e-12) << what << " " << k;
  };
  for (double k : {1e-3, 1e3}) {
    Scene scaled = scene;
    for (Light& light : scaled.lights) {
      for (int c = 0; c < 3; ++c) light.diffuse[c] *= k, light.specular[c] *= k;
    }
    scaled.ambient = {scene.ambient[0] * k, scene.ambient[1] * k, scene.ambient[2] * k};
    expect_scaled(Fit(scaled, set, held_at(k), false, lambda), k, "lights");
    PixelSet weighted = set;
    weighted.samples.weight.assign(set.samples.size(), k);
    expect_scaled(Fit(scene, weighted, held_at(1.0), false, lambda), 1.0,
                  k < 1.0 ? "weights 1e-3, lights" : "weights 1e3, lights");
  }
}

// On noisy data whose pixels are one material up to a little variation, the prior lowers the
// error of kd against the truth where a pixel has 1 or 2 samples: their least squares is mostly
// noise there. (Randomised: the seed is printed; 8 draws, about a second.)
TEST(VaryingFit, ShrinkageLowersTheErrorOfThinPixels) {
  // PixelErrorsMatchTheirStandardErrors' lights and broad highlights: every draw determines the
  // shared parameters.
  const Scene scene = SphereScene({PointLight(1.5, 0.5, 1.5), PointLight(-4, 1, 6, {0.9, 0.7, 0.5}),
                                   PointLight(1, -3, 3, {0.6, 0.8, 1.0}), PointLight(0, 0.5, 9)});
  const uint64_t seed = 20260316;
  std::printf("truth's seed %llu\n", static_cast<unsigned long long>(seed));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> spread(-0.05, 0.05);
  std::vector<Rgb> truth_kd(16 * 16);
  for (Rgb& kd : truth_kd) kd = {0.6 + spread(rng), 0.4 + spread(rng), 0.3 + spread(rng)};
  const PixelSet exact = MakePixelSet(scene, MakeMaterial(15.0), 16, 16,
                                      [&](int x, int y) { return truth_kd[y * 16 + x]; });
  Noise noise(seed + 1, 0.015);
  double thin_error[2] = {0.0, 0.0}, thick_error[2] = {0.0, 0.0};
  size_t thin = 0, thick = 0;
  for (int draw = 0; draw < 8; ++draw) {
    const PixelSet set = Thin(noise.Draw(exact), ThinPixels);
    const VaryingFitResult fits[2] = {Fit(scene, set), Fit(scene, set, {}, false, 2.0)};
    for (const VaryingFitResult& fit : fits) ASSERT_TRUE(fit.usable) << draw << fit.unusable_reason;
    for (size_t p = 0; p < set.kd.size(); ++p) {
      if (!fits[0].maps.fitted[p]) continue;
      const bool is_thin = ThinPixels(static_cast<int32_t>(p)) > 0;
      (is_thin ? thin : thick) += 3;
      for (int j = 0; j < 2; ++j) {
        for (int c = 0; c < 3; ++c) {
          const double e = fits[j].maps.kd[p][c] - set.kd[p][c];
          (is_thin ? thin_error : thick_error)[j] += e * e;
        }
      }
    }
  }
  std::printf(
      "mean squared error of kd, without | with shrinkage 2: thin pixels (%zu values) %.3g | "
      "%.3g, the others (%zu) %.3g | %.3g\n",
      thin, thin_error[0] / thin, thin_error[1] / thin, thick, thick_error[0] / thick,
      thick_error[1] / thick);
  EXPECT_GT(thin, 500u);
  EXPECT_LT(thin_error[1], 0.5 * thin_error[0]);
}

TEST(VaryingFit, RefusesAShrinkThatIsNotANumberOfSamples) {
  const Scene scene = ThreeLights();
  const PixelSet set = MakePixelSet(scene, MakeMaterial(40.0), 8, 8, Pattern);
  for (double bad : {-1.0, -1e-300, std::nan(""), std::numeric_limits<double>::infinity()}) {
    try {
      Fit(scene, set, {}, false, bad);
      FAIL() << bad;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("shrink"), std::string::npos) << e.what();
    }
  }
}

// The two-unknown non-negative least squares against its optimality (KKT) conditions on random
// least-squares problems (A = JᵀJ, b = Jᵀy for J of 5 rows: as a pixel's sums are), a quarter of
// them with nearly parallel columns and many with the optimum on a face: x ≥ 0, the gradient
// Ax − b is 0 where x_j > 0 and ≥ 0 where x_j = 0 (to rounding), and no point of a grid over the
// feasible box costs less.
TEST(TwoUnknownNnls, MeetsTheOptimalityConditions) {
  const uint64_t seed = 20261217;
  std::printf("seed %llu\n", static_cast<unsigned long long>(seed));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  int faces = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    double a_uu = 0.0, a_uv = 0.0, a_vv = 0.0, b_u = 0.0, b_v = 0.0;
    for (int row = 0; row < 5; ++row) {
      const double u = uniform(rng);
      const double v = trial % 4 == 0 ? u * 1.001 + 1e-4 * uniform(rng) : uniform(rng);
      const double y = uniform(rng);
      a_uu += u * u, a_uv += u * v, a_vv += v * v, b_u += u * y, b_v += v * y;
    }
    double kd, ks;
    bool free[2];
    SolveKdKs(a_uu, a_uv, a_vv, b_u, b_v, -1.0, -1.0, &kd, &ks, free);
    ASSERT_GE(kd, 0.0) << trial;
    ASSERT_GE(ks, 0.0) << trial;
    EXPECT_EQ(free[0], kd > 0.0) << trial;
    EXPECT_EQ(free[1], ks > 0.0) << trial;
    faces += !(free[0] && free[1]);
    // Rounding in the gradient grows with the terms it cancels.
    const double g_u = a_uu * kd + a_uv * ks - b_u, g_v = a_uv * kd + a_vv * ks - b_v;
    const double tolerance =
        1e-9 * (std::abs(a_uu * kd) + std::abs(a_uv * ks) + std::abs(a_vv * ks) +
                std::abs(a_uv * kd) + std::abs(b_u) + std::abs(b_v));
    if (kd > 0.0) {
      EXPECT_NEAR(g_u, 0.0, tolerance) << trial;
    } else {
      EXPECT_GE(g_u, -tolerance) << trial;
    }
    if (ks > 0.0) {
      EXPECT_NEAR(g_v, 0.0, tolerance) << trial;
    } else {
      EXPECT_GE(g_v, -tolerance) << trial;
    }
    // cost(x) − cost(x*) = ½dᵀAd + gᵀd with d = x − x*: no cancellation of large terms.
    const double extent = 2.0 * std::max({kd, ks, 1.0});
    for (int i = 0; i <= 40; ++i) {
      for (int j = 0; j <= 40; ++j) {
        const double du = extent * i / 40.0 - kd, dv = extent * j / 40.0 - ks;
        const double rise =
            0.5 * (a_uu * du * du + 2.0 * a_uv * du * dv + a_vv * dv * dv) + g_u * du + g_v * dv;
        EXPECT_GE(rise, -tolerance * extent) << trial;
      }
    }
  }
  EXPECT_GT(faces, 500);
}

// The owl's --vary kd,ks solve (issue 28, item 12) tried s ≈ 2000–2700 on pixels that fit their
// own ks from their highlights at s ≈ 12: there their lobe is 1e-155 to 1e-162 at every sample, so
// Σw·v² underflows below the normal doubles (2e-310 with Σw·u² = 2.7, det = 4e-310, ks = 8e153):
// the 2×2 block of (kd, ks) is singular in floating point. Its inverse had 1/det = inf, the Schur
// complement NaN, and Ceres stopped on "Residual and Jacobian evaluation failed". Here every pixel
// of a set rendered at s = 10 fits its own ks, and the projection runs at every shininess a solve
// may try, 1 to 1e7 in steps of 2.5%: the cost and the normal equations are finite at each (before
// the fix, 45 of the 645 were not, from s = 1097 on).
TEST(VaryingProjection, NormalEquationsStayFiniteWhereALobeUnderflows) {
  const Scene scene = RingLights();
  const Material truth = MakeMaterial(10.0);
  const int size = 16;
  const PixelSet set = MakePixelSet(scene, truth, size, size, Pattern, [](int x, int y) {
    return ((x / 3) + (y / 3)) % 2 == 1 ? Rgb{0.8, 0.6, 0.3} : Rgb{0.2, 0.35, 0.5};
  });
  const PixelFitData data =
      BuildPixelFitData(scene, set.samples, set.pixel, size, size, ShadingModel::kBlinnPhong);
  const varying::PixelIndex index = varying::IndexPixels(data);
  varying::Projection projection;
  projection.fallback = truth.kd;
  projection.own_ks.assign(index.size(), 1);
  std::array<double, kNumParameters> theta = MaterialToTheta(truth);
  int failures = 0;
  for (double log_s = 0.0; log_s <= std::log(1e7); log_s += 0.025) {
    theta[kLogShininess] = log_s;
    varying::ProjectedSums sums;
    varying::ProjectAll(data, index, theta.data(), projection, 2, &sums, nullptr);
    const bool finite = std::isfinite(sums.cost) && sums.jtj.allFinite() && sums.jtr.allFinite();
    failures += !finite;
    EXPECT_TRUE(finite) << "s = " << std::exp(log_s);
  }
  EXPECT_EQ(failures, 0);
}

// The same block alone, with the owl's sums at s = 2412 (red, one pixel of 6 samples): its
// determinant is subnormal, so (kd, ks) is not solved in the interior (its inverse would be
// infinite) but on its best face, kd alone, b_u/a_uu.
TEST(TwoUnknownNnls, ASubnormalDeterminantTakesAFace) {
  const double a_uu = 2.7015547724481834, a_uv = 1.1908671880946176e-155,
               a_vv = 2.0024703812950619e-310, b_u = 1.1291057805102587,
               b_v = 6.2197718726922443e-156;
  double kd, ks;
  bool free[2];
  SolveKdKs(a_uu, a_uv, a_vv, b_u, b_v, -1.0, -1.0, &kd, &ks, free);
  EXPECT_TRUE(free[0]);
  EXPECT_FALSE(free[1]);
  EXPECT_EQ(kd, b_u / a_uu);
  EXPECT_EQ(ks, 0.0);
}

TEST(VaryingFit, RefusesWhatItCannotFit) {
  const Scene scene = ThreeLights();
  const PixelSet set = MakePixelSet(scene, MakeMaterial(40.0), 8, 8, Pattern);
  FitOptions huber;
  huber.loss = LossType::kHuber;
  EXPECT_THROW(Fit(scene, set, huber), InputError);
  FitOptions hold_kd;
  hold_kd.fixed[kKd + 1] = 0.5;
  try {
    Fit(scene, set, hold_kd);
    FAIL() << "holding kd was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("kd.g"), std::string::npos) << e.what();
  }
  FitOptions hold_ks;
  hold_ks.fixed[kKs] = 0.5;
  EXPECT_NO_THROW(Fit(scene, set, hold_ks));  // ks shared: it may be held
  try {
    FitKdKs(scene, set, hold_ks);
    FAIL() << "holding ks was accepted where it varies";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ks.r"), std::string::npos) << e.what();
  }
  const PixelFitData normalized =
      BuildPixelFitData(scene, set.samples, set.pixel, 8, 8, ShadingModel::kNormalizedBlinnPhong);
  VaryingParameters vary;
  vary.kd = true;
  EXPECT_THROW(FitVaryingMaterial(normalized, FitOptions(), vary), InputError);
  std::vector<int32_t> bad = set.pixel;
  bad[3] = 64;  // beyond the 8 × 8 views
  EXPECT_THROW(BuildPixelFitData(scene, set.samples, bad, 8, 8, ShadingModel::kBlinnPhong),
               InputError);
}

TEST(VaryingParameters, NamesWhatItCannotVary) {
  EXPECT_TRUE(ParseVaryingParameters("kd", "--vary").kd);
  EXPECT_FALSE(ParseVaryingParameters("kd", "--vary").ks);
  EXPECT_TRUE(ParseVaryingParameters("kd,ks", "--vary").ks);
  EXPECT_TRUE(ParseVaryingParameters("ks,kd", "--vary").kd);
  EXPECT_TRUE(ParseVaryingParameters("kd,ks,shininess", "--vary").shininess);
  EXPECT_FALSE(ParseVaryingParameters("kd,ks", "--vary").shininess);
  for (const char* alone : {"shininess", "kd,shininess", "ks,shininess"}) {
    try {
      ParseVaryingParameters(alone, "--vary");
      FAIL() << alone;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("shininess varies only with kd and ks"),
                std::string::npos)
          << e.what();
    }
  }
  for (const char* bad : {"foo", "kd,foo", "ks", "", "ka"}) {
    try {
      ParseVaryingParameters(bad, "--vary");
      FAIL() << bad;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("--vary"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace phongfit

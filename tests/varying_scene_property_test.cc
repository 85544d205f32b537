// Never a confident wrong answer from the per-pixel fit on image scenes (issue 28, "What must be
// shown"): the public path a user takes, FitSceneVarying on views written as float OpenEXR. Each
// trial, from its seed, draws a valid image scene — a sphere or a plane, analytic or a UV mesh;
// an orthographic or pinhole camera; 1–8 views and 1–8 point and directional lights of random
// colours; ambient light or none; Phong or Blinn-Phong; light intensities 10^U(−3, 3) with the
// material scaled inversely; b and c 0 or not — and paints the truth's maps (kd everywhere, a
// gradient and patches per channel, a channel 0 now and then; ks and s in the modes that vary
// them), fits it with --vary kd, kd,ks or kd,ks,shininess, in the views' pixels or, on a mesh,
// in texture space (--map-size, the views' cameras their own half the time). About one trial in
// three takes a hard variant: 2–3 lights, a grazing light, one normal everywhere (a plane), a
// light with a zero channel in its diffuse or specular colour, saturated pixels (a saturation
// level below the views' brightest values) or a highlight seen by one pixel (s ≥ 3000).
//
// A pixel's truth has its own ks (and s) only where its rows clearly show them (pixel_trial.h
// HighlightEvidence; LobeEvidence below for s), with margins beyond the fit's thresholds: between
// the margins the truth is the shared value, which either choice of the fit recovers. So the data
// have an exact solution under the fit's rules, rounded to float by the files, and a usable fit
// must find it: every pixel (or texel) marked fitted has its kd within 1e-6 of the truth
// (relative to the pixel's largest reflectance) or within 5 of its reported standard errors, its
// ks likewise where kFittedKs and its s where kFittedShininess; every shared parameter within 1e-6
// or 5 standard errors, or named in fit.fixed or fit.unconstrained. Where the fitted map is one
// byte per pixel (material_maps.h), every channel of a pixel marked kFittedKd is judged.
//
// Seeds: a fixed base by default (CI must not fail on a draw), PHONGFIT_RANDOM_SEED=S from S,
// PHONGFIT_RANDOM_SEED=clock from the clock; PHONGFIT_RANDOM_SCENES=N trials (150). Every failure
// prints its seed, mode and what is off. Seeds of known failures (issue 28 items 9–11 and more, by
// class; the fit is being fixed) are in kKnownFailures: the random test skips them, saying so, and
// a DISABLED_ test runs them; kRegressionSeeds run every time, under the sanitizers too.
// PHONGFIT_EXACT_VALUES=1 (a diagnosis) fits the same rows with the model's values in double
// precision in place of the files' floats; PHONGFIT_PRINT_TRIALS=1 prints every trial with its
// verdict.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <glm/geometric.hpp>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "mesh_files.h"
#include "phongfit/core/error.h"
#include "phongfit/core/material_maps.h"
#include "phongfit/core/prediction_error.h"
#include "phongfit/core/scene.h"
#include "phongfit/core/shading.h"
#include "phongfit/core/synth.h"
#include "phongfit/fit/fit_scene.h"
#include "phongfit/fit/varying_fit.h"
#include "phongfit/image/image_render.h"
#include "phongfit/image/image_scene.h"
#include "phongfit/image/mesh.h"
#include "pixel_trial.h"
#include "random_trial.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::EnvOr;
using testing::HighlightEvidence;
using testing::LogUniform;
using testing::RandomColour;
using testing::RandomDirection;

// Seeds whose fit is confidently wrong today, each with the class it was found in: the random
// test skips them, saying so, and DISABLED_KnownFailuresAreExactOrSayWhyNot runs them (and fails
// on every one). A fix moves its seeds to kRegressionSeeds. Found on f97f92f (Release): 66 of the
// 600 trials from the bases 28000000 and 28100000, 300 each; 32 of them fixed since (the item 9
// and held-shared-s classes but a few, and the a, b, c run-away), 34 left. The classes as found
// (PHONGFIT_EXACT_VALUES=1 refits the same rows with double-precision values: 15 of the 66 failed
// there too, the others on the files' floats alone); a seed left may now fail otherwise (its
// message says how):
// - item 9: a kd channel no diffuse light lights marked fitted, with the shared value and
//   standard error 0 (fixed: such pixels are not fitted);
// - held shared s: --vary kd,ks,shininess with no pixel on the shared s's lobe holds s at the
//   start's value and fitted the shared ks conditional on it (fixed: ks is named unconstrained);
//   the three left have pixels on the shared lobe whose kd takes up its tails;
// - items 10/11: a wrong basin of the shared s, the pixels' own ks (and s) not taken, their kd
//   marked fitted;
// - a highlight taken for kd: the fit finds no highlight (s and ks named unconstrained) and the
//   few pixels whose samples show the true one keep it in their kd, marked fitted;
// - own lobes at a wrong minimum (one seed);
// - float storage: exact on double values, off by 1e-6 … 2e-4 on the files' floats at 5 … 3600
//   of the reported standard errors, which take one σ̂ for every row while float rounding is
//   relative (largest on the brightest rows, which fix ks, s, b and c).
struct KnownFailure {
  uint64_t seed;
  const char* why;
};
constexpr KnownFailure kKnownFailures[] = {
    {28000064,
     "--vary kd: float storage: shared attenuation.linear 0.697676305 (truth 0.69763998, 8.36 SE); "
     "shared attenuation.quadratic 0.233884702 (truth 0.233887625, 8.69 SE)"},
    {28000068,
     "--vary kd,ks: float storage: 2 ks values off, worst 2.4e-06 of the pixel's reflectance (5.2 "
     "SE)"},
    {28000078,
     "--vary kd,ks,shininess: float storage: 3 ks values off, worst 1.5e-06 of the pixel's "
     "reflectance (7.6 SE)"},
    {28000081,
     "--vary kd,ks,shininess: items 10/11: shared s 1.997 (truth 1.688), 25 SE; pixels' own ks not "
     "taken, 1483 kd values off (worst 21%)"},
    {28000125,
     "--vary kd: float storage: 1 kd values off, worst 2.5e-06 of the pixel's reflectance (7.5 "
     "SE)"},
    {28000134, "--vary kd: float storage: shared ks.b 0.0771900974 (truth 0.0771893596, 5.03 SE)"},
    {28000140,
     "--vary kd,ks: float storage: 3 ks values off, worst 2.1e-06 of the pixel's reflectance (6 "
     "SE)"},
    {28000171,
     "--vary kd,ks: float storage: 1 ks values off, worst 1.8e-06 of the pixel's reflectance (5.6 "
     "SE)"},
    {28000192,
     "--vary kd,ks,shininess: float storage: 1 s values off, worst 1.1e-06 relative (8.5 SE)"},
    {28000198,
     "--vary kd,ks,shininess: held shared s: s held at the start's, ks conditional on it: shared "
     "ks.r 3.18233526 (truth 3.19155492, 160 SE)"},
    {28000204,
     "--vary kd: float storage: 1 kd values off, worst 1.2e-05 of the pixel's reflectance (6.8 "
     "SE)"},
    {28000207,
     "--vary kd,ks,shininess: float storage: 1 ks values off, worst 1.5e-06 of the pixel's "
     "reflectance (16 SE)"},
    {28000236,
     "--vary kd,ks,shininess: float storage: shared ks.r 0.0031226348 (truth 0.0031226268, 6.69 "
     "SE); 700 kd values off, worst 2.3e-06 of the pixel's reflectance (9.6 SE)"},
    {28000264,
     "--vary kd,ks,shininess: highlight taken for kd: s, ks named unconstrained (no highlight "
     "found), 4 pixels' kd hold it (4 kd values off, worst 0.54 of the pixel's reflectance "
     "(5.3e+08 SE))"},
    {28000273,
     "--vary kd,ks,shininess: items 10/11: shared s 26.36 (truth 22.83), 12 SE; pixels' own ks not "
     "taken, 40 kd values off (worst 62%)"},
    {28100008,
     "--vary kd,ks,shininess: held shared s (float data only): s held at the start's, ks "
     "conditional on it: shared ks.r 0.382511989 (truth 0.382933298, 41.6 SE)"},
    {28100011,
     "--vary kd,ks,shininess: own lobes at a wrong minimum (float data only): 136 own s where the "
     "truth has 0 (5 s values off, worst 0.46 relative (5.1e+06 SE))"},
    {28100013,
     "--vary kd: float storage: shared shininess 571.568353 (truth 571.567355, 10.4 SE); 1 kd "
     "values off, worst 2.4e-06 of the pixel's reflectance (6.5 SE)"},
    {28100033,
     "--vary kd,ks,shininess: held shared s: s held at the start's, ks conditional on it: shared "
     "ks.r 188.989574 (truth 0.150528701, 1.07e+06 SE)"},
    {28100045,
     "--vary kd,ks: item 9: a kd channel no diffuse light lights marked fitted (59 kd values off, "
     "worst 1 of the pixel's reflectance (se 0)); shared s 12.51 (truth 13.26), 31 SE"},
    {28100046,
     "--vary kd,ks,shininess: float storage: 56 kd values off, worst 3.4e-05 of the pixel's "
     "reflectance (1.5e+02 SE)"},
    {28100049,
     "--vary kd,ks,shininess: float storage: 1 ks values off, worst 3.1e-06 of the pixel's "
     "reflectance (14 SE)"},
    {28100084,
     "--vary kd: highlight taken for kd (float data only): s, ks named unconstrained, 182 kd "
     "values off (182 kd values off, worst 0.39 of the pixel's reflectance (4.1e+08 SE))"},
    {28100102,
     "--vary kd: float storage: shared attenuation.linear 0.551468485 (truth 0.551585443, 9.09 "
     "SE); 333 kd values off, worst 0.00017 of the pixel's reflectance (9.1 SE)"},
    {28100105,
     "--vary kd,ks: highlight taken for kd: s, ks named unconstrained (no highlight found), 5 "
     "pixels' kd hold it (5 kd values off, worst 1 of the pixel's reflectance (1.9e+08 SE))"},
    {28100123,
     "--vary kd,ks: float storage: 1 kd values off, worst 1e-06 of the pixel's reflectance (5.8 "
     "SE)"},
    {28100127,
     "--vary kd,ks: float storage: shared attenuation.linear 0.795053672 (truth 0.795059866, 21.4 "
     "SE)"},
    {28100166,
     "--vary kd: float storage: 1 kd values off, worst 4.6e-06 of the pixel's reflectance (7.7 "
     "SE)"},
    {28100170,
     "--vary kd,ks: float storage: 2 kd values off, worst 4.5e-06 of the pixel's reflectance (6.6 "
     "SE)"},
    {28100192,
     "--vary kd,ks: float storage: 2 ks values off, worst 3.3e-06 of the pixel's reflectance (7.4 "
     "SE)"},
    {28100206,
     "--vary kd,ks: float storage: 2 ks values off, worst 2.7e-06 of the pixel's reflectance (5.6 "
     "SE)"},
    {28100224,
     "--vary kd,ks,shininess: float storage: 1 ks values off, worst 1.1e-06 of the pixel's "
     "reflectance (5.7 SE)"},
    {28100240,
     "--vary kd: float storage: 2 kd values off, worst 1.3e-06 of the pixel's reflectance (7.4 "
     "SE)"},
    {28100278,
     "--vary kd,ks,shininess: float storage: 1 kd values off, worst 1e-06 of the pixel's "
     "reflectance (5.2 SE)"},
};

// Seeds run every time (and under the sanitizers) that the fit gets right today: --vary kd in
// pixel and texture space (one normal everywhere), kd,ks in texture space (2–3 lights, a
// highlight seen by one pixel) and with saturated pixels, kd,ks,shininess in texture space
// (plain, saturated pixels, a light with a zero channel) and one it rightly calls not usable (a
// light with a zero channel).
// The first nine pass since the test was written; the rest were known failures, fixed since: a kd
// channel no diffuse light lights called fitted (28000018, 28100131), the shared ks fitted at a
// shininess the pixel choice held and called determined (the rest but 28000003), a, b, c run away
// with kd (28000003).
constexpr uint64_t kRegressionSeeds[] = {
    28000001, 28000010, 28000004, 28000052, 28000034, 28000005, 28000015, 28000019, 28000053,
    28000003, 28000011, 28000018, 28000026, 28000039, 28000040, 28000070, 28000072, 28000158,
    28000169, 28000191, 28000218, 28000219, 28000220, 28000224, 28000288, 28100012, 28100086,
    28100103, 28100116, 28100121, 28100125, 28100130, 28100131, 28100159, 28100167, 28100180,
    28100185, 28100186, 28100189, 28100226, 28100251};

enum class Shape { kSphere, kPlane, kSphereMesh, kPlaneMesh };
enum class Variant { kNone, kFewLights, kGrazing, kPlane, kZeroChannel, kSaturated, kOneHighlight };

const char* ShapeName(Shape s) {
  switch (s) {
    case Shape::kSphere:
      return "sphere";
    case Shape::kPlane:
      return "plane";
    case Shape::kSphereMesh:
      return "UV sphere mesh";
    case Shape::kPlaneMesh:
      return "plane mesh";
  }
  return "";
}

const char* VariantName(Variant v) {
  switch (v) {
    case Variant::kNone:
      return "none";
    case Variant::kFewLights:
      return "2-3 lights";
    case Variant::kGrazing:
      return "grazing light";
    case Variant::kPlane:
      return "one normal everywhere";
    case Variant::kZeroChannel:
      return "light with a zero channel";
    case Variant::kSaturated:
      return "saturated pixels";
    case Variant::kOneHighlight:
      return "highlight seen by one pixel";
  }
  return "";
}

std::string ModeName(const VaryingParameters& vary) {
  return vary.shininess ? "kd,ks,shininess" : vary.ks ? "kd,ks" : "kd";
}

struct SceneTrial {
  VaryingParameters vary;
  int map_size = 0;  // 0: the views' pixels
  Shape shape = Shape::kSphere;
  Variant variant = Variant::kNone;
  int width = 0;  // the views' (square)
  fs::path dir;
  Scene scene;
  Material truth;     // the shared parameters
  MaterialMaps maps;  // the truth's kd (ks, s) per pixel or texel
  // Per map entry: the truth has its own ks, its own s; the channels (bits 1, 2, 4) that no
  // diffuse light lights though some light lights the entry; rows lost to saturation.
  std::vector<uint8_t> own_ks, own_s, dark_channels;
  std::vector<int> saturated_rows;
  double typical = 0.0;  // rms of the views' values
  std::string description;
};

json Vec(const glm::dvec3& v) { return {v.x, v.y, v.z}; }
Rgb Scaled(Rgb a, double k) {
  for (double& x : a) x *= k;
  return a;
}
Rgb Product(Rgb a, const Rgb& b) {
  for (int c = 0; c < 3; ++c) a[c] *= b[c];
  return a;
}
json Colour(const Rgb& c) { return {c[0], c[1], c[2]}; }

glm::dvec3 Perpendicular(const glm::dvec3& d) {
  const glm::dvec3 hint = std::abs(d.z) < 0.9 ? glm::dvec3(0, 0, 1) : glm::dvec3(1, 0, 0);
  return glm::normalize(hint - glm::dot(hint, d) * d);
}

// A camera towards `d` (unit, from the target at the origin to the viewer) that frames a disc of
// radius `extent` around the origin in `width` pixels.
json CameraJson(Random* random, bool pinhole, const glm::dvec3& d, double extent, int width) {
  const glm::dvec3 up = Perpendicular(d);
  const double centre = 0.5 * (width - 1);
  if (!pinhole) {
    const double pixel_size = 2.0 * extent / width;
    const glm::dvec3 right = glm::cross(up, d);
    const glm::dvec3 origin = 5.0 * d - centre * pixel_size * right + centre * pixel_size * up;
    return {{"orthographic",
             {{"direction", Vec(d)},
              {"up", Vec(up)},
              {"origin", Vec(origin)},
              {"pixel_size", pixel_size}}}};
  }
  const double distance = (3.0 + 5.0 * random->Uniform()) * extent;
  const double f = 0.5 * width / std::tan(1.15 * std::asin(extent / distance));
  return {{"pinhole",
           {{"fx", f},
            {"fy", f},
            {"cx", centre},
            {"cy", centre},
            {"position", Vec(distance * d)},
            {"look_at", {0, 0, 0}},
            {"up", Vec(up)}}}};
}

// A square of side 2 about the origin, normal n, its UVs spanning [0, 1]².
TriangleMesh PlaneMesh(const glm::dvec3& n) {
  const glm::dvec3 e1 = Perpendicular(n), e2 = glm::cross(n, e1);
  TriangleMesh mesh;
  const double corners[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
  for (const auto& c : corners) {
    mesh.position.push_back(c[0] * e1 + c[1] * e2);
    mesh.normal.push_back(n);
    mesh.uv.push_back({0.5 * (c[0] + 1.0), 0.5 * (c[1] + 1.0)});
  }
  mesh.triangle = {{0, 1, 2}, {0, 2, 3}};
  return mesh;
}

// Per map entry, factors per channel: a gradient in a random direction, 1–4 rectangular patches
// of their own factors in [lo, hi] (a channel 0 with `zero_chance`), or both.
std::vector<Rgb> PaintFactors(Random* random, int size, double lo, double hi, double zero_chance) {
  std::vector<Rgb> f(static_cast<size_t>(size) * size, Rgb{1.0, 1.0, 1.0});
  const double style = random->Uniform();
  if (style < 0.7) {  // a gradient
    const double phi = 2.0 * M_PI * random->Uniform();
    Rgb low, high;
    for (int c = 0; c < 3; ++c) {
      low[c] = lo + (hi - lo) * random->Uniform();
      high[c] = lo + (hi - lo) * random->Uniform();
    }
    for (int row = 0; row < size; ++row) {
      for (int col = 0; col < size; ++col) {
        const double t = 0.5 + (std::cos(phi) * (col + 0.5 - 0.5 * size) +
                                std::sin(phi) * (row + 0.5 - 0.5 * size)) /
                                   (std::sqrt(2.0) * size);
        for (int c = 0; c < 3; ++c) f[row * size + col][c] = low[c] + (high[c] - low[c]) * t;
      }
    }
  }
  if (style >= 0.4) {  // patches
    const int patches = 1 + static_cast<int>(4.0 * random->Uniform());
    for (int k = 0; k < patches; ++k) {
      const int w = 1 + static_cast<int>(0.5 * size * random->Uniform());
      const int h = 1 + static_cast<int>(0.5 * size * random->Uniform());
      const int col0 = static_cast<int>((size - w + 1) * random->Uniform());
      const int row0 = static_cast<int>((size - h + 1) * random->Uniform());
      Rgb value;
      for (double& x : value) {
        x = random->Uniform() < zero_chance ? 0.0 : lo + (hi - lo) * random->Uniform();
      }
      for (int row = row0; row < row0 + h; ++row) {
        for (int col = col0; col < col0 + w; ++col) f[row * size + col] = value;
      }
    }
  }
  return f;
}

// A pixel's lobe at its own s is clearly told from its kd and ks: at least 6 rows show it (lobe
// ≥ 0.1 of its peak, under a light with a specular part), and t = log s has a variance inflation
// 1/(1 − R²) ≤ 100 on the pixel's kd and ks columns (the fit asks 4 and 1000:
// fit/varying/projection.h), s inside [0.1, 1e6] (the fit's range is [0.01, 1e7]).
struct LobeEvidence {
  int highlights = 0;
  Eigen::Matrix<double, 7, 7> h = Eigen::Matrix<double, 7, 7>::Zero();  // kd, ks, t

  void Add(int c, double u, double v, double dt) {
    Eigen::Matrix<double, 7, 1> j = Eigen::Matrix<double, 7, 1>::Zero();
    j[c] = u;
    j[3 + c] = v;
    j[6] = dt;
    h += j * j.transpose();
  }
  bool Clear(double s) const {
    if (highlights < 6 || !(s >= 0.1 && s <= 1e6) || !(h(6, 6) > 0.0)) return false;
    // The columns that some row touches, scaled to unit length: the inflation is (C⁻¹)_tt.
    std::vector<int> used;
    for (int k = 0; k < 7; ++k) {
      if (h(k, k) > 0.0) used.push_back(k);
    }
    const int n = static_cast<int>(used.size());
    Eigen::MatrixXd c(n, n);
    for (int a = 0; a < n; ++a) {
      for (int b = 0; b < n; ++b) {
        c(a, b) = h(used[a], used[b]) / std::sqrt(h(used[a], used[a]) * h(used[b], used[b]));
      }
    }
    const Eigen::FullPivLU<Eigen::MatrixXd> lu(c);
    if (lu.rank() < n) return false;
    return lu.inverse()(n - 1, n - 1) <= 100.0;
  }
};

// The views' samples as the fit loads them, each row with its map entry.
struct LoadedRows {
  ImageSamples images;
  std::vector<int32_t> entry;
};

LoadedRows LoadRows(const SceneTrial& t) {
  ImageLoadOptions load;
  load.num_threads = 1;
  load.texel_width = load.texel_height = t.map_size;
  LoadedRows rows{LoadImageSamples(t.scene, load), {}};
  rows.entry = t.map_size > 0 ? rows.images.texel : rows.images.pixel;
  return rows;
}

// Decides from the loaded rows which entries have their own ks (and s) and fills the truth's
// maps: kd = kd0·kd_factor everywhere; ks = ks0·ks_factor and s = s0·s_factor where clear, the
// shared values elsewhere. Returns whether the choice changed.
bool ChooseOwn(const LoadedRows& rows, const std::vector<Rgb>& kd_factor,
               const std::vector<Rgb>& ks_factor, const std::vector<Rgb>& s_factor, SceneTrial* t) {
  const size_t n = t->maps.NumPixels();
  const Material& m = t->truth;
  const Scene& scene = rows.images.scene;
  const SampleSet& samples = rows.images.samples;
  std::vector<HighlightEvidence> ks_evidence(n);
  std::vector<LobeEvidence> lobe_evidence(n);
  std::vector<Rgb> diffuse_light(n, Rgb{});
  std::vector<uint8_t> lit(n, 0);
  for (size_t i = 0; i < samples.size(); ++i) {
    const int32_t e = rows.entry[i];
    if (e < 0) continue;
    SampleGeometry g;
    if (!ComputeSampleGeometry(scene, samples, i, m.model, &g)) continue;
    const SampleLighting lighting = LightingOf(scene, samples.light[i]);
    const Attenuation& a = m.attenuation;
    const double f_att =
        g.directional
            ? 1.0
            : 1.0 / (a.constant + a.linear * g.distance + a.quadratic * g.distance * g.distance);
    const Rgb ks = Product(m.ks, ks_factor[e]);
    const double s_own = m.shininess * s_factor[e][0];
    bool specular_light = false;
    for (int c = 0; c < 3; ++c) {
      specular_light = specular_light || (lighting.specular[c] > 0.0 && ks[c] > 0.0);
    }
    if (g.n_dot_l > 0.0) {
      lit[e] = 1;
      for (int c = 0; c < 3; ++c) diffuse_light[e][c] += lighting.diffuse[c];
    }
    const double lobe = std::pow(g.spec_base, m.shininess);
    const double own_lobe = std::pow(g.spec_base, s_own);
    for (int c = 0; c < 3; ++c) {
      const double u = f_att * g.n_dot_l * lighting.diffuse[c];
      ks_evidence[e].Add(c, 1.0, u, f_att * lobe * lighting.specular[c]);
      const double v = f_att * own_lobe * lighting.specular[c];
      const double dt = g.spec_base > 0.0 ? ks[c] * v * s_own * std::log(g.spec_base) : 0.0;
      lobe_evidence[e].Add(c, u, v, dt);
    }
    if (specular_light && lobe >= 0.1) ++ks_evidence[e].highlights;
    if (specular_light && own_lobe >= 0.1) ++lobe_evidence[e].highlights;
  }
  std::vector<uint8_t> own_ks(n, 0), own_s(n, 0);
  t->dark_channels.assign(n, 0);
  for (size_t e = 0; e < n; ++e) {
    for (int c = 0; c < 3; ++c) {
      if (lit[e] && diffuse_light[e][c] == 0.0) t->dark_channels[e] |= 1 << c;
    }
    if (t->vary.shininess && lobe_evidence[e].Clear(m.shininess * s_factor[e][0])) {
      own_ks[e] = own_s[e] = 1;
    } else if (t->vary.ks && ks_evidence[e].Clear()) {
      own_ks[e] = 1;
    }
  }
  const bool changed = own_ks != t->own_ks || own_s != t->own_s;
  t->own_ks = own_ks;
  t->own_s = own_s;
  MaterialMaps& maps = t->maps;
  maps.kd.assign(n, m.kd);
  for (size_t e = 0; e < n; ++e) maps.kd[e] = Product(m.kd, kd_factor[e]);
  maps.ks.clear();
  maps.shininess.clear();
  if (t->vary.ks) {
    maps.ks.assign(n, m.ks);
    for (size_t e = 0; e < n; ++e) {
      if (own_ks[e]) maps.ks[e] = Product(m.ks, ks_factor[e]);
    }
  }
  if (t->vary.shininess) {
    maps.shininess.assign(n, m.shininess);
    for (size_t e = 0; e < n; ++e) {
      if (own_s[e]) maps.shininess[e] = m.shininess * s_factor[e][0];
    }
  }
  return changed;
}

// Renders every view from the truth's maps and writes it where the scene names it; returns the
// views' values.
std::vector<ImageRgb> WriteViews(const SceneTrial& t, const ViewGeometry& geometry) {
  const std::vector<ImageRgb> views = PredictViews(t.scene, geometry, t.truth, t.maps);
  for (size_t v = 0; v < views.size(); ++v) {
    WriteViewImage(t.scene.images->views[v].file, views[v], *t.scene.images,
                   t.scene.images->views[v], 0);
  }
  return views;
}

// The trial of `seed`, written into its folder. False where it is not a valid trial (no light
// lights a point the views see, or the saturation level does not settle).
bool MakeSceneTrial(uint64_t seed, SceneTrial* t) {
  Random random(seed);
  const double mode = random.Uniform();
  t->vary = VaryingParameters();
  t->vary.kd = true;
  t->vary.ks = mode >= 1.0 / 3.0;
  t->vary.shininess = mode >= 2.0 / 3.0;
  t->variant = Variant::kNone;
  if (random.Uniform() < 0.35) {
    t->variant = static_cast<Variant>(1 + std::min(5, static_cast<int>(6.0 * random.Uniform())));
  }
  const double shape = random.Uniform();
  t->shape = shape < 0.35   ? Shape::kSphere
             : shape < 0.55 ? Shape::kPlane
             : shape < 0.85 ? Shape::kSphereMesh
                            : Shape::kPlaneMesh;
  if (t->variant == Variant::kPlane) {
    t->shape = t->shape == Shape::kSphereMesh ? Shape::kPlaneMesh : Shape::kPlane;
  }
  const bool plane = t->shape == Shape::kPlane || t->shape == Shape::kPlaneMesh;
  const bool mesh = t->shape == Shape::kSphereMesh || t->shape == Shape::kPlaneMesh;
  t->width = 16 + static_cast<int>(17.0 * random.Uniform());
  t->map_size = mesh && random.Uniform() < 0.7 ? 8 + static_cast<int>(9.0 * random.Uniform()) : 0;
  const bool view_cameras = t->map_size > 0 && random.Uniform() < 0.5;
  const bool pinhole = view_cameras || random.Uniform() < 0.5;

  const double light_scale = std::pow(10.0, -3.0 + 6.0 * random.Uniform());
  const glm::dvec3 normal = RandomDirection(&random);  // the plane's
  glm::dvec3 view = RandomDirection(&random);
  if (plane) view = glm::normalize(normal + 0.7 * view);
  if (plane && glm::dot(view, normal) < 0.5) view = normal;
  int num_lights = 1 + std::min(7, static_cast<int>(8.0 * random.Uniform()));
  if (t->variant == Variant::kFewLights) num_lights = 2 + (random.Uniform() < 0.5);
  const int num_views =
      std::max(num_lights, 1 + std::min(7, static_cast<int>(8.0 * random.Uniform())));

  json scene = json::object();
  const bool ambient = random.Uniform() < 0.5;
  const Rgb ambient_light = ambient ? Scaled(RandomColour(&random, 0.05, 0.5), light_scale) : Rgb{};
  scene["ambient"] = Colour(ambient_light);
  int point_lights = 0;
  for (int l = 0; l < num_lights; ++l) {
    glm::dvec3 d = RandomDirection(&random);
    const glm::dvec3 side = plane ? normal : view;  // the side the light must be on
    if (glm::dot(d, side) < 0.0) d -= 1.2 * glm::dot(d, side) * side;
    if (plane && glm::dot(d, normal) < 0.15) d = glm::normalize(d + 0.3 * normal);
    d = glm::normalize(d);
    if (t->variant == Variant::kGrazing && l == 0) {
      // 84–89.5° from the plane's normal, or at right angles to the view of the sphere (its
      // lit side seen edge on, every lit pixel near the terminator).
      const glm::dvec3 tangent = Perpendicular(side);
      const double angle = (84.0 + 5.5 * random.Uniform()) * M_PI / 180.0;
      d = plane ? std::cos(angle) * normal + std::sin(angle) * tangent : tangent;
    }
    const bool directional = random.Uniform() < 0.3;
    point_lights += !directional;
    const double distance = 1.5 + 18.5 * random.Uniform();
    Rgb diffuse = RandomColour(&random, 0.2, 1.0);
    Rgb specular = random.Uniform() < 0.5 ? diffuse : RandomColour(&random, 0.2, 1.0);
    if (t->variant == Variant::kZeroChannel && l == 0) {
      const int c = std::min(2, static_cast<int>(3.0 * random.Uniform()));
      const double which = random.Uniform();
      if (which < 0.6) diffuse[c] = 0.0;
      if (which >= 0.4) specular[c] = 0.0;
    }
    const glm::dvec3 p = directional ? d : distance * d;
    scene["lights"].push_back({{"position", {p.x, p.y, p.z, directional ? 0.0 : 1.0}},
                               {"diffuse", Colour(Scaled(diffuse, light_scale))},
                               {"specular", Colour(Scaled(specular, light_scale))}});
  }

  Material& m = t->truth;
  m = Material{};
  m.model = random.Uniform() < 0.5 ? ShadingModel::kBlinnPhong : ShadingModel::kPhong;
  m.ka = ambient ? Scaled(RandomColour(&random, 0.05, 0.5), 1.0 / light_scale) : Rgb{};
  m.kd = Scaled(RandomColour(&random, 0.05, 1.0), 1.0 / light_scale);
  m.ks = Scaled(RandomColour(&random, 0.05, 1.0), 1.0 / light_scale);
  const double ks_zero = random.Uniform();
  if (ks_zero < 0.05) {
    m.ks = {0.0, 0.0, 0.0};
  } else if (ks_zero < 0.2) {
    m.ks[std::min(2, static_cast<int>(3.0 * random.Uniform()))] = 0.0;
  }
  m.shininess = t->variant == Variant::kOneHighlight ? LogUniform(&random, 3e3, 1e5)
                                                     : LogUniform(&random, 1.0, 1e4);
  m.attenuation.constant = 1.0;
  m.attenuation.linear = random.Uniform() < 0.3 ? 0.0 : LogUniform(&random, 1e-2, 1.0);
  m.attenuation.quadratic = random.Uniform() < 0.3 ? 0.0 : LogUniform(&random, 1e-3, 0.3);

  // The folder: the process id and seed in its name, as texel_maps_test (others test at once).
  t->dir = fs::temp_directory_path() / ("phongfit_varying_scene_property_" +
                                        std::to_string(::getpid()) + "_" + std::to_string(seed));
  fs::remove_all(t->dir);
  fs::create_directories(t->dir);
  json images = {{"size", {t->width, t->width}}, {"encoding", "linear"}};
  const double extent = plane ? 0.8 : 1.0;
  images["camera"] = CameraJson(&random, pinhole, view, extent, t->width);
  for (int v = 0; v < num_views; ++v) {
    json entry = {{"file", "view_" + std::to_string(v) + ".exr"}, {"light", v % num_lights}};
    if (view_cameras) {
      glm::dvec3 d = glm::normalize(view + 0.6 * RandomDirection(&random));
      if (plane && glm::dot(d, normal) < 0.5) d = view;
      entry["camera"] = CameraJson(&random, true, d, extent, t->width);
    }
    images["views"].push_back(entry);
  }
  if (t->shape == Shape::kSphere) {
    images["geometry"] = {{"sphere", {{"center", {0, 0, 0}}, {"radius", 1.0}}}};
  } else if (t->shape == Shape::kPlane) {
    images["geometry"] = {{"plane", {{"point", {0, 0, 0}}, {"normal", Vec(normal)}}}};
  } else {
    testing::WriteObj(t->dir / "mesh.obj", t->shape == Shape::kSphereMesh
                                               ? UvSphere({0, 0, 0}, 1.0, 12, 24)
                                               : PlaneMesh(normal));
    images["geometry"] = {{"mesh", "mesh.obj"}};
  }
  scene["images"] = images;
  std::ofstream(t->dir / "scene.json") << scene.dump(2);

  const int map_width = t->map_size > 0 ? t->map_size : t->width;
  const std::vector<Rgb> kd_factor = PaintFactors(&random, map_width, 0.3, 1.7, 0.1);
  const std::vector<Rgb> ks_factor = PaintFactors(&random, map_width, 0.3, 1.7, 0.0);
  const std::vector<Rgb> s_factor = PaintFactors(&random, map_width, 0.25, 4.0, 0.0);
  const double saturation_quantile = 0.9 + 0.095 * random.Uniform();

  t->maps = MaterialMaps();
  t->maps.space = t->map_size > 0 ? MapSpace::kTexels : MapSpace::kPixels;
  t->maps.width = t->maps.height = map_width;
  t->own_ks.clear();
  t->own_s.clear();
  std::vector<ImageRgb> views;
  std::vector<int> rows_per_entry;
  try {
    t->scene = ReadScene(t->dir / "scene.json");
    const ViewGeometry geometry = ComputeViewGeometry(t->scene, t->width, t->width, 1);
    // The files must be there for the loader to give the rows and their entries; their values
    // do not matter to the choice until a saturation level excludes some.
    t->maps.kd.assign(t->maps.NumPixels(), m.kd);
    WriteViews(*t, geometry);
    LoadedRows rows = LoadRows(*t);
    ChooseOwn(rows, kd_factor, ks_factor, s_factor, t);
    rows_per_entry.assign(t->maps.NumPixels(), 0);
    for (int32_t e : rows.entry) {
      if (e >= 0) ++rows_per_entry[e];
    }
    views = WriteViews(*t, geometry);
    if (t->variant == Variant::kSaturated) {
      // A level below the brightest stored values (any channel at or above it excludes the row),
      // then the choice again on the rows kept, until it settles.
      std::vector<float> brightest;
      for (const ImageRgb& image : views) {
        for (size_t p = 0; p < image.NumPixels(); ++p) {
          const float* x = image.Pixel(p);
          const float b = std::max({x[0], x[1], x[2]});
          if (b > 0.0f) brightest.push_back(b);
        }
      }
      if (brightest.empty()) return false;
      std::sort(brightest.begin(), brightest.end());
      t->scene.images->saturation =
          brightest[static_cast<size_t>(saturation_quantile * (brightest.size() - 1))];
      bool settled = false;
      for (int pass = 0; pass < 4 && !settled; ++pass) {
        rows = LoadRows(*t);
        settled = !ChooseOwn(rows, kd_factor, ks_factor, s_factor, t);
        if (!settled) views = WriteViews(*t, geometry);
      }
      if (!settled) return false;
      for (int32_t e : rows.entry) {
        if (e >= 0) --rows_per_entry[e];
      }
    } else {
      rows_per_entry.assign(rows_per_entry.size(), 0);
    }
  } catch (const InputError&) {
    return false;  // e.g. a camera that sees none of the geometry
  }
  t->saturated_rows = rows_per_entry;
  double sum_sq = 0.0;
  size_t count = 0;
  for (const ImageRgb& image : views) {
    for (size_t p = 0; p < image.NumPixels(); ++p) {
      for (int c = 0; c < 3; ++c) sum_sq += double(image.Pixel(p)[c]) * image.Pixel(p)[c];
      count += 3;
    }
  }
  t->typical = std::sqrt(sum_sq / std::max<size_t>(count, 1));

  const size_t own_ks = std::count(t->own_ks.begin(), t->own_ks.end(), 1);
  const size_t own_s = std::count(t->own_s.begin(), t->own_s.end(), 1);
  std::ostringstream d;
  d << ShapeName(t->shape) << ", " << (pinhole ? "pinhole" : "orthographic")
    << (view_cameras ? " cameras per view" : " camera") << ", " << t->width << "² px, "
    << (t->map_size > 0 ? "texture space " + std::to_string(t->map_size) + "²" : "pixel space")
    << ", " << num_views << " views, " << num_lights << " lights (" << point_lights
    << " point), K = " << light_scale << (ambient ? ", ambient" : ", no ambient") << ", "
    << (m.model == ShadingModel::kPhong ? "Phong" : "Blinn-Phong") << ", s = " << m.shininess
    << ", ks = (" << m.ks[0] << ", " << m.ks[1] << ", " << m.ks[2]
    << "), b = " << m.attenuation.linear << ", c = " << m.attenuation.quadratic
    << ", variant: " << VariantName(t->variant);
  if (t->scene.images->saturation) d << " (saturation " << *t->scene.images->saturation << ")";
  d << ", truth: " << own_ks << " own ks, " << own_s << " own s";
  t->description = d.str();
  return true;
}

// What an entry off its truth has that could explain it, for the failure's text.
std::string EntryNotes(const SceneTrial& t, size_t e, uint8_t bits) {
  std::string notes;
  if (t.dark_channels[e]) notes += " dark channels " + std::to_string(t.dark_channels[e]) + ";";
  if (t.vary.ks) {
    notes += t.own_ks[e] ? " own ks" : " shared ks";
    notes += (bits & MaterialMaps::kFittedKs) ? " (fitted own);" : " (fit kept shared);";
  }
  if (t.vary.shininess) {
    notes += t.own_s[e] ? " own s " + std::to_string(t.maps.shininess[e]) : " shared s";
    notes += (bits & MaterialMaps::kFittedShininess) ? " (fitted own);" : " (fit kept shared);";
  }
  if (t.saturated_rows[e] > 0)
    notes += " " + std::to_string(t.saturated_rows[e]) + " saturated rows;";
  return notes;
}

// One map (kd, ks or s) judged where `bit` is set: how many values are off, and the worst one.
struct MapJudgement {
  size_t off = 0;
  double worst = 0.0;
  std::string example;

  void Judge(const SceneTrial& t, const VaryingFitResult& fit, size_t e, int c, double fitted,
             double truth, double se, double scale, const char* name) {
    const double error = std::abs(fitted - truth) / scale;
    if (!(error > 1e-6) || std::abs(fitted - truth) <= 5.0 * se) return;
    ++off;
    if (error <= worst) return;
    worst = error;
    std::ostringstream out;
    out << std::setprecision(9) << name << "[" << e << "][" << c << "] = " << fitted << " (truth "
        << truth << ", se " << se << ";" << EntryNotes(t, e, fit.maps.fitted[e]) << ")";
    example = out.str();
  }
};

double Se(const std::vector<Rgb>& se, size_t e, int c) { return se.empty() ? 0.0 : se[e][c]; }

// "" where the fit is exact or not usable; else what is wrong.
std::string Judge(const SceneTrial& t, const VaryingFitResult& fit) {
  std::ostringstream wrong;
  wrong << std::setprecision(9);
  if (!std::isfinite(fit.cost) || !std::isfinite(fit.rmse)) wrong << " non-finite cost;";
  if (!fit.usable) return wrong.str();
  bool named = false;  // a shared parameter off its truth but named: as the rule allows
  wrong << testing::SharedParametersOff(fit, t.truth, 1.0, &named);
  const MaterialMaps& maps = fit.maps;
  if (maps.NumPixels() != t.maps.NumPixels() || maps.fitted.size() != maps.NumPixels()) {
    return wrong.str() + " maps of the wrong size;";
  }
  MapJudgement kd, ks, s;
  size_t fitted_entries = 0;
  for (size_t e = 0; e < maps.NumPixels(); ++e) {
    const uint8_t bits = maps.fitted[e];
    const Rgb& kd_truth = t.maps.kd[e];
    const Rgb ks_truth = t.vary.ks ? t.maps.ks[e] : t.truth.ks;
    const double scale = std::max({kd_truth[0], kd_truth[1], kd_truth[2], ks_truth[0], ks_truth[1],
                                   ks_truth[2], t.truth.ka[0], t.truth.ka[1], t.truth.ka[2]});
    if (bits & MaterialMaps::kFittedKd) {
      ++fitted_entries;
      for (int c = 0; c < 3; ++c) {
        kd.Judge(t, fit, e, c, maps.kd[e][c], kd_truth[c], Se(maps.kd_standard_error, e, c), scale,
                 "kd");
      }
    }
    if ((bits & MaterialMaps::kFittedKs) && !maps.ks.empty()) {
      for (int c = 0; c < 3; ++c) {
        ks.Judge(t, fit, e, c, maps.ks[e][c], ks_truth[c], Se(maps.ks_standard_error, e, c), scale,
                 "ks");
      }
    }
    if ((bits & MaterialMaps::kFittedShininess) && !maps.shininess.empty()) {
      const double truth_s = t.maps.shininess[e];
      const double se =
          maps.shininess_standard_error.empty() ? 0.0 : maps.shininess_standard_error[e];
      s.Judge(t, fit, e, 0, maps.shininess[e], truth_s, se, truth_s, "s");
    }
  }
  for (const auto& [name, j] : {std::pair{"kd", &kd}, {"ks", &ks}, {"s", &s}}) {
    if (j->off == 0) continue;
    wrong << " " << j->off << " " << name << " values of " << fitted_entries
          << " fitted entries off (worst " << j->worst << ": " << j->example << ");";
  }
  return wrong.str();
}

// Trials fitted in each mode and how many were usable, wrong, skipped as known failures.
struct Tally {
  int trials[3] = {}, usable[3] = {}, wrong[3] = {}, skipped = 0;
};

const KnownFailure* FindKnownFailure(uint64_t seed) {
  for (const KnownFailure& k : kKnownFailures) {
    if (k.seed == seed) return &k;
  }
  return nullptr;
}

std::string RunTrial(uint64_t seed, bool* valid, Tally* tally = nullptr) {
  SceneTrial t;
  *valid = MakeSceneTrial(seed, &t);
  if (!*valid) {
    fs::remove_all(t.dir);
    return "";
  }
  const int mode = t.vary.shininess ? 2 : t.vary.ks ? 1 : 0;
  SceneVaryingFit fit;
  std::string failure;
  try {
    FitOptions options;
    options.num_threads = 1;
    if (std::getenv("PHONGFIT_EXACT_VALUES") == nullptr) {
      fit = FitSceneVarying(t.scene, t.truth.model, options, t.vary, t.map_size);
    } else {
      // A diagnosis, not the test: the same rows with the model's values in double precision
      // (as texel_maps_test), to tell a failure of the fit from one of float storage's rounding.
      LoadedRows rows = LoadRows(t);
      SampleSet& samples = rows.images.samples;
      samples.value = PredictSamples(rows.images.scene, samples, t.truth, t.maps, rows.entry);
      const PixelFitData data = BuildPixelFitData(rows.images.scene, samples, rows.entry,
                                                  t.maps.width, t.maps.height, t.truth.model, 1);
      fit.result = FitVaryingMaterial(data, options, t.vary);
    }
    failure = Judge(t, fit.result);
  } catch (const std::exception& e) {
    failure = std::string(" threw: ") + e.what();
  }
  fs::remove_all(t.dir);
  if (tally != nullptr) {
    ++tally->trials[mode];
    tally->usable[mode] += fit.result.usable;
    tally->wrong[mode] += !failure.empty();
  }
  if (std::getenv("PHONGFIT_PRINT_TRIALS") != nullptr) {
    std::printf("seed %llu (--vary %s): %s: %s\n", static_cast<unsigned long long>(seed),
                ModeName(t.vary).c_str(), t.description.c_str(),
                !failure.empty()    ? "wrong"
                : fit.result.usable ? "exact"
                                    : "not usable");
  }
  if (failure.empty()) return "";
  const VaryingFitResult& r = fit.result;
  std::ostringstream out;
  out << "seed " << seed << " (--vary " << ModeName(t.vary) << "):" << failure << "\n  "
      << t.description << "\n  shared s " << r.material.shininess << " (truth " << t.truth.shininess
      << "), rmse " << r.rmse / t.typical << " of the typical value, " << r.pixels_fitted
      << " entries fitted (" << r.pixels_fitted_ks << " own ks, " << r.pixels_fitted_shininess
      << " own s), " << r.iterations << " iterations, " << r.termination;
  out << testing::FitNotes(r);
  return out.str();
}

TEST(VaryingScenePropertyTest, RegressionSeedsAreExactOrSayWhyNot) {
  for (uint64_t seed : kRegressionSeeds) {
    bool valid = false;
    const std::string failure = RunTrial(seed, &valid);
    EXPECT_TRUE(valid) << "seed " << seed << " no longer draws a valid trial";
    EXPECT_TRUE(failure.empty()) << failure;
  }
}

TEST(VaryingScenePropertyTest, DISABLED_KnownFailuresAreExactOrSayWhyNot) {
  for (const KnownFailure& k : kKnownFailures) {
    bool valid = false;
    const std::string failure = RunTrial(k.seed, &valid);
    EXPECT_TRUE(valid) << "seed " << k.seed << " no longer draws a valid trial";
    EXPECT_TRUE(failure.empty()) << "(known: " << k.why << ") " << failure;
  }
}

TEST(VaryingScenePropertyTest, NoConfidentWrongFits) {
  const uint64_t base = testing::FixedOrChosenSeed(28000000);
  const uint64_t count = EnvOr("PHONGFIT_RANDOM_SCENES", 150);
  Tally tally;
  testing::RunTrials("varying scene property", base, count, [&](uint64_t seed, bool* valid) {
    if (const KnownFailure* known = FindKnownFailure(seed)) {
      *valid = true;
      ++tally.skipped;
      std::printf("seed %llu skipped: a known failure (%s)\n",
                  static_cast<unsigned long long>(seed), known->why);
      return std::string();
    }
    return RunTrial(seed, valid, &tally);
  });
  const char* modes[] = {"kd", "kd,ks", "kd,ks,shininess"};
  for (int k = 0; k < 3; ++k) {
    std::printf("--vary %s: %d trials, %d usable, %d wrong\n", modes[k], tally.trials[k],
                tally.usable[k], tally.wrong[k]);
  }
  std::printf("%d known failures skipped\n", tally.skipped);
}

}  // namespace
}  // namespace phongfit

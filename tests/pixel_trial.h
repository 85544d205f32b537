// Random per-pixel scenes for property and golden tests of the per-pixel fit (fit/varying_fit.h):
// the random valid scenes of random_trial.h, each of the trial's first kPixels points a pixel seen
// under every light, with a kd of its own (the trial's kd times 0.3–1.7 per channel, a channel 0
// now and then) and, in half the trials (vary_ks), a ks of its own where its samples clearly show
// its highlight. A seed gives the same trial on every platform.
#ifndef PHONGFIT_TESTS_PIXEL_TRIAL_H_
#define PHONGFIT_TESTS_PIXEL_TRIAL_H_

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iomanip>
#include <sstream>
#include <string>
#include <vector>

#include "phongfit/core/samples.h"
#include "phongfit/core/shading.h"
#include "phongfit/core/synth.h"
#include "phongfit/fit/varying_fit.h"
#include "random_trial.h"

namespace phongfit::testing {

constexpr size_t kPixels = 300;  // the trial's first points, each a pixel under every light

// What a pixel's rows say of an own ks: the columns of kd and ks in its least squares (the fit's u
// and v) summed per channel, and how many rows show its highlight. Clear() where it clearly shows
// it: 4 rows with the lobe ≥ 0.1 of its peak under a light with a specular part, and 1 − ρ² ≥ 0.01
// for the kd and ks columns in every channel (ten times the fit's separation threshold, 1e-3, and
// one row above its 3: fit/varying/projection.h). A test gives a pixel its own ks only there:
// elsewhere a ks of its own would be data the model with a shared ks cannot explain, and between
// the margins the truth is the shared ks, which either choice of the fit recovers.
struct HighlightEvidence {
  int highlights = 0;
  Rgb uu{}, vv{}, uv{};

  void Add(int c, double w, double u, double v) {
    uu[c] += w * u * u;
    vv[c] += w * v * v;
    uv[c] += w * u * v;
  }
  bool Clear() const {
    bool separate = highlights >= 4;
    for (int c = 0; c < 3 && separate; ++c) {
      separate = uv[c] * uv[c] <= (1.0 - 1e-2) * uu[c] * vv[c];
    }
    return separate;
  }
};

struct PixelTrial {
  Trial trial;
  bool vary_ks = false;
  SampleSet samples;  // kPixels × lights rows
  std::vector<int32_t> pixel;
  std::vector<Rgb> kd, ks;  // per pixel, the truth (ks: the shared one where not its own)
  std::vector<uint8_t> own_ks;
  double typical = 0.0;  // rms of the values
};

// The rows of each pixel under every light, with their values rendered from the pixel's kd and
// ks by the model's linearity in them: I = I(kd = ks = 0) + Σ_c kd_c·∂I/∂kd_c + ks_c·∂I/∂ks_c,
// each part by the library (RenderSamples).
inline bool MakePixelTrial(uint64_t seed, PixelTrial* out) {
  Trial& trial = out->trial;
  if (!MakeTrial(seed, kPixels, &trial) || trial.samples.size() < kPixels) return false;
  Random random(seed ^ 0x9e3779b97f4a7c15ull);
  out->vary_ks = random.Uniform() < 0.5;
  const Material& m = trial.truth;
  SampleSet& s = out->samples;
  s = SampleSet{};
  out->pixel.clear();
  for (size_t l = 0; l < trial.scene.lights.size(); ++l) {
    for (size_t p = 0; p < kPixels; ++p) {
      s.light.push_back(static_cast<int32_t>(l));
      s.position.push_back(trial.samples.position[p]);
      s.normal.push_back(trial.samples.normal[p]);
      s.value.push_back({0.0, 0.0, 0.0});
      if (!trial.samples.viewer.empty()) s.viewer.push_back(trial.samples.viewer[p]);
      if (trial.weight_scale > 0.0) {
        s.weight.push_back(trial.weight_scale * (0.5 + 1.5 * random.Uniform()));
      }
      out->pixel.push_back(static_cast<int32_t>(p));
    }
  }
  out->kd.assign(kPixels, m.kd);
  for (Rgb& kd : out->kd) {
    for (double& x : kd) x *= random.Uniform() < 0.05 ? 0.0 : 0.3 + 1.4 * random.Uniform();
  }
  // Which pixels clearly show their highlight (HighlightEvidence): only those get a ks of their
  // own.
  std::vector<HighlightEvidence> evidence(kPixels);
  SampleSet lambert = s, specular = s;
  for (size_t i = 0; i < s.size(); ++i) {
    SampleGeometry g;
    if (!ComputeSampleGeometry(trial.scene, s, i, m.model, &g)) return false;
    const SampleLighting lighting = LightingOf(trial.scene, s.light[i]);
    const double lobe = std::pow(g.spec_base, m.shininess);
    const size_t p = out->pixel[i];
    const Attenuation& a = m.attenuation;
    const double f_att =
        g.directional
            ? 1.0
            : 1.0 / (a.constant + a.linear * g.distance + a.quadratic * g.distance * g.distance);
    const double w = s.Weight(i);
    bool lit_specular = false;
    for (int c = 0; c < 3; ++c) {
      // The columns of kd and ks in the pixel's least squares (the fit's u and v).
      const double u = f_att * g.n_dot_l * lighting.diffuse[c];
      const double v = f_att * lobe * lighting.specular[c];
      evidence[p].Add(c, w, u, v);
      lit_specular = lit_specular || (lighting.specular[c] > 0.0 && m.ks[c] > 0.0);
    }
    if (lit_specular && lobe >= 0.1) ++evidence[p].highlights;
  }
  out->ks.assign(kPixels, m.ks);
  out->own_ks.assign(kPixels, 0);
  for (size_t p = 0; p < kPixels && out->vary_ks; ++p) {
    if (!evidence[p].Clear()) continue;
    out->own_ks[p] = 1;
    for (double& x : out->ks[p]) x *= 0.3 + 1.4 * random.Uniform();
  }
  Material rest = m, diffuse = m, highlight = m;
  rest.kd = {0.0, 0.0, 0.0};
  if (out->vary_ks) rest.ks = {0.0, 0.0, 0.0};
  diffuse.ka = diffuse.ks = {0.0, 0.0, 0.0};
  diffuse.kd = {1.0, 1.0, 1.0};
  highlight.ka = highlight.kd = {0.0, 0.0, 0.0};
  highlight.ks = {1.0, 1.0, 1.0};
  RenderSamples(trial.scene, rest, &s);
  RenderSamples(trial.scene, diffuse, &lambert);
  RenderSamples(trial.scene, highlight, &specular);
  double sum_sq = 0.0;
  for (size_t i = 0; i < s.size(); ++i) {
    const size_t p = out->pixel[i];
    for (int c = 0; c < 3; ++c) {
      s.value[i][c] += out->kd[p][c] * lambert.value[i][c];
      if (out->vary_ks) s.value[i][c] += out->ks[p][c] * specular.value[i][c];
      const double x = s.value[i][c] / trial.light_scale;
      sum_sq += x * x;
    }
  }
  out->typical = trial.light_scale * std::sqrt(sum_sq / (3.0 * s.size()));
  return true;
}

// True where parameter `index` is named in fit.fixed (the plan left it out, with a reason) or
// fit.unconstrained (the data do not determine it).
inline bool NamedInFit(const VaryingFitResult& fit, int index) {
  for (const auto* list : {&fit.fixed, &fit.unconstrained}) {
    for (const auto& [i, why] : *list) {
      if (i == index) return true;
    }
  }
  return false;
}

// The shared parameters of a per-pixel fit (kd aside: the maps') off the truth's: each must be
// within 1e-6 of it, or within 5 standard errors (determined only that well in double
// precision), or named in fit.fixed or fit.unconstrained (then `*named` is set). A zero truth is
// judged against the size of its group: reflectances against the largest of the material's, b
// and c against what they add to a at distances of `unit`. "" where none is off.
inline std::string SharedParametersOff(const VaryingFitResult& fit, const Material& truth_material,
                                       double unit, bool* named) {
  std::ostringstream wrong;
  wrong << std::setprecision(9);
  const auto fitted = MaterialToTheta(fit.material);
  const auto truth = MaterialToTheta(truth_material);
  double reflectance = 0.0;
  for (int k = kKa; k < kLogShininess; ++k) reflectance = std::max(reflectance, truth[k]);
  for (int k = 0; k < kNumParameters; ++k) {
    if (k >= kKd && k < kKd + 3) continue;  // kd is the maps'
    double f = fitted[k], x = truth[k];
    if (k == kLogShininess) f = std::exp(f), x = std::exp(x);
    double reference = std::abs(x);
    if (k < kLogShininess) reference = std::max(reference, reflectance);
    if (k == kAttLinear) reference = std::max(reference, 1.0 / unit);
    if (k == kAttQuadratic) reference = std::max(reference, 1.0 / (unit * unit));
    if (k == kAttConstant) reference = 1.0;
    if (!(std::abs(f - x) / reference > 1e-6)) continue;
    if (std::abs(f - x) <= 5.0 * fit.standard_error[k]) continue;
    if (NamedInFit(fit, k)) {
      *named = true;
      continue;
    }
    wrong << " shared " << ParameterName(k) << " " << f << " (truth " << x << ", se "
          << fit.standard_error[k] << ");";
  }
  return wrong.str();
}

// What a per-pixel fit says of itself, a line each: held and unconstrained parameters with their
// reasons, and its warnings.
inline std::string FitNotes(const VaryingFitResult& fit) {
  std::string out;
  for (const auto& [index, why] : fit.fixed) {
    out += "\n  fixed: " + std::string(ParameterName(index)) + ": " + why;
  }
  for (const auto& [index, why] : fit.unconstrained) {
    out += "\n  unconstrained: " + std::string(ParameterName(index)) + ": " + why;
  }
  for (const std::string& w : fit.warnings) out += "\n  warning: " + w;
  return out;
}

}  // namespace phongfit::testing

#endif  // PHONGFIT_TESTS_PIXEL_TRIAL_H_

// Random per-pixel scenes for property and golden tests of the per-pixel fit (fit/varying_fit.h):
// the random valid scenes of random_trial.h, each of the trial's first kPixels points a pixel seen
// under every light, with a kd of its own (the trial's kd times 0.3–1.7 per channel, a channel 0
// now and then) and, in half the trials (vary_ks), a ks of its own where its samples clearly show
// its highlight. A seed gives the same trial on every platform.
#ifndef PHONGFIT_TESTS_PIXEL_TRIAL_H_
#define PHONGFIT_TESTS_PIXEL_TRIAL_H_

#include <cmath>
#include <cstdint>
#include <vector>

#include "phongfit/core/samples.h"
#include "phongfit/core/shading.h"
#include "phongfit/core/synth.h"
#include "random_trial.h"

namespace phongfit::testing {

constexpr size_t kPixels = 300;  // the trial's first points, each a pixel under every light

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
  // Which pixels clearly show their highlight: 4 rows with the lobe ≥ 0.1 of its peak under a
  // light with a specular part, and 1 − ρ² ≥ 0.01 for the kd and ks columns (ten times the fit's
  // thresholds, 3 and 1e-3). Only those get a ks of their own: elsewhere a ks of its own would be
  // data the model with a shared ks cannot explain, and between the margins the truth is the
  // shared ks, which either choice of the fit recovers.
  std::vector<int> highlights(kPixels, 0);
  std::vector<Rgb> uu(kPixels, Rgb{}), vv(kPixels, Rgb{}), uv(kPixels, Rgb{});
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
      uu[p][c] += w * u * u;
      vv[p][c] += w * v * v;
      uv[p][c] += w * u * v;
      lit_specular = lit_specular || (lighting.specular[c] > 0.0 && m.ks[c] > 0.0);
    }
    if (lit_specular && lobe >= 0.1) ++highlights[p];
  }
  out->ks.assign(kPixels, m.ks);
  out->own_ks.assign(kPixels, 0);
  for (size_t p = 0; p < kPixels && out->vary_ks; ++p) {
    bool separate = highlights[p] >= 4;
    for (int c = 0; c < 3 && separate; ++c) {
      separate = uv[p][c] * uv[p][c] <= (1.0 - 1e-2) * uu[p][c] * vv[p][c];
    }
    if (!separate) continue;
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

}  // namespace phongfit::testing

#endif  // PHONGFIT_TESTS_PIXEL_TRIAL_H_

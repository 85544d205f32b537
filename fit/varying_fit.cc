#include "phongfit/fit/varying_fit.h"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>

#include "estimate_uncertainty.h"
#include "fit_stages.h"
#include "generic_fit.h"
#include "identifiability.h"
#include "parameter_plan.h"
#include "phong_kernel.h"
#include "phongfit/core/error.h"
#include "phongfit/core/material_io.h"
#include "phongfit/core/shading.h"
#include "sample_cost.h"
#include "solve.h"
#include "two_unknown_nnls.h"
#include "util/format.h"
#include "util/huge_pages.h"
#include "util/parallel.h"
#include "varying_lobe.h"

namespace phongfit {

void PixelFitData::Reserve(size_t rows) {
  data.Reserve(rows);
  pixel.reserve(rows);
}

void PixelFitData::Append(PixelFitData&& other) {
  if (!data.lighting.empty() &&
      (other.width != width || other.height != height || other.data.model != data.model ||
       other.data.lighting.size() != data.lighting.size())) {
    throw InputError("per-pixel fit: appending " + std::to_string(other.width) + "×" +
                     std::to_string(other.height) + " views to " + std::to_string(width) + "×" +
                     std::to_string(height) + " ones, or of another scene or model");
  }
  if (data.lighting.empty()) {
    data.model = other.data.model;
    data.lighting = other.data.lighting;
    data.light_directional = other.data.light_directional;
    width = other.width;
    height = other.height;
  }
  data.AppendUnsorted(other.data);
  pixel.insert(pixel.end(), other.pixel.begin(), other.pixel.end());
  other = PixelFitData();
}

PixelFitData BuildPixelFitData(const Scene& scene, const SampleSet& samples,
                               const std::vector<int32_t>& pixel, int width, int height,
                               ShadingModel model, int num_threads) {
  const size_t n = samples.size();
  const size_t num_pixels = static_cast<size_t>(width) * static_cast<size_t>(height);
  if (pixel.size() != n) {
    throw InputError("per-pixel fit: " + std::to_string(pixel.size()) + " pixel indices for " +
                     std::to_string(n) + " samples");
  }
  // Rows with viewers of their own (views with cameras of their own, LoadImageSamples) are
  // welcome: their indices are texels (FitSceneVarying), the same surface point in every view.
  // Pixel indices of such views would not be, and FitSceneVarying refuses them.
  PixelFitData out;
  out.width = width;
  out.height = height;
  // The lights' terms, as BuildFitData computes them (an empty sample set gives only those).
  out.data = BuildFitData(scene, SampleSet(), model);
  for (size_t i = 0; i < n; ++i) {
    if (pixel[i] < 0 || static_cast<size_t>(pixel[i]) >= num_pixels) {
      throw InputError("per-pixel fit: sample " + std::to_string(i) + " has pixel " +
                       std::to_string(pixel[i]) + ", outside the " + std::to_string(width) + "×" +
                       std::to_string(height) + " views");
    }
  }
  // Each row's place in light order (a stable counting sort, as FitData::SortByLight), so that
  // the data need no sort after and each row keeps its pixel.
  const std::vector<size_t> place =
      PlacesInLightOrder<size_t>(samples.light, scene.lights.size(), num_threads);
  FitData& data = out.data;
  const bool has_weight = !samples.weight.empty();
  auto resize = [&](size_t rows) {
    data.Resize(rows, has_weight);
    out.pixel.resize(rows);
  };
  // Advised before the first write: the arrays are fresh memory for every batch of views
  // FitSceneVarying appends, 64 bytes a row, which would otherwise fault in 4 KiB at a time.
  data.Reserve(n);
  if (has_weight) data.weight.reserve(n);
  out.pixel.reserve(n);
  AdviseHugePages(data.n_dot_l);
  AdviseHugePages(data.spec_base);
  AdviseHugePages(data.log_spec);
  AdviseHugePages(data.distance);
  AdviseHugePages(data.light);
  AdviseHugePages(data.observed);
  AdviseHugePages(data.weight);
  AdviseHugePages(out.pixel);
  resize(n);
  // Each row's terms (the costly part: directions, normalisations, powers) written straight to
  // its place, in parallel, as Add would write them; the unusable rows are then squeezed out in
  // order (as BuildFitData does), which leaves the rows Add would have appended in light order.
  constexpr int32_t kUnusable = FitData::kUnusableRow;  // in `light`: the row is dropped below
  std::atomic<size_t> dropped{0};
  ForEachChunk(
      n, kSampleChunkSize, ResolveThreadCount(num_threads), [&](size_t, size_t begin, size_t end) {
        size_t chunk_dropped = 0;
        for (size_t i = begin; i < end; ++i) {
          const size_t k = place[i];
          SampleGeometry g;
          // As BuildFitData: a zero weight, or a point at its light or the viewer, tells nothing.
          if (samples.Weight(i) == 0.0 || !ComputeSampleGeometry(scene, samples, i, model, &g)) {
            data.light[k] = kUnusable;
            ++chunk_dropped;
            continue;
          }
          data.Set(k, g, samples.light[i], samples.value[i]);
          if (has_weight) data.weight[k] = samples.weight[i];
          out.pixel[k] = pixel[i];
        }
        dropped += chunk_dropped;
      });
  data.dropped = dropped;
  if (data.dropped > 0) {
    resize(
        data.RemoveUnusableRows([&](size_t to, size_t from) { out.pixel[to] = out.pixel[from]; }));
  }
  // As Add keeps them: no weights where every kept row's is 1.
  if (std::all_of(data.weight.begin(), data.weight.end(), [](double w) { return w == 1.0; })) {
    data.weight = SampleArray<double>();
  }
  return out;
}

namespace {

// kd's and ks's places among a channel's 7 parameters (ChannelPartials).
constexpr int kChannelKd = 1;
constexpr int kChannelKs = 2;

// θ index of the k-th of the 7 parameters of channel c (the order of ChannelPartials).
int ChannelIndex(int c, int k) {
  static constexpr int kShared[4] = {kLogShininess, kAttConstant, kAttLinear, kAttQuadratic};
  if (k == 0) return kKa + c;
  if (k == 1) return kKd + c;
  if (k == 2) return kKs + c;
  return kShared[k - 3];
}

// The samples grouped by pixel: rows[offset[k] … offset[k+1]) are pixel_id[k]'s rows of the fit
// data, in light order.
struct PixelIndex {
  std::vector<int32_t> pixel_id;
  std::vector<size_t> offset;
  std::vector<uint32_t> rows;
  size_t size() const { return pixel_id.size(); }
};

PixelIndex IndexPixels(const PixelFitData& input) {
  const size_t num_pixels = static_cast<size_t>(input.width) * input.height;
  const size_t n = input.data.size();
  if (n > std::numeric_limits<uint32_t>::max()) {
    throw InputError("per-pixel fit: " + std::to_string(n) +
                     " samples; at most 2^32 − 1 can be fitted per pixel at once");
  }
  std::vector<size_t> count(num_pixels + 1, 0);
  for (int32_t p : input.pixel) ++count[p + 1];
  PixelIndex index;
  index.offset.push_back(0);
  std::vector<size_t> slot(num_pixels, 0);
  for (size_t p = 0; p < num_pixels; ++p) {
    if (count[p + 1] == 0) continue;
    slot[p] = index.offset.back();
    index.pixel_id.push_back(static_cast<int32_t>(p));
    index.offset.push_back(index.offset.back() + count[p + 1]);
  }
  index.rows.resize(n);
  for (size_t i = 0; i < n; ++i) index.rows[slot[input.pixel[i]]++] = static_cast<uint32_t>(i);
  return index;
}

// Pixels per chunk of the reduction: chunk k always covers the same pixels (deterministic sums).
constexpr size_t kPixelChunk = 256;

// A sample shows a pixel's highlight where its lobe (N·H)^s (R·V for Phong) is at least this
// fraction of its peak: there ks weighs at least a tenth of what it does at the lobe's centre.
constexpr double kHighlightLobe = 0.1;
// A pixel fits its own ks (--vary kd,ks) only from at least this many samples that show its
// highlight: two unknowns per channel, and one sample more so that a residual judges them.
constexpr int kMinPixelHighlightSamples = 3;
// ... and only where its 2×2 system tells kd from ks: 1 − ρ² at least this in every channel (ρ the
// correlation of the two columns, Σw·u·v / √(Σw·u²·Σw·v²)). Below it ks's variance is over 1000
// times what it would be with kd known (its error over 30 times): kd and ks trade along one line
// and the pixel's ks would be the noise's.
constexpr double kMinKsSeparation = 1e-3;
// Solves of the shared parameters at most, each after choosing the pixels that fit their own ks
// at the last solve's θ (the choice depends on the lobe's width): it settles in one or two.
constexpr int kMaxKsRounds = 3;
// A pixel fits its own shininess (--vary kd,ks,shininess) only where it fits its own ks and at
// least this many of its samples show the lobe at its own s: kd, ks and the lobe's width per
// channel, and one sample more so that a residual judges them.
constexpr int kMinLobeSamples = 4;
// ... and only where its t = log s is told from its kd and ks: t's variance at most this many
// times what it would be with kd and ks known (1/(1 − R²) ≤ 1000, R² of t's column on the
// others', the bound kMinKsSeparation puts on ks). Above it the lobe's width trades with the
// highlight's height and s would be the noise's.
constexpr double kMaxLobeInflation = 1e3;

// The prior of a shrinkage pass (varying_fit.h): λ pseudo-samples per pixel that say kd = kd0
// (and, for an own ks, ks = ks0), each with a typical sample's information.
struct Shrinkage {
  double weight = 0.0;  // λ; 0: no prior
  Rgb kd{};             // kd0
  Rgb ks{};             // ks0
  // Per channel, a typical sample's w·u² (and w·v² among the pixels with their own ks): the
  // information-weighted mean Σ(w·u²)²/Σw·u² over the rows (TypicalInformation).
  Rgb kd_information{};
  Rgb ks_information{};
};

// How a pass treats the pixels: the kd (and ks) of a channel no sample lights (it changes no
// value there), which pixels (of the index) fit their own ks (empty: none, --vary kd; every
// pixel then uses θ's shared ks), and the shrinkage of the final maps (weight 0 in every pass of
// the solve: θ is fitted without it).
// With --vary kd,ks,shininess, own_s marks the pixels (of the index) that fit their own lobe
// (kd, ks and s: SolveLobe); empty: none.
struct Projection {
  Rgb fallback{};
  std::vector<uint8_t> own_ks;
  Shrinkage shrink;
  std::vector<uint8_t> own_s;
  bool OwnKs(size_t k) const { return !own_ks.empty() && own_ks[k] != 0; }
  bool OwnS(size_t k) const { return !own_s.empty() && own_s[k] != 0; }
};

// The sums of a pass over the pixels at θ: the cost and the normal equations of the shared
// parameters with every pixel's kd (and own ks) eliminated (the Schur complement), over all 13
// entries of θ (kd's rows and columns stay 0; ks's gather the pixels that keep the shared ks).
struct ProjectedSums {
  double cost = 0.0;        // ½Σ w·r² with every per-pixel value at its optimum
  double prior_cost = 0.0;  // ½Σ p·(x − x0)² of a shrinkage pass (Shrinkage); 0 without
  Eigen::Matrix<double, kNumParameters, kNumParameters> jtj =
      Eigen::Matrix<double, kNumParameters, kNumParameters>::Zero();
  Eigen::Matrix<double, kNumParameters, 1> jtr = Eigen::Matrix<double, kNumParameters, 1>::Zero();
  // jtj's diagonal before the pixels' values are eliminated: how much each shared parameter
  // changes the values at all, beside what is left of it once the pixels' own values follow.
  Eigen::Matrix<double, kNumParameters, 1> raw_diagonal =
      Eigen::Matrix<double, kNumParameters, 1>::Zero();
  size_t fitted_values = 0;  // per-pixel values the samples determine (and are > 0)
};

// The shared parameters' covariance σ̂²·H⁻¹ over θ's 13 entries and σ̂², for the per-pixel
// standard errors of the final pass.
struct SharedErrors {
  const Eigen::MatrixXd* covariance = nullptr;
  double sigma2 = 0.0;
};

// What a pass reports of each pixel, where asked.
struct PixelOutcome {
  Rgb kd{};
  Rgb ks{};            // the pixel's own ks where own_ks, else θ's
  Rgb curvature{};     // Σ w·(∂I/∂kd)² per channel: 0 where no sample lights the pixel
  Rgb ks_curvature{};  // Σ w·(∂I/∂ks)² per channel
  // Standard errors of kd and of an own ks (0 where not fitted), where the pass has SharedErrors:
  // σ̂²·[H_ll⁻¹]_jj + c_jᵀ·Σ·c_j, H_ll the pixel's block of its own values, c_j = H_θl·H_ll⁻¹'s
  // column (their coupling to the shared parameters), Σ the shared covariance: the joint
  // problem's Gauss-Newton covariance, which the fit never forms. A value at its bound 0 gets the
  // error of the one-unknown fit without the bound (the scale of what the data resolve there).
  Rgb kd_standard_error{};
  Rgb ks_standard_error{};
  // Σ(w·u²)² and Σ(w·v²)² per channel, for a shrinkage's typical sample (TypicalInformation).
  Rgb information2{};
  Rgb ks_information2{};
  bool own_ks = false;
  // At this pass's θ: the samples that show the pixel's highlight (kHighlightLobe), and the
  // least over the channels of 1 − ρ², how well kd and ks separate (0 where either is unseen).
  int highlight_samples = 0;
  double separation = 0.0;
  // The pixel's kd rests on one lit sample (N·L > 0) that could also show a highlight (spec > 0
  // under a light with a specular part): the sample alone cannot tell the two apart.
  bool lone_lit_sample = false;
  // A pixel with its own lobe (Projection::own_s): its log s, the standard error of s
  // (s·σ(log s), first order; 0 where t is not eliminated), whether t ended strictly inside the
  // allowed range, and t's variance inflation (LobeSolution). highlight_samples is then at its
  // own s.
  bool own_s = false;
  double log_shininess = 0.0;
  double shininess_standard_error = 0.0;
  bool lobe_interior = false;
  double inflation = 0.0;
};

// A row's colour-free terms at θ, computed once per pass (ProjectPixel uses them twice).
struct RowTerms {
  double f_att;     // 1 for a directional light
  double lambert;   // N·L
  double spec_pow;  // spec^s
  double d_spec;    // ∂(spec^s)/∂(log s)
  double distance;  // 0 for a directional light
  bool directional;
  const SampleLighting* lighting;
};

// One pixel at θ: its kd solved exactly (per channel, Σ w·u·(y − g) / Σ w·u², u = ∂I/∂kd, g the
// value without the diffuse term, held at ≥ 0) or, where it fits its own ks, its (kd, ks)
// (SolveKdKs, v = ∂I/∂ks, g then the ambient term alone), then its residuals' normal equations
// with those eliminated, added to `sums`. The value and partials are ShadeRgbWithPartials'
// (phong_kernel.h), assembled from the row's terms (tests/varying_fit_test.cc holds the result
// against a dense solve). With `shrink` the pixel's values have its prior (varying_fit.h): p =
// λ·(a typical sample's w·u²) on each diagonal of their block, p·x0 on the right-hand side, in
// the solve, the elimination and the standard errors (and p·(x − x0) in the gradient: sums of
// the joint cost with p held, which no solve uses).
void ProjectPixel(const FitData& data, const uint32_t* rows, size_t count, const double* theta,
                  double shininess, const Rgb& fallback, bool own_ks, const Shrinkage* shrink,
                  const SharedErrors* errors, ProjectedSums* sums, PixelOutcome* outcome) {
  thread_local std::vector<RowTerms> terms;
  terms.resize(count);
  const double att_a = theta[kAttConstant], att_b = theta[kAttLinear], att_c = theta[kAttQuadratic];
  double a[3] = {0.0, 0.0, 0.0}, b[3] = {0.0, 0.0, 0.0};
  // The ks column's sums: Σw·u·v, Σw·v², Σw·v·(y − ambient).
  double a_uv[3] = {0.0, 0.0, 0.0}, a_vv[3] = {0.0, 0.0, 0.0}, b_v[3] = {0.0, 0.0, 0.0};
  // Where `outcome` is asked for: Σ(w·u²)² and Σ(w·v²)², for a shrinkage's typical sample.
  double a_uu2[3] = {0.0, 0.0, 0.0}, a_vv2[3] = {0.0, 0.0, 0.0};
  int highlight_samples = 0;
  int lit_samples = 0, lit_specular = 0;
  for (size_t k = 0; k < count; ++k) {
    const uint32_t i = rows[k];
    RowTerms& t = terms[k];
    t.directional = data.Directional(i);
    t.distance = t.directional ? 0.0 : data.distance[i];
    t.f_att =
        t.directional ? 1.0 : 1.0 / (att_a + att_b * t.distance + att_c * t.distance * t.distance);
    t.lambert = data.n_dot_l[i];
    t.spec_pow = 0.0;
    t.d_spec = 0.0;
    if (data.spec_base[i] > 0.0) {
      t.spec_pow = std::exp(shininess * data.log_spec[i]);
      t.d_spec = t.spec_pow * data.log_spec[i] * shininess;
    }
    t.lighting = &data.lighting[data.light[i]];
    const Rgb& specular = t.lighting->specular;
    if (t.spec_pow >= kHighlightLobe && specular[0] + specular[1] + specular[2] > 0.0) {
      ++highlight_samples;
    }
    if (t.lambert > 0.0) {
      ++lit_samples;
      if (data.spec_base[i] > 0.0 && specular[0] + specular[1] + specular[2] > 0.0) {
        ++lit_specular;
      }
    }
    const double w = data.Weight(i);
    for (int c = 0; c < 3; ++c) {
      const double u = t.f_att * t.lighting->diffuse[c] * t.lambert;
      const double v = t.f_att * specular[c] * t.spec_pow;
      const double ambient = theta[kKa + c] * t.lighting->ambient[c];
      a[c] += w * u * u;
      a_uv[c] += w * u * v;
      a_vv[c] += w * v * v;
      if (outcome != nullptr) {
        a_uu2[c] += (w * u * u) * (w * u * u);
        a_vv2[c] += (w * v * v) * (w * v * v);
      }
      if (own_ks) {
        b[c] += w * u * (data.observed[i][c] - ambient);
        b_v[c] += w * v * (data.observed[i][c] - ambient);
      } else {
        const double g = ambient + t.f_att * theta[kKs + c] * specular[c] * t.spec_pow;
        b[c] += w * u * (data.observed[i][c] - g);
      }
    }
  }
  // The prior's weight on each value (0 without shrinkage, and where no sample sees the value:
  // a zero diagonal keeps its fallback, and the fitted map its 0), λ·(a typical sample's w·u²),
  // and the regularised system: p on the diagonal, p·x0 on the right-hand side.
  double prior_kd[3] = {0.0, 0.0, 0.0}, prior_ks[3] = {0.0, 0.0, 0.0};
  double a_kd[3], a_ks[3], b_kd[3], b_ks[3];
  for (int c = 0; c < 3; ++c) {
    if (shrink != nullptr) {
      if (a[c] > 0.0) prior_kd[c] = shrink->weight * shrink->kd_information[c];
      if (own_ks && a_vv[c] > 0.0) prior_ks[c] = shrink->weight * shrink->ks_information[c];
    }
    a_kd[c] = a[c] + prior_kd[c];
    a_ks[c] = a_vv[c] + prior_ks[c];
    b_kd[c] = shrink != nullptr ? b[c] + prior_kd[c] * shrink->kd[c] : b[c];
    b_ks[c] = shrink != nullptr ? b_v[c] + prior_ks[c] * shrink->ks[c] : b_v[c];
  }
  // Per channel: which of kd, ks are off their bound (eliminated), and their values.
  bool eliminate[3][2] = {{false, false}, {false, false}, {false, false}};
  double kd[3], ks[3];
  for (int c = 0; c < 3; ++c) {
    if (own_ks) {
      SolveKdKs(a_kd[c], a_uv[c], a_ks[c], b_kd[c], b_ks[c], fallback[c], theta[kKs + c], &kd[c],
                &ks[c], eliminate[c]);
      continue;
    }
    // The one-unknown least squares with kd ≥ 0: its unconstrained optimum, or the bound where
    // that is negative (exact for one unknown: the cost is a parabola in kd, with or without the
    // prior, whose kd0 ≥ 0).
    eliminate[c][0] = a_kd[c] > 0.0 && b_kd[c] > 0.0;
    kd[c] = a_kd[c] > 0.0 ? std::max(b_kd[c] / a_kd[c], 0.0) : fallback[c];
    ks[c] = theta[kKs + c];
  }
  // Per channel, the lower triangle of Σ w·∂I∂Iᵀ and Σ w·r·∂I over [ka, kd, ks, log s, a, b, c].
  double h[3][kChannelParameters][kChannelParameters] = {};
  double g[3][kChannelParameters] = {};
  double cost = 0.0;
  for (size_t k = 0; k < count; ++k) {
    const uint32_t i = rows[k];
    const RowTerms& t = terms[k];
    const double w = data.Weight(i);
    for (int c = 0; c < 3; ++c) {
      const double id = t.lighting->diffuse[c], is = t.lighting->specular[c];
      const double direct = kd[c] * id * t.lambert + ks[c] * is * t.spec_pow;
      const double r =
          theta[kKa + c] * t.lighting->ambient[c] + t.f_att * direct - data.observed[i][c];
      cost += w * r * r;
      double d[kChannelParameters];
      d[0] = t.lighting->ambient[c];
      d[1] = t.f_att * id * t.lambert;
      d[2] = t.f_att * is * t.spec_pow;
      d[3] = t.f_att * ks[c] * is * t.d_spec;
      // ∂f/∂a = −f², ∂f/∂b = −f²·d, ∂f/∂c = −f²·d² (0 for a directional light: f = 1).
      const double d_f = t.directional ? 0.0 : -t.f_att * t.f_att * direct;
      d[4] = d_f;
      d[5] = d_f * t.distance;
      d[6] = d_f * t.distance * t.distance;
      for (int p = 0; p < kChannelParameters; ++p) {
        const double wd = w * d[p];
        g[c][p] += wd * r;
        for (int q = 0; q <= p; ++q) h[c][p][q] += wd * d[q];
      }
    }
  }
  sums->cost += 0.5 * cost;
  if (shrink != nullptr) {
    double prior_cost = 0.0;
    for (int c = 0; c < 3; ++c) {
      prior_cost += prior_kd[c] * (kd[c] - shrink->kd[c]) * (kd[c] - shrink->kd[c]);
      prior_cost += prior_ks[c] * (ks[c] - shrink->ks[c]) * (ks[c] - shrink->ks[c]);
    }
    sums->prior_cost += 0.5 * prior_cost;
  }
  // The channel's own values among its 7 parameters: kd, and ks where the pixel fits its own.
  auto is_local = [&](int p) { return p == kChannelKd || (own_ks && p == kChannelKs); };
  for (int c = 0; c < 3; ++c) {
    Eigen::Matrix<double, kChannelParameters, kChannelParameters> full;
    for (int p = 0; p < kChannelParameters; ++p) {
      for (int q = 0; q <= p; ++q) full(p, q) = full(q, p) = h[c][p][q];
    }
    Eigen::Map<Eigen::Matrix<double, kChannelParameters, 1>> gc(g[c]);
    for (int p = 0; p < kChannelParameters; ++p) {
      if (!is_local(p)) sums->raw_diagonal(ChannelIndex(c, p)) += full(p, p);
    }
    if (shrink != nullptr) {
      // The prior's curvature and gradient on the pixel's own values (0 on a shared ks).
      full(kChannelKd, kChannelKd) += prior_kd[c];
      gc(kChannelKd) += prior_kd[c] * (kd[c] - shrink->kd[c]);
      full(kChannelKs, kChannelKs) += prior_ks[c];
      gc(kChannelKs) += prior_ks[c] * (ks[c] - shrink->ks[c]);
    }
    // H_θl·H_ll⁻¹ (columns kd, ks) and H_ll⁻¹'s diagonal, for the standard errors.
    Eigen::Matrix<double, kChannelParameters, 2> coupling =
        Eigen::Matrix<double, kChannelParameters, 2>::Zero();
    double local_inverse[2] = {0.0, 0.0};
    if (eliminate[c][0] && eliminate[c][1]) {
      // The Schur complement of the 2×2 block of (kd_c, ks_c): H − H[:,l]·H_ll⁻¹·H[l,:], the
      // gradient likewise (H_ll⁻¹·g[l] is 0 up to rounding at their optimum).
      Eigen::Matrix<double, kChannelParameters, 2> columns;
      columns.col(0) = full.col(kChannelKd);
      columns.col(1) = full.col(kChannelKs);
      const Eigen::Matrix2d block = columns.middleRows<2>(kChannelKd);
      const Eigen::Matrix2d inverse = block.inverse();
      coupling = columns * inverse;
      full -= coupling * columns.transpose();
      gc -= coupling * Eigen::Vector2d(gc(kChannelKd), gc(kChannelKs));
      local_inverse[0] = inverse(0, 0), local_inverse[1] = inverse(1, 1);
      sums->fitted_values += 2;
    } else {
      for (int j = 0; j < 2; ++j) {
        if (!eliminate[c][j]) continue;
        // The Schur complement of one value: the curvature of the shared parameters with it
        // following them (variable projection), H − H[:,l]·H[l,:]/H[l,l], the gradient likewise.
        const int l = j == 0 ? kChannelKd : kChannelKs;
        coupling.col(j) = full.col(l) / full(l, l);
        full -= coupling.col(j) * full.row(l);
        gc -= coupling.col(j) * gc(l);
        ++sums->fitted_values;
      }
    }
    for (int p = 0; p < kChannelParameters; ++p) {
      if (is_local(p)) continue;
      const int ip = ChannelIndex(c, p);
      sums->jtr(ip) += gc(p);
      for (int q = 0; q < kChannelParameters; ++q) {
        if (!is_local(q)) sums->jtj(ip, ChannelIndex(c, q)) += full(p, q);
      }
    }
    if (outcome == nullptr) continue;
    outcome->kd[c] = kd[c];
    outcome->ks[c] = ks[c];
    outcome->curvature[c] = a[c];
    outcome->ks_curvature[c] = a_vv[c];
    if (errors == nullptr) continue;
    // The data's curvature (0: nothing seen, no error), and with the prior's (the regularised
    // estimate's: its block is H_ll + P, so its errors are those of the joint problem with the
    // pseudo-samples among the data).
    const double curvature[2] = {a[c], a_vv[c]};
    const double regularised[2] = {a_kd[c], a_ks[c]};
    double* standard_error[2] = {&outcome->kd_standard_error[c], &outcome->ks_standard_error[c]};
    for (int j = 0; j < (own_ks ? 2 : 1); ++j) {
      *standard_error[j] = 0.0;
      if (!(curvature[j] > 0.0)) continue;
      if (!eliminate[c][j]) {
        *standard_error[j] = std::sqrt(errors->sigma2 / regularised[j]);  // on its bound
        continue;
      }
      Eigen::Matrix<double, kNumParameters, 1> v = Eigen::Matrix<double, kNumParameters, 1>::Zero();
      for (int p = 0; p < kChannelParameters; ++p) {
        if (!is_local(p)) v(ChannelIndex(c, p)) = coupling(p, j);
      }
      // One value alone: its block is its curvature Σw·u² itself.
      const double variance = (eliminate[c][1 - j] && own_ks ? errors->sigma2 * local_inverse[j]
                                                             : errors->sigma2 / regularised[j]) +
                              v.dot(*errors->covariance * v);
      *standard_error[j] = std::sqrt(std::max(variance, 0.0));
    }
  }
  if (outcome == nullptr) return;
  for (int c = 0; c < 3; ++c) {
    outcome->information2[c] = a_uu2[c];
    outcome->ks_information2[c] = a_vv2[c];
  }
  outcome->own_ks = own_ks;
  outcome->highlight_samples = highlight_samples;
  outcome->lone_lit_sample = lit_samples == 1 && lit_specular == 1;
  outcome->separation = 1.0;
  for (int c = 0; c < 3; ++c) {
    const double rho2 = a[c] > 0.0 && a_vv[c] > 0.0 ? a_uv[c] * a_uv[c] / (a[c] * a_vv[c]) : 1.0;
    outcome->separation = std::min(outcome->separation, 1.0 - rho2);
  }
}

// One pixel with its own lobe at θ (--vary kd,ks,shininess): its kd, ks and s at their optimum
// and its 13 × 13 block eliminated (SolveLobe, varying_lobe.h), added to `sums` at θ's indices
// of ka and the attenuation; the shared s and ks do not reach it. Standard errors as
// ProjectPixel's: σ̂²·[H_ll⁻¹]_jj + c_jᵀ·Σ·c_j over the pixel's 7-value block. No shrinkage
// (refused with a varying s: CheckVaryingOptions).
void ProjectLobePixel(const FitData& data, const uint32_t* rows, size_t count, const double* theta,
                      const Rgb& fallback, const SharedErrors* errors, ProjectedSums* sums,
                      PixelOutcome* outcome) {
  const Rgb shared_ks{theta[kKs], theta[kKs + 1], theta[kKs + 2]};
  const LobeSolution lobe =
      SolveLobe(data, rows, count, theta, fallback, shared_ks, kHighlightLobe);
  sums->cost += lobe.cost;
  sums->fitted_values += static_cast<size_t>(lobe.eliminated_count);
  for (int a = 0; a < kLobeShared; ++a) {
    sums->jtr(LobeSharedIndex(a)) += lobe.jtr(a);
    for (int b = 0; b < kLobeShared; ++b) {
      sums->jtj(LobeSharedIndex(a), LobeSharedIndex(b)) += lobe.jtj(a, b);
    }
  }
  if (outcome == nullptr) return;
  outcome->kd = lobe.kd;
  outcome->ks = lobe.ks;
  outcome->curvature = lobe.curvature;
  outcome->ks_curvature = lobe.ks_curvature;
  outcome->own_ks = true;
  outcome->own_s = true;
  outcome->log_shininess = lobe.log_shininess;
  outcome->lobe_interior = lobe.interior;
  outcome->inflation = lobe.inflation;
  outcome->highlight_samples = lobe.highlight_samples;
  if (errors == nullptr) return;
  // Each own value's variance; one on its bound gets the one-unknown error without the bound, as
  // in ProjectPixel (0 where nothing is seen).
  double standard_error[kLobeLocals];
  for (int j = 0; j < kLobeLocals; ++j) {
    standard_error[j] = 0.0;
    if (!(lobe.h_diagonal[j] > 0.0)) continue;
    if (!lobe.eliminated[j]) {
      standard_error[j] = std::sqrt(errors->sigma2 / lobe.h_diagonal[j]);
      continue;
    }
    Eigen::Matrix<double, kNumParameters, 1> v = Eigen::Matrix<double, kNumParameters, 1>::Zero();
    for (int a = 0; a < kLobeShared; ++a) v(LobeSharedIndex(a)) = lobe.coupling(a, j);
    const double variance = errors->sigma2 * lobe.local_inverse[j] + v.dot(*errors->covariance * v);
    standard_error[j] = std::sqrt(std::max(variance, 0.0));
  }
  for (int c = 0; c < 3; ++c) {
    outcome->kd_standard_error[c] = lobe.curvature[c] > 0.0 ? standard_error[c] : 0.0;
    outcome->ks_standard_error[c] = lobe.ks_curvature[c] > 0.0 ? standard_error[3 + c] : 0.0;
  }
  // s = e^t: σ(s) = s·σ(t) to first order. A t held (on a bound) has no error of its own to give.
  outcome->shininess_standard_error =
      lobe.eliminated[kLobeT] ? std::exp(lobe.log_shininess) * standard_error[kLobeT] : 0.0;
}

// One pass over every pixel at θ, in fixed chunks reduced in order (the same sums whatever the
// thread count). With `outcomes` (one per pixel of `index`), each pixel's result is kept, and
// with `errors` its standard errors.
void ProjectAll(const PixelFitData& input, const PixelIndex& index, const double* theta,
                const Projection& projection, int num_threads, ProjectedSums* out,
                std::vector<PixelOutcome>* outcomes, const SharedErrors* errors = nullptr) {
  const double shininess = std::exp(theta[kLogShininess]);
  const Shrinkage* shrink = projection.shrink.weight > 0.0 ? &projection.shrink : nullptr;
  const size_t num_chunks = (index.size() + kPixelChunk - 1) / kPixelChunk;
  std::vector<ProjectedSums> chunks(num_chunks);
  ForEachChunk(index.size(), kPixelChunk, num_threads, [&](size_t k, size_t begin, size_t end) {
    for (size_t p = begin; p < end; ++p) {
      if (projection.OwnS(p)) {
        ProjectLobePixel(input.data, index.rows.data() + index.offset[p],
                         index.offset[p + 1] - index.offset[p], theta, projection.fallback, errors,
                         &chunks[k], outcomes != nullptr ? &(*outcomes)[p] : nullptr);
        continue;
      }
      ProjectPixel(input.data, index.rows.data() + index.offset[p],
                   index.offset[p + 1] - index.offset[p], theta, shininess, projection.fallback,
                   projection.OwnKs(p), shrink, errors, &chunks[k],
                   outcomes != nullptr ? &(*outcomes)[p] : nullptr);
    }
  });
  *out = ProjectedSums();
  for (const ProjectedSums& chunk : chunks) {
    out->cost += chunk.cost;
    out->prior_cost += chunk.prior_cost;
    out->jtj += chunk.jtj;
    out->jtr += chunk.jtr;
    out->raw_diagonal += chunk.raw_diagonal;
    out->fitted_values += chunk.fitted_values;
  }
}

// Which pixels fit their own ks at θ (--vary kd,ks): those with kMinPixelHighlightSamples samples
// that show their highlight and a 2×2 system that separates kd from ks (kMinKsSeparation); the
// others keep the shared ks, which all their samples fit (the lobe's tails as well as its peak;
// where they do not determine it, the fit says so: CovarianceOf).
struct KsChoice {
  std::vector<uint8_t> own;     // per pixel of the index
  size_t few_highlights = 0;    // lit pixels that keep the shared ks: too few highlight samples
  size_t inseparable = 0;       // ... and those whose kd and ks do not separate
  std::vector<int> highlights;  // per pixel: its highlight samples at θ's s
  // With a varying shininess (ChooseOwnLobes): the pixels that fit their own lobe, and of the
  // pixels with their own ks those that keep the shared s (too few samples show their lobe, or
  // its s ends on a bound; or t is not told from kd and ks), and the highlight samples at θ's s
  // of every pixel that keeps the shared s.
  std::vector<uint8_t> own_s;
  size_t few_lobe = 0;
  size_t lobe_inflated = 0;
  size_t shared_s_highlights = 0;
  bool SharedSDetermined() const {
    return own_s.empty() || shared_s_highlights >= static_cast<size_t>(kMinPixelHighlightSamples);
  }
};

KsChoice ChooseOwnKs(const PixelFitData& input, const PixelIndex& index, const double* theta,
                     const Rgb& fallback, int num_threads) {
  std::vector<PixelOutcome> outcomes(index.size());
  ProjectedSums sums;
  ProjectAll(input, index, theta, Projection{fallback, {}, {}, {}}, num_threads, &sums, &outcomes);
  KsChoice choice;
  choice.own.assign(index.size(), 0);
  choice.highlights.assign(index.size(), 0);
  for (size_t k = 0; k < index.size(); ++k) {
    const PixelOutcome& o = outcomes[k];
    choice.highlights[k] = o.highlight_samples;
    const bool lit = o.curvature[0] > 0.0 || o.curvature[1] > 0.0 || o.curvature[2] > 0.0;
    if (o.highlight_samples >= kMinPixelHighlightSamples && o.separation >= kMinKsSeparation) {
      choice.own[k] = 1;
      continue;
    }
    if (!lit) continue;
    if (o.highlight_samples < kMinPixelHighlightSamples) {
      ++choice.few_highlights;
    } else {
      ++choice.inseparable;
    }
  }
  return choice;
}

// Which of the pixels with their own ks (`choice`, at θ) also fit their own lobe: those whose
// lobe, solved alone (SolveLobe), ends strictly inside the allowed range, is shown by
// kMinLobeSamples samples at its own s, and whose t is told from kd and ks (kMaxLobeInflation).
void ChooseOwnLobes(const PixelFitData& input, const PixelIndex& index, const double* theta,
                    const Rgb& fallback, int num_threads, KsChoice* choice) {
  Projection trial{fallback, choice->own, {}, choice->own};
  std::vector<PixelOutcome> outcomes(index.size());
  ProjectedSums sums;
  ProjectAll(input, index, theta, trial, num_threads, &sums, &outcomes);
  choice->own_s.assign(index.size(), 0);
  choice->few_lobe = choice->lobe_inflated = choice->shared_s_highlights = 0;
  for (size_t k = 0; k < index.size(); ++k) {
    const PixelOutcome& o = outcomes[k];
    if (choice->own[k] && o.lobe_interior && o.highlight_samples >= kMinLobeSamples &&
        o.inflation <= kMaxLobeInflation) {
      choice->own_s[k] = 1;
      continue;
    }
    choice->shared_s_highlights += static_cast<size_t>(choice->highlights[k]);
    if (!choice->own[k]) continue;
    if (!o.lobe_interior || o.highlight_samples < kMinLobeSamples) {
      ++choice->few_lobe;
    } else {
      ++choice->lobe_inflated;
    }
  }
}

// ChooseOwnKs, and with a varying shininess ChooseOwnLobes.
KsChoice ChoosePixels(const PixelFitData& input, const PixelIndex& index, const double* theta,
                      const Rgb& fallback, bool vary_shininess, int num_threads) {
  KsChoice choice = ChooseOwnKs(input, index, theta, fallback, num_threads);
  if (vary_shininess) ChooseOwnLobes(input, index, theta, fallback, num_threads, &choice);
  return choice;
}

// `free` without the shared s where `choice` leaves it undetermined (the shared ks is always
// fitted: where its pixels do not determine it, the covariance says so).
std::vector<int> FreeForChoice(const std::vector<int>& free, const KsChoice& choice) {
  if (choice.SharedSDetermined()) return free;
  std::vector<int> out;
  for (int k : free) {
    if (k != kLogShininess) out.push_back(k);
  }
  return out;
}

// The projected problem as one Ceres residual block (the compressed residual of sample_cost.h),
// over the free shared parameters.
class ProjectedCostFunction : public ceres::CostFunction {
 public:
  // With `offset` the parameters are the free entries' changes from `theta` (see SolveProjected),
  // else the entries themselves.
  ProjectedCostFunction(const PixelFitData& input, const PixelIndex& index,
                        const std::array<double, kNumParameters>& theta, std::vector<int> free,
                        const Projection& projection, int num_threads, bool offset)
      : input_(input),
        index_(index),
        theta_(theta),
        free_(std::move(free)),
        projection_(projection),
        num_threads_(num_threads),
        offset_(offset) {
    set_num_residuals(static_cast<int>(free_.size()) + 1);
    mutable_parameter_block_sizes()->push_back(static_cast<int>(free_.size()));
    double lo = INFINITY, hi = -INFINITY;
    for (size_t i = 0; i < input.data.size(); ++i) {
      if (input.data.Directional(i)) continue;
      lo = std::min(lo, input.data.distance[i]);
      hi = std::max(hi, input.data.distance[i]);
    }
    min_distance_ = lo;
    max_distance_ = hi;
  }

  std::array<double, kNumParameters> FullTheta(const double* x) const {
    std::array<double, kNumParameters> theta = theta_;
    for (size_t k = 0; k < free_.size(); ++k) {
      const int i = free_[k];
      // An offset's sum can round past the bound its change was held at: the bound is the value.
      theta[i] = offset_ ? std::max(theta_[i] + x[k], LowerBound(i)) : x[k];
    }
    return theta;
  }

  static double LowerBound(int i) {
    // Reflectances and attenuation coefficients are non-negative.
    return i == kLogShininess ? std::log(kMinShininess) : 0.0;
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const std::array<double, kNumParameters> theta = FullTheta(parameters[0]);
    if (!AttenuationPositiveOver(theta.data(), min_distance_, max_distance_)) return false;
    const int p = static_cast<int>(free_.size());
    const double* x = parameters[0];
    // Ceres asks for the cost at a trial point and then, where it takes the step, for the
    // Jacobian at the same point: one pass gives both, kept for the second call (as
    // SampleCostFunction does; Ceres calls from one thread).
    if (!std::equal(x, x + p, cached_x_.begin(), cached_x_.end())) {
      ProjectAll(input_, index_, theta.data(), projection_, num_threads_, &cached_sums_, nullptr);
      cached_x_.assign(x, x + p);
    }
    const ProjectedSums& sums = cached_sums_;
    if (!std::isfinite(sums.cost)) return false;
    const double total = 2.0 * sums.cost;
    if (jacobians == nullptr || jacobians[0] == nullptr) {
      residuals[0] = std::sqrt(total);
      for (int k = 1; k <= p; ++k) residuals[k] = 0.0;
      return true;
    }
    Eigen::MatrixXd jtj(p, p);
    Eigen::VectorXd jtr(p);
    for (int a = 0; a < p; ++a) {
      jtr(a) = sums.jtr(free_[a]);
      for (int b = 0; b < p; ++b) jtj(a, b) = sums.jtj(free_[a], free_[b]);
    }
    return CompressNormalEquations(jtj, jtr, total, residuals, jacobians[0]);
  }

 private:
  const PixelFitData& input_;
  const PixelIndex& index_;
  const std::array<double, kNumParameters> theta_;
  const std::vector<int> free_;
  const Projection& projection_;
  const int num_threads_;
  const bool offset_;
  double min_distance_ = 0.0, max_distance_ = -1.0;
  mutable std::vector<double> cached_x_;
  mutable ProjectedSums cached_sums_;
};

// One Levenberg-Marquardt solve of the projected cost from `theta` (updated in place), over the
// free entries or (`offset`) their changes from `theta`. Returns Ceres' summary.
ceres::Solver::Summary SolveOnce(const PixelFitData& input, const PixelIndex& index,
                                 const std::vector<int>& free, const Projection& projection,
                                 const FitOptions& options, int num_threads, bool offset,
                                 std::array<double, kNumParameters>* theta) {
  std::vector<double> x;
  for (int k : free) x.push_back(offset ? 0.0 : (*theta)[k]);
  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ProjectedCostFunction cost(input, index, *theta, free, projection, num_threads, offset);
  problem.AddResidualBlock(&cost, nullptr, x.data());
  for (size_t k = 0; k < free.size(); ++k) {
    const int i = free[k];
    const double from = offset ? (*theta)[i] : 0.0;
    problem.SetParameterLowerBound(x.data(), static_cast<int>(k),
                                   ProjectedCostFunction::LowerBound(i) - from);
    if (i == kLogShininess) {
      problem.SetParameterUpperBound(x.data(), static_cast<int>(k), std::log(kMaxShininess) - from);
    }
  }
  ceres::Solver::Options solver_options;
  SetStoppingRules(options, &solver_options);
  solver_options.num_threads = 1;  // the cost function runs its own threads
  solver_options.minimizer_progress_to_stdout = options.trace;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  *theta = cost.FullTheta(x.data());
  return summary;
}

// Levenberg-Marquardt on the projected cost from `theta` (updated in place) over the `free`
// entries, with Ceres' stops checked (below). Returns Ceres' last summary (with the first
// solve's initial cost); `*iterations` gets the iterations of every solve.
//
// Ceres stops on its gradient test where x − Π(x − g) is 0 in floating point: where the gradient
// is below the rounding of the parameters themselves, |g| < ε·|x|. On exact data the residuals,
// and so g, vanish near the solution, and along a weakly determined direction (a narrow highlight
// that few samples see) g is that small while the step H⁻¹g is not (measured on random noise-free
// scenes: s 3e-5 off, "Gradient max norm 0" after 2 iterations). Its step test is relative to
// |x| likewise: along such a direction LM's steps fall below 1e-12·|x| before the minimum
// (measured: 70 iterations, rmse 7e-8 of the values on exact data). Such a stop is then checked
// by a solve over the changes from where it stopped, whose tests see g and the step themselves: it
// goes on until a test that is not fooled (the cost's, or a step or gradient that is truly 0)
// ends it.
ceres::Solver::Summary SolveChecked(const PixelFitData& input, const PixelIndex& index,
                                    const std::vector<int>& free, const Projection& projection,
                                    const FitOptions& options, int num_threads,
                                    std::array<double, kNumParameters>* theta, int* iterations) {
  constexpr int kMaxRestarts = 3;  // each restart is a whole solve; one has sufficed where measured
  ceres::Solver::Summary summary =
      SolveOnce(input, index, free, projection, options, num_threads, /*offset=*/false, theta);
  const double initial_cost = summary.initial_cost;
  // Ceres lists the evaluation at the start as iteration 0 (none where the first one failed).
  *iterations = std::max(static_cast<int>(summary.iterations.size()) - 1, 0);
  for (int restart = 0; restart < kMaxRestarts && summary.termination_type == ceres::CONVERGENCE &&
                        (summary.message.rfind("Gradient tolerance", 0) == 0 ||
                         summary.message.rfind("Parameter tolerance", 0) == 0);
       ++restart) {
    const double before = summary.final_cost;
    summary =
        SolveOnce(input, index, free, projection, options, num_threads, /*offset=*/true, theta);
    const int more = std::max(static_cast<int>(summary.iterations.size()) - 1, 0);
    *iterations += more;
    // Done where the restart took no step, or none that changed the cost beyond the tolerance.
    if (more == 0 || !(before - summary.final_cost > options.function_tolerance * before)) break;
  }
  summary.initial_cost = initial_cost;
  return summary;
}

// True where entry i of θ rests on a bound of ProjectedCostFunction's box.
bool OnBound(int i, const std::array<double, kNumParameters>& theta) {
  if (theta[i] <= ProjectedCostFunction::LowerBound(i)) return true;
  return i == kLogShininess && theta[i] >= std::log(kMaxShininess);
}

// SolveChecked, and where it ends with free entries on their bound, again with those held there
// (an active set). Ceres computes each step without the bounds and then projects it onto the box
// (ceres-solver issue #187): where the unconstrained step leaves the box along a coordinate that
// couples to the others, the projection drops the part of the step that the other coordinates'
// parts were computed with. Its ratio of actual to predicted decrease then stays low (measured:
// 0.1 … 0.2 for steps of 1e-10, with c = 0 truly and its gradient pushing it below 0) and the
// solve creeps until its function tolerance stops it short of the minimum (seed 8000129 of
// varying_random_scenes_test: rmse 2e-10 of the values on exact data, s 1.6e-4 off, its
// standard error claiming 4e-6). Held entries whose gradient then points into the box (the bound
// is no longer the data's answer) are freed again and the whole solve repeated, at most
// kMaxActiveSetRounds times.
// With `hold_bounds` false (the multi-start's short solves, where a basin's depth is what counts)
// SolveChecked alone.
void SolveProjected(const PixelFitData& input, const PixelIndex& index,
                    const std::vector<int>& free, const Projection& projection,
                    const FitOptions& options, int num_threads, bool hold_bounds,
                    std::array<double, kNumParameters>* theta, VaryingFitResult* result) {
  if (free.empty()) {
    result->converged = true;
    result->termination = "nothing shared to fit: every shared parameter is held";
    return;
  }
  // Each round is a whole solve; where measured one held set settled it.
  constexpr int kMaxActiveSetRounds = 2;
  int iterations = 0;
  ceres::Solver::Summary summary =
      SolveChecked(input, index, free, projection, options, num_threads, theta, &iterations);
  result->initial_cost = summary.initial_cost;
  for (int round = 0; hold_bounds && round < kMaxActiveSetRounds; ++round) {
    std::vector<int> interior;
    for (int k : free) {
      if (!OnBound(k, *theta)) interior.push_back(k);
    }
    if (interior.size() == free.size() || interior.empty()) break;
    int more = 0;
    const std::array<double, kNumParameters> before = *theta;
    const ceres::Solver::Summary held =
        SolveChecked(input, index, interior, projection, options, num_threads, theta, &more);
    iterations += more;
    if (held.termination_type == ceres::FAILURE || !(held.final_cost <= summary.final_cost)) {
      *theta = before;  // no lower with the bounds held: the first solve's end stands
      break;
    }
    summary = held;
    // Free again the held entries whose gradient now points into the box: the cost falls there.
    ProjectedSums sums;
    ProjectAll(input, index, theta->data(), projection, num_threads, &sums, nullptr);
    // Only where that decrease, g²/(2·H_kk) along the entry alone, is one the function tolerance
    // would not stop at: at the data's rounding the gradient's sign is noise.
    bool release = false;
    for (int k : free) {
      if (std::find(interior.begin(), interior.end(), k) != interior.end()) continue;
      const bool at_upper = k == kLogShininess && (*theta)[k] >= std::log(kMaxShininess);
      const double g = sums.jtr(k), h = sums.jtj(k, k);
      release = release || ((at_upper ? g > 0.0 : g < 0.0) && h > 0.0 &&
                            g * g / (2.0 * h) > options.function_tolerance * sums.cost);
    }
    if (!release) break;
    const double held_cost = summary.final_cost;
    summary = SolveChecked(input, index, free, projection, options, num_threads, theta, &more);
    iterations += more;
    // Freed, the solve took no step that lowered the cost beyond its tolerance: done.
    const bool moved = held_cost - summary.final_cost > options.function_tolerance * held_cost;
    if (!moved) break;
  }
  result->iterations = iterations;
  result->converged = summary.termination_type == ceres::CONVERGENCE;
  result->termination = summary.message;
}

// The shared parameters' covariance σ̂²·H⁻¹ (H the Schur-reduced normal equations `sums.jtj`
// at the solution: the shared block of the joint problem's Gauss-Newton covariance), over θ's 13
// entries (0 where held). The parameters that move along a free shared direction the data do not
// determine are named in `*undetermined_out` ("" where there is none).
Eigen::MatrixXd CovarianceOf(const ProjectedSums& sums, const std::vector<int>& free, double sigma2,
                             std::string* undetermined_out) {
  Eigen::MatrixXd covariance = Eigen::MatrixXd::Zero(kNumParameters, kNumParameters);
  // A parameter of which the pixels' own values leave less than kNullDirectionRatio of its
  // curvature is one they take up: what it does, they do (a pixel's kd takes up its one lit
  // sample's highlight). Column scaling (below) would hide that, rounding's remainder scaled to
  // 1; it is named, and the rest judged without it.
  std::string undetermined;
  std::vector<int> kept;
  for (int k : free) {
    if (sums.jtj(k, k) > kNullDirectionRatio * sums.raw_diagonal(k)) {
      kept.push_back(k);
    } else {
      undetermined += (undetermined.empty() ? "" : ", ") + ParameterName(k);
    }
  }
  *undetermined_out = undetermined;
  const int p = static_cast<int>(kept.size());
  if (p == 0) return covariance;
  Eigen::MatrixXd h(p, p);
  for (int a = 0; a < p; ++a) {
    for (int b = 0; b < p; ++b) h(a, b) = sums.jtj(kept[a], kept[b]);
  }
  // Column-scaled, as the compressed residual judges directions (sample_cost.cc), so that the
  // verdict does not depend on the parameters' units.
  Eigen::VectorXd scale(p);
  for (int a = 0; a < p; ++a) scale(a) = h(a, a) > 0.0 ? std::sqrt(h(a, a)) : 1.0;
  const Eigen::MatrixXd m =
      scale.cwiseInverse().asDiagonal() * h * scale.cwiseInverse().asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(m);
  const Eigen::VectorXd& lambda = eigen.eigenvalues();
  const Eigen::MatrixXd& q = eigen.eigenvectors();
  // A direction whose curvature is below kNullDirectionRatio of the best-determined one's is a
  // null direction (the threshold of the uniform fit's analysis, estimate_uncertainty.h).
  const double floor = kNullDirectionRatio * std::max(lambda.maxCoeff(), 0.0);
  Eigen::MatrixXd inverse = Eigen::MatrixXd::Zero(p, p);
  for (int k = 0; k < p; ++k) {
    if (lambda(k) > floor && lambda(k) > 0.0) {
      inverse += q.col(k) * q.col(k).transpose() / lambda(k);
      continue;
    }
    // The parameters that move along the null direction (a component above 0.1 of the unit
    // eigenvector: the ones that trade with each other there).
    for (int a = 0; a < p; ++a) {
      if (std::abs(q(a, k)) > 0.1) {
        undetermined += (undetermined.empty() ? "" : ", ") + ParameterName(kept[a]);
      }
    }
  }
  *undetermined_out = undetermined;
  inverse = scale.cwiseInverse().asDiagonal() * inverse * scale.cwiseInverse().asDiagonal();
  for (int a = 0; a < p; ++a) {
    for (int b = 0; b < p; ++b) covariance(kept[a], kept[b]) = sigma2 * inverse(a, b);
  }
  return covariance;
}

// σ̂ and CovarianceOf the solve's final pass; a free shared direction the data do not determine
// makes the fit not usable and is named.
// `value_norm` is √(Σ w·|y|²).
Eigen::MatrixXd SharedCovariance(const ProjectedSums& sums, const std::vector<int>& free,
                                 size_t residuals, double value_norm, VaryingFitResult* result) {
  const int p = static_cast<int>(free.size());
  const double dof = static_cast<double>(residuals) - p - static_cast<double>(sums.fitted_values);
  // σ̂ at least RoundingSigma: on exact data it would otherwise be the rounding of one pass's
  // sums, and the errors would claim digits double precision does not resolve. No degree of
  // freedom left (as many unknowns as values): σ̂ is unknown, reported as 0.
  const double rounding_sigma = RoundingSigma(value_norm, residuals);
  const double sigma2 =
      dof > 0.0 ? std::max(2.0 * sums.cost / dof, rounding_sigma * rounding_sigma) : 0.0;
  result->residual_sigma = std::sqrt(sigma2);
  std::string undetermined;
  Eigen::MatrixXd covariance = CovarianceOf(sums, free, sigma2, &undetermined);
  if (!undetermined.empty()) result->unusable_reason = "the data do not determine " + undetermined;
  return covariance;
}

// How far the solve's end `theta` is from the minimum of its own linear model, in standard
// errors of σ = √sigma2: the Gauss-Newton step δ = −H⁻¹g over the `determined` entries off
// their bounds (those on one are the box's answer, their gradient pointing out of it), as
// √(δᵀHδ/σ²) = √(gᵀ·σ²H⁻¹·g)/σ². At a minimum g is 0 up to the data's noise or rounding, and so
// is the distance; a solve stopped by its function tolerance on a curved valley
// (Levenberg-Marquardt taking ever shorter steps along it) has a linear model that still points
// far along the valley. 0 where σ is 0 (no degree of freedom left). Measured in σ̂ on random
// noise-free scenes: 0.1 and 0.3 at two fits exact to 1e-6 (seeds 7000199, 8000129); 43 at
// both without RefineProfileMinimum and the active set; 4 and 30 at two that stopped on their
// function tolerance with rmse 1e-5 of the values (7000043) and ks 2e-5 off (7000021).
double StopDistance(const ProjectedSums& sums, const std::vector<int>& determined,
                    const std::array<double, kNumParameters>& theta, double sigma2) {
  if (!(sigma2 > 0.0)) return 0.0;
  std::vector<int> interior;
  for (int k : determined) {
    if (!OnBound(k, theta)) interior.push_back(k);
  }
  std::string undetermined;  // named already by SharedCovariance where it matters
  const Eigen::MatrixXd covariance = CovarianceOf(sums, interior, sigma2, &undetermined);
  const Eigen::VectorXd g = sums.jtr;
  const double d2 = g.dot(covariance * g) / (sigma2 * sigma2);
  // The covariance is positive semi-definite: d2 < 0 is rounding.
  return std::sqrt(std::max(d2, 0.0));
}

// Pixel k of `index` at θ, as ProjectAll solves it.
PixelOutcome OutcomeOf(const PixelFitData& input, const PixelIndex& index, const double* theta,
                       const Projection& projection, size_t k) {
  PixelOutcome outcome;
  ProjectedSums scratch;
  const uint32_t* rows = index.rows.data() + index.offset[k];
  const size_t count = index.offset[k + 1] - index.offset[k];
  if (projection.OwnS(k)) {
    ProjectLobePixel(input.data, rows, count, theta, projection.fallback, nullptr, &scratch,
                     &outcome);
  } else {
    const Shrinkage* shrink = projection.shrink.weight > 0.0 ? &projection.shrink : nullptr;
    ProjectPixel(input.data, rows, count, theta, std::exp(theta[kLogShininess]),
                 projection.fallback, projection.OwnKs(k), shrink, nullptr, &scratch, &outcome);
  }
  return outcome;
}

// The rows whose fitted highlight, ks·Is·f_att·spec^s in some channel with the pixel's own ks
// (and s) where it has one, exceeds kVisibleHighlight of the value predicted there, counted up to
// `enough` (as SamplesShowingHighlight counts the uniform fit's). Pixel by pixel, solved as
// ProjectAll would: where the highlight shows, the first few pixels that have one suffice.
size_t RowsShowingHighlight(const PixelFitData& input, const PixelIndex& index,
                            const std::array<double, kNumParameters>& theta,
                            const Projection& projection, size_t enough) {
  const FitData& data = input.data;
  size_t count = 0;
  const double shared_s = std::exp(theta[kLogShininess]);
  for (size_t k = 0; k < index.size() && count < enough; ++k) {
    // Solving the pixel is the cost; a pixel with its own ks or s is solved, one with θ's lobe
    // only where a row's highlight at θ's ks exceeds half kVisibleHighlight of its observed value
    // in some channel (the predicted one, which the test below uses, is the observed on exact
    // data; half leaves room for a misfit). A pixel the filter skips wrongly only lowers the
    // count, which can call a lobe unmeasured, never one measured that is not.
    if (!projection.OwnKs(k) && !projection.OwnS(k)) {
      bool candidate = false;
      for (size_t r = index.offset[k]; r < index.offset[k + 1] && !candidate; ++r) {
        const uint32_t i = index.rows[r];
        if (!(data.spec_base[i] > 0.0)) continue;
        const double lobe = std::exp(shared_s * data.log_spec[i]);
        const double d = data.distance[i];
        const double f_att = data.Directional(i)
                                 ? 1.0
                                 : 1.0 / (theta[kAttConstant] + theta[kAttLinear] * d +
                                          theta[kAttQuadratic] * d * d);
        const Rgb& specular = data.lighting[data.light[i]].specular;
        for (int c = 0; c < 3 && !candidate; ++c) {
          candidate = theta[kKs + c] * specular[c] * f_att * lobe >
                      0.5 * kVisibleHighlight * std::abs(data.observed[i][c]);
        }
      }
      if (!candidate) continue;
    }
    const PixelOutcome o = OutcomeOf(input, index, theta.data(), projection, k);
    // A pixel with its own lobe shows it at its own s.
    const double shininess = std::exp(o.own_s ? o.log_shininess : theta[kLogShininess]);
    std::array<double, kNumParameters> pixel_theta = theta;
    for (int c = 0; c < 3; ++c) {
      pixel_theta[kKd + c] = o.kd[c];
      pixel_theta[kKs + c] = o.ks[c];
    }
    for (size_t r = index.offset[k]; r < index.offset[k + 1] && count < enough; ++r) {
      const uint32_t i = index.rows[r];
      if (!(data.spec_base[i] > 0.0)) continue;
      double rgb[3];
      ChannelPartials partials[3];
      ShadeRgbWithPartials(pixel_theta.data(), shininess, data.n_dot_l[i], data.spec_base[i],
                           data.log_spec[i], data.distance[i], data.Directional(i),
                           data.lighting[data.light[i]], rgb, partials);
      for (int c = 0; c < 3; ++c) {
        // ∂I_c/∂ks_c = f_att·Is_c·spec^s: the highlight is ks_c times it.
        if (pixel_theta[kKs + c] * partials[c].d[2] > kVisibleHighlight * std::abs(rgb[c])) {
          ++count;
          break;
        }
      }
    }
  }
  return count;
}

// Above this many samples the start's uniform fit runs on a subset of the pixels (every k-th,
// with all its samples): at 300000 samples it takes a fraction of a second, and the DiLiGenT ball
// (1.5M samples) keeps 3200 of its 15800 pixels, each under all 96 lights.
constexpr size_t kStartSamples = 300000;
// The multi-start's short solves run on at most this many samples (whole pixels likewise): each
// of its passes then costs a few milliseconds.
constexpr size_t kMultiStartSamples = 50000;

// The pixels a part of the data stands for: every k-th pixel (in raster order, with all its rows,
// light-sorted as `input`) such that at most `limit` rows remain, in `*storage`, with its index;
// `input` itself, and `index`, where it has no more rows (nothing is copied).
struct Subset {
  const PixelFitData* data;
  const PixelIndex* index;
};
Subset PixelSubset(const PixelFitData& input, const PixelIndex& index, size_t limit,
                   PixelFitData* storage, PixelIndex* storage_index) {
  const FitData& data = input.data;
  if (data.size() <= limit) return {&input, &index};
  const size_t stride = (data.size() + limit - 1) / limit;
  std::vector<uint8_t> keep(static_cast<size_t>(input.width) * input.height, 0);
  for (size_t k = 0; k < index.size(); k += stride) keep[index.pixel_id[k]] = 1;
  PixelFitData& out = *storage;
  out = PixelFitData();
  out.width = input.width;
  out.height = input.height;
  out.data.model = data.model;
  out.data.lighting = data.lighting;
  out.data.light_directional = data.light_directional;
  for (size_t i = 0; i < data.size(); ++i) {
    if (!keep[input.pixel[i]]) continue;
    out.data.Add(data.Geometry(i), data.light[i], data.observed[i], data.Weight(i));
    out.pixel.push_back(input.pixel[i]);
  }
  *storage_index = IndexPixels(out);
  return {&out, storage_index};
}

// Whether the lobe is measured, as the uniform fit judges it (estimate_uncertainty.cc:
// FindActive, CheckHighlightSamples): kMinHighlightSamples rows must show the fitted highlight
// above kVisibleHighlight of their value. Where none does (or the shininess's column is below
// 1e-9 of the values' norm, ks ≈ 0), the shininess changes no value: it is named in
// `unconstrained` and left out of `*free`'s covariance. So is the shared ks, where the pixels'
// samples tell it from kd (a narrower lobe would hide any ks); where they do not (a pixel's kd
// can take up its highlight: one lit sample each), ks stays in `*free`, and the covariance names
// it among what the data do not determine. (Measured on random noise-free scenes: ks 1e-20 and s
// at a start of the multi-start, any value, called usable.) Where one or two rows show it, the
// width is not measured and what they show is split between the lobe and the other terms: the
// fit is not usable.
void NameUnmeasuredHighlight(const PixelFitData& input, const PixelIndex& index,
                             const std::array<double, kNumParameters>& theta,
                             const Projection& projection, int num_threads,
                             const ProjectedSums& sums, double value_norm, std::vector<int>* free,
                             VaryingFitResult* result) {
  if (std::find(free->begin(), free->end(), kLogShininess) == free->end()) return;
  // The highlight as a whole: what the fit without one (ks = 0, every pixel's kd solved again)
  // loses. Below kVisibleHighlight² of Σ w·y², it is below kVisibleHighlight of the values
  // wherever it is, and no sample's highlight is measured, however many the fitted lobe reaches
  // (measured on random noise-free scenes: a highlight of 4e-9 of the values, s 1.7× off with an
  // error of 0.5%).
  // On a large set the share is taken over the multi-start's subset of whole pixels (a pass over
  // all of them cost 0.07 s on the DiLiGenT ball, where the highlight's share is 10 orders of
  // magnitude above the bound); on one of at most kMultiStartSamples, the subset is the set.
  PixelFitData storage;
  PixelIndex storage_index;
  const Subset part = PixelSubset(input, index, kMultiStartSamples, &storage, &storage_index);
  Projection with{projection.fallback, {}, {}, {}};
  if (!projection.own_ks.empty() || !projection.own_s.empty()) {
    // The subset's pixels keep their choice (looked up by pixel id).
    std::vector<uint8_t> own_ks(static_cast<size_t>(input.width) * input.height, 0);
    std::vector<uint8_t> own_s(own_ks.size(), 0);
    for (size_t k = 0; k < index.size(); ++k) {
      own_ks[index.pixel_id[k]] = projection.OwnKs(k);
      own_s[index.pixel_id[k]] = projection.OwnS(k);
    }
    for (size_t k = 0; k < part.index->size(); ++k) {
      with.own_ks.push_back(own_ks[part.index->pixel_id[k]]);
      with.own_s.push_back(own_s[part.index->pixel_id[k]]);
    }
  }
  std::array<double, kNumParameters> without = theta;
  for (int c = 0; c < 3; ++c) without[kKs + c] = 0.0;
  ProjectedSums with_highlight, no_highlight;
  ProjectAll(*part.data, *part.index, theta.data(), with, num_threads, &with_highlight, nullptr);
  ProjectAll(*part.data, *part.index, without.data(), Projection{projection.fallback, {}, {}, {}},
             num_threads, &no_highlight, nullptr);
  const double part_norm2 = WeightedSquareSum(part.data->data, num_threads);
  const bool invisible = !(no_highlight.cost - with_highlight.cost >
                           0.5 * kVisibleHighlight * kVisibleHighlight * part_norm2);
  const bool no_effect =
      invisible || !(std::sqrt(sums.jtj(kLogShininess, kLogShininess)) > 1e-9 * value_norm);
  const size_t showing =
      no_effect ? 0 : RowsShowingHighlight(input, index, theta, projection, kMinHighlightSamples);
  if (showing >= kMinHighlightSamples) return;
  if (showing > 0) {
    result->unusable_reason += std::string(result->unusable_reason.empty() ? "" : "; ") + "only " +
                               std::to_string(showing) +
                               " sample(s) show the fitted highlight above " +
                               FormatShort(kVisibleHighlight) +
                               " of their value: its width is not measured, and what they show is "
                               "split between the lobe and the other parameters";
    return;
  }
  std::vector<int> without_s;
  for (int k : *free) {
    if (k != kLogShininess) without_s.push_back(k);
  }
  result->unconstrained.emplace_back(kLogShininess,
                                     "no sample shows the fitted highlight above " +
                                         FormatShort(kVisibleHighlight) +
                                         " of its value, so the shininess changes no value");
  std::string undetermined;
  CovarianceOf(sums, without_s, 1.0, &undetermined);
  *free = without_s;
  if (!undetermined.empty()) return;
  std::vector<int> kept;
  for (int k : without_s) {
    if (k >= kKs && k < kKs + 3) {
      result->unconstrained.emplace_back(
          k,
          "no sample shows a highlight at the solution: a narrower lobe would hide any ks, so "
          "the data do not determine it");
    } else {
      kept.push_back(k);
    }
  }
  *free = kept;
}

// The maps from the final pass: each pixel's kd (and ks, where it varies), what its samples
// determined (MaterialMaps::fitted's bits) and the standard errors (PixelOutcome). A channel no
// sample lights, and the ks of a pixel that keeps the shared one, hold the shared value.
//
// Where the fit measured no highlight (`highlight_unmeasured`: the shininess and ks are
// unconstrained), a pixel whose kd rests on one lit sample that could show a highlight has no kd
// the data determine: a highlight there, which no other sample would show, is indistinguishable
// from kd (measured on random noise-free scenes: kd 1.3× off on such pixels, the fit exact). It
// keeps the shared kd and is 0 in `fitted`, and a warning counts such pixels.
void FillMaps(const PixelFitData& input, const PixelIndex& index,
              const std::vector<PixelOutcome>& outcomes, const Material& shared,
              const VaryingParameters& vary, bool highlight_unmeasured, VaryingFitResult* result) {
  const bool vary_ks = vary.ks;
  MaterialMaps& maps = result->maps;
  maps.width = input.width;
  maps.height = input.height;
  const size_t n = maps.NumPixels();
  maps.kd.assign(n, shared.kd);
  maps.fitted.assign(n, 0);
  maps.kd_standard_error.assign(n, Rgb{0.0, 0.0, 0.0});
  if (vary_ks) {
    maps.ks.assign(n, shared.ks);
    maps.ks_standard_error.assign(n, Rgb{0.0, 0.0, 0.0});
  }
  if (vary.shininess) {
    maps.shininess.assign(n, shared.shininess);
    maps.shininess_standard_error.assign(n, 0.0);
  }
  size_t lone = 0;
  for (size_t k = 0; k < index.size(); ++k) {
    const PixelOutcome& o = outcomes[k];
    const size_t pixel = static_cast<size_t>(index.pixel_id[k]);
    if (highlight_unmeasured && o.lone_lit_sample && !o.own_ks) {
      ++lone;
      continue;
    }
    bool fitted = false;
    for (int c = 0; c < 3; ++c) {
      if (!(o.curvature[c] > 0.0)) continue;
      fitted = true;
      maps.kd[pixel][c] = o.kd[c];
      maps.kd_standard_error[pixel][c] = o.kd_standard_error[c];
    }
    if (fitted) {
      maps.fitted[pixel] |= MaterialMaps::kFittedKd;
      ++result->pixels_fitted;
    }
    // No highlight measured: no pixel's ks is either (it keeps the shared ks, itself
    // unconstrained).
    if (!vary_ks || !o.own_ks || highlight_unmeasured) continue;
    maps.fitted[pixel] |= MaterialMaps::kFittedKs;
    ++result->pixels_fitted_ks;
    for (int c = 0; c < 3; ++c) {
      if (!(o.ks_curvature[c] > 0.0)) continue;
      maps.ks[pixel][c] = o.ks[c];
      maps.ks_standard_error[pixel][c] = o.ks_standard_error[c];
    }
    if (!vary.shininess || !o.own_s) continue;
    maps.fitted[pixel] |= MaterialMaps::kFittedShininess;
    ++result->pixels_fitted_shininess;
    maps.shininess[pixel] = std::exp(o.log_shininess);
    maps.shininess_standard_error[pixel] = o.shininess_standard_error;
  }
  if (lone > 0) {
    result->warnings.push_back(
        std::to_string(lone) +
        " pixels' kd rest on one lit sample that could show a highlight, and the fit measured "
        "none: a highlight there would be taken for kd, so they keep the shared kd (the fitted "
        "map marks them 0)");
  }
}

// The shared material's kd: the mean of the fitted pixels' kd, each weighted by its samples.
Rgb MeanKd(const PixelIndex& index, const std::vector<PixelOutcome>& outcomes,
           const Rgb& fallback) {
  Rgb sum{0.0, 0.0, 0.0};
  double weight = 0.0;
  for (size_t k = 0; k < index.size(); ++k) {
    const PixelOutcome& o = outcomes[k];
    if (!(o.curvature[0] > 0.0 || o.curvature[1] > 0.0 || o.curvature[2] > 0.0)) continue;
    const double rows = static_cast<double>(index.offset[k + 1] - index.offset[k]);
    for (int c = 0; c < 3; ++c) sum[c] += rows * o.kd[c];
    weight += rows;
  }
  if (weight == 0.0) return fallback;
  for (double& x : sum) x /= weight;
  return sum;
}

// The value a shrinkage pulls kd towards: the fitted pixels' kd averaged with their precision,
// Σ_p a_p·kd_p / Σ_p a_p per channel (a_p = Σw·u², the inverse of kd_p's variance up to σ̂²).
// Where every pixel has kd alone and none is on its bound this is Σb/Σa, the one kd that best fits
// every sample at θ. A mean over pixels instead would follow the few pixels lit only at grazing
// angles, whose kd = y/u is large and mostly noise (measured on 3 views of the DiLiGenT ball: the
// samples-weighted mean 0.172 in red, the precision-weighted 0.161, the uniform fit 0.161).
Rgb PrecisionWeightedKd(const std::vector<PixelOutcome>& outcomes, const Rgb& fallback) {
  Rgb sum{0.0, 0.0, 0.0}, weight{0.0, 0.0, 0.0};
  for (const PixelOutcome& o : outcomes) {
    for (int c = 0; c < 3; ++c) {
      if (!(o.curvature[c] > 0.0)) continue;
      sum[c] += o.curvature[c] * o.kd[c];
      weight[c] += o.curvature[c];
    }
  }
  Rgb out = fallback;
  for (int c = 0; c < 3; ++c) {
    if (weight[c] > 0.0) out[c] = sum[c] / weight[c];
  }
  return out;
}

// A shrinkage's typical sample per channel: the information-weighted mean of each row's w·u²,
// Σ(w·u²)² / Σw·u² over every row of the lit pixels (w·v² likewise over the rows of the pixels
// with their own ks). n rows of it carry n times its information, so a pixel of n typical rows
// is pulled by λ/(n + λ), one of weaker rows (lit at grazing angles, far from the light) more.
void TypicalInformation(const std::vector<PixelOutcome>& outcomes, Shrinkage* shrink) {
  Rgb kd_sum{}, kd_sum2{}, ks_sum{}, ks_sum2{};
  for (const PixelOutcome& o : outcomes) {
    for (int c = 0; c < 3; ++c) {
      kd_sum[c] += o.curvature[c];
      kd_sum2[c] += o.information2[c];
      if (!o.own_ks) continue;
      ks_sum[c] += o.ks_curvature[c];
      ks_sum2[c] += o.ks_information2[c];
    }
  }
  for (int c = 0; c < 3; ++c) {
    // 0 where nothing is seen: no pixel then has a value of its own to pull.
    shrink->kd_information[c] = kd_sum[c] > 0.0 ? kd_sum2[c] / kd_sum[c] : 0.0;
    shrink->ks_information[c] = ks_sum[c] > 0.0 ? ks_sum2[c] / ks_sum[c] : 0.0;
  }
}

// The free linear shared parameters (ka, ks): at a given s and attenuation the projected cost
// is a quadratic in them (with the pixels' values eliminated), so one Gauss-Newton step puts them
// at their least squares.
std::vector<int> LinearShared(const std::vector<int>& free) {
  std::vector<int> linear;
  for (int k : free) {
    if (k < kLogShininess) linear.push_back(k);
  }
  return linear;
}

// The projected cost's profile at `*at`'s s and attenuation: the `linear` entries of `*at` (from
// LinearShared) set to their least squares for them (one Gauss-Newton step from `*at`'s, which
// is exact for them, then held ≥ 0), and the cost there (INFINITY where not finite).
double ProfileCost(const PixelFitData& input, const PixelIndex& index,
                   const std::vector<int>& linear, const Projection& projection, int num_threads,
                   std::array<double, kNumParameters>* at) {
  ProjectedSums sums;
  ProjectAll(input, index, at->data(), projection, num_threads, &sums, nullptr);
  if (!linear.empty()) {
    const int n = static_cast<int>(linear.size());
    Eigen::MatrixXd h(n, n);
    Eigen::VectorXd g(n);
    for (int a = 0; a < n; ++a) {
      g(a) = sums.jtr(linear[a]);
      for (int b = 0; b < n; ++b) h(a, b) = sums.jtj(linear[a], linear[b]);
    }
    // A singular block (a ks no sample's highlight moves at this s) leaves those entries.
    const Eigen::VectorXd step = h.completeOrthogonalDecomposition().solve(-g);
    for (int a = 0; a < n && step.allFinite(); ++a) {
      (*at)[linear[a]] = std::max((*at)[linear[a]] + step(a), 0.0);
    }
    ProjectAll(input, index, at->data(), projection, num_threads, &sums, nullptr);
  }
  return std::isfinite(sums.cost) ? sums.cost : INFINITY;
}

// The projected cost over a grid of shininesses, four a decade over 1 … 1e6 (the uniform fit's
// search's, initialize.h), each with the linear shared parameters (ka, ks) at their least squares
// for it (ProfileCost), the attenuation at `theta`'s. Returns the grid's local minima, at most
// kMaxProfileStarts of them, the lowest first.
std::vector<double> ProfileMinima(const PixelFitData& input, const PixelIndex& index,
                                  const std::vector<int>& free, const Rgb& fallback,
                                  int num_threads,
                                  const std::array<double, kNumParameters>& theta) {
  constexpr int kMaxProfileStarts = 3;
  constexpr int kProfilePerDecade = 4;
  const std::vector<int> linear = LinearShared(free);
  const Projection projection{fallback, {}, {}, {}};
  std::vector<double> grid, cost;
  for (int k = 0; k <= 6 * kProfilePerDecade; ++k) {
    std::array<double, kNumParameters> at = theta;
    at[kLogShininess] = std::log(10.0) * k / kProfilePerDecade;
    cost.push_back(ProfileCost(input, index, linear, projection, num_threads, &at));
    grid.push_back(at[kLogShininess]);
  }
  std::vector<std::pair<double, double>> minima;  // (cost, log s)
  for (size_t k = 0; k < grid.size(); ++k) {
    const bool below_left = k == 0 || cost[k] < cost[k - 1];
    const bool below_right = k + 1 == grid.size() || cost[k] <= cost[k + 1];
    if (below_left && below_right && std::isfinite(cost[k])) minima.emplace_back(cost[k], grid[k]);
  }
  std::sort(minima.begin(), minima.end());
  std::vector<double> out;
  for (size_t k = 0; k < minima.size() && k < kMaxProfileStarts; ++k)
    out.push_back(minima[k].second);
  return out;
}

// The minimum in t = log s of the profile (ProfileCost) at `*theta`'s attenuation, within
// `half_width` of `*theta`'s t: a scan of kRefineCells cells, then golden sections of the best
// point's two cells down to kRefineTolerance. `*theta` is moved there (t and the linear shared
// parameters) where that is below `cost`; returns the cost `*theta` then has.
//
// Why: where few samples show a narrow highlight, and those in its tail (lobe 1e-4 … 1e-6 of its
// peak), the shared ks that fits them grows as (N·H)^−s, by e^8 … e^14 per unit of log s, and
// the projected cost's valley in (ks, t) is that curved. Levenberg-Marquardt over ks and t
// together crawls along it: its linear model of ks·(N·H)^s holds only for steps in t far below
// 1/8, and where an attenuation coefficient rests on its bound 0 the box's projection of each step
// also drops the part the model counted on (its ratio of actual to predicted decrease stays at
// 0.1 … 0.2 for steps of 1e-10). Measured on two random noise-free scenes (seeds 7000199 and
// 8000129: 2 highlight samples, b or c truly 0): the multi-start's best start ended at s = 3162
// (truth 3902) and 20308 (truth 17395), and the solve from there stopped on its function tolerance
// at 1e-16 … 1e-14 of the values' cost, s 20% off, its standard error claiming 0.3% and 1%. With
// ks eliminated the profile in t alone is straight: its minimum is within 1e-4 of the truth's,
// and the solve from there ends at the truth to 1e-6 (the second only with SolveProjected's
// active set: without it, c = 0 on its bound, it stopped with s 1.6e-4 off, 43 standard errors).
double RefineProfileMinimum(const PixelFitData& input, const PixelIndex& index,
                            const std::vector<int>& free, const Projection& projection,
                            int num_threads, double half_width, double cost,
                            std::array<double, kNumParameters>* theta) {
  // 8 cells over the window (scan points an eighth of a decade apart at 2 starts a decade): a
  // narrow basin of the profile inside the window is not stepped over.
  constexpr int kRefineCells = 8;
  // In log s: a relative change of 1e-4 in s, far below the step Levenberg-Marquardt then takes
  // reliably (its linear model holds for |Δt·s·log(N·H)| ≪ 1, s·log(N·H) ≥ −14 where a lobe
  // above 1e-6 of its peak is seen).
  constexpr double kRefineTolerance = 1e-4;
  const std::vector<int> linear = LinearShared(free);
  const double lo = std::log(kMinShininess), hi = std::log(kMaxShininess);
  const double t0 = (*theta)[kLogShininess];
  auto profile = [&](double t, std::array<double, kNumParameters>* at) {
    *at = *theta;
    (*at)[kLogShininess] = std::clamp(t, lo, hi);  // within the box the solve keeps s in
    return ProfileCost(input, index, linear, projection, num_threads, at);
  };
  std::array<double, kNumParameters> at;
  double best_cost = INFINITY, best_t = t0;
  const double cell = 2.0 * half_width / kRefineCells;
  for (int k = 0; k <= kRefineCells; ++k) {
    const double t = std::clamp(t0 - half_width + cell * k, lo, hi);
    const double c = profile(t, &at);
    if (c < best_cost) best_cost = c, best_t = t;
  }
  if (!std::isfinite(best_cost)) return cost;
  // Golden sections of [best − cell, best + cell]: the profile is unimodal there wherever the
  // scan resolved its basin.
  const double golden = (std::sqrt(5.0) - 1.0) / 2.0;
  double a = std::max(best_t - cell, lo), b = std::min(best_t + cell, hi);
  double x1 = b - golden * (b - a), x2 = a + golden * (b - a);
  double f1 = profile(x1, &at), f2 = profile(x2, &at);
  while (b - a > kRefineTolerance) {
    if (f1 <= f2) {
      b = x2, x2 = x1, f2 = f1;
      x1 = b - golden * (b - a);
      f1 = profile(x1, &at);
    } else {
      a = x1, x1 = x2, f1 = f2;
      x2 = a + golden * (b - a);
      f2 = profile(x2, &at);
    }
  }
  if (f1 < best_cost) best_cost = f1, best_t = x1;
  if (f2 < best_cost) best_cost = f2, best_t = x2;
  if (!(best_cost < cost)) return cost;
  profile(best_t, &at);
  *theta = at;
  return best_cost;
}

// The start of the projected solve: from the uniform fit's θ, from one shininess a decade
// from 1 to 1e5 (as the uniform fit's multi-start, multi_start.h) and from the local minima of
// the projected cost's profile over s (ProfileMinima), a short solve with s held
// and then free, on a subset; the lowest cost wins. The uniform fit's basin need not be the
// varying fit's: one material's highlight must also explain the kd it cannot vary. (On the
// painted buddha every start ends on the bound s = 0.01 or above its cost: the bound is the
// data's answer there, and the fit says so.) With ks per pixel, each start chooses the pixels
// that fit their own ks at its own shininess (ChooseOwnKs).
std::array<double, kNumParameters> ChooseProjectedStart(
    const PixelFitData& input, const PixelIndex& index, const std::vector<int>& free,
    const Rgb& fallback, bool vary_ks, const FitOptions& options, int num_threads,
    const std::array<double, kNumParameters>& uniform_theta, pipeline::StageTrace* trace) {
  const bool fits_shininess = std::find(free.begin(), free.end(), kLogShininess) != free.end();
  if (!fits_shininess || !options.multi_start) return uniform_theta;
  PixelFitData subset_storage;
  PixelIndex subset_index_storage;
  const Subset part =
      PixelSubset(input, index, kMultiStartSamples, &subset_storage, &subset_index_storage);
  const PixelFitData& subset = *part.data;
  const PixelIndex& subset_index = *part.index;
  FitOptions short_solve = options;
  short_solve.max_iterations = 10;  // a basin's depth shows within a few steps
  short_solve.trace = false;
  std::vector<double> starts = {uniform_theta[kLogShininess]};
  // Two a decade, and the profile's local minima: a narrow highlight that few samples see has a
  // basin in s narrower than a decade (measured on random noise-free scenes, one start a decade:
  // s = 3e4, 1.7e4 and 5.5e3 left at the start nearest them, rmse 1e-13 to 2e-8 of the values,
  // called usable; two a decade found the first two, the profile the third). Those starts cost
  // as much on a large set as on a small one (the subset is the same size): on the DiLiGenT ball
  // (1.5e6 samples) 0.38 s, a third of the per-pixel fit, for the same answer to the bit. Above
  // kStartSamples samples the fit keeps one start a decade: a gap where a large set's highlight is
  // seen by one or two samples only, which no test here covers.
  const bool dense = input.data.size() <= kStartSamples;
  const int per_decade = dense ? 2 : 1;
  for (int k = 0; k <= 5 * per_decade; ++k) starts.push_back(std::log(10.0) * k / per_decade);
  if (dense) {
    for (double log_s :
         ProfileMinima(subset, subset_index, free, fallback, num_threads, uniform_theta)) {
      starts.push_back(log_s);
    }
  }
  std::array<double, kNumParameters> best = uniform_theta;
  double best_cost = INFINITY;
  Projection best_projection{fallback, {}, {}, {}};  // the best start's (its pixels' own ks)
  for (double log_s : starts) {
    std::array<double, kNumParameters> theta = uniform_theta;
    theta[kLogShininess] = log_s;
    Projection projection{fallback, {}, {}, {}};
    std::vector<int> start_free = free;
    if (vary_ks) {
      KsChoice choice = ChooseOwnKs(subset, subset_index, theta.data(), fallback, num_threads);
      projection.own_ks = std::move(choice.own);
    }
    std::vector<int> held_s;
    for (int k : start_free) {
      if (k != kLogShininess) held_s.push_back(k);
    }
    VaryingFitResult scratch;
    SolveProjected(subset, subset_index, held_s, projection, short_solve, num_threads, false,
                   &theta, &scratch);
    SolveProjected(subset, subset_index, start_free, projection, short_solve, num_threads, false,
                   &theta, &scratch);
    ProjectedSums sums;
    ProjectAll(subset, subset_index, theta.data(), projection, num_threads, &sums, nullptr);
    if (trace != nullptr) {
      char line[160];
      std::snprintf(line, sizeof(line), "start s = %.6g → s = %.6g: cost %.6g", std::exp(log_s),
                    std::exp(theta[kLogShininess]), sums.cost);
      trace->Note(line);
    }
    if (std::isfinite(sums.cost) && sums.cost < best_cost) {
      best_cost = sums.cost, best = theta;
      best_projection = std::move(projection);
    }
  }
  // The best start's minimum in t with ks eliminated (RefineProfileMinimum), within half the
  // starts' spacing.
  const double refined =
      RefineProfileMinimum(subset, subset_index, free, best_projection, num_threads,
                           0.5 * std::log(10.0) / per_decade, best_cost, &best);
  if (trace != nullptr) {
    char line[160];
    std::snprintf(line, sizeof(line), "profile's minimum: s = %.6g: cost %.6g",
                  std::exp(best[kLogShininess]), refined);
    trace->Note(line);
  }
  return best;
}

void CheckVaryingOptions(const FitData& data, const FitOptions& options,
                         const VaryingParameters& vary) {
  // The projection assembles the Phong family's values and partials (phong_kernel.h).
  if (!HasFastKernel(data.model)) {
    throw InputError("model " + std::string(ToString(data.model)) +
                     ": a per-pixel fit is of blinn-phong or phong only");
  }
  if (!vary.kd)
    throw InputError("FitOptions: a per-pixel fit varies kd; nothing to vary was given");
  if (options.loss != LossType::kNone) {
    throw InputError("FitOptions::loss: a per-pixel fit is plain least squares only, got " +
                     std::string(ToString(options.loss)));
  }
  if (vary.shininess && !vary.ks) {
    throw InputError("VaryingParameters::shininess: the shininess varies only with kd and ks");
  }
  if (vary.shininess && vary.shrink > 0.0) {
    throw InputError("VaryingParameters::shrink: " + FormatShort(vary.shrink) +
                     " with a varying shininess; shrinkage pulls kd and ks only (not built for "
                     "log s): vary kd,ks to shrink, or shrink 0");
  }
  if (!(vary.shrink >= 0.0) || !std::isfinite(vary.shrink)) {
    throw InputError("VaryingParameters::shrink: expected a number of pseudo-samples >= 0, got " +
                     FormatShort(vary.shrink));
  }
  for (const auto& [index, value] : options.fixed) {
    if ((index >= kKd && index < kKd + 3) || (vary.ks && index >= kKs && index < kKs + 3)) {
      throw InputError("FitOptions::fixed[" + ParameterName(index) + "]: " +
                       (index < kKs ? "kd" : "ks") + " varies per pixel and cannot be held");
    }
    if (vary.shininess && index == kLogShininess) {
      throw InputError("FitOptions::fixed[" + ParameterName(index) +
                       "]: the shininess varies per pixel and cannot be held");
    }
  }
}

// The one material's cost ½Σw·r² over every sample of `data`.
double UniformCost(const FitData& data, const Material& material, int num_threads) {
  const std::array<double, kNumParameters> theta = MaterialToTheta(material);
  NormalEquations sums;
  Accumulate(data, theta.data(), nullptr, false, ResolveThreadCount(num_threads), &sums);
  return sums.cost;
}

// The varying fit of `input` (in the data's units: ChooseDataUnits) from the uniform fit's
// material `uniform` (in the same units), into `*result`.
void FitInDataUnits(const PixelFitData& input, const PixelIndex& index, const FitOptions& options,
                    const VaryingParameters& vary, const Material& uniform,
                    pipeline::StageTrace& trace, VaryingFitResult* out) {
  VaryingFitResult& result = *out;
  // What the scene and the options let the shared parameters show: the plan's rules before any
  // fit (the user's holds, the gauge, no ambient light, no point light, no highlight; see
  // parameter_plan.h). The uniform fit's later holds are not carried over: they judged a model
  // without per-pixel kd (measured: b held at 0 by the uniform fit of a checker, so the varying
  // fit ended at 4e-5 instead of 0 on exact data).
  ParameterPlan plan = PlanParameters(input.data, options);
  PlanObservability(input.data, &plan);
  std::array<double, kNumParameters> theta = MaterialToTheta(uniform);
  std::vector<int> free;
  for (int i = 0; i < kNumParameters; ++i) {
    if (i >= kKd && i < kKd + 3) continue;  // per pixel
    if (plan.free[i]) {
      free.push_back(i);
    } else {
      theta[i] = plan.theta[i];
    }
  }
  for (const auto& [index, why] : plan.fixed) {
    if (index < kKd || index >= kKd + 3) result.fixed.emplace_back(index, why);
  }
  result.pixels = index.size();
  result.samples = input.data.size();
  const int num_threads = ResolveThreadCount(options.num_threads);
  // With ks per pixel the start is the fit of kd alone (one ks for every pixel), solved to its end
  // from its own multi-start, and the pixels that fit their own ks are chosen there (measured on
  // 1200 random noise-free scenes, half of them with ks per pixel: 4 usable and wrong when each
  // start chose the pixels at its own shininess, 2 so, neither with ks per pixel).
  theta = ChooseProjectedStart(input, index, free, uniform.kd, /*vary_ks=*/false, options,
                               num_threads, theta, &trace);
  trace.Mark("multi-start");
  Projection projection{uniform.kd, {}, {}, {}};
  if (vary.ks) {
    VaryingFitResult kd_alone;
    SolveProjected(input, index, free, projection, options, num_threads, true, &theta, &kd_alone);
    result.iterations += kd_alone.iterations;
    trace.Mark("kd alone");
  }
  // With ks per pixel, which pixels fit their own ks depends on the lobe (ChooseOwnKs): chosen at
  // the start, then again at each solve's end, and solved again until the choice holds (at most
  // kMaxKsRounds solves). The shared ks is then a parameter of θ that only the other pixels use.
  KsChoice choice;
  const std::vector<int> plan_free = free;
  if (vary.ks) {
    choice = ChoosePixels(input, index, theta.data(), uniform.kd, vary.shininess, num_threads);
    free = FreeForChoice(plan_free, choice);
    projection.own_ks = choice.own;
    projection.own_s = choice.own_s;
  }
  for (int round = 0;; ++round) {
    VaryingFitResult solve;
    SolveProjected(input, index, free, projection, options, num_threads, true, &theta, &solve);
    if (round == 0) result.initial_cost = solve.initial_cost;
    result.iterations += solve.iterations;
    result.converged = solve.converged;
    result.termination = solve.termination;
    if (!vary.ks) break;
    KsChoice next =
        ChoosePixels(input, index, theta.data(), uniform.kd, vary.shininess, num_threads);
    if (next.own == projection.own_ks && next.own_s == projection.own_s) break;
    if (round + 1 == kMaxKsRounds) {
      size_t changed = 0;
      for (size_t k = 0; k < index.size(); ++k) {
        changed += next.own[k] != projection.own_ks[k] ||
                   (vary.shininess && next.own_s[k] != projection.own_s[k]);
      }
      result.warnings.push_back(
          std::string("which pixels fit their own ks") + (vary.shininess ? " and s" : "") +
          " still changed after " + std::to_string(kMaxKsRounds) + " solves (" +
          std::to_string(changed) + " pixels): the maps are those of the last solve's choice");
      break;
    }
    choice = std::move(next);
    free = FreeForChoice(plan_free, choice);
    projection.own_ks = choice.own;
    projection.own_s = choice.own_s;
  }
  trace.Mark("projected solve");
  if (vary.ks) {
    if (vary.shininess && !choice.SharedSDetermined() && plan.free[kLogShininess]) {
      result.fixed.emplace_back(
          kLogShininess,
          "every pixel that shows its highlight fits its own shininess: the shared s, of the "
          "pixels that do not, is held at the start's (fewer than " +
              std::to_string(kMinPixelHighlightSamples) + " highlight samples show it)");
    }
    const size_t keep_s = choice.few_lobe + choice.lobe_inflated;
    if (vary.shininess && keep_s > 0) {
      result.warnings.push_back(
          std::to_string(keep_s) +
          " pixels with their own ks keep the shared shininess (the fitted map's bit 4 is 0): " +
          std::to_string(choice.few_lobe) + " show their lobe in fewer than " +
          std::to_string(kMinLobeSamples) + " samples at their own s or end on its bound, " +
          std::to_string(choice.lobe_inflated) + " cannot tell s from kd and ks (t's variance " +
          "inflation above " + FormatShort(kMaxLobeInflation) + ")");
    }
    const size_t keep = choice.few_highlights + choice.inseparable;
    if (keep > 0) {
      result.warnings.push_back(
          std::to_string(keep) + " lit pixels keep the shared ks (the fitted map's bit 2 is 0): " +
          std::to_string(choice.few_highlights) + " show their highlight in fewer than " +
          std::to_string(kMinPixelHighlightSamples) + " samples (lobe ≥ " +
          FormatShort(kHighlightLobe) + " of its peak), " + std::to_string(choice.inseparable) +
          " cannot tell kd from ks (1 − ρ² < " + FormatShort(kMinKsSeparation) + ")");
    }
  }

  // The final pass: every pixel's values at the solution, then (with the shared parameters'
  // covariance from its sums) again for their standard errors.
  ProjectedSums sums;
  ProjectAll(input, index, theta.data(), projection, num_threads, &sums, nullptr);
  if (free.empty()) result.initial_cost = sums.cost;
  result.cost = sums.cost;
  double total_weight = 0.0;
  for (size_t i = 0; i < input.data.size(); ++i) total_weight += input.data.Weight(i);
  result.rmse = total_weight > 0.0 ? std::sqrt(2.0 * sums.cost / (3.0 * total_weight)) : 0.0;
  const double value_norm = std::sqrt(WeightedSquareSum(input.data, num_threads));
  std::vector<int> determined = free;
  NameUnmeasuredHighlight(input, index, theta, projection, num_threads, sums, value_norm,
                          &determined, &result);
  const Eigen::MatrixXd covariance =
      SharedCovariance(sums, determined, 3 * input.data.size(), value_norm, &result);
  // A stop farther from the minimum than the standard errors say it may be: not converged
  // (below), however Ceres' tests ended the solve.
  if (result.converged && result.unusable_reason.empty()) {
    // In σ̂, but not below kStopRoundingSlack of its floor: on exact data what is left is rounding.
    const double sigma =
        std::max(result.residual_sigma,
                 kStopRoundingSlack * RoundingSigma(value_norm, 3 * input.data.size()));
    const double distance = StopDistance(sums, determined, theta, sigma * sigma);
    if (distance > kMaxStopDistance) {
      result.converged = false;
      result.termination = "it stopped " + FormatShort(distance) +
                           " standard errors from the minimum of its linear model (" +
                           result.termination + ")";
    }
  }
  for (int i = 0; i < kNumParameters; ++i) {
    double se = std::sqrt(std::max(covariance(i, i), 0.0));
    // The shininess is fitted as log s: its standard error in s is s·σ(log s) (first order).
    if (i == kLogShininess) se *= std::exp(theta[kLogShininess]);
    result.standard_error[i] = se;
  }
  std::vector<PixelOutcome> outcomes(index.size());
  const SharedErrors errors{&covariance, result.residual_sigma * result.residual_sigma};
  {
    ProjectedSums again;
    ProjectAll(input, index, theta.data(), projection, num_threads, &again, &outcomes, &errors);
  }
  result.material = ThetaToMaterial(theta.data(), input.data.model);
  result.material.kd = MeanKd(index, outcomes, uniform.kd);
  if (vary.shrink > 0.0) {
    // The maps again at the same θ with the prior, towards the shared material (the λ = 0 maps'
    // precision-weighted kd, θ's ks). Their standard errors are those of the joint problem with the
    // pseudo-samples among the data, σ̂²·(JᵀJ + P)⁻¹: a pass with the prior gives the Schur
    // complement with H_ll + P, whose inverse is that problem's shared block, and a second pass
    // each pixel's errors from it. σ̂ stays the λ = 0 fit's (the shrunk maps' residuals hold the
    // prior's bias, which is no noise), and so do the shared parameters' reported errors: θ was
    // fitted without the prior.
    projection.shrink.weight = vary.shrink;
    projection.shrink.kd = PrecisionWeightedKd(outcomes, result.material.kd);
    projection.shrink.ks = result.material.ks;
    TypicalInformation(outcomes, &projection.shrink);
    ProjectedSums shrunk;
    ProjectAll(input, index, theta.data(), projection, num_threads, &shrunk, nullptr);
    // The prior adds curvature to the pixels' values only: a shared direction it leaves
    // undetermined is one the λ = 0 analysis above has named already.
    std::string undetermined;
    const Eigen::MatrixXd shrunk_covariance =
        CovarianceOf(shrunk, free, errors.sigma2, &undetermined);
    const SharedErrors shrunk_errors{&shrunk_covariance, errors.sigma2};
    ProjectAll(input, index, theta.data(), projection, num_threads, &shrunk, &outcomes,
               &shrunk_errors);
    result.shrink_kd = projection.shrink.kd;
    result.shrink_ks = projection.shrink.ks;
    result.unshrunk_cost = result.cost;
    result.cost = shrunk.cost;
    result.prior_cost = shrunk.prior_cost;
    result.rmse = total_weight > 0.0 ? std::sqrt(2.0 * shrunk.cost / (3.0 * total_weight)) : 0.0;
  }
  const bool highlight_unmeasured =
      std::any_of(result.unconstrained.begin(), result.unconstrained.end(),
                  [](const auto& u) { return u.first == kLogShininess; });
  FillMaps(input, index, outcomes, result.material, vary, highlight_unmeasured, &result);

  // Shared parameters the solve left on a bound (Ceres' box constraints stop exactly there).
  for (int i : free) {
    if (i == kLogShininess) {
      const bool low = theta[i] <= std::log(kMinShininess),
                 high = theta[i] >= std::log(kMaxShininess);
      if (low || high) {
        // As in the uniform fit: a lobe that broad is nearly constant (it trades with kd), one that
        // narrow is seen by no sample; either way the width is not measured.
        result.unusable_reason += std::string(result.unusable_reason.empty() ? "" : "; ") +
                                  "the shininess is at its " + (low ? "lower" : "upper") +
                                  " bound " + FormatShort(low ? kMinShininess : kMaxShininess);
      }
    } else if (theta[i] == 0.0) {
      result.warnings.push_back(
          ParameterName(i) + " is at its bound 0: its standard error is that of a fit held there");
    }
  }
  bool finite = std::isfinite(result.cost);
  for (double t : theta) finite = finite && std::isfinite(t);
  if (!finite) {
    result.unusable_reason = "it ended at non-finite parameters";
  } else if (!result.unusable_reason.empty()) {
    // a bound or an undetermined direction (above)
  } else if (!result.converged) {
    result.unusable_reason = "the solver did not converge: " + result.termination;
  } else if (result.pixels_fitted == 0) {
    result.unusable_reason = "no sample lights any pixel: there is no kd to fit";
  }
  result.usable = result.unusable_reason.empty();
  if (!result.usable) result.warnings.push_back("the fit is not usable: " + result.unusable_reason);
  if (result.pixels_fitted < result.pixels) {
    result.warnings.push_back(std::to_string(result.pixels - result.pixels_fitted) + " of " +
                              std::to_string(result.pixels) +
                              " pixels have no lit sample: their kd is not fitted (the maps keep "
                              "the shared kd there, and the fitted map marks them 0)");
  }
  trace.Mark("final pass and maps");
}

// `result`, fitted in `units`, in the input's units: every reflectance (the material's, the maps'
// and their standard errors, the shrinkage's targets) × value / light, b ÷ distance, c ÷
// distance², costs × value²·weight, rmse × value, σ̂ × value·√weight. Powers of 2: exact.
void Unscale(const DataUnits& units, VaryingFitResult* result) {
  std::array<double, kNumParameters> theta = MaterialToTheta(result->material);
  for (int k = 0; k < kNumParameters; ++k) {
    theta[k] = units.Unscale(k, theta[k]);
    if (k != kLogShininess) {
      result->standard_error[k] = units.Unscale(k, result->standard_error[k]);
    }
  }
  result->material = ThetaToMaterial(theta.data(), result->material.model);
  auto unscale_rgb = [&units](int first, Rgb* rgb) {
    for (int c = 0; c < 3; ++c) (*rgb)[c] = units.Unscale(first + c, (*rgb)[c]);
  };
  MaterialMaps& maps = result->maps;
  for (Rgb& kd : maps.kd) unscale_rgb(kKd, &kd);
  for (Rgb& se : maps.kd_standard_error) unscale_rgb(kKd, &se);
  for (Rgb& ks : maps.ks) unscale_rgb(kKs, &ks);
  for (Rgb& se : maps.ks_standard_error) unscale_rgb(kKs, &se);
  unscale_rgb(kKd, &result->shrink_kd);
  unscale_rgb(kKs, &result->shrink_ks);
  const double cost = units.value * units.value * units.weight;
  for (double* c :
       {&result->initial_cost, &result->cost, &result->prior_cost, &result->unshrunk_cost}) {
    *c *= cost;
  }
  result->rmse *= units.value;
  result->residual_sigma *= units.value * std::sqrt(units.weight);
}

}  // namespace

VaryingFitResult FitVaryingMaterial(const PixelFitData& input, const FitOptions& options,
                                    const VaryingParameters& vary) {
  CheckVaryingOptions(input.data, options, vary);
  CheckHasSamples(input.data);
  const auto began = std::chrono::steady_clock::now();
  VaryingFitResult result;
  result.vary = vary;
  pipeline::StageTrace trace(options.trace);
  const PixelIndex index = IndexPixels(input);
  trace.Mark("pixel index");
  // The start: the uniform fit (its global search, fit.h) of every pixel's samples, or of a
  // subset of whole pixels where there are many (the start needs the shared parameters' basin,
  // not their last digit, which the projected solve on all samples then finds).
  {
    PixelFitData storage;
    PixelIndex storage_index;
    const Subset start = PixelSubset(input, index, kStartSamples, &storage, &storage_index);
    result.uniform_pixels = start.index->size();
    // With Gauss-Newton's model (FitOptions::exact_hessian off): the per-pixel fit was made
    // exact or saying why not (varying_random_scenes_test) from these starts. From the exact
    // Hessian's, regression seed 5000148's projected solve stalled in the lobe's curved valley
    // 575 standard errors from the truth and StopDistance, whose linear model counts the stall's
    // residuals as noise, did not say so.
    FitOptions uniform_options = options;
    uniform_options.exact_hessian = false;
    result.uniform = FitMaterial(start.data->data, uniform_options);
  }
  trace.Mark("uniform fit");
  // The projected solve runs in the data's own units, as the uniform fit does (identifiability.h):
  // values, distances, weights and light colours far from unit scale are rescaled by powers of 2
  // (exact), so that a fit does not depend on them (measured on random noise-free scenes before:
  // weights of 1e-21 left every gradient below Ceres' resolution, and the solve stopped at its
  // start). Data already near unit scale, as photographs are, are fitted as they are, uncopied.
  const DataUnits units = ChooseDataUnits(input.data);
  if (!units.Rescaled()) {
    FitInDataUnits(input, index, options, vary, result.uniform.material, trace, &result);
  } else {
    PixelFitData scaled;
    scaled.data = InDataUnits(input.data, units);
    scaled.pixel = input.pixel;
    scaled.width = input.width;
    scaled.height = input.height;
    std::array<double, kNumParameters> uniform = MaterialToTheta(result.uniform.material);
    for (int k = 0; k < kNumParameters; ++k) {
      if (k != kLogShininess) uniform[k] /= units.Unscale(k, 1.0);
    }
    FitInDataUnits(scaled, index, units.ScaledOptions(options), vary,
                   ThetaToMaterial(uniform.data(), input.data.model), trace, &result);
    Unscale(units, &result);
  }
  // The one material's cost and rmse, in the input's units (it was fitted in them).
  result.uniform_cost = UniformCost(input.data, result.uniform.material, options.num_threads);
  double total_weight = 0.0;
  for (size_t i = 0; i < input.data.size(); ++i) total_weight += input.data.Weight(i);
  result.uniform_rmse =
      total_weight > 0.0 ? std::sqrt(2.0 * result.uniform_cost / (3.0 * total_weight)) : 0.0;
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();
  return result;
}

namespace {

// A map's values per channel over the pixels that fitted it (`bit` of MaterialMaps::fitted):
// mean, standard deviation over the pixels, the 5th, 50th and 95th percentiles, and the median
// standard error (how much of the spread is noise).
nlohmann::json MapSummary(const MaterialMaps& maps, const std::vector<Rgb>& map,
                          const std::vector<Rgb>& standard_error, uint8_t bit) {
  nlohmann::json out = nlohmann::json::object();
  const char* names[3] = {"r", "g", "b"};
  for (int c = 0; c < 3; ++c) {
    std::vector<double> values, errors;
    for (size_t p = 0; p < map.size(); ++p) {
      if (!(maps.fitted[p] & bit)) continue;
      values.push_back(map[p][c]);
      if (!standard_error.empty()) errors.push_back(standard_error[p][c]);
    }
    if (values.empty()) continue;
    double mean = 0.0, square = 0.0;
    for (double v : values) mean += v;
    mean /= values.size();
    for (double v : values) square += (v - mean) * (v - mean);
    auto percentile = [](std::vector<double> v, double q) {
      const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
      std::nth_element(v.begin(), v.begin() + k, v.end());
      return v[k];
    };
    nlohmann::json channel = {{"mean", mean},
                              {"sd", std::sqrt(square / values.size())},
                              {"p5", percentile(values, 0.05)},
                              {"median", percentile(values, 0.5)},
                              {"p95", percentile(values, 0.95)}};
    if (!errors.empty()) channel["median_standard_error"] = percentile(errors, 0.5);
    out[names[c]] = channel;
  }
  return out;
}

}  // namespace

nlohmann::json VaryingFitToJson(const VaryingFitResult& result,
                                const std::vector<std::pair<std::string, std::string>>& map_files) {
  nlohmann::json out = MaterialToJson(result.material);
  nlohmann::json maps = nlohmann::json::object();
  if (result.maps.space == MapSpace::kTexels) maps["space"] = "uv";
  for (const auto& [name, file] : map_files) maps[name] = file;
  out["maps"] = maps;
  nlohmann::json fit;
  fit["varying"] = result.vary.shininess ? nlohmann::json{"kd", "ks", "shininess"}
                   : result.vary.ks      ? nlohmann::json{"kd", "ks"}
                                         : nlohmann::json{"kd"};
  fit["cost"] = result.cost;
  fit["initial_cost"] = result.initial_cost;
  fit["rmse"] = result.rmse;
  fit["iterations"] = result.iterations;
  fit["seconds"] = result.seconds;
  fit["samples"] = result.samples;
  fit["pixels"] = result.pixels;
  fit["pixels_fitted"] = result.pixels_fitted;
  if (result.vary.ks) fit["pixels_fitted_ks"] = result.pixels_fitted_ks;
  if (result.vary.shininess) fit["pixels_fitted_shininess"] = result.pixels_fitted_shininess;
  fit["converged"] = result.converged;
  fit["usable"] = result.usable;
  fit["termination"] = result.termination;
  nlohmann::json fixed = nlohmann::json::object();
  for (const auto& [index, why] : result.fixed) fixed[ParameterName(index)] = why;
  fit["fixed"] = fixed;
  nlohmann::json unconstrained = nlohmann::json::object();
  for (const auto& [index, why] : result.unconstrained) unconstrained[ParameterName(index)] = why;
  fit["unconstrained"] = unconstrained;
  nlohmann::json errors = nlohmann::json::object();
  // Held or not determined: no standard error.
  const std::vector<bool> is_fixed = [&] {
    std::vector<bool> v(kNumParameters, false);
    for (const auto& entry : result.fixed) v[entry.first] = true;
    for (const auto& entry : result.unconstrained) v[entry.first] = true;
    return v;
  }();
  for (int i = 0; i < kNumParameters; ++i) {
    if (is_fixed[i] || (i >= kKd && i < kKd + 3)) continue;
    // The shared ks is that of the pixels that keep it (where ks varies).
    errors[ParameterName(i)] = result.standard_error[i];
  }
  fit["standard_errors"] = errors;
  fit["residual_sigma"] = result.residual_sigma;
  fit["kd_over_pixels"] = MapSummary(result.maps, result.maps.kd, result.maps.kd_standard_error,
                                     MaterialMaps::kFittedKd);
  if (result.vary.ks) {
    fit["ks_over_pixels"] = MapSummary(result.maps, result.maps.ks, result.maps.ks_standard_error,
                                       MaterialMaps::kFittedKs);
  }
  if (result.vary.shininess) {
    // One value per pixel: the summary of its r channel (the map holds s in each).
    std::vector<Rgb> s(result.maps.shininess.size()), se(s.size());
    for (size_t p = 0; p < s.size(); ++p) {
      const double v = result.maps.shininess[p], e = result.maps.shininess_standard_error[p];
      s[p] = {v, v, v}, se[p] = {e, e, e};
    }
    const nlohmann::json summary = MapSummary(result.maps, s, se, MaterialMaps::kFittedShininess);
    fit["shininess_over_pixels"] = summary.contains("r") ? summary["r"] : nlohmann::json::object();
  }
  if (result.vary.shrink > 0.0) {
    // "cost" and "rmse" are the data's, of the shrunk maps; the prior's cost beside them, and the
    // data cost the maps had without it (at the same shared parameters).
    nlohmann::json towards = {{"kd", result.shrink_kd}};
    if (result.vary.ks) towards["ks"] = result.shrink_ks;
    fit["shrinkage"] = {{"weight", result.vary.shrink},
                        {"towards", towards},
                        {"prior_cost", result.prior_cost},
                        {"cost_without", result.unshrunk_cost}};
  }
  fit["warnings"] = result.warnings;
  if (!result.usable) fit["unusable_reason"] = result.unusable_reason;
  fit["uniform"] = {{"cost", result.uniform_cost},
                    {"rmse", result.uniform_rmse},
                    {"pixels", result.uniform_pixels},
                    {"usable", result.uniform.usable},
                    {"kd", result.uniform.material.kd}};
  out["fit"] = fit;
  return out;
}

}  // namespace phongfit

#include "varying/maps.h"

#include <string>

namespace phongfit::varying {

namespace {

// The warnings on the pixels FillMaps did not fit: lone-lit ones, channels no light reaches
// anywhere (`seen` false), pixels lit in some channels only.
void WarnOfPixelsNotFitted(const bool seen[3], size_t pixels, VaryingFitResult* result) {
  const size_t lone = result->pixels_lone_lit;
  if (lone > 0) {
    result->warnings.push_back(
        std::to_string(lone) +
        " pixels' kd rest on one lit sample that could show a highlight, and the fit measured "
        "none: a highlight there would be taken for kd, so they keep the shared kd (the fitted "
        "map marks them 0)");
  }
  const char* names[3] = {"r", "g", "b"};
  std::string unseen;
  for (int c = 0; c < 3; ++c) {
    if (!seen[c]) unseen += std::string(unseen.empty() ? "" : ", ") + "kd." + names[c];
  }
  if (!unseen.empty() && result->pixels_unlit < pixels) {
    result->warnings.push_back(
        "no light's diffuse part reaches any pixel in " + unseen +
        ": no sample measures it, and every pixel keeps the shared value there");
  }
  if (result->pixels_partly_lit > 0) {
    result->warnings.push_back(
        std::to_string(result->pixels_partly_lit) +
        " pixels are lit in some channels only (their lights have no diffuse part in the others): "
        "their kd is not fitted (the maps keep the shared kd in the unlit channels, and the "
        "fitted map marks them 0)");
  }
}

}  // namespace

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
  // The channels some sample lights at any pixel: a channel no light's diffuse part reaches is
  // not measured anywhere, and is not asked of a pixel (it keeps the shared kd there).
  bool seen[3] = {false, false, false};
  for (const PixelOutcome& o : outcomes) {
    for (int c = 0; c < 3; ++c) seen[c] = seen[c] || o.curvature[c] > 0.0;
  }
  size_t& lone = result->pixels_lone_lit;
  for (size_t k = 0; k < index.size(); ++k) {
    const PixelOutcome& o = outcomes[k];
    const size_t pixel = static_cast<size_t>(index.pixel_id[k]);
    if (highlight_unmeasured && o.lone_lit_sample && !o.own_ks) {
      ++lone;
      continue;
    }
    // Fitted only where every channel that is measured anywhere is measured here: a pixel whose
    // lights reach some of its channels only (a light without a diffuse blue, say) has kd values
    // of its own there and the shared kd in the others, with standard error 0 — not a fitted kd.
    bool lit = false, every_channel = true;
    for (int c = 0; c < 3; ++c) {
      if (!(o.curvature[c] > 0.0)) {
        every_channel = every_channel && !seen[c];
        continue;
      }
      lit = true;
      maps.kd[pixel][c] = o.kd[c];
      maps.kd_standard_error[pixel][c] = o.kd_standard_error[c];
    }
    if (!lit) {
      ++result->pixels_unlit;
      continue;
    }
    if (!every_channel) {
      ++result->pixels_partly_lit;
      continue;
    }
    maps.fitted[pixel] |= MaterialMaps::kFittedKd;
    ++result->pixels_fitted;
    // No highlight measured: no pixel's ks is either (it keeps the shared ks, itself
    // unconstrained). A pixel fits its own ks only where every channel tells kd from ks
    // (ChooseOwnKs), so each of its channels has both measured.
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
  WarnOfPixelsNotFitted(seen, index.size(), result);
}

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

}  // namespace phongfit::varying

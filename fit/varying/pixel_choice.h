// The per-pixel fit's pixel choice (--vary kd,ks and kd,ks,shininess): at the shared parameters θ,
// which pixels fit their own ks (their samples show their highlight and tell kd from ks) and which
// of those their own lobe; the others keep the shared values. The choice depends on the lobe's
// width, so the driver makes it again after each shared solve until it holds.
#ifndef PHONGFIT_FIT_VARYING_PIXEL_CHOICE_H_
#define PHONGFIT_FIT_VARYING_PIXEL_CHOICE_H_

#include <cstddef>
#include <cstdint>
#include <vector>

#include "varying/projection.h"

namespace phongfit::varying {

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
                     const Rgb& fallback, int num_threads);

// ChooseOwnKs, and with a varying shininess ChooseOwnLobes.
KsChoice ChoosePixels(const PixelFitData& input, const PixelIndex& index, const double* theta,
                      const Rgb& fallback, bool vary_shininess, int num_threads);

// `free` without the shared s where `choice` leaves it undetermined (the shared ks is always
// fitted: where its pixels do not determine it, the covariance says so).
std::vector<int> FreeForChoice(const std::vector<int>& free, const KsChoice& choice);

}  // namespace phongfit::varying

#endif  // PHONGFIT_FIT_VARYING_PIXEL_CHOICE_H_

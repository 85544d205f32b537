#include "varying/pixel_choice.h"

#include <utility>
#include <vector>

namespace phongfit::varying {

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

KsChoice ChoosePixels(const PixelFitData& input, const PixelIndex& index, const double* theta,
                      const Rgb& fallback, bool vary_shininess, int num_threads) {
  KsChoice choice = ChooseOwnKs(input, index, theta, fallback, num_threads);
  if (vary_shininess) ChooseOwnLobes(input, index, theta, fallback, num_threads, &choice);
  return choice;
}

std::vector<int> FreeForChoice(const std::vector<int>& free, const KsChoice& choice) {
  if (choice.SharedSDetermined()) return free;
  std::vector<int> out;
  for (int k : free) {
    if (k != kLogShininess) out.push_back(k);
  }
  return out;
}

}  // namespace phongfit::varying

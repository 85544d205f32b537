// The per-pixel fit's samples grouped by pixel (PixelIndex), and parts of them that stand for the
// whole (PixelSubset): the start's uniform fit and the multi-start's short solves run on every
// k-th pixel, with all its rows, where there are many.
#ifndef PHONGFIT_FIT_VARYING_PIXEL_INDEX_H_
#define PHONGFIT_FIT_VARYING_PIXEL_INDEX_H_

#include <cstddef>
#include <cstdint>
#include <vector>

#include "phongfit/fit/varying_fit.h"

namespace phongfit::varying {

// The samples grouped by pixel: rows[offset[k] … offset[k+1]) are pixel_id[k]'s rows of the fit
// data, in light order.
struct PixelIndex {
  std::vector<int32_t> pixel_id;
  std::vector<size_t> offset;
  std::vector<uint32_t> rows;
  size_t size() const { return pixel_id.size(); }
};

PixelIndex IndexPixels(const PixelFitData& input);

// Pixels per chunk of the reduction: chunk k always covers the same pixels (deterministic sums).
constexpr size_t kPixelChunk = 256;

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
                   PixelFitData* storage, PixelIndex* storage_index);

}  // namespace phongfit::varying

#endif  // PHONGFIT_FIT_VARYING_PIXEL_INDEX_H_

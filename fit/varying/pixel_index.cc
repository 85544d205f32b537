#include "varying/pixel_index.h"

#include <limits>
#include <string>

#include "phongfit/core/error.h"

namespace phongfit::varying {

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

}  // namespace phongfit::varying

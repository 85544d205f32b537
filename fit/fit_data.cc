#include "phongfit/fit/fit_data.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <type_traits>

#include "phongfit/core/shading.h"

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace phongfit {

void FitData::Add(const SampleGeometry& g, int32_t light_index, const Rgb& value, double w) {
  n_dot_l.push_back(g.n_dot_l);
  spec_base.push_back(g.spec_base);
  log_spec.push_back(g.spec_base > 0.0 ? std::log(g.spec_base) : 0.0);
  distance.push_back(g.directional ? 0.0 : g.distance);
  light.push_back(light_index);
  observed.push_back(value);
  if (!weight.empty() || w != 1.0) {
    if (weight.empty()) weight.assign(light.size() - 1, 1.0);
    weight.push_back(w);
  }
}

void FitData::Reserve(size_t n) {
  n_dot_l.reserve(n);
  spec_base.reserve(n);
  log_spec.reserve(n);
  distance.reserve(n);
  light.reserve(n);
  observed.reserve(n);
}

void FitData::AppendUnsorted(const FitData& other) {
  assert(other.model == model && other.lighting.size() == lighting.size());
  auto append = [](auto& to, const auto& from) { to.insert(to.end(), from.begin(), from.end()); };
  if (!weight.empty() || !other.weight.empty()) {
    if (weight.empty()) weight.assign(size(), 1.0);
    if (other.weight.empty()) {
      weight.insert(weight.end(), other.size(), 1.0);
    } else {
      append(weight, other.weight);
    }
  }
  append(n_dot_l, other.n_dot_l);
  append(spec_base, other.spec_base);
  append(log_spec, other.log_spec);
  append(distance, other.distance);
  append(light, other.light);
  append(observed, other.observed);
  dropped += other.dropped;
}

void FitData::Append(const FitData& other) {
  AppendUnsorted(other);
  SortByLight();
}

void FitData::SortByLight() {
  if (std::is_sorted(light.begin(), light.end())) return;
  // A stable counting sort: the order within a light is kept.
  std::vector<size_t> start(lighting.size() + 1, 0);
  for (int32_t l : light) ++start[l + 1];
  for (size_t l = 0; l < lighting.size(); ++l) start[l + 1] += start[l];
  std::vector<size_t> order(size());
  for (size_t i = 0; i < size(); ++i) order[start[light[i]]++] = i;
  auto permute = [&](auto& v) {
    if (v.empty()) return;
    std::remove_reference_t<decltype(v)> sorted(v.size());
    for (size_t k = 0; k < order.size(); ++k) sorted[k] = v[order[k]];
    v.swap(sorted);
  };
  permute(n_dot_l);
  permute(spec_base);
  permute(log_spec);
  permute(distance);
  permute(light);
  permute(observed);
  permute(weight);
}

namespace {

// Asks the kernel to back the reserved storage of `v` with huge pages where it can (Linux'
// transparent huge pages, "madvise" mode): the arrays are written once, front to back, and on a
// virtual machine the first touch of each 4 KiB page is most of BuildFitData's time (measured:
// 1e6 rows in 0.19 s fresh, 0.04 s in reused memory). Only the 2 MiB-aligned interior can be
// huge; the advice changes no value, and a kernel that declines it leaves everything as it was.
template <typename T>
void AdviseHugePages(const std::vector<T>& v) {
#if defined(MADV_HUGEPAGE)
  constexpr uintptr_t kHugePage = uintptr_t{2} << 20;
  const auto begin = reinterpret_cast<uintptr_t>(v.data());
  const uintptr_t end = begin + v.capacity() * sizeof(T);
  const uintptr_t first = (begin + kHugePage - 1) & ~(kHugePage - 1);
  const uintptr_t last = end & ~(kHugePage - 1);
  if (last > first) madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
#else
  (void)v;
#endif
}

// The fit data of rows 0 … n−1; row(i, &light, &p, &n, &viewer) gives row i's light index, point,
// unit normal and viewer (null: the scene's), value(i) its observed value, weight(i) its weight.
template <typename Row, typename Value, typename Weight>
FitData BuildFitDataFrom(const Scene& scene, size_t n, ShadingModel model, const Row& row,
                         const Value& value, const Weight& weight) {
  FitData data;
  data.model = model;
  for (size_t l = 0; l < scene.lights.size(); ++l) {
    data.lighting.push_back(LightingOf(scene, l));
    data.light_directional.push_back(scene.lights[l].IsDirectional() ? 1 : 0);
  }
  data.Reserve(n);
  AdviseHugePages(data.n_dot_l), AdviseHugePages(data.spec_base), AdviseHugePages(data.log_spec);
  AdviseHugePages(data.distance), AdviseHugePages(data.light), AdviseHugePages(data.observed);
  for (size_t i = 0; i < n; ++i) {
    const double w = weight(i);
    int32_t light = 0;
    glm::dvec3 p, normal;
    const glm::dvec3* viewer = nullptr;
    SampleGeometry g;
    // A zero weight, or a point at its light or the viewer, contributes nothing to the fit.
    bool usable = w != 0.0;
    if (usable) {
      row(i, &light, &p, &normal, &viewer);
      usable = ComputeSampleGeometry(scene, light, p, normal, viewer, model, &g);
    }
    if (!usable) {
      ++data.dropped;
      continue;
    }
    data.Add(g, light, value(i), w);
  }
  data.SortByLight();
  return data;
}

}  // namespace

FitData BuildFitData(const Scene& scene, const SampleSet& samples, ShadingModel model) {
  return BuildFitDataFrom(
      scene, samples.size(), model,
      [&](size_t i, int32_t* light, glm::dvec3* p, glm::dvec3* n, const glm::dvec3** viewer) {
        *light = samples.light[i];
        *p = samples.position[i];
        *n = samples.normal[i];
        *viewer = samples.viewer.empty() ? nullptr : &samples.viewer[i];
      },
      [&](size_t i) { return samples.value[i]; }, [&](size_t i) { return samples.Weight(i); });
}

FitData BuildFitData(const Scene& scene, const SampleView& samples, ShadingModel model) {
  CheckSampleView(samples, scene.lights.size());
  glm::dvec3 viewer_position;
  return BuildFitDataFrom(
      scene, samples.size, model,
      [&](size_t i, int32_t* light, glm::dvec3* p, glm::dvec3* n, const glm::dvec3** viewer) {
        *light = static_cast<int32_t>(samples.Light(i));  // in range: CheckSampleView
        *p = samples.Position(i);
        NormalizeNormal(samples.Normal(i), n);  // CheckSampleView made sure it can be
        *viewer = nullptr;
        if (samples.HasViewer()) {
          viewer_position = samples.ViewerAt(i);
          *viewer = &viewer_position;
        }
      },
      [&](size_t i) { return samples.Value(i); }, [&](size_t i) { return samples.Weight(i); });
}

}  // namespace phongfit

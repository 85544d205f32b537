#include "phongfit/core/shading.h"

#include <string>

#include "phongfit/core/error.h"

namespace phongfit {

bool ComputeSampleGeometry(const Scene& scene, int32_t light_index, const glm::dvec3& p,
                           const glm::dvec3& n, const glm::dvec3* viewer_position,
                           ShadingModel model, SampleGeometry* geometry) {
  const Light& light = scene.lights[light_index];
  glm::dvec3 l, v;
  double distance = 0.0;
  if (!DirectionToLight(light, p, &l, &distance)) return false;
  const Viewer viewer =
      viewer_position == nullptr ? scene.viewer : Viewer{glm::dvec4(*viewer_position, 1.0)};
  if (!DirectionToViewer(viewer, p, &v)) return false;
  *geometry = ComputeGeometry(model, n, l, v, distance, light.IsDirectional());
  return true;
}

bool ComputeSampleGeometry(const Scene& scene, const SampleSet& samples, size_t i,
                           ShadingModel model, SampleGeometry* geometry) {
  return ComputeSampleGeometry(scene, samples.light[i], samples.position[i], samples.normal[i],
                               samples.viewer.empty() ? nullptr : &samples.viewer[i], model,
                               geometry);
}

bool ComputeSampleGeometry(const Scene& scene, const SampleRow& row, ShadingModel model,
                           SampleGeometry* geometry) {
  return ComputeSampleGeometry(scene, row.light, row.position, row.normal, row.viewer, model,
                               geometry);
}

SampleLighting LightingOf(const Scene& scene, size_t light) {
  return {scene.ambient, scene.lights[light].diffuse, scene.lights[light].specular};
}

void RenderSamples(const Scene& scene, const Material& material, SampleSet* samples) {
  for (size_t i = 0; i < samples->size(); ++i) {
    SampleGeometry g;
    if (!ComputeSampleGeometry(scene, *samples, i, material.model, &g)) {
      throw InputError("sample " + std::to_string(i + 1) +
                       ": its point coincides with its light or the viewer");
    }
    samples->value[i] = Shade(material, g, LightingOf(scene, samples->light[i]));
  }
}

std::vector<Rgb> RenderSampleView(const Scene& scene, const Material& material,
                                  const SampleView& samples) {
  CheckSampleView(samples, scene.lights.size());
  std::vector<Rgb> values(samples.size);
  for (size_t i = 0; i < samples.size; ++i) {
    const auto light = static_cast<int32_t>(samples.Light(i));
    glm::dvec3 n, viewer;
    NormalizeNormal(samples.Normal(i), &n);  // CheckSampleView made sure it can be
    if (samples.HasViewer()) viewer = samples.ViewerAt(i);
    SampleGeometry g;
    if (!ComputeSampleGeometry(scene, light, samples.Position(i), n,
                               samples.HasViewer() ? &viewer : nullptr, material.model, &g)) {
      throw InputError(samples.name + ": row " + std::to_string(i) +
                       ": its point coincides with its light or the viewer");
    }
    values[i] = Shade(material, g, LightingOf(scene, light));
  }
  return values;
}

}  // namespace phongfit

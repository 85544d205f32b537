#include "phongfit/core/shading.h"

#include <string>

#include "phongfit/core/error.h"

namespace phongfit {

bool ComputeSampleGeometry(const Scene& scene, const SampleSet& samples, size_t i,
                           ShadingModel model, SampleGeometry* geometry) {
  const Light& light = scene.lights[samples.light[i]];
  const glm::dvec3& p = samples.position[i];
  glm::dvec3 l, v;
  double distance = 0.0;
  if (!DirectionToLight(light, p, &l, &distance)) return false;
  const Viewer viewer =
      samples.viewer.empty() ? scene.viewer : Viewer{glm::dvec4(samples.viewer[i], 1.0)};
  if (!DirectionToViewer(viewer, p, &v)) return false;
  *geometry = ComputeGeometry(model, samples.normal[i], l, v, distance, light.IsDirectional());
  return true;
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

}  // namespace phongfit

#include "phongfit/core/shading.h"

#include <string>

#include "phongfit/core/error.h"

namespace phongfit {

namespace {

// `viewer`: the row's own viewer position, or null for the scene's viewer.
bool GeometryOf(const Scene& scene, int32_t light_index, const glm::dvec3& p, const glm::dvec3& n,
                const glm::dvec3* viewer_position, ShadingModel model, SampleGeometry* geometry) {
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

}  // namespace

bool ComputeSampleGeometry(const Scene& scene, const SampleSet& samples, size_t i,
                           ShadingModel model, SampleGeometry* geometry) {
  return GeometryOf(scene, samples.light[i], samples.position[i], samples.normal[i],
                    samples.viewer.empty() ? nullptr : &samples.viewer[i], model, geometry);
}

bool ComputeSampleGeometry(const Scene& scene, const SampleRow& row, ShadingModel model,
                           SampleGeometry* geometry) {
  return GeometryOf(scene, row.light, row.position, row.normal, row.viewer, model, geometry);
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

// Shading a scene's samples: the colour-free geometry of each sample (from the scene's lights and
// viewer and the sample's point and normal) and the light colours it sees. Rendering, synthesis
// and the fit all get their per-sample terms from here.
#ifndef PHONGFIT_CORE_SHADING_H_
#define PHONGFIT_CORE_SHADING_H_

#include <cstdint>
#include <vector>

#include "phongfit/core/model.h"
#include "phongfit/core/samples.h"
#include "phongfit/core/scene.h"

namespace phongfit {

// The terms of sample i. Returns false where they are undefined (the point coincides with a point
// light or the viewer); such a sample can be neither rendered nor fitted.
bool ComputeSampleGeometry(const Scene& scene, const SampleSet& samples, size_t i,
                           ShadingModel model, SampleGeometry* geometry);

// The same for one row given by its parts: the light's index, the point, the unit normal and the
// viewer (null: the scene's; else a point). Both forms above and below go through this one.
bool ComputeSampleGeometry(const Scene& scene, int32_t light, const glm::dvec3& p,
                           const glm::dvec3& n, const glm::dvec3* viewer, ShadingModel model,
                           SampleGeometry* geometry);

// The same for one row as a reader hands it on (samples.h), before any SampleSet holds it.
bool ComputeSampleGeometry(const Scene& scene, const SampleRow& row, ShadingModel model,
                           SampleGeometry* geometry);

SampleLighting LightingOf(const Scene& scene, size_t light);

// Replaces each sample's value by the material's prediction. Throws InputError naming the row of
// a sample whose geometry is undefined.
void RenderSamples(const Scene& scene, const Material& material, SampleSet* samples);

// The material's prediction for each row of `samples` (CheckSampleView first; normals normalised
// as read), in row order, as RenderSamples computes it. Throws InputError naming the row (counted
// from 0) of a sample whose geometry is undefined.
std::vector<Rgb> RenderSampleView(const Scene& scene, const Material& material,
                                  const SampleView& samples);

}  // namespace phongfit

#endif  // PHONGFIT_CORE_SHADING_H_

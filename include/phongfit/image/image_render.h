// Rendering an image scene's views with a material: at every pixel the geometry covers (and the
// mask keeps), the model's value for the view's light, I = Shade(material, geometry(p, n, L, V)),
// with V from the camera; 0 elsewhere. Predicted values are in observed units (what the loader
// produces after the view's scale); a file stores them as the camera would have recorded them,
// I / scale, encoded as the scene says (image_scene.h), so that loading a written view gives the
// prediction back.
#ifndef PHONGFIT_IMAGE_IMAGE_RENDER_H_
#define PHONGFIT_IMAGE_IMAGE_RENDER_H_

#include <filesystem>
#include <vector>

#include "phongfit/core/material_maps.h"
#include "phongfit/core/model.h"
#include "phongfit/core/scene.h"
#include "phongfit/image/image_io.h"
#include "phongfit/image/image_scene.h"

namespace phongfit {

// The predicted value of every pixel of every view (observed units), each seen from its view's
// camera (ComputeViewGeometry). Pixels without geometry are 0; a pixel in the mesh's shadow
// (FindShadows) is lit by the ambient light alone, as the loader takes it. Throws InputError if a
// pixel's point coincides with its point light. With `maps` (the views' size: CheckMapsSize), each
// pixel takes the maps' values there; with texture-space maps (MapSpace::kTexels, any size), the
// values of the texel its UV falls in (TexelIndex; InputError where the geometry has no UVs).
std::vector<ImageRgb> PredictViews(const Scene& scene, const ViewGeometry& geometry,
                                   const Material& material,
                                   const MaterialMaps& maps = MaterialMaps());
// The same where every view has the set's camera (std::invalid_argument otherwise).
std::vector<ImageRgb> PredictViews(const Scene& scene, const PixelGeometry& geometry,
                                   const Material& material,
                                   const MaterialMaps& maps = MaterialMaps());

// Writes a view's predicted values as the file its camera would have recorded: I / scale, as
// OpenEXR (linear float) for .exr, otherwise `bits`-bit codes in the scene's encoding (values
// beyond the code range are clipped, as a camera saturates).
void WriteViewImage(const std::filesystem::path& path, const ImageRgb& predicted,
                    const ImageSetSpec& spec, const ImageView& view, int bits);

}  // namespace phongfit

#endif  // PHONGFIT_IMAGE_IMAGE_RENDER_H_

// Material maps on disk (core/material_maps.h): float OpenEXR images beside material.json, which
// names them, relative to its own folder, in "maps":
//   "kd"                the diffuse colour per pixel (RGB, linear)
//   "kd_standard_error" its standard error per pixel and channel (0 where not fitted)
//   "ks", "ks_standard_error"  likewise for the specular colour (--vary kd,ks)
//   "shininess", "shininess_standard_error"  the shininess s per pixel and its standard error
//                       (--vary kd,ks,shininess): one value per pixel, in every channel alike
//   "fitted"            per pixel the bits of what the data determined (MaterialMaps::fitted): 1
//                       kd, 2 ks, 4 s, so 0 to 7 (all three channels alike); 0 keeps the shared
//                       values
//   "kd_preview", "ks_preview"  8-bit sRGB PNGs of kd and ks, for looking at only: never read
//                       back
//   "space"             "pixels" (the default): the images are in the views' pixel coordinates,
//                       the size of the views; "uv": they are textures for the surface's UVs
//                       (the mesh's, or the scene's UV map), of any size, read at the nearest
//                       texel (MaterialMaps, TexelIndex)
#ifndef PHONGFIT_IMAGE_MATERIAL_MAPS_IO_H_
#define PHONGFIT_IMAGE_MATERIAL_MAPS_IO_H_

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "phongfit/core/export.h"
#include "phongfit/core/material_maps.h"
#include "phongfit/image/mesh.h"

namespace phongfit {

struct MapFile {
  std::string name;            // the key in "maps"
  std::filesystem::path path;  // where to write it: beside material.json
  std::string bytes;           // the file's content
};

// The files of `maps` for a material.json at `json_path` (<stem>.kd.exr, <stem>.kd_se.exr,
// <stem>.ks.exr, <stem>.ks_se.exr, <stem>.shininess.exr, <stem>.shininess_se.exr,
// <stem>.fitted.exr, <stem>.kd.preview.png,
// <stem>.ks.preview.png, those the maps hold; <stem> is json_path's name without ".json").
std::vector<MapFile> EncodeMaterialMaps(const MaterialMaps& maps,
                                        const std::filesystem::path& json_path);

// The paths EncodeMaterialMaps writes for `json_path` (whatever the maps hold).
std::vector<std::filesystem::path> MaterialMapPaths(const std::filesystem::path& json_path);

// The maps a material.json names (empty maps where it names none), read relative to its folder.
// Throws InputError naming the JSON file, the key and the image for a missing or unreadable
// file, an unknown key, or maps of different sizes.
MaterialMaps ReadMaterialMaps(const nlohmann::json& material,
                              const std::filesystem::path& json_path);
MaterialMaps ReadMaterialMaps(const std::filesystem::path& json_path);

// An export (core/export.h) of `material` with `maps` to `output` (mtl or gltf; the OpenGL
// snippet has no textures: InputError): the material's text, and the files beside it that it
// names (ExportTexturePaths): <stem>.kd.png and <stem>.ks.png, the maps as 8-bit sRGB
// textures (SrgbEncoded); with a shininess map, for MTL <stem>.ns.png (map_Ns: s over its
// largest value, linear 16-bit grey) and for glTF <stem>.roughness.png (metallicRoughnessTexture:
// each pixel's roughness in green, linear 8-bit); and for MTL the textures' mesh <stem>.obj (<stem>
// is output's name without its extension). A texture that clips values above 1 is named in the
// warnings.
struct TexturedExport {
  ExportResult result;
  std::vector<MapFile> files;  // name: "kd", "ks" or "obj"
};
// Texture-space maps (MapSpace::kTexels) are put on `mesh` (the scene's, with UVs) where it is
// given: the glTF holds it and the OBJ beside the MTL is it; without it, the preview quad, with a
// warning.
TexturedExport ExportWithMaps(const Material& material, const MaterialMaps& maps,
                              ExportFormat format, const ExportOptions& options,
                              const std::filesystem::path& output,
                              const TriangleMesh* mesh = nullptr);
// The files beside `output` ExportWithMaps may write (whatever the maps hold).
std::vector<std::filesystem::path> ExportTexturePaths(const std::filesystem::path& output);

// A linear colour as the 8-bit previews and textures encode it: clipped to [0, 1], then sRGB.
Rgb SrgbEncoded(const Rgb& linear);

// InputError unless pixel maps (if any) are `width` × `height`: `what` names the maps' file and
// `against` what fixes the size (the scene's views). Texture-space maps pass (any size).
void CheckMapsSize(const MaterialMaps& maps, int width, int height, const std::string& what,
                   const std::string& against);

}  // namespace phongfit

#endif  // PHONGFIT_IMAGE_MATERIAL_MAPS_IO_H_

// Importing a DiLiGenT photometric-stereo object directory (Shi et al., CVPR 2016) as an image
// scene. The layout: NNN.png views (16-bit, linear), filenames.txt (line i names view i),
// light_directions.txt (line i: unit vector towards distant light i), light_intensities.txt
// (line i: its R G B intensity) and mask.png. The frame is x right, y up, z towards the camera,
// the camera orthographic along (0, 0, 1). Each view's observed value is
// (pixel / 65535) / intensity_c: "encoding": "linear" and "scale" 1/intensity.
//
// The geometry is the normals the data set provides: normal_gt.txt (a crop's text form of
// DiLiGenT's Normal_gt.mat), converted to an OpenEXR normal map the scene names, or else
// Normal_gt.png, which the scene names as it is (DiLiGenT codes n as (n + 1)/2 per channel, R G B =
// x y z in the lights' frame: the scene's coded-map convention). A sphere fitted to the mask is
// used only when asked for, and only where the mask is a disc: on any other object it is the wrong
// geometry, and the fit would not say so.
#ifndef PHONGFIT_IMAGE_DILIGENT_H_
#define PHONGFIT_IMAGE_DILIGENT_H_

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "phongfit/image/image_io.h"

namespace phongfit {

struct DiligentImportOptions {
  // Which views to list, by their 1-based number in filenames.txt: all, the odd or the even ones
  // (for cross-validation: fit on one half, predict the other).
  enum class Views { kAll, kOdd, kEven };
  Views views = Views::kAll;
  // kNormals: the data set's normals (see the file comment). kSphere: a sphere fitted to the mask
  // (FitCircleToMask), which must be a disc (kMinDiscOverlap). Unset: kNormals where the folder
  // has normals; where it has none, an error that asks for kSphere (a guess is not a default).
  enum class Geometry { kNormals, kSphere };
  std::optional<Geometry> geometry;
  // Where normal_gt.txt is written as an OpenEXR normal map for the scene to name. Unset: beside
  // the scene file, as <scene stem>.normals.exr.
  std::optional<std::filesystem::path> normals_out;
  // The normals' text file in the data set's folder: normal_gt.txt, or another estimate in its
  // form (e.g. normal_gt_odd.txt, from the odd views only, so that the even ones are truly held
  // out). Where it is not there, the folder's Normal_gt.png is used as before.
  std::filesystem::path normals_file = "normal_gt.txt";
};

// The sphere is used only where both fractions of MaskCircle reach this. Measured: the ball's mask
// (r = 71 px) 0.9992 and 0.9996, a rasterised disc of radius 8 px 1 and 0.995 (5 px: 0.976), an
// ellipse of axis ratio 0.95 0.984, of 0.9 0.966, a square 0.909: the rim's pixels pass, a shape
// whose normals would be off by more than a few degrees does not.
constexpr double kMinDiscOverlap = 0.98;

// The scene JSON for the object in `dir`, to be written at `scene_file` (its paths are relative
// to that file's directory). Reads the text files, the mask and the normals, and writes the
// normal map converted from normal_gt.txt (DiligentImportOptions::normals_out). Throws InputError
// naming the file and line of anything malformed, and where the geometry cannot be trusted: no
// normals and no geometry asked for, only Normal_gt.mat (not read: how to convert it is in the
// message), a sphere asked for on a mask that is not a disc.
nlohmann::json ImportDiligent(const std::filesystem::path& dir,
                              const std::filesystem::path& scene_file,
                              const DiligentImportOptions& options);

// The sphere fitted to a mask: centre (column, row) and radius, in pixels (the mask's centroid
// and √(area/π)), and how well the mask is that disc: pixel centres at distance ≤ radius count
// as inside the circle, circle pixels beyond the image as outside the mask.
struct MaskCircle {
  double u = 0.0;
  double v = 0.0;
  double radius = 0.0;
  double mask_inside = 0.0;    // fraction of the mask's pixels inside the circle
  double circle_inside = 0.0;  // fraction of the circle's pixels inside the mask
};
MaskCircle FitCircleToMask(const std::filesystem::path& mask);

// normal_gt.txt ("row col nx ny nz" per mask pixel, this crop's text form of DiLiGenT's
// Normal_gt.mat) as a normal map of the mask's size: the normals where given, 0 (no geometry)
// elsewhere. Throws InputError naming the file and line of anything malformed.
ImageRgb ReadDiligentNormals(const std::filesystem::path& dir,
                             const std::filesystem::path& file = "normal_gt.txt");

}  // namespace phongfit

#endif  // PHONGFIT_IMAGE_DILIGENT_H_

// Importing a COLMAP sparse model in its text form (cameras.txt, images.txt; points3D.txt is not
// read) as an image scene whose views each carry their own camera (image_spec.h).
//
// cameras.txt: one camera a line, CAMERA_ID MODEL WIDTH HEIGHT PARAMS…, for the models
//   SIMPLE_PINHOLE f cx cy            PINHOLE fx fy cx cy
//   SIMPLE_RADIAL  f cx cy k          RADIAL  f cx cy k1 k2
//   OPENCV         fx fy cx cy k1 k2 p1 p2
// (COLMAP's radial and tangential terms are OpenCV's, Distortion in image_spec.h); any other model
// is refused naming it and the line. images.txt: two lines per image, IMAGE_ID QW QX QY QZ TX TY TZ
// CAMERA_ID NAME, then its 2D points (not read). The pose is world → camera, x_cam = R(q)·X + t
// with q = (QW, QX, QY, QZ) Hamilton's unit quaternion (normalised here), so the centre is
// C = −Rᵀ·t. Lines starting with '#' are comments.
//
// COLMAP puts the centre of the top-left pixel at (0.5, 0.5), phongfit (as OpenCV) at (0, 0): the
// principal point is moved by −0.5 px in both coordinates; nothing else depends on the origin.
//
// The lights come from a JSON file the user writes (COLMAP knows none):
//   {"ambient": [r, g, b],                        optional, the scene's ambient
//    "lights": [{…}, …],                          as scene.json's "lights"
//    "views": {"NAME": 0, "OTHER": {…}},          per image NAME: a light index or a light object
//    "default": 0}                                optional: the light of images not in "views"
#ifndef PHONGFIT_IMAGE_COLMAP_H_
#define PHONGFIT_IMAGE_COLMAP_H_

#include <cstdint>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "phongfit/core/image_spec.h"

namespace phongfit {

struct ColmapCamera {
  int width = 0;
  int height = 0;
  Camera camera;  // intrinsics and distortion in phongfit's pixel convention; pose unset
  int line = 0;   // where cameras.txt gives it
};

struct ColmapImage {
  int64_t id = 0;
  int64_t camera_id = 0;
  std::string name;  // relative to the images folder
  Camera camera;     // the camera's intrinsics with this image's pose
  int line = 0;      // where images.txt gives it
};

// Read cameras.txt and images.txt. Throw InputError naming the file and line (and the value) for
// a malformed number, a model other than the five above, a camera id given twice, an image whose
// CAMERA_ID no camera has, a quaternion of zero norm, a file that lists nothing.
std::map<int64_t, ColmapCamera> ReadColmapCameras(const std::filesystem::path& path);
std::vector<ColmapImage> ReadColmapImages(const std::filesystem::path& path,
                                          const std::map<int64_t, ColmapCamera>& cameras);

// What an importer of posed photographs (import colmap, import opencv) takes beside its own files.
struct PosedImportOptions {
  std::filesystem::path images_dir;  // the folder the images' NAMEs are relative to
  std::filesystem::path lights;      // the lights JSON (the file comment)
  // The geometry block ("images.geometry") as scene.json takes it; a mesh path in it
  // ({"mesh": "path"}) is given relative to the current directory and written relative to the
  // scene.
  nlohmann::json geometry;
};
using ColmapImportOptions = PosedImportOptions;

// One photograph an importer read: its name (relative to images_dir, the key of the lights file's
// "views") and camera (intrinsics and pose), and where its input gives it, for messages
// ("images.txt:3", "list.yml: images[2]").
struct PosedImage {
  std::string name;
  Camera camera;
  std::string where;
};

// The scene JSON for `images` (in their order), to be written at `scene_file` (its paths are
// relative to it), every image a view of `width` x `height` pixels with its own camera and its
// light from the lights file. Throws InputError for a lights file that is malformed (naming it and
// the JSON path), gives an image no light (naming the image's `where`) or names in "views" an
// image that is not in `images` (`source` says where they come from).
nlohmann::json PosedImagesToScene(const std::vector<PosedImage>& images, int width, int height,
                                  const PosedImportOptions& options,
                                  const std::filesystem::path& scene_file,
                                  const std::string& source);

// Sets `camera`'s pose from a world → camera rotation R (its rows) and translation t,
// x_cam = R·X + t: its axes are R's rows and its centre C = −Rᵀ·t.
void SetWorldToCamera(const glm::dvec3& r0, const glm::dvec3& r1, const glm::dvec3& r2,
                      const glm::dvec3& t, Camera* camera);

// The scene JSON for the model in `sparse_dir`, to be written at `scene_file` (its paths are
// relative to it): every image a view with its own camera, in images.txt's order, with the views'
// size from their cameras (which must all have one size: phongfit's views share it).
nlohmann::json ImportColmap(const std::filesystem::path& sparse_dir,
                            const ColmapImportOptions& options,
                            const std::filesystem::path& scene_file);

}  // namespace phongfit

#endif  // PHONGFIT_IMAGE_COLMAP_H_

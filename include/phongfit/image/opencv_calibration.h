// Importing OpenCV calibration output as an image scene whose views each carry their own camera
// (image_spec.h), read with cv::FileStorage (YAML, XML or JSON, told apart by FileStorage from the
// file's first bytes).
//
// The calibration file, as OpenCV's calibration sample (samples/cpp/calibration.cpp) writes it:
//   image_width, image_height    the views' size in pixels
//   camera_matrix                3x3 K = [fx 0 cx; 0 fy cy; 0 0 1] (no skew)
//   distortion_coefficients      1x4, 4x1, 1x5 or 5x1: k1 k2 p1 p2 [k3] (Distortion); OpenCV's
//                                8, 12 and 14-coefficient models only where every term past k3
//                                is zero (phongfit models k1, k2, p1, p2, k3)
//   extrinsic_parameters         optional, N x 6: per calibration image its rvec and tvec
// Other nodes (nframes, flags, image_points, …) are not read.
//
// The poses come from one of
//   - an image list as imagelist_creator writes it ("images": a sequence of file names), paired
//     by order with the calibration's extrinsic_parameters rows (the calibration's own images);
//   - a poses file, "views": a sequence of maps {image: NAME, rvec: …, tvec: …} (what a loop over
//     cv::solvePnP writes; rvec and tvec as 3x1 / 1x3 matrices or sequences of 3 numbers); the
//     calibration's extrinsic_parameters are then not read.
// A pose is OpenCV's world → camera: x_cam = R·X + t with R = Rodrigues(rvec) (rotation by |rvec|
// about rvec/|rvec|; a zero rvec is the identity), so the centre is C = −Rᵀ·t.
//
// OpenCV's pixel convention is phongfit's (the top-left pixel's centre at (0, 0)): the intrinsics
// are taken as they are, with no half-pixel shift (unlike COLMAP's, colmap.h).
#ifndef PHONGFIT_IMAGE_OPENCV_CALIBRATION_H_
#define PHONGFIT_IMAGE_OPENCV_CALIBRATION_H_

#include <filesystem>
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "phongfit/core/image_spec.h"
#include "phongfit/image/colmap.h"

namespace phongfit {

// One rvec, tvec pair and where its file gives it (for messages).
struct OpenCvPose {
  glm::dvec3 rvec{0.0, 0.0, 0.0};
  glm::dvec3 tvec{0.0, 0.0, 0.0};
  std::string where;  // "calibration.yml: extrinsic_parameters row 2", "poses.yml: views[1]"
};

struct OpenCvCalibration {
  int width = 0;
  int height = 0;
  Camera camera;                       // intrinsics and distortion; pose unset
  std::vector<OpenCvPose> extrinsics;  // extrinsic_parameters' rows; empty where it has none
};

struct OpenCvPosedName {
  std::string image;
  OpenCvPose pose;
};

// Each throws InputError naming the file, the node and the value: a file FileStorage cannot open
// or parse, a missing node, a matrix of the wrong size or with a non-finite entry, a distortion
// model phongfit does not have, a non-positive focal length, skew, a size outside [1, 32768].
OpenCvCalibration ReadOpenCvCalibration(const std::filesystem::path& path);
std::vector<std::string> ReadOpenCvImageList(const std::filesystem::path& path);
std::vector<OpenCvPosedName> ReadOpenCvPoses(const std::filesystem::path& path);

// R = Rodrigues(rvec), as cv::Rodrigues (phongfit links no calib3d): the rotation by θ = |rvec|
// about k = rvec/θ (glm's axis-angle rotation), R = cos θ·I + (1 − cos θ)·k·kᵀ + sin θ·[k]×; the
// identity for θ below DBL_EPSILON (as OpenCV). glm's matrices are column-major: R[j][i] is row
// i, column j.
glm::dmat3 RodriguesToMatrix(const glm::dvec3& rvec);
// `intrinsics` with the pose x_cam = Rodrigues(rvec)·X + tvec.
Camera WithOpenCvPose(const Camera& intrinsics, const OpenCvPose& pose);

struct OpenCvImportOptions : PosedImportOptions {
  // Exactly one of the two (the file comment).
  std::filesystem::path image_list;
  std::filesystem::path poses;
};

// The scene JSON for `calibration` and the image list or poses, to be written at `scene_file`
// (its paths are relative to it): every image a view with its own camera, in the list's (or the
// poses file's) order. Throws InputError also where the image list and extrinsic_parameters have
// different lengths, or the calibration has no extrinsic_parameters for an image list.
nlohmann::json ImportOpenCv(const std::filesystem::path& calibration,
                            const OpenCvImportOptions& options,
                            const std::filesystem::path& scene_file);

}  // namespace phongfit

#endif  // PHONGFIT_IMAGE_OPENCV_CALIBRATION_H_

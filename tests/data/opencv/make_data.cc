// Writes this folder's calibration.yml, images.xml and poses.yml with cv::FileStorage, as
// OpenCV's calibration sample (samples/cpp/calibration.cpp, saveCameraParams), imagelist_creator
// and a solvePnP loop write them, and prints cv::projectPoints of three world points through
// each view: the reference values of tests/opencv_calibration_test.cc (kReference). Not built by
// CMake: phongfit links no calib3d. With libopencv-calib3d-dev installed,
//   g++ -std=c++17 make_data.cc -I/usr/include/opencv4 -lopencv_calib3d -lopencv_core
//   ./a.out
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <vector>

int main() {
  const cv::Mat K = (cv::Mat_<double>(3, 3) << 92, 0, 23, 0, 93, 21, 0, 0, 1);
  const cv::Mat dist = (cv::Mat_<double>(1, 5) << -0.1, 0.02, 0.001, -0.002, 0.005);
  const double pi = 3.14159265358979323846;
  // Four views of the unit sphere at the origin, each from about 5 units away.
  const std::vector<cv::Vec3d> rvecs = {{0, 0, 0}, {0, pi, 0}, {0, pi / 2, 0}, {0.3, -0.4, 0.2}};
  const std::vector<cv::Vec3d> tvecs = {{0, 0, 5}, {0, 0, 5}, {0, 0, 5}, {0.2, -0.1, 5.5}};
  const std::vector<const char*> names = {"a.exr", "b.exr", "c.exr", "d.exr"};

  cv::FileStorage calibration("calibration.yml", cv::FileStorage::WRITE);
  calibration << "calibration_time"
              << "Thu 01 Jan 2026 00:00:00 UTC";
  calibration << "nframes" << static_cast<int>(rvecs.size());
  calibration << "image_width" << 48;
  calibration << "image_height" << 40;
  calibration << "board_width" << 9;
  calibration << "board_height" << 6;
  calibration << "square_size" << 0.025;
  calibration << "flags" << 0;
  calibration << "camera_matrix" << K;
  calibration << "distortion_coefficients" << dist;
  calibration << "avg_reprojection_error" << 0.2;
  cv::Mat extrinsics(static_cast<int>(rvecs.size()), 6, CV_64F);
  for (int i = 0; i < extrinsics.rows; ++i) {
    for (int j = 0; j < 3; ++j) {
      extrinsics.at<double>(i, j) = rvecs[i][j];
      extrinsics.at<double>(i, 3 + j) = tvecs[i][j];
    }
  }
  calibration.writeComment(
      "a set of 6-tuples (rotation vector + translation vector) for each view");
  calibration << "extrinsic_parameters" << extrinsics;
  calibration.release();

  cv::FileStorage list("images.xml", cv::FileStorage::WRITE);
  list << "images"
       << "[";
  for (const char* name : names) list << name;
  list << "]";
  list.release();

  // The same poses as a solvePnP loop would write them, one map per view, in another order.
  cv::FileStorage poses("poses.yml", cv::FileStorage::WRITE);
  poses << "views"
        << "[";
  for (const int i : {3, 0, 1, 2}) {
    poses << "{"
          << "image" << names[i] << "rvec" << cv::Mat(rvecs[i]) << "tvec" << cv::Mat(tvecs[i])
          << "}";
  }
  poses << "]";
  poses.release();

  const std::vector<cv::Point3d> points = {{0, 0, 0}, {0.3, -0.2, 0.1}, {-0.5, 0.4, -0.3}};
  for (size_t v = 0; v < rvecs.size(); ++v) {
    std::vector<cv::Point2d> pixels;
    cv::projectPoints(points, rvecs[v], tvecs[v], K, dist, pixels);
    std::printf("    {");
    for (const cv::Point2d& p : pixels) std::printf("{%.17g, %.17g}, ", p.x, p.y);
    std::printf("},\n");
  }
  return 0;
}

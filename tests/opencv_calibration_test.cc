// Tests of src/opencv_calibration: the calibration in tests/data/opencv (written by cv::FileStorage
// as OpenCV's calibration sample, imagelist_creator and a solvePnP loop write them; make_data.cc)
// read as the cameras cv::projectPoints says, by either source of poses; Rodrigues a rotation (and
// cv::Rodrigues's, where calib3d is installed); bad inputs refused naming the file and the node
// (exit 2, one line, nothing of OpenCV's own); the round trip import → render → fit.
#include "phongfit/image/opencv_calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <glm/geometric.hpp>
#include <glm/matrix.hpp>
#include <random>
#include <string>

#ifdef PHONGFIT_HAVE_CALIB3D
#include <opencv2/calib3d.hpp>
#endif

#include "phongfit/core/error.h"
#include "phongfit/core/material_io.h"
#include "phongfit/core/scene.h"
#include "process_util.h"
#include "test_util.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::RunPhongfit;
using testing::RunResult;
using testing::ScratchDir;

const fs::path kData = fs::path(PHONGFIT_SOURCE_DIR) / "tests" / "data" / "opencv";
const fs::path kLights =
    fs::path(PHONGFIT_SOURCE_DIR) / "tests" / "data" / "colmap" / "lights.json";

// cv::projectPoints (OpenCV 4.6) of kPoints through the four views of calibration.yml, printed by
// make_data.cc to 17 digits.
const glm::dvec3 kPoints[3] = {{0, 0, 0}, {0.3, -0.2, 0.1}, {-0.5, 0.4, -0.3}};
const double kReference[4][3][2] = {
    {{23, 21}, {28.406445116208761, 17.35637117693004}, {13.22161793165958, 28.906699391712365}},
    {{23, 21}, {17.368477513076733, 17.206018468534978}, {31.661963457612607, 28.008421486143437}},
    {{23, 21}, {24.956254286966143, 17.044332651490311}, {17.982613115839133, 27.761283939089978}},
    {{26.343989363941642, 19.309831462790367},
     {30.874088188063979, 16.404476420928265},
     {18.600895875489186, 26.547920842920444}},
};

OpenCvImportOptions SphereOptions() {
  OpenCvImportOptions options;
  options.images_dir = "images";
  options.lights = kLights;
  options.geometry = {{"sphere", {{"center", {0, 0, 0}}, {"radius", 1}}}};
  return options;
}

Scene ImportedScene(const OpenCvImportOptions& options) {
  const fs::path scene_file = fs::path("out") / "scene.json";
  return SceneFromJson(ImportOpenCv(kData / "calibration.yml", options, scene_file), scene_file);
}

// Pixel (u, v) of `x` through `camera` against cv::projectPoints's, to within its printed digits
// and the two implementations' rounding.
void ExpectProjects(const Camera& camera, const glm::dvec3& x, const double (&pixel)[2]) {
  double u = 0.0, v = 0.0;
  ASSERT_TRUE(camera.Project(x, &u, &v));
  EXPECT_NEAR(u, pixel[0], 1e-10);
  EXPECT_NEAR(v, pixel[1], 1e-10);
}

// The image list (XML) paired with extrinsic_parameters: one camera, its intrinsics as written
// (no half-pixel shift), each view's pose; known points project where cv::projectPoints puts them.
TEST(OpenCvCalibrationTest, ReadsTheCamerasProjectPointsSays) {
  OpenCvImportOptions options = SphereOptions();
  options.image_list = kData / "images.xml";
  const Scene scene = ImportedScene(options);
  const ImageSetSpec& spec = *scene.images;
  ASSERT_EQ(spec.views.size(), 4u);
  EXPECT_EQ(spec.width, 48);
  EXPECT_EQ(spec.height, 40);
  EXPECT_EQ(spec.views[0].file, fs::path("out") / "../images/a.exr");
  EXPECT_EQ(spec.views[3].file, fs::path("out") / "../images/d.exr");
  EXPECT_TRUE(spec.HasViewCameras());
  for (size_t v = 0; v < 4; ++v) {
    const Camera& camera = spec.ViewCamera(v);
    EXPECT_EQ(camera.type, Camera::Type::kPinhole);
    EXPECT_EQ(camera.fx, 92.0);
    EXPECT_EQ(camera.fy, 93.0);
    EXPECT_EQ(camera.cx, 23.0);  // OpenCV's pixel centres are phongfit's
    EXPECT_EQ(camera.cy, 21.0);
    EXPECT_EQ(camera.distortion, (Distortion{-0.1, 0.02, 0.001, -0.002, 0.005}));
    for (int p = 0; p < 3; ++p) {
      SCOPED_TRACE("view " + std::to_string(v) + ", point " + std::to_string(p));
      ExpectProjects(camera, kPoints[p], kReference[v][p]);
    }
  }
  // rvec 0 is the identity: C = −t; rvec (0, π, 0) turns the camera round: C = (0, 0, 5).
  EXPECT_EQ(spec.ViewCamera(0).center, glm::dvec3(0, 0, -5));
  EXPECT_NEAR(glm::length(spec.ViewCamera(1).center - glm::dvec3(0, 0, 5)), 0.0, 1e-14);
  // The lights by name, as for COLMAP (the lights file is tests/data/colmap's).
  EXPECT_EQ(spec.views[0].light, 0);
  EXPECT_EQ(spec.views[2].light, 2);
  EXPECT_EQ(spec.views[3].light, 3);  // d.exr: the "default", an inline light appended
  EXPECT_EQ(scene.ambient, (Rgb{0.1, 0.1, 0.12}));
}

// poses.yml (a solvePnP loop's per-view rvec, tvec; its order d, a, b, c) gives the same cameras
// as the extrinsics, in its own order; the calibration's extrinsics are not read.
TEST(OpenCvCalibrationTest, ThePosesFileGivesTheSameCameras) {
  OpenCvImportOptions options = SphereOptions();
  options.poses = kData / "poses.yml";
  const ImageSetSpec spec = *ImportedScene(options).images;
  ASSERT_EQ(spec.views.size(), 4u);
  const int order[4] = {3, 0, 1, 2};
  for (size_t v = 0; v < 4; ++v) {
    EXPECT_EQ(spec.views[v].file.filename(),
              std::string(1, static_cast<char>('a' + order[v])) + ".exr");
    for (int p = 0; p < 3; ++p)
      ExpectProjects(spec.ViewCamera(v), kPoints[p], kReference[order[v]][p]);
  }
}

// Rodrigues's R is a rotation by |rvec| about rvec: orthonormal, det 1, rvec fixed, trace
// 1 + 2 cos θ; a zero rvec (or one below DBL_EPSILON) is the identity.
TEST(OpenCvCalibrationTest, RodriguesIsTheRotationAboutRvec) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  for (int i = 0; i < 200; ++i) {
    const glm::dvec3 axis = glm::normalize(glm::dvec3(uniform(rng), uniform(rng), uniform(rng)));
    const double theta = i == 0   ? 1e-9
                         : i == 1 ? 3.14159265358979
                                  : 3.14 * (uniform(rng) + 1.0) / 2;
    const glm::dvec3 rvec = theta * axis;
    const glm::dmat3 r = RodriguesToMatrix(rvec);
    const glm::dmat3 rtr = glm::transpose(r) * r;
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) EXPECT_NEAR(rtr[a][b], a == b ? 1.0 : 0.0, 1e-14);
    }
    EXPECT_NEAR(glm::determinant(r), 1.0, 1e-14);
    EXPECT_NEAR(glm::length(r * rvec - rvec), 0.0, 1e-14);
    EXPECT_NEAR(r[0][0] + r[1][1] + r[2][2], 1.0 + 2.0 * std::cos(theta), 1e-14);
  }
  // The sense: +90° about z takes x to y (glm's r * v is R·v).
  const glm::dvec3 y = RodriguesToMatrix({0, 0, std::acos(0.0)}) * glm::dvec3(1, 0, 0);
  EXPECT_NEAR(glm::length(y - glm::dvec3(0, 1, 0)), 0.0, 1e-15);
  EXPECT_EQ(RodriguesToMatrix({0, 0, 0}), glm::dmat3(1.0));
  EXPECT_EQ(RodriguesToMatrix({1e-17, 0, 0}), glm::dmat3(1.0));
}

#ifdef PHONGFIT_HAVE_CALIB3D
// Where calib3d is installed (phongfit links none), random poses and distorted points through the
// imported camera against cv::Rodrigues and cv::projectPoints, live.
TEST(OpenCvCalibrationTest, MatchesCalib3dLive) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const OpenCvCalibration calibration = ReadOpenCvCalibration(kData / "calibration.yml");
  const Camera& k = calibration.camera;
  const cv::Matx33d K(k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
  const Distortion& d = k.distortion;
  const std::vector<double> dist = {d.k1, d.k2, d.p1, d.p2, d.k3};
  for (int i = 0; i < 100; ++i) {
    const double scale = i < 10 ? 1e-12 : 2.0;  // the small-angle branch too
    const cv::Vec3d rvec(scale * uniform(rng), scale * uniform(rng), scale * uniform(rng));
    const cv::Vec3d tvec(0.5 * uniform(rng), 0.5 * uniform(rng), 5 + uniform(rng));
    cv::Matx33d r_cv;
    cv::Rodrigues(rvec, r_cv);
    const glm::dmat3 r = RodriguesToMatrix({rvec[0], rvec[1], rvec[2]});
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) EXPECT_NEAR(r[b][a], r_cv(a, b), 1e-15);
    }
    const Camera camera =
        WithOpenCvPose(k, {{rvec[0], rvec[1], rvec[2]}, {tvec[0], tvec[1], tvec[2]}, ""});
    const std::vector<cv::Point3d> points = {{uniform(rng), uniform(rng), uniform(rng)}};
    std::vector<cv::Point2d> pixels;
    cv::projectPoints(points, rvec, tvec, K, dist, pixels);
    double u = 0.0, v = 0.0;
    ASSERT_TRUE(camera.Project({points[0].x, points[0].y, points[0].z}, &u, &v));
    EXPECT_NEAR(u, pixels[0].x, 1e-9);
    EXPECT_NEAR(v, pixels[0].y, 1e-9);
  }
}
#endif

// A calibration as the sample writes it, two images, for the error cases to alter.
const char kCalibration[] = R"(%YAML:1.0
---
image_width: 48
image_height: 40
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 92., 0., 23., 0., 93., 21., 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.1, 0.02, 0.001, -0.002, 0.005 ]
extrinsic_parameters: !!opencv-matrix
   rows: 2
   cols: 6
   dt: d
   data: [ 0., 0., 0., 0., 0., 5., 0., 3.14159, 0., 0., 0., 5. ]
)";
const char kImageList[] = "%YAML:1.0\n---\nimages:\n  - a.exr\n  - b.exr\n";
const char kPoses[] = R"(%YAML:1.0
---
views:
  - { image: a.exr, rvec: [ 0, 0, 0 ], tvec: [ 0, 0, 5 ] }
  - { image: b.exr, rvec: [ 0, 3.14159, 0 ], tvec: [ 0, 0, 5 ] }
)";

// `text` with `from` (which it must hold) replaced by `to`.
std::string With(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// Imports dir/calibration.yml with the poses `poses_args` and lights for any image names.
RunResult Import(const fs::path& dir, const std::vector<std::string>& poses_args,
                 const fs::path& calibration = "") {
  std::ofstream(dir / "lights.json")
      << R"({"lights": [{"position": [0, 0, -5, 1]}], "default": 0})";
  std::vector<std::string> args = {
      "import",
      "opencv",
      (calibration.empty() ? dir / "calibration.yml" : calibration).string(),
      "--lights",
      (dir / "lights.json").string(),
      "--images",
      dir.string(),
      "--sphere",
      "0",
      "0",
      "0",
      "1",
      "-o",
      (dir / "scene.json").string()};
  args.insert(args.end(), poses_args.begin(), poses_args.end());
  return RunPhongfit(args);
}

TEST(OpenCvCalibrationTest, BadInputNamesTheFileAndNode) {
  const ScratchDir scratch;
  struct Case {
    const char* name;
    std::string calibration, list, poses;  // poses "": the image list is given
    const char* file;                      // the file the message names
    std::string message;                   // what it must say after "<file>: "
  };
  const std::string k = kCalibration, l = kImageList, p = kPoses;
  const std::string k_data = "data: [ 92., 0., 23., 0., 93., 21., 0., 0., 1. ]";
  // Nested 100,000 deep (200 KB) in each of FileStorage's syntaxes: its parsers recursed until the
  // stack overflowed (SIGSEGV).
  const size_t deep = 100000;
  const auto nested = [&](const std::string& open, const std::string& close) {
    std::string text;
    for (size_t i = 0; i < deep; ++i) text += open;
    for (size_t i = 0; i < deep; ++i) text += close;
    return text;
  };
  // A base64 matrix whose header (24 bytes naming the element type) is blank: FileStorage looped
  // forever on it, in YAML (!!binary) and JSON ($base64$).
  const std::string blank_base64 =
      "ICAgICAgICAgICAgICAgICAgICAgICAgAAAAAAAAV0AAAAAAAAAAAAAAAAAAADdAAAAAAAAAAAAAAAAAAEBXQAAAAAAA"
      "AD"
      "VAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAPA/";
  const std::string d_data = "cols: 5\n   dt: d\n   data: [ -0.1, 0.02, 0.001, -0.002, 0.005 ]";
  const Case cases[] = {
      {"no_camera_matrix", With(k, "camera_matrix:", "camera_matrx:"), l, "", "calibration.yml",
       "camera_matrix: missing"},
      {"camera_matrix_3x4",
       With(With(k, "cols: 3", "cols: 4"), k_data,
            "data: [ 92, 0, 23, 0, 0, 93, 21, 0, 0, 0, 1, 0 ]"),
       l, "", "calibration.yml", "camera_matrix: expected a 3x3 matrix, got 3x4"},
      {"camera_matrix_nan", With(k, k_data, "data: [ 92., 0., 23., 0., .Nan, 21., 0., 0., 1. ]"), l,
       "", "calibration.yml", "camera_matrix: entry (1, 1): expected a finite number, got nan"},
      {"camera_matrix_data_count", With(k, k_data, "data: [ 92., 0., 23. ]"), l, "",
       "calibration.yml", "camera_matrix: not a readable OpenCV matrix"},
      {"camera_matrix_scalar",
       With(With(k, k_data, ""),
            "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n",
            "camera_matrix: 92\n"),
       l, "", "calibration.yml",
       "camera_matrix: expected an OpenCV matrix (rows, cols, dt, data), got 92"},
      {"skew", With(k, k_data, "data: [ 92., 0.5, 23., 0., 93., 21., 0., 0., 1. ]"), l, "",
       "calibration.yml", "camera_matrix: the skew K(0, 1) = 0.5: phongfit's cameras have none"},
      {"focal", With(k, k_data, "data: [ -92., 0., 23., 0., 93., 21., 0., 0., 1. ]"), l, "",
       "calibration.yml", "camera_matrix: the focal lengths fx, fy must be positive, got -92, 93"},
      {"rational_model",
       With(k, d_data,
            "cols: 8\n   dt: d\n   data: [ -0.1, 0.02, 0.001, -0.002, 0.005, 0.01, 0, 0 ]"),
       l, "", "calibration.yml",
       "distortion_coefficients: 8 coefficients with k4 = 0.01: phongfit models only k1, k2, p1, "
       "p2, k3"},
      {"three_coefficients", With(k, d_data, "cols: 3\n   dt: d\n   data: [ -0.1, 0.02, 0.001 ]"),
       l, "", "calibration.yml",
       "distortion_coefficients: expected 4 or 5 coefficients (k1 k2 p1 p2 [k3]), got 3"},
      {"no_width", With(k, "image_width: 48\n", ""), l, "", "calibration.yml",
       "image_width: missing"},
      {"zero_height", With(k, "image_height: 40", "image_height: 0"), l, "", "calibration.yml",
       "image_height: expected a whole number of pixels in [1, 32768], got 0"},
      {"row_count", k, l + "  - c.exr\n", "", "calibration.yml",
       "extrinsic_parameters: 2 rows, but "},
      {"extrinsic_cols",
       With(With(k, "rows: 2\n   cols: 6", "rows: 2\n   cols: 5"),
            "0., 0., 5., 0., 3.14159, 0., 0., 0., 5. ]", "0., 5., 0., 3.14159, 0., 0., 5. ]"),
       l, "", "calibration.yml",
       "extrinsic_parameters: expected N x 6 (rvec, tvec per image), got 2x5"},
      {"extrinsic_inf", With(k, "0., 3.14159, 0., 0., 0., 5. ]", "0., .Inf, 0., 0., 0., 5. ]"), l,
       "", "calibration.yml",
       "extrinsic_parameters: entry (1, 1): expected a finite number, got inf"},
      {"no_extrinsics", With(k, "extrinsic_parameters:", "extrinsics:"), l, "", "calibration.yml",
       "extrinsic_parameters: missing: an image list takes its poses from the calibration's"},
      {"malformed_yaml", With(k, "image_height: 40", "image_height: [40"), l, "", "calibration.yml",
       "line 5: cannot parse the file as OpenCV's YAML, XML or JSON: "},
      {"malformed_xml", k, "<?xml version=\"1.0\"?>\n<opencv_storage>\n<images>a.exr</imag>\n", "",
       "list.yml", "line 3: cannot parse the file as OpenCV's YAML, XML or JSON: "},
      {"binary", std::string("\x01\x02\x00garbage", 10), l, "", "calibration.yml",
       "cannot parse the file as OpenCV's YAML, XML or JSON"},
      {"no_images", k, "%YAML:1.0\n---\nimage: [ a.exr ]\n", "", "list.yml", "images: missing"},
      {"deep_flow", k, "%YAML:1.0\n---\nimages: " + nested("[", "]") + "\n", "", "list.yml",
       "line 3: nested deeper than 64 levels"},
      {"deep_flow_map", k, "%YAML:1.0\n---\nimages: " + nested("{a: ", "}") + "\n", "", "list.yml",
       "line 3: nested deeper than 64 levels"},
      {"deep_block", k, "%YAML:1.0\n---\nimages:\n  " + nested("- ", "") + "a.exr\n", "",
       "list.yml", "line 4: nested deeper than 64 levels"},
      {"deep_json", k, "{\"images\": " + nested("[", "]") + "}\n", "", "list.yml",
       "line 1: nested deeper than 64 levels"},
      {"deep_xml", k,
       "<?xml version=\"1.0\"?>\n<opencv_storage>\n<images>" + nested("<a>", "</a>") +
           "</images></opencv_storage>\n",
       "", "list.yml", "line 3: nested deeper than 64 levels"},
      {"binary_yaml", With(k, k_data, "data: !!binary |\n      " + blank_base64), l, "",
       "calibration.yml",
       "line 9: base64 data (!!binary) is not read: write the matrices as text (cv::FileStorage "
       "without its BASE64 flag)"},
      {"binary_json", k,
       "{\"images\": [\"a.exr\", \"b.exr\"],\n\"m\": {\"type_id\": \"opencv-matrix\", \"rows\": 3, "
       "\"cols\": 3, \"dt\": \"d\", \"data\": \"$base64$" +
           blank_base64 + "\"}}\n",
       "", "list.yml",
       "line 2: base64 data ($base64$) is not read: write the matrices as text (cv::FileStorage "
       "without its BASE64 flag)"},
      {"image_not_a_name", k, "%YAML:1.0\n---\nimages: [ a.exr, 7 ]\n", "", "list.yml",
       "images[1]: expected a file name (a string; quote one that reads as a number), got 7"},
      {"poses_rvec_nan", k, l, With(p, "rvec: [ 0, 3.14159, 0 ]", "rvec: [ 0, .NaN, 0 ]"),
       "poses.yml", "views[1].rvec[1]: expected a finite number, got nan"},
      {"poses_no_tvec", k, l,
       With(p, ", tvec: [ 0, 0, 5 ] }\n  - { image: b", " }\n  - { image: b"), "poses.yml",
       "views[0].tvec: missing"},
      {"poses_rvec_size", k, l, With(p, "rvec: [ 0, 0, 0 ]", "rvec: [ 0, 0 ]"), "poses.yml",
       "views[0].rvec: expected 3 numbers, got a sequence of 2"},
  };
  for (const Case& c : cases) {
    const fs::path dir = scratch / c.name;
    fs::create_directories(dir);
    std::ofstream(dir / "calibration.yml") << c.calibration;
    std::ofstream(dir / "list.yml") << c.list;
    std::ofstream(dir / "poses.yml") << c.poses;
    const RunResult run = Import(
        dir, c.poses.empty() ? std::vector<std::string>{"--image-list", (dir / "list.yml").string()}
                             : std::vector<std::string>{"--poses", (dir / "poses.yml").string()});
    EXPECT_EQ(run.exit_code, 2) << c.name << ": " << run.err;
    const std::string expected = (dir / c.file).string() + ": " + c.message;
    EXPECT_EQ(run.err.rfind("phongfit: error: " + expected, 0), 0u) << c.name << ": " << run.err;
    // One line: OpenCV printed nothing of its own.
    EXPECT_EQ(run.err.find('\n'), run.err.size() - 1) << c.name << ": " << run.err;
    EXPECT_FALSE(fs::exists(dir / "scene.json")) << c.name;
  }
  // The unchanged files import; a zero rvec is the identity; eight coefficients whose terms past
  // k3 are zero are the five-coefficient model.
  const fs::path dir = scratch / "good";
  fs::create_directories(dir);
  std::ofstream(dir / "calibration.yml") << With(
      k, d_data, "cols: 8\n   dt: d\n   data: [ -0.1, 0.02, 0.001, -0.002, 0.005, 0, 0, 0 ]");
  std::ofstream(dir / "list.yml") << l;
  RunResult run = Import(dir, {"--image-list", (dir / "list.yml").string()});
  EXPECT_EQ(run.exit_code, 0) << run.err;
  std::ofstream(dir / "poses.yml") << p;
  run = Import(dir, {"--poses", (dir / "poses.yml").string()});
  EXPECT_EQ(run.exit_code, 0) << run.err;
  // A calibration that does not exist, or is a folder.
  run = Import(dir, {"--poses", (dir / "poses.yml").string()}, scratch / "nothing.yml");
  EXPECT_EQ(run.exit_code, 2) << run.err;
  EXPECT_NE(run.err.find((scratch / "nothing.yml").string()), std::string::npos) << run.err;
  run = Import(dir, {"--poses", (dir / "poses.yml").string()}, dir);
  EXPECT_EQ(run.exit_code, 2) << run.err;
  EXPECT_NE(run.err.find(dir.string() + ": expected the calibration file"), std::string::npos)
      << run.err;
}

TEST(OpenCvCalibrationTest, TheCommandLineTakesOneSourceOfPosesAndItsOwnOptions) {
  const ScratchDir scratch;
  const fs::path dir = scratch.path();
  std::ofstream(dir / "calibration.yml") << kCalibration;
  std::ofstream(dir / "list.yml") << kImageList;
  std::ofstream(dir / "poses.yml") << kPoses;
  RunResult run = Import(
      dir, {"--image-list", (dir / "list.yml").string(), "--poses", (dir / "poses.yml").string()});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("exactly one of --image-list LIST.yml"), std::string::npos) << run.err;
  run = Import(dir, {});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("exactly one of --image-list LIST.yml"), std::string::npos) << run.err;
  run = Import(dir, {"--poses", (dir / "poses.yml").string(), "--views", "odd"});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--views is not an option of import opencv"), std::string::npos)
      << run.err;
  // colmap takes none of opencv's own.
  run = RunPhongfit({"import", "colmap",
                     (fs::path(PHONGFIT_SOURCE_DIR) / "tests/data/colmap").string(), "--images",
                     dir.string(), "--lights", kLights.string(), "--sphere", "0", "0", "0", "1",
                     "--poses", (dir / "poses.yml").string(), "-o", (dir / "s.json").string()});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--poses is not an option of import colmap"), std::string::npos)
      << run.err;
  // No output replaces an input.
  run = RunPhongfit({"import", "opencv", (dir / "calibration.yml").string(), "--poses",
                     (dir / "poses.yml").string(), "--lights", (dir / "lights.json").string(),
                     "--sphere", "0", "0", "0", "1", "-o", (dir / "poses.yml").string()});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("refusing to overwrite the input file"), std::string::npos) << run.err;
  // --images defaults to the current directory, where OpenCV's tools open the list's names.
  run = RunPhongfit({"import", "opencv", (dir / "calibration.yml").string(), "--poses",
                     (dir / "poses.yml").string(), "--lights", (dir / "lights.json").string(),
                     "--sphere", "0", "0", "0", "1", "-o", (dir / "here.json").string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json scene = json::parse(std::ifstream(dir / "here.json"));
  EXPECT_EQ((dir / scene["images"]["views"][1]["file"].get<std::string>()).lexically_normal(),
            (fs::current_path() / "b.exr").lexically_normal());
}

// The calibration's four views of the sphere, imported through the image list, rendered by
// `render --into-scene` with a known material (OpenEXR, through the distorted lens), then fitted:
// the fit recovers the material, as ColmapTest.ImportRenderFitRoundTrip.
TEST(OpenCvCalibrationTest, ImportRenderFitRoundTrip) {
  const ScratchDir scratch;
  fs::create_directories(scratch / "images");
  RunResult run = RunPhongfit(
      {"import", "opencv", (kData / "calibration.yml").string(), "--image-list",
       (kData / "images.xml").string(), "--images", (scratch / "images").string(), "--lights",
       kLights.string(), "--sphere", "0", "0", "0", "1", "-o", (scratch / "scene.json").string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const Material truth = testing::MakeMaterial(30.0, {1.0, 0.1, 0.05});
  ASSERT_EQ(testing::RenderIntoSceneAndFit(scratch.path(), MaterialToJson(truth).dump(2)), "");
  ASSERT_TRUE(fs::exists(scratch / "images" / "d.exr"));
  testing::ExpectMaterialNear(truth, ReadMaterial(scratch / "fit.json"), 1e-6);
  const json out = json::parse(std::ifstream(scratch / "fit.json"));
  EXPECT_EQ(out["fit"]["images"]["cameras"], 4);
  EXPECT_EQ(out["fit"]["images"]["per_view"].size(), 4u);
}

}  // namespace
}  // namespace phongfit

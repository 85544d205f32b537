// Tests of src/colmap: the hand-made model in tests/data/colmap (three camera models, four images,
// a non-unit quaternion) read as the cameras it says, bad inputs refused naming the file and line
// (exit 2), and the command line's round trip import → render → fit through distorted lenses.
#include "phongfit/image/colmap.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <glm/geometric.hpp>
#include <string>
#include <vector>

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

const fs::path kModel = fs::path(PHONGFIT_SOURCE_DIR) / "tests" / "data" / "colmap";

void ExpectVecNear(const glm::dvec3& a, const glm::dvec3& b, double tolerance) {
  EXPECT_NEAR(a.x, b.x, tolerance);
  EXPECT_NEAR(a.y, b.y, tolerance);
  EXPECT_NEAR(a.z, b.z, tolerance);
}

struct Intrinsics {
  double fx, fy, cx, cy;
};

// The camera's intrinsics and pose to 1e-12 (the image's rows run down: axis_down is
// axis_forward × axis_right).
void ExpectCamera(const Camera& camera, const Intrinsics& k, const glm::dvec3& center,
                  const glm::dvec3& right, const glm::dvec3& forward) {
  const double tol = 1e-12;
  EXPECT_NEAR(camera.fx, k.fx, tol);
  EXPECT_NEAR(camera.fy, k.fy, tol);
  EXPECT_NEAR(camera.cx, k.cx, tol);
  EXPECT_NEAR(camera.cy, k.cy, tol);
  ExpectVecNear(camera.center, center, tol);
  ExpectVecNear(camera.axis_right, right, tol);
  ExpectVecNear(camera.axis_down, glm::cross(forward, right), tol);
  ExpectVecNear(camera.axis_forward, forward, tol);
}

ColmapImportOptions SphereOptions() {
  ColmapImportOptions options;
  options.images_dir = "images";
  options.lights = kModel / "lights.json";
  options.geometry = {{"sphere", {{"center", {0, 0, 0}}, {"radius", 1}}}};
  return options;
}

// The cameras the files say, worked out by hand: R(q) for q = 1 (identity), (0, 0, 1, 0) (180°
// about y: diag(−1, 1, −1)), (√½, 0, √½, 0) (90° about y: rows (0, 0, 1), (0, 1, 0), (−1, 0, 0))
// and (2, 0, 0, 0) (the identity once normalised); C = −Rᵀ·t; cx, cy moved by −0.5 px.
TEST(ColmapTest, ReadsTheCamerasTheModelSays) {
  const fs::path scene_file = fs::path("out") / "scene.json";
  const json j = ImportColmap(kModel, SphereOptions(), scene_file);
  const Scene scene = SceneFromJson(j, scene_file);
  const ImageSetSpec& spec = *scene.images;
  ASSERT_EQ(spec.views.size(), 4u);
  EXPECT_EQ(spec.width, 48);
  EXPECT_EQ(spec.height, 40);
  EXPECT_EQ(spec.views[0].file, fs::path("out") / "../images/a.exr");
  EXPECT_TRUE(spec.HasViewCameras());

  // 1 PINHOLE 48 40 90 95 24 20, q = 1, t = (0, 0, 5)
  ExpectCamera(spec.ViewCamera(0), {90, 95, 23.5, 19.5}, {0, 0, -5}, {1, 0, 0}, {0, 0, 1});
  EXPECT_TRUE(spec.ViewCamera(0).distortion.IsZero());
  // 2 SIMPLE_RADIAL 48 40 100 24.5 19.5 -0.05, q = (0, 0, 1, 0), t = (0, 0, 5)
  const Camera& b = spec.ViewCamera(1);
  ExpectCamera(b, {100, 100, 24.0, 19.0}, {0, 0, 5}, {-1, 0, 0}, {0, 0, -1});
  EXPECT_EQ(b.distortion.k1, -0.05);
  EXPECT_EQ(b.distortion.k2, 0.0);
  // 3 OPENCV 48 40 92 93 23 21 -0.1 0.02 0.001 -0.002, q = (√½, 0, √½, 0), t = (0, 0, 5)
  const Camera& c = spec.ViewCamera(2);
  ExpectCamera(c, {92, 93, 22.5, 20.5}, {5, 0, 0}, {0, 0, 1}, {-1, 0, 0});
  EXPECT_EQ(c.distortion.k1, -0.1);
  EXPECT_EQ(c.distortion.k2, 0.02);
  EXPECT_EQ(c.distortion.p1, 0.001);
  EXPECT_EQ(c.distortion.p2, -0.002);
  EXPECT_EQ(c.distortion.k3, 0.0);
  // Camera 1 again, q = (2, 0, 0, 0): the identity once normalised; t = (0.3, −0.2, 6).
  ExpectCamera(spec.ViewCamera(3), {90, 95, 23.5, 19.5}, {-0.3, 0.2, -6}, {1, 0, 0}, {0, 0, 1});

  // Every camera looks at the sphere: the world origin projects near the principal point.
  for (size_t v = 0; v < 3; ++v) {
    const Camera& camera = spec.ViewCamera(v);
    double u = 0.0, w = 0.0;
    ASSERT_TRUE(camera.Project({0, 0, 0}, &u, &w));
    EXPECT_NEAR(u, camera.cx, 1e-12);
    EXPECT_NEAR(w, camera.cy, 1e-12);
  }
  // The lights: "views" by name, image 4 the "default" (an inline light, appended).
  EXPECT_EQ(spec.views[0].light, 0);
  EXPECT_EQ(spec.views[2].light, 2);
  ASSERT_EQ(scene.lights.size(), 4u);
  EXPECT_EQ(spec.views[3].light, 3);
  ExpectVecNear(glm::dvec3(scene.lights[3].position), {0.5, -2, -5}, 0.0);
  EXPECT_EQ(scene.ambient, (Rgb{0.1, 0.1, 0.12}));
}

TEST(ColmapTest, AMeshIsWrittenRelativeToTheScene) {
  ColmapImportOptions options = SphereOptions();
  options.geometry = {{"mesh", "models/bunny.ply"}};
  const json j = ImportColmap(kModel, options, fs::path("out") / "scene.json");
  EXPECT_EQ(j["images"]["geometry"]["mesh"], "../models/bunny.ply");
}

// Writes `cameras` and `images` as a model in `dir`; returns the lights file beside them.
fs::path WriteModel(const fs::path& dir, const std::string& cameras, const std::string& images) {
  fs::create_directories(dir / "images");
  std::ofstream(dir / "cameras.txt") << cameras;
  std::ofstream(dir / "images.txt") << images;
  std::ofstream(dir / "lights.json")
      << R"({"lights": [{"position": [0, 0, -5, 1]}], "default": 0})";
  return dir / "lights.json";
}

RunResult Import(const fs::path& dir, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args = {"import",
                                   "colmap",
                                   dir.string(),
                                   "--images",
                                   (dir / "images").string(),
                                   "--lights",
                                   (dir / "lights.json").string(),
                                   "-o",
                                   (dir / "scene.json").string()};
  if (extra.empty()) {
    for (const char* s : {"--sphere", "0", "0", "0", "1"}) args.push_back(s);
  }
  args.insert(args.end(), extra.begin(), extra.end());
  return RunPhongfit(args);
}

const char kCameras[] = "1 PINHOLE 48 40 90 95 24 20\n";
const char kImages[] = "1 1 0 0 0 0 0 5 1 a.exr\n\n2 0 0 1 0 0 0 -5 1 b.exr\n1 2 3\n";

// ImportColmap's error for the model in `dir`; "" if there is none.
std::string ImportError(const fs::path& dir) {
  ColmapImportOptions options = SphereOptions();
  options.lights = dir / "lights.json";
  try {
    ImportColmap(dir, options, dir / "scene.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ColmapTest, BadInputNamesTheFileAndLine) {
  const ScratchDir scratch;
  struct Case {
    const char* name;
    std::string cameras, images;
    std::string message;  // what the error must say, after the directory
  };
  const Case cases[] = {
      {"no_camera", kCameras, "1 1 0 0 0 0 0 5 1 a.exr\n\n2 1 0 0 0 0 0 5 7 b.exr\n\n",
       "images.txt:3: image 2 (b.exr) names camera 7, which cameras.txt does not list"},
      {"malformed_number", "# c\n1 PINHOLE 48 40 9o 95 24 20\n", kImages,
       "cameras.txt:2: fx: expected a finite number, got \"9o\""},
      {"zero_quaternion", kCameras, "# i\n1 0 0 0 0 0 0 5 1 a.exr\n\n",
       "images.txt:2: the quaternion QW QX QY QZ has zero norm"},
      {"unknown_model", "1 FISHEYE 48 40 90 24 20 0.1\n", kImages,
       "cameras.txt:1: camera model FISHEYE is not supported"},
      {"parameter_count", "1 OPENCV 48 40 90 95 24 20 0.1\n", kImages,
       "cameras.txt:1: OPENCV takes 8 parameters, got 5"},
      {"camera_twice", std::string(kCameras) + kCameras, kImages,
       "cameras.txt:2: camera 1 is given twice (first on line 1)"},
      {"image_twice", kCameras, "1 1 0 0 0 0 0 5 1 a.exr\n\n1 1 0 0 0 0 0 5 1 b.exr\n\n",
       "images.txt:3: image 1 is given twice (first on line 1)"},
      {"short_line", kCameras, "1 1 0 0 0 0 0 5 a.exr\n\n",
       "images.txt:1: expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME"},
      {"bad_id", kCameras, "x 1 0 0 0 0 0 5 1 a.exr\n\n",
       "images.txt:1: IMAGE_ID: expected a whole number, got \"x\""},
      {"infinite", kCameras, "1 inf 0 0 0 0 0 5 1 a.exr\n\n",
       "images.txt:1: QW: expected a finite number, got \"inf\""},
      {"no_image", kCameras, "# nothing\n", "images.txt: lists no image"},
  };
  for (const Case& c : cases) {
    const fs::path dir = scratch / c.name;
    WriteModel(dir, c.cameras, c.images);
    const std::string error = ImportError(dir);
    EXPECT_NE(error.find((dir / c.message).string()), std::string::npos) << c.name << ": " << error;
  }
  // The command line: exit 2, the message, no scene written.
  const RunResult run = Import(scratch / "no_camera");
  EXPECT_EQ(run.exit_code, 2) << run.err;
  EXPECT_NE(run.err.find((scratch / "no_camera" / cases[0].message).string()), std::string::npos)
      << run.err;
  EXPECT_FALSE(fs::exists(scratch / "no_camera" / "scene.json"));

  // A lights file that gives an image no light, or names an image the model does not have.
  const fs::path dir = scratch / "lights";
  WriteModel(dir, kCameras, kImages);
  std::ofstream(dir / "lights.json") << R"({"lights": [{"position": [0, 0, -5, 1]}],
    "views": {"a.exr": 0, "c.exr": 0}})";
  EXPECT_NE(ImportError(dir).find((dir / "images.txt").string() + ":3: image b.exr has no light"),
            std::string::npos)
      << ImportError(dir);
  std::ofstream(dir / "lights.json") << R"({"lights": [{"position": [0, 0, -5, 1]}],
    "views": {"a.exr": 0, "c.exr": 0}, "default": 0})";
  EXPECT_NE(ImportError(dir).find("lights.json: views.c.exr: no image of"), std::string::npos)
      << ImportError(dir);
}

// A quaternion is normalised by its largest component first: components of 1e160 (whose squares
// overflow) or 1e-160 (whose squares underflow) give the rotation they say, as (0, 0, 1, 0) and
// (√½, 0, √½, 0) do in ReadsTheCamerasTheModelSays. The first became the identity, the second
// was refused as of zero norm.
TEST(ColmapTest, AQuaternionOfAnyScaleGivesItsRotation) {
  const ScratchDir scratch;
  for (const std::string scale : {"e160", "e-160"}) {
    SCOPED_TRACE(scale);
    const fs::path dir = scratch / scale;
    WriteModel(dir, kCameras,
               "1 0 0 1" + scale + " 0 0 0 5 1 a.exr\n\n2 0.7071067811865476" + scale +
                   " 0 0.7071067811865476" + scale + " 0 0 0 5 1 b.exr\n\n");
    try {
      const std::vector<ColmapImage> images =
          ReadColmapImages(dir / "images.txt", ReadColmapCameras(dir / "cameras.txt"));
      ASSERT_EQ(images.size(), 2u);
      ExpectCamera(images[0].camera, {90, 95, 23.5, 19.5}, {0, 0, 5}, {-1, 0, 0}, {0, 0, -1});
      ExpectCamera(images[1].camera, {90, 95, 23.5, 19.5}, {5, 0, 0}, {0, 0, 1}, {-1, 0, 0});
    } catch (const InputError& e) {
      ADD_FAILURE() << e.what();
    }
  }
}

TEST(ColmapTest, TheCommandLineTakesOneGeometryAndItsOwnOptions) {
  const ScratchDir scratch;
  const fs::path dir = scratch / "model";
  WriteModel(dir, kCameras, kImages);
  RunResult run = Import(dir, {"--sphere", "0", "0", "0", "1", "--mesh", "m.ply"});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("exactly one of --mesh, --sphere, --plane"), std::string::npos) << run.err;
  run = Import(dir, {"--plane", "0", "0", "0", "0", "0", "1", "--views", "odd"});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--views is not an option of import colmap"), std::string::npos)
      << run.err;
  // No output replaces an input.
  run = RunPhongfit({"import", "colmap", dir.string(), "--images", (dir / "images").string(),
                     "--lights", (dir / "lights.json").string(), "--sphere", "0", "0", "0", "1",
                     "-o", (dir / "images.txt").string()});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("refusing to overwrite the input file"), std::string::npos) << run.err;
}

// Image 1 looks away from the sphere (C = (0, 0, −5), forward −z): the scene imports, and every
// command that reads it refuses it, naming the view and its file (before its file is read).
TEST(ColmapTest, ACameraThatSeesNothingIsRefused) {
  const ScratchDir scratch;
  const fs::path dir = scratch / "model";
  WriteModel(dir, kCameras, "1 0 0 1 0 0 0 -5 1 a.exr\n\n2 1 0 0 0 0 0 5 1 b.exr\n\n");
  ASSERT_EQ(Import(dir).exit_code, 0);
  const RunResult run = RunPhongfit({"check", (dir / "scene.json").string()});
  EXPECT_EQ(run.exit_code, 2) << run.err;
  EXPECT_NE(
      run.err.find((dir / "scene.json").string() + ": images.views[0].camera (the camera of " +
                   (dir / "images" / "a.exr").generic_string() + "): sees none of the geometry"),
      std::string::npos)
      << run.err;
}

// The hand-made model, imported with the sphere it looks at, rendered by `render --into-scene`
// with a known material (OpenEXR views through two distorted lenses), then fitted: the uniform fit
// recovers the material, as from one camera (image_scene_test.cc).
TEST(ColmapTest, ImportRenderFitRoundTrip) {
  const ScratchDir scratch;
  fs::create_directories(scratch / "images");
  RunResult run =
      RunPhongfit({"import", "colmap", kModel.string(), "--images", (scratch / "images").string(),
                   "--lights", (kModel / "lights.json").string(), "--sphere", "0", "0", "0", "1",
                   "-o", (scratch / "scene.json").string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const Material truth = testing::MakeMaterial(30.0, {1.0, 0.1, 0.05});
  ASSERT_EQ(testing::RenderIntoSceneAndFit(scratch.path(), MaterialToJson(truth).dump(2)), "");
  ASSERT_TRUE(fs::exists(scratch / "images" / "d.exr"));
  // As image_scene_test's RecoversTheMaterialFromOpenExr: float pixels' rounding (6e-8 relative)
  // averaged by the fit.
  testing::ExpectMaterialNear(truth, ReadMaterial(scratch / "fit.json"), 1e-6);
  // The fit's image counts are per view, each seen by its own camera.
  const json out = json::parse(std::ifstream(scratch / "fit.json"));
  EXPECT_EQ(out["fit"]["images"]["cameras"], 4);
  EXPECT_EQ(out["fit"]["images"]["per_view"].size(), 4u);
  // compare reads it too.
  run = RunPhongfit({"compare", (scratch / "scene.json").string(), "-m",
                     (scratch / "fit.json").string(), "-o", (scratch / "cmp.png").string()});
  EXPECT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(fs::exists(scratch / "cmp_d.png"));  // view 3's picture, named after d.exr
}

}  // namespace
}  // namespace phongfit

// Tests of src/diligent on the real DiLiGenT "ball" data (read from ../shared/data/diligent-ball
// beside the project, never copied into it; skipped where absent): the import, its default
// geometry (the data set's normals), the sphere fitted to the mask against the ground-truth
// normals, the saturated pixels, and the held-out error of a Blinn-Phong fit (odd views fitted,
// even views predicted). The geometry's choices and refusals run on small folders written here.
#include "phongfit/image/diligent.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <glm/geometric.hpp>
#include <optional>
#include <sstream>

#include "phongfit/core/error.h"
#include "phongfit/core/prediction_error.h"
#include "phongfit/core/scene.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_data.h"
#include "phongfit/image/image_io.h"
#include "phongfit/image/image_scene.h"
#include "test_util.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;

const fs::path kData = fs::path(PHONGFIT_SOURCE_DIR "/../shared/data/diligent-ball");

#define SKIP_WITHOUT_DATA()                                              \
  if (!fs::exists(kData / "filenames.txt")) {                            \
    GTEST_SKIP() << "DiLiGenT ball data not found at " << kData.string() \
                 << " (see /work/shared/data/diligent-ball/README.md)";  \
  }

Scene ImportScene(DiligentImportOptions::Views views, const std::string& name,
                  std::optional<DiligentImportOptions::Geometry> geometry = std::nullopt) {
  const fs::path dir = fs::temp_directory_path() / "phongfit_diligent_test";
  fs::create_directories(dir);
  DiligentImportOptions options;
  options.views = views;
  options.geometry = geometry;
  const fs::path file = dir / (name + ".json");
  return SceneFromJson(ImportDiligent(kData, file, options), file);
}

// A DiLiGenT folder (testing::WriteDiligentFolder) in this test's temporary directory.
fs::path MakeFolder(const std::string& name, const std::function<bool(int, int)>& mask) {
  const fs::path dir = fs::temp_directory_path() / "phongfit_diligent_test" / name;
  testing::WriteDiligentFolder(dir, mask);
  return dir;
}

bool Disc(int row, int col) { return std::hypot(row - 31.5, col - 31.5) <= 25.0; }

std::string ImportError(const fs::path& dir, const DiligentImportOptions& options) {
  try {
    ImportDiligent(dir, dir / "scene.json", options);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(DiligentTest, ImportsLightsViewsAndRadiometry) {
  SKIP_WITHOUT_DATA();
  const Scene all = ImportScene(DiligentImportOptions::Views::kAll, "all");
  ASSERT_TRUE(all.images);
  EXPECT_EQ(all.lights.size(), 96u);
  EXPECT_EQ(all.images->views.size(), 96u);
  EXPECT_TRUE(all.lights[0].IsDirectional());
  EXPECT_NEAR(all.lights[0].position.y, -0.4317, 1e-12);            // light_directions.txt, line 1
  EXPECT_NEAR(all.images->views[0].scale[2], 1.0 / 2.1336, 1e-12);  // light_intensities.txt
  EXPECT_EQ(all.images->encoding, ImageEncoding::kLinear);
  EXPECT_TRUE(all.images->camera.AsViewer().IsDirectional());
  const Scene odd = ImportScene(DiligentImportOptions::Views::kOdd, "odd");
  ASSERT_EQ(odd.images->views.size(), 48u);
  EXPECT_EQ(odd.images->views[1].file.filename(), "003.png");
  EXPECT_EQ(odd.images->views[1].light, 2);
  EXPECT_THROW(ImportDiligent(kData / "nothing", "s.json", {}), InputError);
}

TEST(DiligentTest, DefaultGeometryIsTheDataSetsNormals) {
  SKIP_WITHOUT_DATA();
  // Not a sphere fitted to the mask: on any object but the ball that is the wrong geometry.
  const fs::path file = fs::temp_directory_path() / "phongfit_diligent_test" / "default.json";
  fs::create_directories(file.parent_path());
  const nlohmann::json scene = ImportDiligent(kData, file, {});
  ASSERT_TRUE(scene["images"]["geometry"].contains("maps")) << scene["images"]["geometry"];
  EXPECT_FALSE(scene["images"]["geometry"].contains("sphere"));
  EXPECT_EQ(scene["images"]["geometry"]["maps"]["normal"], "default.normals.exr");
  // The map holds normal_gt.txt: the scene sees exactly its normals, on every mask pixel.
  const ImageRgb truth = ReadDiligentNormals(kData);
  const ImageRgb written = ReadImage(file.parent_path() / "default.normals.exr");
  ASSERT_EQ(written.rgb.size(), truth.rgb.size());
  for (size_t i = 0; i < truth.rgb.size(); ++i) ASSERT_EQ(written.rgb[i], truth.rgb[i]) << i;
  const Scene loaded = SceneFromJson(scene, file);
  const PixelGeometry g = ComputePixelGeometry(*loaded.images, truth.width, truth.height);
  EXPECT_EQ(g.size(), 15791u);  // README.md: 15,791 mask pixels
}

// Another normals file of the folder (normal_gt_odd.txt, say) is read in place of normal_gt.txt.
TEST(DiligentTest, NormalsFileNamesTheEstimateToUse) {
  const fs::path dir = MakeFolder("normals_file", Disc);
  std::ofstream(dir / "normal_alt.txt") << "10 12 0.6 0 0.8\n";
  DiligentImportOptions options;
  options.normals_file = "normal_alt.txt";
  const nlohmann::json scene = ImportDiligent(dir, dir / "alt.json", options);
  EXPECT_EQ(scene["images"]["geometry"]["maps"]["normal"], "alt.normals.exr");
  const ImageRgb normals = ReadImage(dir / "alt.normals.exr");
  const float* n = normals.Pixel(10 * static_cast<size_t>(normals.width) + 12);
  EXPECT_FLOAT_EQ(n[0], 0.6f);
  EXPECT_FLOAT_EQ(n[2], 0.8f);
  EXPECT_EQ(normals.Pixel(0)[2], 0.0f);  // a pixel the file does not list
}

TEST(DiligentTest, MaskSphereMatchesTheGroundTruthNormals) {
  SKIP_WITHOUT_DATA();
  const MaskCircle circle = FitCircleToMask(kData / "mask.png");
  // README.md: centre about (75.86, 75.88), radius about 70.9 pixels.
  EXPECT_NEAR(circle.u, 75.86, 0.01);
  EXPECT_NEAR(circle.v, 75.88, 0.01);
  EXPECT_NEAR(circle.radius, 70.9, 0.01);
  // The ball's mask is a disc (measured: 0.9992 and 0.9996), so the sphere is allowed.
  EXPECT_GE(circle.mask_inside, 0.999);
  EXPECT_GE(circle.circle_inside, 0.998);
  const Scene scene = ImportScene(DiligentImportOptions::Views::kAll, "sphere",
                                  DiligentImportOptions::Geometry::kSphere);
  ASSERT_EQ(scene.images->geometry.type, ImageGeometry::Type::kSphere);
  const ImageRgb truth = ReadDiligentNormals(kData);
  const PixelGeometry g = ComputePixelGeometry(*scene.images, truth.width, truth.height);
  double sum_angle = 0.0;
  size_t count = 0;
  for (size_t k = 0; k < g.size(); ++k) {
    const float* t = truth.Pixel(g.pixel[k]);
    const glm::dvec3 n(t[0], t[1], t[2]);
    if (glm::length(n) < 0.5) continue;  // no ground truth here
    sum_angle += std::acos(std::clamp(glm::dot(glm::normalize(n), g.normal[k]), -1.0, 1.0));
    ++count;
  }
  EXPECT_GT(count, 15700u);
  // README.md: the ground truth agrees with an ideal sphere to about 0.14° on average; the
  // sphere fitted to the mask is within 0.186° on average (measured; its rim pixels, where a
  // pixel spans degrees of normal, weigh most).
  EXPECT_LT(sum_angle / count * 180.0 / M_PI, 0.2);
}

TEST(DiligentTest, WithoutNormalsTheGeometryMustBeAskedFor) {
  const fs::path dir = MakeFolder("no_normals", Disc);
  const std::string error = ImportError(dir, {});
  EXPECT_NE(error.find("no ground-truth normals"), std::string::npos) << error;
  // The library names the option; `phongfit import` says --geometry sphere (cli_flags_test.cc).
  EXPECT_NE(
      error.find("DiligentImportOptions::geometry = DiligentImportOptions::Geometry::kSphere"),
      std::string::npos)
      << error;
  DiligentImportOptions normals;
  normals.geometry = DiligentImportOptions::Geometry::kNormals;
  EXPECT_NE(ImportError(dir, normals)
                .find("for DiligentImportOptions::geometry = "
                      "DiligentImportOptions::Geometry::kNormals"),
            std::string::npos);
  DiligentImportOptions sphere;
  sphere.geometry = DiligentImportOptions::Geometry::kSphere;
  const nlohmann::json scene = ImportDiligent(dir, dir / "scene.json", sphere);
  EXPECT_NEAR(scene["images"]["geometry"]["sphere"]["radius_px"].get<double>(), 25.0, 0.1);
}

TEST(DiligentTest, OnlyTheMatlabNormalsSayHowToConvertThem) {
  const fs::path dir = MakeFolder("mat_only", Disc);
  std::ofstream(dir / "Normal_gt.mat") << "MATLAB 5.0 MAT-file";
  const std::string error = ImportError(dir, {});
  EXPECT_NE(error.find((dir / "Normal_gt.mat").string() + ": a MATLAB file"), std::string::npos)
      << error;
  EXPECT_NE(error.find("normal_gt.txt"), std::string::npos) << error;
}

TEST(DiligentTest, NormalGtPngIsNamedAsItIs) {
  const fs::path dir = MakeFolder("png_normals", Disc);
  // DiLiGenT's coding, (n + 1)/2: the scene reads n = (0, 0, 1) where the mask is.
  ImageRgb normals;
  normals.Resize(64, 64);
  for (size_t i = 0; i < normals.NumPixels(); ++i) {
    normals.Pixel(i)[0] = normals.Pixel(i)[1] = 0.5f;
    normals.Pixel(i)[2] = 1.0f;
  }
  WriteIntegerImage(dir / "Normal_gt.png", normals, 16);
  const nlohmann::json scene = ImportDiligent(dir, dir / "scene.json", {});
  EXPECT_EQ(scene["images"]["geometry"]["maps"]["normal"], "Normal_gt.png");
  const Scene loaded = SceneFromJson(scene, dir / "scene.json");
  const PixelGeometry g = ComputePixelGeometry(*loaded.images, 64, 64);
  ASSERT_GT(g.size(), 0u);
  EXPECT_NEAR(g.normal[0].z, 1.0, 1e-4);
  // There is no normal_gt.txt to write elsewhere.
  DiligentImportOptions out;
  out.normals_out = dir / "n.exr";
  EXPECT_NE(ImportError(dir, out).find("as it is"), std::string::npos);
}

TEST(DiligentTest, SphereOnAMaskThatIsNotADiscIsRefused) {
  // A square: the fitted circle leaves its corners out and bulges past its sides.
  const fs::path dir = MakeFolder(
      "square", [](int row, int col) { return row >= 10 && row < 54 && col >= 10 && col < 54; });
  DiligentImportOptions sphere;
  sphere.geometry = DiligentImportOptions::Geometry::kSphere;
  const std::string error = ImportError(dir, sphere);
  EXPECT_NE(error.find((dir / "mask.png").string() + ": the mask is not a disc"), std::string::npos)
      << error;
  const MaskCircle circle = FitCircleToMask(dir / "mask.png");
  EXPECT_LT(circle.mask_inside, kMinDiscOverlap);
  EXPECT_LT(circle.circle_inside, kMinDiscOverlap);
  // An ellipse of axis ratio 0.9 neither.
  const fs::path ellipse = MakeFolder("ellipse", [](int row, int col) {
    return std::hypot((row - 31.5) / 0.9, col - 31.5) <= 25.0;
  });
  EXPECT_NE(ImportError(ellipse, sphere).find("not a disc"), std::string::npos);
}

// The lists as a user's copy may have them: written byte for byte.
void WriteBytes(const fs::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

DiligentImportOptions Sphere() {
  DiligentImportOptions sphere;
  sphere.geometry = DiligentImportOptions::Geometry::kSphere;
  return sphere;
}

TEST(DiligentTest, ASubnormalIntensityIsAnErrorNotANullScale) {
  const fs::path dir = MakeFolder("subnormal", Disc);
  WriteBytes(dir / "light_intensities.txt", "1e-320 1 1\n");
  const std::string error = ImportError(dir, Sphere());
  EXPECT_NE(error.find((dir / "light_intensities.txt").string() + ":1: the intensities (1e-320, "),
            std::string::npos)
      << error;
  EXPECT_NE(error.find("not a finite double"), std::string::npos) << error;
}

TEST(DiligentTest, ADirectionThatCannotBeNormalisedIsAnError) {
  const fs::path dir = MakeFolder("huge_direction", Disc);
  WriteBytes(dir / "light_directions.txt", "1e308 1e308 1e308\n");
  std::string error = ImportError(dir, Sphere());
  EXPECT_NE(error.find((dir / "light_directions.txt").string() +
                       ":1: the light direction (1e+308, 1e+308, 1e+308) cannot be normalised: "
                       "its squared length overflows"),
            std::string::npos)
      << error;
  WriteBytes(dir / "light_directions.txt", "1e-200 0 0\n");
  error = ImportError(dir, Sphere());
  EXPECT_NE(error.find("underflows"), std::string::npos) << error;
  // A scene written by hand meets the same check, with its JSON path.
  nlohmann::json scene =
      ImportDiligent(MakeFolder("unit_direction", Disc), dir / "s.json", Sphere());
  scene["lights"][0]["position"] = {1e308, 1e308, 1e308, 0.0};
  try {
    SceneFromJson(scene, dir / "s.json");
    ADD_FAILURE() << "a light direction of 1e308 was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("lights[0].position: the direction cannot be normalised"),
              std::string::npos)
        << e.what();
  }
}

TEST(DiligentTest, ErrorsCountFileLinesNotDataRows) {
  const fs::path dir = MakeFolder("line_numbers", Disc);
  WriteBytes(dir / "filenames.txt", "001.png\n002.png\n");
  WriteBytes(dir / "light_directions.txt", "# x y z\n\n0 0 1\n0 0 0\n");
  WriteBytes(dir / "light_intensities.txt", "1 1 1\n# off\n0 1 1\n");
  std::string error = ImportError(dir, Sphere());
  EXPECT_NE(
      error.find("light_directions.txt:4: the light direction (0.0, 0.0, 0.0) must be non-zero"),
      std::string::npos)
      << error;
  WriteBytes(dir / "light_directions.txt", "# x y z\n\n0 0 1\n0 1 1\n");
  error = ImportError(dir, Sphere());
  EXPECT_NE(error.find("light_intensities.txt:3: the intensities (0.0, 1.0, 1.0) must be positive"),
            std::string::npos)
      << error;
}

TEST(DiligentTest, AByteOrderMarkAndEveryLineEndingAreRead) {
  const fs::path dir = MakeFolder("line_endings", Disc);
  WriteBytes(dir / "filenames.txt",
             "\xEF\xBB\xBF"
             "001.png\r002.png\r003.png\r");  // classic Mac
  WriteBytes(dir / "light_directions.txt",
             "\xEF\xBB\xBF"
             "0 0 1\r\n0 1 1\r\n1 0 1\r\n");
  WriteBytes(dir / "light_intensities.txt", "1 1 1\n2 2 2\r4 4 4");  // mixed, no last end
  const nlohmann::json scene = ImportDiligent(dir, dir / "scene.json", Sphere());
  const nlohmann::json& views = scene["images"]["views"];
  ASSERT_EQ(views.size(), 3u) << scene.dump();
  EXPECT_EQ(views[0]["file"], "001.png");
  EXPECT_EQ(views[2]["file"], "003.png");
  EXPECT_EQ(views[2]["scale"][0], 0.25);
  EXPECT_EQ(scene["lights"][1]["position"][1], 1.0);
  WriteBytes(dir / "light_directions.txt", "0 0 1\r0 1 1\rx 0 1\r");
  EXPECT_NE(ImportError(dir, Sphere()).find("light_directions.txt:3: expected three numbers"),
            std::string::npos);
}

TEST(DiligentTest, SaturatedPixelsAreExcludedInEveryView) {
  SKIP_WITHOUT_DATA();
  const ImageSamples s = LoadImageSamples(ImportScene(DiligentImportOptions::Views::kAll, "all"));
  EXPECT_EQ(s.stats.masked, 152u * 152u - 15791u);  // README.md: 15,791 mask pixels
  // README.md: every image has 1–16 saturated pixels (a channel at 65535), in the highlight.
  for (const ImageViewStats& v : s.stats.per_view) {
    EXPECT_GE(v.saturated, 1u);
    EXPECT_LE(v.saturated, 16u);
    EXPECT_EQ(v.nan, 0u);
  }
}

TEST(DiligentTest, HeldOutErrorOfABlinnPhongFit) {
  SKIP_WITHOUT_DATA();
  const ImageSamples train =
      LoadImageSamples(ImportScene(DiligentImportOptions::Views::kOdd, "odd"));
  const ImageSamples test =
      LoadImageSamples(ImportScene(DiligentImportOptions::Views::kEven, "even"));
  FitOptions options;
  const FitResult fit =
      FitMaterial(BuildFitData(train.scene, train.samples, ShadingModel::kBlinnPhong), options);
  ASSERT_TRUE(fit.IsUsable()) << fit.termination;
  const PredictionError error =
      ComputePredictionError(test.samples, PredictSamples(test.scene, test.samples, fit.material));
  EXPECT_EQ(error.samples, test.samples.size());
  // Measured (docs/diligent.md), on the ground-truth normals: held-out relative RMS 0.0884, median
  // per-pixel relative error 0.0384. The bounds leave 3% for other platforms' rounding; a worse
  // fit (wrong radiometry or channel order, wrong normals, saturated pixels kept) exceeds them by
  // far.
  EXPECT_LT(error.relative_rms, 0.091);
  EXPECT_LT(error.median_relative, 0.0396);
}

}  // namespace
}  // namespace phongfit

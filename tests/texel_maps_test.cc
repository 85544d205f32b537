// Texture-space maps (`fit --vary kd --map-size N`, MapSpace::kTexels): a UV-mapped sphere mesh
// seen by cameras that move between views (views[i].camera), every view adding its samples to
// the texels its pixels' UVs fall in. Exact data give back the texture on every texel the data
// determine; views rendered from it and written as OpenEXR round trip through the binary (fit,
// compare, render); the same views of one material fit it back (a mesh seen by moving cameras);
// what cannot be fitted in texture space is refused, naming why.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <glm/geometric.hpp>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "mesh_files.h"
#include "phongfit/core/error.h"
#include "phongfit/core/json_util.h"
#include "phongfit/core/material_io.h"
#include "phongfit/core/material_maps.h"
#include "phongfit/core/prediction_error.h"
#include "phongfit/core/scene.h"
#include "phongfit/fit/fit_scene.h"
#include "phongfit/fit/varying_fit.h"
#include "phongfit/image/image_render.h"
#include "phongfit/image/image_scene.h"
#include "phongfit/image/material_maps_io.h"
#include "phongfit/image/mesh.h"
#include "process_util.h"
#include "test_util.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr int kMapSize = 16;
constexpr int kImageSize = 64;

fs::path TempDir(const std::string& name) {
  // The process id in the name: other checkouts run these tests at the same time, and a fixed
  // name let one run remove another's folder (seen: "cannot open for writing" in the round trip).
  const fs::path dir = fs::temp_directory_path() /
                       ("phongfit_texel_maps_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

json PinholeAt(const glm::dvec3& eye) {
  return {{"pinhole",
           {{"fx", 90},
            {"fy", 90},
            {"cx", 31.5},
            {"cy", 31.5},
            {"position", {eye.x, eye.y, eye.z}},
            {"look_at", {0, 0, 0}},
            {"up", {0, 0, 1}}}}};
}

// A unit sphere at the origin (`mesh`, written to dir) seen by four cameras around it, each
// taking one view under each of five point lights: 20 views, each with its own camera.
fs::path WriteScene(const fs::path& dir, const TriangleMesh& mesh) {
  testing::WriteObj(dir / "sphere.obj", mesh);
  const std::vector<glm::dvec3> eyes = {{4, 0, 1}, {0, 4, 1.5}, {-4, 0, 0.5}, {0, -4, 1}};
  json scene = json::parse(R"({
    "ambient": [0.1, 0.1, 0.12],
    "lights": [
      {"position": [3, 2, 3, 1], "diffuse": [1, 1, 1], "specular": [1, 1, 1]},
      {"position": [-2, 3, 2, 1], "diffuse": [0.9, 1, 0.8], "specular": [0.9, 1, 0.8]},
      {"position": [2, -3, 2.5, 1], "diffuse": [1, 0.9, 1], "specular": [1, 0.9, 1]},
      {"position": [-3, -2, 1, 1], "diffuse": [1, 1, 0.9], "specular": [1, 1, 0.9]},
      {"position": [0.5, 0.5, 4, 1], "diffuse": [0.8, 0.9, 1], "specular": [0.8, 0.9, 1]}
    ],
    "images": {"size": [64, 64], "views": [], "geometry": {"mesh": "sphere.obj"},
               "encoding": "linear"}
  })");
  scene["images"]["camera"] = PinholeAt(eyes[0]);
  for (size_t c = 0; c < eyes.size(); ++c) {
    for (int l = 0; l < 5; ++l) {
      scene["images"]["views"].push_back(
          {{"file", "view_" + std::to_string(c) + "_" + std::to_string(l) + ".exr"},
           {"light", l},
           {"camera", PinholeAt(eyes[c])}});
    }
  }
  std::ofstream(dir / "scene.json") << scene.dump(2);
  return dir / "scene.json";
}

// The true kd: a checker of 4 × 4-texel squares in two colours.
MaterialMaps TruthMaps() {
  MaterialMaps maps;
  maps.space = MapSpace::kTexels;
  maps.width = kMapSize;
  maps.height = kMapSize;
  maps.kd.resize(maps.NumPixels());
  for (int row = 0; row < kMapSize; ++row) {
    for (int col = 0; col < kMapSize; ++col) {
      const bool odd = (row / 4 + col / 4) % 2 == 1;
      maps.kd[row * kMapSize + col] = odd ? Rgb{0.7, 0.3, 0.15} : Rgb{0.2, 0.45, 0.5};
    }
  }
  return maps;
}

// Every view of `scene` rendered with `material` (and `maps`), written where the scene names it.
void RenderViews(const Scene& scene, const Material& material, const MaterialMaps& maps) {
  const ViewGeometry geometry = ComputeViewGeometry(scene, kImageSize, kImageSize);
  const std::vector<ImageRgb> views = PredictViews(scene, geometry, material, maps);
  for (size_t v = 0; v < views.size(); ++v) {
    WriteViewImage(scene.images->views[v].file, views[v], *scene.images, scene.images->views[v], 0);
  }
}

TEST(TexelIndexTest, WrapsAndCountsRowsFromTheTop) {
  EXPECT_EQ(TexelIndex(0.0, 0.999, 4, 4), 0);        // top-left texel
  EXPECT_EQ(TexelIndex(0.99, 0.0, 4, 4), 15);        // v = 0: the bottom row
  EXPECT_EQ(TexelIndex(0.3, 0.6, 4, 4), 1 * 4 + 1);  // column ⌊1.2⌋, row ⌊1.6⌋
  EXPECT_EQ(TexelIndex(1.3, -0.4, 4, 4), TexelIndex(0.3, 0.6, 4, 4));  // repeat
  EXPECT_EQ(TexelIndex(-1e-20, 0.5, 4, 4), 2 * 4 + 3);  // wraps to 1 (rounded): the last column
  EXPECT_EQ(TexelIndex(std::nan(""), 0.5, 4, 4), -1);
}

TEST(TexelMapsTest, ExactSamplesGiveBackEveryDeterminedTexel) {
  const fs::path dir = TempDir("exact");
  const Scene scene = ReadScene(WriteScene(dir, UvSphere({0, 0, 0}, 1.0, 24, 48)));
  const Material truth = testing::MakeMaterial(25.0);
  const MaterialMaps maps = TruthMaps();
  RenderViews(scene, truth, maps);
  ImageLoadOptions load;
  load.texel_width = kMapSize;
  load.texel_height = kMapSize;
  ImageSamples images = LoadImageSamples(scene, load);
  ASSERT_EQ(images.texel.size(), images.samples.size());
  EXPECT_EQ(images.stats.cameras, 4u);
  // The files hold floats: the values are replaced by the model's, in double precision, at the
  // loaded geometry, so that the fit sees exact data (the binary's round trip, below, has the
  // files' rounding).
  images.samples.value = PredictSamples(images.scene, images.samples, truth, maps, images.texel);
  const PixelFitData data = BuildPixelFitData(images.scene, images.samples, images.texel, kMapSize,
                                              kMapSize, truth.model);
  VaryingParameters vary;
  vary.kd = true;
  const VaryingFitResult fit = FitVaryingMaterial(data, FitOptions(), vary);
  ASSERT_TRUE(fit.usable) << fit.unusable_reason;
  EXPECT_LT(fit.rmse, 1e-9);
  // Most of the texture faces some camera and some light.
  EXPECT_GT(fit.pixels_fitted, kMapSize * kMapSize / 2u);
  size_t checked = 0;
  double worst = 0.0;
  for (size_t t = 0; t < maps.kd.size(); ++t) {
    if (!(fit.maps.fitted[t] & MaterialMaps::kFittedKd)) continue;
    ++checked;
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(fit.maps.kd[t][c], maps.kd[t][c], 1e-6 * maps.kd[t][c]) << "texel " << t;
      worst = std::max(worst, std::abs(fit.maps.kd[t][c] / maps.kd[t][c] - 1.0));
    }
  }
  EXPECT_EQ(checked, fit.pixels_fitted);
  std::printf("%zu of %d texels fitted, worst relative error of kd %.3g\n", checked,
              kMapSize * kMapSize, worst);
  Material shared = fit.material;
  shared.kd = truth.kd;  // fit.material.kd is the mean over the texels, not a parameter
  testing::ExpectMaterialNear(truth, shared, 1e-6);
}

// --vary kd,ks,shininess in texture space: views rendered from the truth's kd checker and a
// shininess map of 25 on every texel where the material says 40 (so that only a render through
// the texels' map gives views of 25, and whichever texels fit their own s the model holds: a
// checker of two s breaks it where a texel of the other s keeps the shared one). On exact data
// every texel that fits its own s gives it back to 1e-6, and so does the shared s.
TEST(TexelMapsTest, ExactSamplesGiveBackEachTexelsShininess) {
  const fs::path dir = TempDir("shininess");
  const Scene scene = ReadScene(WriteScene(dir, UvSphere({0, 0, 0}, 1.0, 24, 48)));
  const Material truth = testing::MakeMaterial(40.0);
  MaterialMaps maps = TruthMaps();
  maps.shininess.assign(maps.kd.size(), 25.0);
  ImageLoadOptions load;
  load.texel_width = kMapSize;
  load.texel_height = kMapSize;
  RenderViews(scene, truth, maps);
  ImageSamples images = LoadImageSamples(scene, load);
  images.samples.value = PredictSamples(images.scene, images.samples, truth, maps, images.texel);
  const PixelFitData data = BuildPixelFitData(images.scene, images.samples, images.texel, kMapSize,
                                              kMapSize, truth.model);
  VaryingParameters vary;
  vary.kd = vary.ks = vary.shininess = true;
  const VaryingFitResult fit = FitVaryingMaterial(data, FitOptions(), vary);
  ASSERT_TRUE(fit.usable) << fit.unusable_reason;
  EXPECT_LT(fit.rmse, 1e-9);
  size_t own = 0;
  for (size_t t = 0; t < maps.kd.size(); ++t) {
    if (!(fit.maps.fitted[t] & MaterialMaps::kFittedShininess)) continue;
    ++own;
    EXPECT_NEAR(fit.maps.shininess[t], 25.0, 25.0 * 1e-6) << t;
  }
  std::printf("%zu of %zu lit texels fit their own s\n", own, fit.pixels_fitted);
  EXPECT_GT(own, 10u);
  EXPECT_EQ(own, fit.pixels_fitted_shininess);
  EXPECT_NEAR(fit.material.shininess, 25.0, 25.0 * 1e-6);
}

TEST(TexelMapsTest, OneMaterialSeenByMovingCamerasFitsBack) {
  const fs::path dir = TempDir("uniform");
  const Scene scene = ReadScene(WriteScene(dir, UvSphere({0, 0, 0}, 1.0, 24, 48)));
  const Material truth = testing::MakeMaterial(25.0);
  RenderViews(scene, truth, MaterialMaps());
  const SceneFit fit = FitScene(scene, std::optional<FitData>(), truth.model, FitOptions());
  ASSERT_TRUE(fit.result.usable) << fit.result.UnusableReason();
  ASSERT_TRUE(fit.image_stats);
  EXPECT_EQ(fit.image_stats->cameras, 4u);
  // The views are stored as float: the fit is as close as their rounding allows (about 3e-8
  // relative per value).
  testing::ExpectMaterialNear(truth, fit.result.material, 1e-5);
}

TEST(TexelMapsTest, RoundTripThroughTheCommandLine) {
  const fs::path dir = TempDir("cli");
  WriteScene(dir, UvSphere({0, 0, 0}, 1.0, 24, 48));
  json truth = MaterialToJson(testing::MakeMaterial(25.0));
  truth["maps"] = {{"space", "uv"}, {"kd", "truth.kd.exr"}};
  std::ofstream(dir / "truth.json") << truth.dump(2);
  const MaterialMaps maps = TruthMaps();
  ImageRgb kd;
  kd.Resize(kMapSize, kMapSize);
  for (size_t t = 0; t < maps.kd.size(); ++t) {
    for (int c = 0; c < 3; ++c) kd.Pixel(t)[c] = static_cast<float>(maps.kd[t][c]);
  }
  WriteExr(dir / "truth.kd.exr", kd);
  auto run = [&](const std::string& args) { return testing::RunPhongfitShell(dir, args); };
  // render reads the texture-space maps through each view's UVs.
  testing::RunResult r = run("render scene.json -m truth.json --into-scene -q");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run("fit scene.json --vary kd --map-size 16 -o fitted.json -q");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json fitted = ParseJsonFile(dir / "fitted.json");
  EXPECT_EQ(fitted["maps"]["space"], "uv");
  const MaterialMaps back = ReadMaterialMaps(dir / "fitted.json");
  EXPECT_EQ(back.space, MapSpace::kTexels);
  ASSERT_EQ(back.width, kMapSize);
  size_t fitted_texels = 0;
  double worst = 0.0;
  for (size_t t = 0; t < back.kd.size(); ++t) {
    if (!(back.fitted[t] & MaterialMaps::kFittedKd)) continue;
    ++fitted_texels;
    for (int c = 0; c < 3; ++c) {
      // Float views and a float map: the fit of float-rounded values (2^-24 relative each),
      // not exact data (measured: 4.4e-7 at worst).
      EXPECT_NEAR(back.kd[t][c], maps.kd[t][c], 2e-6 * maps.kd[t][c]) << "texel " << t;
      worst = std::max(worst, std::abs(back.kd[t][c] / maps.kd[t][c] - 1.0));
    }
  }
  EXPECT_GT(fitted_texels, kMapSize * kMapSize / 2u);
  std::printf("%zu of %d texels fitted, worst relative error of kd %.3g\n", fitted_texels,
              kMapSize * kMapSize, worst);
  // compare predicts every view from the fitted texture.
  r = run("compare scene.json -m fitted.json --metrics metrics.json -q");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json metrics = ParseJsonFile(dir / "metrics.json");
  EXPECT_LT(metrics["all"]["relative_rms"].get<double>(), 1e-5);
  // Exported, the textures go on the scene's mesh: the glTF holds its vertices with their UVs
  // in glTF's convention (v down), repeating; the OBJ beside the MTL is the mesh.
  // As read back (assimp leaves out the two vertices no triangle uses: the poles' seam copies).
  const TriangleMesh sphere = ReadMesh(dir / "sphere.obj");
  r = run("fit scene.json --vary kd --map-size 16 -o exported.json --export gltf --export mtl -q");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json gltf = ParseJsonFile(dir / "exported.gltf");
  const json& attributes = gltf["meshes"][0]["primitives"][0]["attributes"];
  EXPECT_EQ(gltf["accessors"][attributes["POSITION"].get<size_t>()]["count"],
            sphere.position.size());
  EXPECT_EQ(gltf["accessors"][gltf["meshes"][0]["primitives"][0]["indices"].get<size_t>()]["count"],
            3 * sphere.NumTriangles());
  EXPECT_EQ(gltf["samplers"][0]["wrapS"], 10497);  // REPEAT, as TexelIndex wraps
  {
    const std::string uri = gltf["buffers"][0]["uri"];
    const std::string prefix = "data:application/octet-stream;base64,";
    ASSERT_EQ(uri.rfind(prefix, 0), 0u);
    // The first vertex's UV (the north pole at u = 0, v = 1) as glTF stores it: (0, 0).
    const json& uv_accessor = gltf["accessors"][attributes["TEXCOORD_0"].get<size_t>()];
    const size_t uv_offset =
        gltf["bufferViews"][uv_accessor["bufferView"].get<size_t>()]["byteOffset"];
    EXPECT_EQ(uv_offset % 4, 0u);
    EXPECT_EQ(uv_accessor["count"], sphere.uv.size());
  }
  const std::string obj = [&] {
    std::ifstream in(dir / "exported.obj");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }();
  size_t vertices = 0;
  for (size_t at = obj.find("\nv "); at != std::string::npos; at = obj.find("\nv ", at + 1)) {
    ++vertices;
  }
  EXPECT_EQ(vertices, sphere.position.size());
  // phongfit export puts them on the mesh given, and warns where it has none.
  r = run("export exported.json -f gltf --mesh sphere.obj -o again.gltf");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(ParseJsonFile(dir / "again.gltf")["accessors"][0]["count"], sphere.position.size());
  r = run("export exported.json -f gltf -o quad.gltf");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("preview quad"), std::string::npos) << r.err;
  EXPECT_EQ(ParseJsonFile(dir / "quad.gltf")["accessors"][0]["count"], 4);

  // Per-pixel maps need one camera: refused, naming the way out.
  r = run("fit scene.json --vary kd -o pixels.json");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--map-size"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "pixels.json"));
}

TEST(TexelMapsTest, GeometryWithoutUvsIsRefused) {
  const fs::path dir = TempDir("no_uv");
  TriangleMesh mesh = UvSphere({0, 0, 0}, 1.0, 12, 24);
  mesh.uv.clear();
  const Scene scene = ReadScene(WriteScene(dir, mesh));
  RenderViews(scene, testing::MakeMaterial(25.0), MaterialMaps());
  VaryingParameters vary;
  vary.kd = true;
  try {
    FitSceneVarying(scene, ShadingModel::kBlinnPhong, FitOptions(), vary, kMapSize);
    ADD_FAILURE() << "a mesh without UVs was fitted in texture space";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("sphere.obj"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no UVs"), std::string::npos) << e.what();
  }
  // Rendering texture-space maps on it is refused as well.
  EXPECT_THROW(PredictViews(scene, ComputeViewGeometry(scene, kImageSize, kImageSize),
                            testing::MakeMaterial(25.0), TruthMaps()),
               InputError);
}

// A mesh some of whose faces have no texture coordinates (OBJ faces without vt, whose corners
// assimp puts at UV (0, 0), all in one texel: issue 31, item 18) is refused in texture space,
// naming the file and the first such face's line; so is rendering texture-space maps on it.
TEST(TexelMapsTest, MeshWithFacesWithoutUvsIsRefused) {
  const fs::path dir = TempDir("partial_uv");
  const Scene scene = ReadScene(WriteScene(dir, UvSphere({0, 0, 0}, 1.0, 12, 24)));
  // The first half of the faces written without their vt indices: "f a/a/a" as "f a//a".
  std::ifstream in(dir / "sphere.obj");
  std::string text, line;
  size_t faces = 0, first_face_line = 0, line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.rfind("f ", 0) == 0 && faces++ < 24 * 12 / 2) {
      if (first_face_line == 0) first_face_line = line_number;
      std::string stripped = "f";
      std::istringstream corners(line.substr(2));
      std::string corner;
      while (corners >> corner) {
        const size_t slash = corner.find('/');
        stripped += " " + corner.substr(0, slash) + "/" + corner.substr(corner.rfind('/'));
      }
      line = stripped;
    }
    text += line + "\n";
  }
  in.close();
  std::ofstream(dir / "sphere.obj") << text;
  RenderViews(scene, testing::MakeMaterial(25.0), MaterialMaps());
  VaryingParameters vary;
  vary.kd = true;
  try {
    FitSceneVarying(scene, ShadingModel::kBlinnPhong, FitOptions(), vary, kMapSize);
    ADD_FAILURE() << "a mesh with faces without UVs was fitted in texture space";
  } catch (const InputError& e) {
    const std::string where =
        (dir / "sphere.obj").string() + ":" + std::to_string(first_face_line) + ": ";
    EXPECT_NE(std::string(e.what()).find(where), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no texture coordinates"), std::string::npos) << e.what();
  }
  EXPECT_THROW(PredictViews(scene, ComputeViewGeometry(scene, kImageSize, kImageSize),
                            testing::MakeMaterial(25.0), TruthMaps()),
               InputError);
}

}  // namespace
}  // namespace phongfit

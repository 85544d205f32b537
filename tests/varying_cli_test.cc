// `phongfit fit --vary kd` through the binary (cli/fit_varying.cc), with the maps read back by
// render and compare (image/material_maps_io.h): views rendered from a known kd map are fitted
// back to it, and every bad input exits 2 with nothing written.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "phongfit/core/export.h"
#include "phongfit/core/json_util.h"
#include "phongfit/image/image_io.h"
#include "phongfit/image/material_maps_io.h"
#include "process_util.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;

class VaryingCliTest : public ::testing::Test {
 public:  // for the helpers below the fixture
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           (std::string("phongfit_varying_cli_test_") +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // The bundled image scene with every view as OpenEXR (float: no 8-bit rounding of the
    // views, so that the round trip is limited by float storage alone).
    nlohmann::json scene = ParseJsonFile(fs::path(PHONGFIT_SOURCE_DIR) / "data/images/scene.json");
    for (auto& view : scene["images"]["views"]) {
      std::string file = view["file"];
      view["file"] = fs::path(file).replace_extension(".exr").string();
    }
    std::ofstream(dir_ / "scene.json") << scene.dump(2);
    // The true material: the example's, its kd a checker of two colours.
    nlohmann::json material =
        ParseJsonFile(fs::path(PHONGFIT_SOURCE_DIR) / "data/example/material.json");
    material["maps"] = {{"kd", "truth.kd.exr"}};
    std::ofstream(dir_ / "truth.json") << material.dump(2);
    kd_.Resize(64, 64);
    for (int y = 0; y < 64; ++y) {
      for (int x = 0; x < 64; ++x) {
        const bool odd = ((x / 8) + (y / 8)) % 2 == 1;
        const float rgb[3] = {odd ? 0.7f : 0.2f, odd ? 0.3f : 0.5f, odd ? 0.1f : 0.4f};
        for (int c = 0; c < 3; ++c) kd_.Pixel(static_cast<size_t>(y) * 64 + x)[c] = rgb[c];
      }
    }
    WriteExr(dir_ / "truth.kd.exr", kd_);
  }

  int Run(const std::string& args) {
    const testing::RunResult run = testing::RunPhongfitShell(dir_, args);
    err_ = run.err;
    return run.exit_code;
  }

  // `args` is bad input: exit 2, with `message` in what it says.
  void ExpectRefused(const std::string& args, const std::string& message) {
    EXPECT_EQ(Run(args), 2) << args;
    EXPECT_NE(err_.find(message), std::string::npos) << args << ": " << err_;
  }

  // A 64 × 64 map of one value, as the views.
  void WriteUniformMap(const std::string& file, const Rgb& value) const {
    ImageRgb map;
    map.Resize(64, 64);
    for (size_t p = 0; p < map.NumPixels(); ++p) {
      for (int c = 0; c < 3; ++c) map.Pixel(p)[c] = static_cast<float>(value[c]);
    }
    WriteExr(dir_ / file, map);
  }

  // The end of a round trip through the binary (material.json): `own` pixels fitted their own
  // value, as fit[`count_key`] says, `kept` kept the shared one, `worst` (relative) is float
  // storage's, and compare predicts the views with the fitted maps to float rounding.
  void ExpectRoundTrip(const nlohmann::json& json, const char* count_key, size_t own, size_t kept,
                       double worst) {
    std::printf("%s: %zu pixels fit their own, %zu keep the shared value; worst %.3g\n", count_key,
                own, kept, worst);
    EXPECT_EQ(json["fit"][count_key].get<size_t>(), own);
    EXPECT_GT(own, 0u);
    EXPECT_GT(kept, 0u);
    EXPECT_LT(worst, 1e-5);  // float storage, as FitsTheMapItWasRenderedFrom
    ASSERT_EQ(Run("compare --scene scene.json -m material.json --metrics metrics.json"), 0) << err_;
    EXPECT_LT(ParseJsonFile(dir_ / "metrics.json")["all"]["relative_rms"].get<double>(), 1e-5);
  }

  // compare's relative rms of the views with truth.json, its map `file` rewritten to `value`.
  double RelativeRmsWithTruthMap(const std::string& file, const Rgb& value) {
    WriteUniformMap(file, value);
    EXPECT_EQ(Run("compare --scene scene.json -m truth.json --metrics metrics.json"), 0) << err_;
    return ParseJsonFile(dir_ / "metrics.json")["all"]["relative_rms"].get<double>();
  }

  std::string Bytes(const std::string& file) const {
    std::ifstream in(dir_ / file, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }

  fs::path dir_;
  ImageRgb kd_;
  std::string err_;
};

TEST_F(VaryingCliTest, FitsTheMapItWasRenderedFrom) {
  ASSERT_EQ(Run("render --scene scene.json -m truth.json --into-scene"), 0) << err_;
  ASSERT_EQ(Run("fit scene.json --vary kd -q -o out/material.json"), 2) << "no such folder";
  fs::create_directories(dir_ / "out");
  ASSERT_EQ(Run("fit scene.json --vary kd -q -o out/material.json"), 0) << err_;
  const nlohmann::json json = ParseJsonFile(dir_ / "out/material.json");
  EXPECT_EQ(json["maps"]["kd"], "material.kd.exr");
  EXPECT_TRUE(json["fit"]["usable"].get<bool>());
  for (const char* file : {"material.kd.exr", "material.kd_se.exr", "material.fitted.exr",
                           "material.kd.preview.png"}) {
    EXPECT_TRUE(fs::exists(dir_ / "out" / file)) << file;
  }
  const MaterialMaps maps = ReadMaterialMaps(dir_ / "out/material.json");
  ASSERT_EQ(maps.width, 64);
  size_t fitted = 0;
  double worst = 0.0;
  for (size_t p = 0; p < maps.NumPixels(); ++p) {
    if (!maps.fitted[p]) continue;
    ++fitted;
    for (int c = 0; c < 3; ++c) {
      worst = std::max(worst, std::abs(maps.kd[p][c] - kd_.Pixel(p)[c]) / kd_.Pixel(p)[c]);
    }
  }
  EXPECT_GT(fitted, 1500u);
  // The views and the map are stored as 32-bit floats (relative rounding 6e-8): the fit of such
  // values recovers kd to about that, far from the checker's contrast.
  EXPECT_LT(worst, 1e-5);
  // compare reads the maps: the views are predicted to float rounding.
  ASSERT_EQ(Run("compare --scene scene.json -m out/material.json --metrics metrics.json"), 0)
      << err_;
  EXPECT_LT(ParseJsonFile(dir_ / "metrics.json")["all"]["relative_rms"].get<double>(), 1e-5);
  // And the uniform material cannot: the maps are what compare used.
  nlohmann::json shared = json;
  shared.erase("maps");
  std::ofstream(dir_ / "shared.json") << shared.dump(2);
  ASSERT_EQ(Run("compare --scene scene.json -m shared.json --metrics metrics.json"), 0);
  EXPECT_GT(ParseJsonFile(dir_ / "metrics.json")["all"]["relative_rms"].get<double>(), 0.05);
}

// --vary kd,ks: views rendered from a kd checker and a ks map (one colour, so that whichever
// pixels show their highlight often enough to fit their own ks, the model holds) come back; the
// pixels without come back marked; render and compare read the ks map.
TEST_F(VaryingCliTest, FitsKdAndKsMaps) {
  const Rgb ks{0.5, 0.5, 0.45};
  WriteUniformMap("truth.ks.exr", ks);
  nlohmann::json truth = ParseJsonFile(dir_ / "truth.json");
  truth["maps"]["ks"] = "truth.ks.exr";
  std::ofstream(dir_ / "truth.json") << truth.dump(2);
  ASSERT_EQ(Run("render --scene scene.json -m truth.json --into-scene"), 0) << err_;
  ASSERT_EQ(Run("fit scene.json --vary kd,ks -q -o material.json"), 0) << err_;
  const nlohmann::json json = ParseJsonFile(dir_ / "material.json");
  EXPECT_EQ(json["fit"]["varying"], nlohmann::json({"kd", "ks"}));
  for (const char* file : {"material.ks.exr", "material.ks_se.exr", "material.ks.preview.png"}) {
    EXPECT_TRUE(fs::exists(dir_ / file)) << file;
  }
  const MaterialMaps maps = ReadMaterialMaps(dir_ / "material.json");
  ASSERT_EQ(maps.ks.size(), maps.NumPixels());
  size_t own = 0, kept = 0;
  double worst = 0.0;
  for (size_t p = 0; p < maps.NumPixels(); ++p) {
    if (!(maps.fitted[p] & MaterialMaps::kFittedKd)) continue;
    if (!(maps.fitted[p] & MaterialMaps::kFittedKs)) {
      ++kept;
      continue;
    }
    ++own;
    for (int c = 0; c < 3; ++c) {
      worst = std::max(worst, std::abs(maps.ks[p][c] - ks[c]) / ks[c]);
      worst = std::max(worst, std::abs(maps.kd[p][c] - kd_.Pixel(p)[c]) / kd_.Pixel(p)[c]);
    }
  }
  ExpectRoundTrip(json, "pixels_fitted_ks", own, kept, worst);
  // compare reads the ks map: twice the truth's predicts the views far worse.
  EXPECT_GT(RelativeRmsWithTruthMap("truth.ks.exr", {2 * ks[0], 2 * ks[1], 2 * ks[2]}), 1e-2);
}

// --vary kd,ks,shininess: views rendered from a kd checker, one ks and a shininess map of one
// value, 25 (not material.json's 40: only a render that reads the map gives views of it; one
// value, so that whichever pixels fit their own lobe the model holds) come back to float
// storage; the pixels without keep the shared s and are marked; compare reads the map.
TEST_F(VaryingCliTest, FitsKdKsAndShininessMaps) {
  WriteUniformMap("truth.shininess.exr", {25.0, 25.0, 25.0});
  nlohmann::json truth = ParseJsonFile(dir_ / "truth.json");
  truth["maps"]["shininess"] = "truth.shininess.exr";
  std::ofstream(dir_ / "truth.json") << truth.dump(2);
  ASSERT_EQ(Run("render --scene scene.json -m truth.json --into-scene"), 0) << err_;
  ASSERT_EQ(Run("fit scene.json --vary kd,ks,shininess -q -o material.json"), 0) << err_;
  const nlohmann::json json = ParseJsonFile(dir_ / "material.json");
  EXPECT_EQ(json["fit"]["varying"], nlohmann::json({"kd", "ks", "shininess"}));
  EXPECT_EQ(json["maps"]["shininess"], "material.shininess.exr");
  EXPECT_EQ(json["maps"]["shininess_standard_error"], "material.shininess_se.exr");
  EXPECT_LT(std::abs(json["shininess"].get<double>() - 25.0), 25.0 * 1e-5);
  const MaterialMaps maps = ReadMaterialMaps(dir_ / "material.json");
  ASSERT_EQ(maps.shininess.size(), maps.NumPixels());
  ASSERT_EQ(maps.shininess_standard_error.size(), maps.NumPixels());
  size_t own = 0, kept = 0;
  double worst = 0.0;
  for (size_t p = 0; p < maps.NumPixels(); ++p) {
    if (!(maps.fitted[p] & MaterialMaps::kFittedKd)) continue;
    if (!(maps.fitted[p] & MaterialMaps::kFittedShininess)) {
      ++kept;
      EXPECT_EQ(maps.shininess[p], static_cast<float>(json["shininess"].get<double>())) << p;
      continue;
    }
    ++own;
    EXPECT_TRUE(maps.fitted[p] & MaterialMaps::kFittedKs) << p;
    worst = std::max(worst, std::abs(maps.shininess[p] - 25.0) / 25.0);
    for (int c = 0; c < 3; ++c) {
      worst = std::max(worst, std::abs(maps.kd[p][c] - kd_.Pixel(p)[c]) / kd_.Pixel(p)[c]);
    }
  }
  ExpectRoundTrip(json, "pixels_fitted_shininess", own, kept, worst);
  // compare reads the shininess map: one of twice the truth's predicts the views far worse.
  EXPECT_GT(RelativeRmsWithTruthMap("truth.shininess.exr", {50.0, 50.0, 50.0}), 1e-3);
}

// The lines of `file` that start with `key` and a space, the rest of each.
std::vector<std::string> Lines(const fs::path& file, const std::string& key) {
  std::ifstream in(file);
  std::vector<std::string> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key + " ", 0) == 0) out.push_back(line.substr(key.size() + 1));
  }
  return out;
}

// An 8-bit texture holds the map's sRGB encoding (SrgbEncoded), code for code.
void ExpectTextureOf(const fs::path& png, const std::vector<Rgb>& map) {
  const ImageRgb texture = ReadImage(png);
  ASSERT_EQ(texture.NumPixels(), map.size()) << png;
  size_t differ = 0;
  for (size_t p = 0; p < map.size(); ++p) {
    const Rgb encoded = SrgbEncoded(map[p]);
    for (int c = 0; c < 3; ++c) {
      differ += std::lround(texture.Pixel(p)[c] * 255.0) != std::lround(encoded[c] * 255.0);
    }
  }
  EXPECT_EQ(differ, 0u) << png;
}

// --vary kd,ks --export gltf --export mtl, and phongfit export of the material: the textures are
// the maps' sRGB encoding, every file the glTF, MTL and OBJ name is there; what cannot hold
// textures (the OpenGL snippet, standard output) is refused with nothing written, as is a texture
// that would replace an input.
TEST_F(VaryingCliTest, ExportsTheMapsAsTextures) {
  ASSERT_EQ(Run("render --scene scene.json -m truth.json --into-scene"), 0) << err_;
  ASSERT_EQ(Run("fit scene.json --vary kd,ks -q --export gltf --export mtl -o material.json"), 0)
      << err_;
  const MaterialMaps maps = ReadMaterialMaps(dir_ / "material.json");
  const nlohmann::json gltf = ParseJsonFile(dir_ / "material.gltf");
  ASSERT_EQ(gltf["images"].size(), 2u);
  for (const auto& image : gltf["images"]) {
    EXPECT_TRUE(fs::exists(dir_ / image["uri"].get<std::string>())) << image;
  }
  const nlohmann::json& material = gltf["materials"][0];
  const size_t kd = material["pbrMetallicRoughness"]["baseColorTexture"]["index"];
  const size_t ks =
      material["extensions"]["KHR_materials_specular"]["specularColorTexture"]["index"];
  const auto image_of = [&](size_t texture) {
    return dir_ / gltf["images"][gltf["textures"][texture]["source"].get<size_t>()]["uri"]
                      .get<std::string>();
  };
  ExpectTextureOf(image_of(kd), maps.kd);
  ExpectTextureOf(image_of(ks), maps.ks);
  EXPECT_EQ(gltf["meshes"][0]["primitives"][0]["material"], 0);
  // MTL: the maps and the preview mesh that uses it.
  EXPECT_EQ(Lines(dir_ / "material.mtl", "map_Kd"), std::vector<std::string>{"material.kd.png"});
  EXPECT_EQ(Lines(dir_ / "material.mtl", "map_Ks"), std::vector<std::string>{"material.ks.png"});
  EXPECT_EQ(Lines(dir_ / "material.obj", "mtllib"), std::vector<std::string>{"material.mtl"});
  EXPECT_EQ(Lines(dir_ / "material.obj", "v").size(), 4u);

  // phongfit export reads the maps too.
  ASSERT_EQ(Run("export material.json -f mtl -o exported.mtl -q"), 0) << err_;
  for (const char* file : {"exported.mtl", "exported.obj", "exported.kd.png", "exported.ks.png"}) {
    EXPECT_TRUE(fs::exists(dir_ / file)) << file;
  }
  ExpectTextureOf(dir_ / "exported.kd.png", maps.kd);
  ExpectRefused("export material.json -f gl -o exported.gl.h", "no textures");
  ExpectRefused("export material.json -f gltf", "give -o FILE");
  ExpectRefused("fit scene.json --vary kd --export gl -o other.json", "--export gl");
  // A texture's name is a map the material reads: refused, nothing written.
  fs::copy_file(dir_ / "material.kd.png", dir_ / "own.kd.png");
  nlohmann::json own = ParseJsonFile(dir_ / "material.json");
  own["maps"] = {{"kd", "own.kd.png"}};
  std::ofstream(dir_ / "own.json") << own.dump(2);
  ExpectRefused("export own.json -f gltf -o own.gltf", "refusing to overwrite");
  // A map file that is missing.
  own["maps"] = {{"kd", "gone.kd.exr"}};
  std::ofstream(dir_ / "gone.json") << own.dump(2);
  ExpectRefused("export gone.json -f gltf -o gone.gltf", "gone.kd.exr");
  for (const char* file :
       {"exported.gl.h", "other.json", "other.gl.h", "own.gltf", "gone.gltf", "gone.kd.png"}) {
    EXPECT_FALSE(fs::exists(dir_ / file)) << file;
  }
}

// Several scenes: each one's material.json and maps in --output-dir, a summary row each.
// Several scenes (--output-dir) with `--vary vary`: each scene's material.json and its maps
// (files with `suffixes` after the stem) in out/, the maps of the views' size, and an ok row per
// scene in the summary.
void ExpectBatchWritesEachScenesMaps(VaryingCliTest* test, const std::string& vary,
                                     const std::vector<std::string>& suffixes) {
  ASSERT_EQ(test->Run("render --scene scene.json -m truth.json --into-scene"), 0) << test->err_;
  fs::copy_file(test->dir_ / "scene.json", test->dir_ / "again.json");
  ASSERT_EQ(test->Run("fit scene.json again.json --vary " + vary +
                      " -q --output-dir out --summary summary.csv"),
            0)
      << test->err_;
  for (const char* stem : {"scene", "again"}) {
    const fs::path json = test->dir_ / "out" / (std::string(stem) + ".material.json");
    ASSERT_TRUE(fs::exists(json)) << json;
    for (const std::string& suffix : suffixes) {
      EXPECT_TRUE(fs::exists(test->dir_ / "out" / (std::string(stem) + ".material" + suffix)))
          << suffix;
    }
    const MaterialMaps maps = ReadMaterialMaps(json);
    EXPECT_EQ(maps.width, 64);
  }
  std::ifstream summary(test->dir_ / "summary.csv");
  std::string header, first, second;
  std::getline(summary, header);
  std::getline(summary, first);
  std::getline(summary, second);
  EXPECT_NE(first.find(",ok,"), std::string::npos) << first;
  EXPECT_NE(second.find(",ok,"), std::string::npos) << second;
}

TEST_F(VaryingCliTest, BatchWritesEachScenesMaps) {
  ExpectBatchWritesEachScenesMaps(this, "kd", {".kd.exr"});
}

TEST_F(VaryingCliTest, BatchWritesEachScenesShininessMaps) {
  ExpectBatchWritesEachScenesMaps(this, "kd,ks,shininess",
                                  {".kd.exr", ".ks.exr", ".shininess.exr", ".shininess_se.exr"});
}

TEST_F(VaryingCliTest, BadInputExitsTwoAndWritesNothing) {
  ASSERT_EQ(Run("render --scene scene.json -m truth.json --into-scene"), 0) << err_;
  ExpectRefused("fit scene.json --vary foo -o m.json", "unknown parameter 'foo'");
  ExpectRefused("fit scene.json --vary ks -o m.json", "ks varies only with kd");
  ExpectRefused("fit scene.json --vary kd,shininess -o m.json",
                "shininess varies only with kd and ks");
  ExpectRefused("fit scene.json --vary kd,ks,shininess --shrink 1 -o m.json",
                "with a varying shininess");
  // Standard output cannot hold the maps.
  ExpectRefused("fit scene.json --vary kd", "-o FILE");
  ExpectRefused("fit scene.json --vary kd --loss huber -o m.json", "plain least squares only");
  // An empty list is not a uniform fit, and texture space is a varying fit's.
  ExpectRefused("fit scene.json --vary '' -o m.json", "expected a parameter name");
  ExpectRefused("fit scene.json --map-size 8 -o m.json", "give --vary too");
  ExpectRefused("fit scene.json --vary kd --map-size 16385 -o m.json", "16384");
  // The bundled scene's sphere has no texture coordinates.
  ExpectRefused("fit scene.json --vary kd --map-size 8 -o m.json",
                "texture-space maps (--map-size) need each pixel's texture coordinate");
  EXPECT_EQ(Run("fit " + std::string(PHONGFIT_SOURCE_DIR) +
                "/data/example/scene.json --vary kd -o m.json"),
            2);
  EXPECT_NE(err_.find("lists no images"), std::string::npos) << err_;
  EXPECT_FALSE(fs::exists(dir_ / "m.json"));
  EXPECT_FALSE(fs::exists(dir_ / "m.kd.exr"));

  // Views of two sizes, decoded one per batch (--threads 1): the second size is refused, naming
  // the view, as a load of all views at once refuses it (once this read past the pixel index).
  {
    nlohmann::json scene = ParseJsonFile(dir_ / "scene.json");
    scene["images"].erase("size");
    std::ofstream(dir_ / "sizes.json") << scene.dump(2);
    ImageRgb small_view;
    small_view.Resize(32, 32);
    fs::copy_file(dir_ / "view_3.exr", dir_ / "view_3.keep.exr");
    WriteExr(dir_ / "view_3.exr", small_view);
    EXPECT_EQ(Run("fit sizes.json --vary kd --threads 1 -o sizes.material.json"), 2);
    EXPECT_NE(err_.find("view_3.exr"), std::string::npos) << err_;
    EXPECT_FALSE(fs::exists(dir_ / "sizes.material.json"));
    fs::rename(dir_ / "view_3.keep.exr", dir_ / "view_3.exr");
  }
  // Maps of the wrong size for the views.
  ImageRgb small;
  small.Resize(32, 32);
  WriteExr(dir_ / "small.kd.exr", small);
  nlohmann::json material = ParseJsonFile(dir_ / "truth.json");
  material["maps"]["kd"] = "small.kd.exr";
  std::ofstream(dir_ / "small.json") << material.dump(2);
  ExpectRefused("render --scene scene.json -m small.json -o r.exr", "32×32");
  EXPECT_EQ(Run("compare --scene scene.json -m small.json --metrics c.json"), 2);
  // A ks map of the wrong size, beside a right kd map.
  material["maps"] = {{"kd", "truth.kd.exr"}, {"ks", "small.kd.exr"}};
  std::ofstream(dir_ / "small_ks.json") << material.dump(2);
  ExpectRefused("render --scene scene.json -m small_ks.json -o r.exr", "maps.ks");
  // A shininess map of the wrong size, one that is not there, one that is not one value per
  // pixel, and one that is not a shininess.
  material["maps"] = {{"kd", "truth.kd.exr"}, {"shininess", "small.kd.exr"}};
  std::ofstream(dir_ / "small_s.json") << material.dump(2);
  ExpectRefused("render --scene scene.json -m small_s.json -o r.exr", "maps.shininess");
  ExpectRefused("compare --scene scene.json -m small_s.json --metrics c.json", "32×32");
  material["maps"]["shininess"] = "missing.shininess.exr";
  std::ofstream(dir_ / "missing_s.json") << material.dump(2);
  ExpectRefused("render --scene scene.json -m missing_s.json -o r.exr", "missing.shininess.exr");
  material["maps"]["shininess"] = "truth.kd.exr";  // three different channels
  std::ofstream(dir_ / "rgb_s.json") << material.dump(2);
  ExpectRefused("render --scene scene.json -m rgb_s.json -o r.exr", "one value per pixel");
  ImageRgb zero;
  zero.Resize(64, 64);
  WriteExr(dir_ / "zero.shininess.exr", zero);
  material["maps"]["shininess"] = "zero.shininess.exr";
  std::ofstream(dir_ / "zero_s.json") << material.dump(2);
  ExpectRefused("render --scene scene.json -m zero_s.json -o r.exr", "finite and > 0");
  // A map file that is not there.
  material["maps"]["kd"] = "missing.exr";
  std::ofstream(dir_ / "missing.json") << material.dump(2);
  ExpectRefused("render --scene scene.json -m missing.json -o r.exr", "missing.exr");
  EXPECT_NE(err_.find("maps.kd"), std::string::npos) << err_;
  // An unknown map.
  material["maps"] = {{"kd", "truth.kd.exr"}, {"roughness", "truth.kd.exr"}};
  std::ofstream(dir_ / "unknown.json") << material.dump(2);
  ExpectRefused("render --scene scene.json -m unknown.json -o r.exr", "roughness");
  for (const char* file : {"r_000.exr", "c.json"}) EXPECT_FALSE(fs::exists(dir_ / file)) << file;
}

// --vary kd,ks,shininess --export mtl --export gltf, and phongfit export: MTL's map_Ns is s over
// Ns (16-bit linear), glTF's metallicRoughnessTexture each pixel's roughness from its s (the
// uniform export's conversion) in green, with roughnessFactor 1.
TEST_F(VaryingCliTest, ExportsTheShininessMap) {
  ASSERT_EQ(Run("render --scene scene.json -m truth.json --into-scene"), 0) << err_;
  ASSERT_EQ(Run("fit scene.json --vary kd,ks,shininess -q --export gltf --export mtl -o "
                "material.json"),
            0)
      << err_;
  const MaterialMaps maps = ReadMaterialMaps(dir_ / "material.json");
  ASSERT_EQ(maps.shininess.size(), maps.NumPixels());
  const double largest = *std::max_element(maps.shininess.begin(), maps.shininess.end());
  EXPECT_EQ(Lines(dir_ / "material.mtl", "map_Ns"), std::vector<std::string>{"material.ns.png"});
  const std::vector<std::string> ns = Lines(dir_ / "material.mtl", "Ns");
  ASSERT_EQ(ns.size(), 1u);
  // Ns is the fit's largest s (a double); the map read back holds it as a float.
  EXPECT_LT(std::abs(std::stod(ns[0]) - largest), 1.2e-7 * largest) << ns[0];
  const ImageRgb ns_texture = ReadImage(dir_ / "material.ns.png");
  ASSERT_EQ(ns_texture.NumPixels(), maps.NumPixels());
  double worst = 0.0;
  for (size_t p = 0; p < maps.NumPixels(); ++p) {
    worst = std::max(worst, std::abs(ns_texture.Pixel(p)[0] * largest - maps.shininess[p]));
  }
  EXPECT_LE(worst, 0.5 * largest / 65535.0 * 1.001);  // half a 16-bit step
  const nlohmann::json gltf = ParseJsonFile(dir_ / "material.gltf");
  const nlohmann::json& pbr = gltf["materials"][0]["pbrMetallicRoughness"];
  EXPECT_EQ(pbr["roughnessFactor"], 1.0);
  const size_t texture = pbr["metallicRoughnessTexture"]["index"];
  const std::string uri = gltf["images"][gltf["textures"][texture]["source"].get<size_t>()]["uri"];
  EXPECT_EQ(uri, "material.roughness.png");
  const ImageRgb roughness = ReadImage(dir_ / uri);
  ASSERT_EQ(roughness.NumPixels(), maps.NumPixels());
  size_t differ = 0;
  for (size_t p = 0; p < maps.NumPixels(); ++p) {
    differ += std::lround(roughness.Pixel(p)[1] * 255.0) !=
              std::lround(ShininessToRoughness(maps.shininess[p]) * 255.0);
  }
  EXPECT_EQ(differ, 0u);
  // phongfit export reads the shininess map too.
  ASSERT_EQ(Run("export material.json -f mtl -o exported.mtl -q"), 0) << err_;
  EXPECT_EQ(Lines(dir_ / "exported.mtl", "map_Ns"), std::vector<std::string>{"exported.ns.png"});
  EXPECT_EQ(Bytes("exported.ns.png"), Bytes("material.ns.png"));
}

// --shrink through the binary: 0 writes the very bytes of no --shrink, λ > 0 records its weight
// in material.json, and a value that is no number of samples (negative, nan, inf) or --shrink
// without --vary exits 2 naming the flag, with nothing written. (The prior's maths:
// tests/varying_fit_test.cc.)
TEST_F(VaryingCliTest, ShrinkZeroIsNoShrink) {
  ASSERT_EQ(Run("render --scene scene.json -m truth.json --into-scene"), 0) << err_;
  ASSERT_EQ(Run("fit scene.json --vary kd -q -o a.json --threads 1"), 0) << err_;
  ASSERT_EQ(Run("fit scene.json --vary kd --shrink 0 -q -o b.json --threads 1"), 0) << err_;
  for (const char* map : {".kd.exr", ".kd_se.exr", ".fitted.exr", ".kd.preview.png"}) {
    ASSERT_EQ(Run("render --scene scene.json -m truth.json --into-scene"), 0) << err_;
    const std::string a = Bytes(std::string("a") + map), b = Bytes(std::string("b") + map);
    EXPECT_FALSE(a.empty()) << map;
    EXPECT_TRUE(a == b) << map;
  }
  // material.json likewise, but for the times and the files' names.
  nlohmann::json a = ParseJsonFile(dir_ / "a.json"), b = ParseJsonFile(dir_ / "b.json");
  for (nlohmann::json* json : {&a, &b}) {
    ASSERT_EQ(Run("render --scene scene.json -m truth.json --into-scene"), 0) << err_;
    json->erase("maps");
    (*json)["fit"].erase("seconds");
    (*json)["fit"]["images"].erase("seconds");
  }
  EXPECT_EQ(a, b);
  EXPECT_FALSE(a["fit"].contains("shrinkage"));
}

TEST_F(VaryingCliTest, ShrinkRecordsItsWeight) {
  ASSERT_EQ(Run("render --scene scene.json -m truth.json --into-scene"), 0) << err_;
  ASSERT_EQ(Run("fit scene.json --vary kd,ks --shrink 2.5 -o m.json"), 0) << err_;
  EXPECT_NE(err_.find("shrunk towards the shared material by 2.5 pseudo-samples"),
            std::string::npos)
      << err_;
  const nlohmann::json fit = ParseJsonFile(dir_ / "m.json")["fit"];
  ASSERT_TRUE(fit.contains("shrinkage")) << fit.dump(2);
  EXPECT_EQ(fit["shrinkage"]["weight"].get<double>(), 2.5);
  EXPECT_EQ(fit["shrinkage"]["towards"]["kd"].size(), 3u);
  EXPECT_EQ(fit["shrinkage"]["towards"]["ks"].size(), 3u);
  EXPECT_GE(fit["shrinkage"]["prior_cost"].get<double>(), 0.0);
  EXPECT_GE(fit["cost"].get<double>(), fit["shrinkage"]["cost_without"].get<double>());
}

TEST_F(VaryingCliTest, ShrinkRefusesWhatIsNoNumberOfSamples) {
  ASSERT_EQ(Run("render --scene scene.json -m truth.json --into-scene"), 0) << err_;
  for (const char* bad : {"-1", "nan", "inf", "-inf"}) {
    ASSERT_EQ(Run("render --scene scene.json -m truth.json --into-scene"), 0) << err_;
    EXPECT_EQ(Run(std::string("fit scene.json --vary kd -q -o m.json --shrink ") + bad), 2) << bad;
    EXPECT_NE(err_.find("--shrink"), std::string::npos) << bad << ": " << err_;
    EXPECT_FALSE(fs::exists(dir_ / "m.json")) << bad;
  }
  EXPECT_EQ(Run("fit scene.json -q -o m.json --shrink 1"), 2);
  EXPECT_NE(err_.find("--shrink"), std::string::npos) << err_;
  EXPECT_NE(err_.find("--vary"), std::string::npos) << err_;
  EXPECT_FALSE(fs::exists(dir_ / "m.json"));
}

}  // namespace
}  // namespace phongfit

// Tests of the image commands (cli/render_images.cc, cli/compare_command.cc,
// cli/import_command.cc, fit/fit_scene.cc) through the binary: render views, fit from them with
// the exclusion counts in the output, compare, and the errors a user sees.
#include <ImfFrameBuffer.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "image_bombs.h"
#include "process_util.h"
#include "test_util.h"

namespace {

namespace fs = std::filesystem;

// The exit code of `phongfit args`; what it printed is in last_err.
std::string last_err;
int ExitCodeOf(const std::string& args) {
  const phongfit::testing::RunResult run =
      phongfit::testing::RunPhongfitShell(fs::current_path(), args);
  last_err = run.err;
  return run.exit_code;
}

nlohmann::json ReadJson(const fs::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

class ImageCommandsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // One folder a test: ctest runs the tests of this file in parallel processes.
    dir_ = fs::temp_directory_path() /
           (std::string("phongfit_image_commands_test_") +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // The repository's synthetic set, its views rendered afresh into the temporary directory.
    const fs::path data = fs::path(PHONGFIT_SOURCE_DIR) / "data";
    fs::copy_file(data / "images" / "scene.json", dir_ / "scene.json");
    material_ = (data / "example" / "material.json").string();
  }
  fs::path dir_;
  std::string material_;
};

TEST_F(ImageCommandsTest, RenderFitCompare) {
  const std::string scene = (dir_ / "scene.json").string();
  ASSERT_EQ(ExitCodeOf("render --scene " + scene + " -m " + material_ + " --into-scene"), 0);
  EXPECT_TRUE(fs::exists(dir_ / "view_0.exr"));
  EXPECT_TRUE(fs::exists(dir_ / "view_5.png"));
  ASSERT_EQ(ExitCodeOf("render --scene " + scene + " -m " + material_ + " -o " +
                       (dir_ / "out.png").string()),
            0);
  EXPECT_TRUE(fs::exists(dir_ / "out_000.png"));
  EXPECT_TRUE(fs::exists(dir_ / "out_005.png"));
  EXPECT_FALSE(fs::exists(dir_ / "out_006.png"));

  const fs::path fit = dir_ / "fit.json";
  ASSERT_EQ(ExitCodeOf("fit " + scene + " -q -o " + fit.string()), 0);
  const nlohmann::json result = ReadJson(fit);
  const nlohmann::json& images = result["fit"]["images"];
  EXPECT_EQ(images["views"], 6);
  EXPECT_EQ(images["samples"], result["fit"]["samples"]);
  EXPECT_EQ(images["saturated"], 0);
  EXPECT_EQ(images["per_view"].size(), 6u);
  EXPECT_NEAR(result["shininess"].get<double>(), 40.0, 0.4);

  const fs::path metrics = dir_ / "metrics.json";
  ASSERT_EQ(ExitCodeOf("compare --scene " + scene + " -m " + fit.string() + " -o " +
                       (dir_ / "cmp.png").string() + " --metrics " + metrics.string()),
            0);
  // Named after the views' files (view_0.png … view_5.png), not numbered anew.
  EXPECT_TRUE(fs::exists(dir_ / "cmp_view_0.png"));
  EXPECT_TRUE(fs::exists(dir_ / "cmp_view_5.png"));
  EXPECT_FALSE(fs::exists(dir_ / "cmp_000.png"));
  const nlohmann::json m = ReadJson(metrics);
  EXPECT_LT(m["all"]["relative_rms"].get<double>(), 0.01);
  // The metrics go to standard output only where nothing else is asked for.
  const std::string compare = "compare --scene " + scene + " -m " + fit.string();
  const phongfit::testing::RunResult pictures =
      phongfit::testing::RunPhongfitShell(dir_, compare + " -o " + (dir_ / "cmp.png").string());
  EXPECT_EQ(pictures.exit_code, 0) << pictures.err;
  EXPECT_EQ(pictures.out, "");
  const phongfit::testing::RunResult alone = phongfit::testing::RunPhongfitShell(dir_, compare);
  EXPECT_EQ(alone.exit_code, 0) << alone.err;
  EXPECT_LT(nlohmann::json::parse(alone.out)["all"]["relative_rms"].get<double>(), 0.01);
}

TEST_F(ImageCommandsTest, UserErrorsExitWithTwo) {
  const std::string scene = (dir_ / "scene.json").string();
  // The views do not exist yet: fitting names a missing file.
  EXPECT_EQ(ExitCodeOf("fit " + scene + " -q -o " + (dir_ / "fit.json").string()), 2);
  EXPECT_FALSE(fs::exists(dir_ / "fit.json"));
  EXPECT_EQ(ExitCodeOf("render --scene " + scene + " -m " + material_),
            2);  // neither -o nor --into-scene
  EXPECT_EQ(ExitCodeOf("import diligent " + dir_.string() + " -o " + (dir_ / "s.json").string()),
            2);
}

TEST_F(ImageCommandsTest, ImportTakesTheDataSetsNormalsAndAsksForASphere) {
  // A DiLiGenT folder without normals: the import refuses to guess a sphere, and makes one only
  // when asked (the views need not exist to import).
  const fs::path folder = dir_ / "no_normals";
  phongfit::testing::WriteDiligentFolder(
      folder, [](int row, int col) { return std::hypot(row - 31.5, col - 31.5) <= 25.0; });
  const fs::path scene = dir_ / "imported.json";
  EXPECT_EQ(ExitCodeOf("import diligent " + folder.string() + " -o " + scene.string()), 2);
  EXPECT_FALSE(fs::exists(scene));
  // The importer names its option; the command line says which flag sets it.
  EXPECT_NE(last_err.find("pass --geometry sphere"), std::string::npos) << last_err;
  EXPECT_EQ(last_err.find("DiligentImportOptions"), std::string::npos) << last_err;
  ASSERT_EQ(
      ExitCodeOf("import diligent " + folder.string() + " --geometry sphere -o " + scene.string()),
      0);
  EXPECT_TRUE(ReadJson(scene)["images"]["geometry"].contains("sphere"));

  const fs::path ball = fs::path(PHONGFIT_SOURCE_DIR "/../shared/data/diligent-ball");
  if (!fs::exists(ball / "normal_gt.txt")) {
    GTEST_SKIP() << "DiLiGenT ball data not found at " << ball.string()
                 << " (see /work/shared/data/diligent-ball/README.md)";
  }
  ASSERT_EQ(ExitCodeOf("import diligent " + ball.string() + " -o " + scene.string()), 0);
  const nlohmann::json geometry = ReadJson(scene)["images"]["geometry"];
  EXPECT_EQ(geometry["maps"]["normal"], "imported.normals.exr") << geometry;
  EXPECT_TRUE(fs::exists(dir_ / "imported.normals.exr"));
}

// The bombs of issue 12: a few hundred bytes whose headers claim 15000² (OpenEXR), 10000² and
// 20000² (PNG) pixels. Under a 1 GiB address-space limit each is refused at its header with exit 2,
// naming the file and its size; with --max-pixels raised past it, the allocation that then fails
// is still exit 2 ("out of memory"), never 3.
TEST_F(ImageCommandsTest, ImagesThatWouldExhaustMemoryAreRefusedAtTheirHeader) {
  using phongfit::testing::RunPhongfit;
  phongfit::testing::WriteExrHeader(dir_ / "bomb.exr", 15000, 15000);
  phongfit::testing::WriteBytes(dir_ / "bomb10k.png", phongfit::testing::PngHeader(10000, 10000));
  phongfit::testing::WriteBytes(dir_ / "bomb20k.png", phongfit::testing::PngHeader(20000, 20000));
  nlohmann::json scene = ReadJson(dir_ / "scene.json");
  scene["images"].erase("size");
  phongfit::testing::RunOptions limited;
  limited.memory_limit_mb = 1024;
  for (const std::string name : {"bomb.exr", "bomb10k.png", "bomb20k.png"}) {
    scene["images"]["views"] = {{{"file", name}, {"light", 0}}};
    const fs::path scene_file = dir_ / (name + ".json");
    std::ofstream(scene_file) << scene.dump();
    const std::string size = name == "bomb.exr"           ? "15000x15000"
                             : name.substr(4, 3) == "10k" ? "10000x10000"
                                                          : "20000x20000";
    for (const char* command : {"fit", "check"}) {
      const phongfit::testing::RunResult r =
          RunPhongfit({command, scene_file.string(), "-q"}, limited);
      EXPECT_EQ(r.exit_code, 2) << command << " " << name << ": " << r.err;
      EXPECT_NE(r.err.find((dir_ / name).string() + ": the image is " + size + " pixels"),
                std::string::npos)
          << r.err;
      EXPECT_NE(r.err.find("(raise --max-pixels if"), std::string::npos) << r.err;
    }
    // Past the limit, the allocation itself fails: exit 2, out of memory. Checked where the
    // allocator is the program's own: AddressSanitizer's reports a failed allocation of this
    // size and aborts even with allocator_may_return_null (seen in .ci/sanitize: "allocator is
    // out of memory trying to allocate 0x141dd7600 bytes"), so std::bad_alloc never reaches
    // main(). The header refusals above are checked in every build.
    if (phongfit::testing::kAddressSanitizer) continue;
    const phongfit::testing::RunResult raised =
        RunPhongfit({"check", scene_file.string(), "--max-pixels", "1000000000"}, limited);
    EXPECT_EQ(raised.exit_code, 2) << name << ": " << raised.err;
    EXPECT_EQ(raised.err.find("internal error"), std::string::npos) << raised.err;
  }
}

// A size × size OpenEXR image of one value in every channel, NaN included (WriteExr would write
// a NaN as 0: the tool never writes one, but a material's maps may come from anywhere).
void WriteUniformExr(const fs::path& path, int size, float value) {
  std::vector<float> rgb(3 * static_cast<size_t>(size) * size, value);
  Imf::Header header(size, size);
  const char* names[] = {"R", "G", "B"};
  for (const char* name : names) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
  Imf::OutputFile file(path.c_str(), header);
  Imf::FrameBuffer frame_buffer;
  for (int c = 0; c < 3; ++c) {
    frame_buffer.insert(names[c], Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(rgb.data() + c),
                                             3 * sizeof(float), 3 * sizeof(float) * size));
  }
  file.setFrameBuffer(frame_buffer);
  file.writePixels(size);
}

// check -m reads the material's maps as render does (issue 31, item 14: it said "ok" for every
// broken-map material): a missing map file, a NaN in a map and maps of another size than the
// views are errors, exit 2, each named as render names it; good maps pass.
TEST_F(ImageCommandsTest, CheckReadsTheMaterialsMapsAsRenderDoes) {
  const std::string scene = (dir_ / "scene.json").string();
  ASSERT_EQ(ExitCodeOf("render --scene " + scene + " -m " + material_ + " --into-scene"), 0);
  struct Case {
    std::string name;  // the map is <name>.kd.exr, not written where size is 0
    int size;
    float value;
    std::string error;  // what the error says; "" for good maps
  };
  const std::vector<Case> cases = {
      {"missing", 0, 0.0f, "missing.kd.exr"},
      {"nan", 64, std::numeric_limits<float>::quiet_NaN(), "a reflectance must be finite"},
      {"small", 32, 0.5f, "the maps are 32×32 pixels, but " + scene + "'s views are 64×64"},
      {"good", 64, 0.5f, ""}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    nlohmann::json material = ReadJson(material_);
    material["maps"] = {{"kd", c.name + ".kd.exr"}};
    const fs::path material_file = dir_ / (c.name + ".json");
    std::ofstream(material_file) << material.dump();
    if (c.size > 0) WriteUniformExr(dir_ / (c.name + ".kd.exr"), c.size, c.value);
    const std::string check = "check -q " + scene + " -m " + material_file.string();
    const std::string render = "render --scene " + scene + " -m " + material_file.string() +
                               " -o " + (dir_ / (c.name + "_out.exr")).string();
    if (c.error.empty()) {
      EXPECT_EQ(ExitCodeOf(check), 0) << last_err;
      EXPECT_EQ(ExitCodeOf(render), 0) << last_err;
      continue;
    }
    EXPECT_EQ(ExitCodeOf(check), 2) << last_err;
    EXPECT_NE(last_err.find(c.error), std::string::npos) << last_err;
    const std::string check_error = last_err;
    EXPECT_EQ(ExitCodeOf(render), 2) << last_err;
    EXPECT_EQ(last_err, check_error);  // the same error, by the same code
  }
}

// A prediction beyond a float's range is refused, naming the view and the value, rather than
// written to OpenEXR as 0 (issue 31, item 15: a light of 1e40 rendered 1909 of 2502 lit pixels
// black, exit 0); nothing is written.
TEST_F(ImageCommandsTest, RenderRefusesValuesBeyondAFloatsRange) {
  nlohmann::json scene = ReadJson(dir_ / "scene.json");
  scene["lights"][0]["diffuse"] = {1e40, 1e40, 1e40};
  const fs::path scene_file = dir_ / "bright.json";
  std::ofstream(scene_file) << scene.dump();
  EXPECT_EQ(ExitCodeOf("render --scene " + scene_file.string() + " -m " + material_ + " -o " +
                       (dir_ / "out.exr").string()),
            2)
      << last_err;
  EXPECT_NE(last_err.find("view_0.exr: pixel ("), std::string::npos) << last_err;
  EXPECT_NE(last_err.find("e+"), std::string::npos) << last_err;  // the value, briefly
  EXPECT_NE(last_err.find("beyond the range of a float"), std::string::npos) << last_err;
  for (const char* name : {"out_000.exr", "out_001.exr"}) EXPECT_FALSE(fs::exists(dir_ / name));
}

// An OpenEXR view with 10,000 channels and none of R, G, B or Y is refused in a line a person
// reads: the first channels named and how many more (issue 31, item 20: the error listed all
// 10,000, 69 KB).
TEST_F(ImageCommandsTest, ManyChannelsAreListedBriefly) {
  Imf::Header header(1, 1);
  for (int c = 0; c < 10000; ++c) {
    header.channels().insert("c" + std::to_string(c), Imf::Channel(Imf::FLOAT));
  }
  { Imf::OutputFile file((dir_ / "wide.exr").c_str(), header); }  // the header is what is read
  nlohmann::json scene = ReadJson(dir_ / "scene.json");
  scene["images"]["size"] = {1, 1};
  scene["images"]["views"] = {{{"file", "wide.exr"}, {"light", 0}}};
  std::ofstream(dir_ / "wide.json") << scene.dump();
  EXPECT_EQ(ExitCodeOf("check -q " + (dir_ / "wide.json").string()), 2) << last_err;
  EXPECT_NE(
      last_err.find("wide.exr: an OpenEXR image needs channels R, G, B or Y (has 10000: c0, "),
      std::string::npos)
      << last_err.substr(0, 500);
  EXPECT_NE(last_err.find(", … and 9992 more)"), std::string::npos) << last_err.substr(0, 500);
  EXPECT_LT(last_err.size(), 1000u) << last_err.substr(0, 500);
}

}  // namespace

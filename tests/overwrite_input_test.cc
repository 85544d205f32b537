// No command writes over one of its inputs (src/file_util.h: NoteInput, CheckNotAnInput), through
// the binary: for every command, an output named like an input (under another spelling, through a
// hard link, or by a name the command derives: fit --export, render's and compare's numbered
// pictures, import's scene) is refused with exit 2, the message names the output and the input,
// every file in the folder is unchanged byte for byte and none is added.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "process_util.h"
#include "test_util.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;
using testing::RunPhongfit;
using testing::RunResult;
using testing::ScratchDir;

const fs::path kData = fs::path(PHONGFIT_SOURCE_DIR) / "data";

std::string ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// A folder with the repository's image scene (views view_0.exr … view_5.png), its view 3 renamed
// v_003.png (the name render and compare derive for view 3 of `-o v.png`), the example material
// and scene, and samples for the example scene.
class OverwriteInputTest : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::copy(kData / "images", dir_.path() / "images");
    fs::rename(dir_ / "images/view_3.png", dir_ / "images/v_003.png");
    std::string scene = ReadBytes(dir_ / "images/scene.json");
    scene.replace(scene.find("view_3.png"), 10, "v_003.png");
    std::ofstream(dir_ / "images/scene.json") << scene;
    fs::copy_file(kData / "example/material.json", dir_ / "material.json");
    fs::copy_file(kData / "example/scene.json", dir_ / "scene.json");
    const RunResult synth = RunPhongfit({"synth", "--scene", "scene.json", "-m", "material.json",
                                         "-n", "2000", "-o", "samples.csv"},
                                        {dir_.path()});
    ASSERT_EQ(synth.exit_code, 0) << synth.err;
  }

  // Runs `args` in the folder and expects the refusal: exit 2, a message naming `output` and
  // `input`, and the folder exactly as it was.
  void ExpectRefused(const std::vector<std::string>& args, const std::string& output,
                     const std::string& input) {
    ExpectRefusedSaying(args, output + ": refusing to overwrite the input file " + input);
  }
  // Exit 2, `message` on standard error, the folder exactly as it was.
  void ExpectRefusedSaying(const std::vector<std::string>& args, const std::string& message) {
    std::string command;
    for (const std::string& a : args) command += " " + a;
    SCOPED_TRACE(command);
    const auto before = testing::SnapshotFiles(dir_.path());
    const RunResult r = RunPhongfit(args, {dir_.path()});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << r.err;
    const auto after = testing::SnapshotFiles(dir_.path());
    EXPECT_EQ(after.size(), before.size()) << "files were added";
    for (const auto& [name, bytes] : before) {
      EXPECT_TRUE(after.count(name) && after.at(name) == bytes) << name << " changed";
    }
  }

  ScratchDir dir_;
};

TEST_F(OverwriteInputTest, Fit) {
  // The name derived by --export is the scene (a scene named in.gltf).
  fs::copy_file(dir_ / "scene.json", dir_ / "in.gltf");
  ExpectRefused({"fit", "in.gltf", "--samples", "samples.csv", "-o", "in.json", "--export", "gltf"},
                "in.gltf", "in.gltf");
  // A view, spelt through a folder that climbs back, and one through a hard link.
  ExpectRefused({"fit", "images/scene.json", "-o", "./images/../images/view_0.exr"},
                "./images/../images/view_0.exr", "images/view_0.exr");
  fs::create_hard_link(dir_ / "images/view_4.png", dir_ / "hard.png");
  ExpectRefused({"fit", "images/scene.json", "-o", "hard.png"}, "hard.png", "images/view_4.png");
  ExpectRefused({"fit", "scene.json", "--samples", "samples.csv", "--truth", "material.json", "-o",
                 "./material.json"},
                "./material.json", "material.json");
}

TEST_F(OverwriteInputTest, FitSeveralScenes) {
  fs::copy_file(dir_ / "scene.json", dir_ / "b.json");
  ExpectRefused({"fit", "scene.json", "b.json", "--output-dir", "out", "--summary", "./b.json"},
                "./b.json", "b.json");
}

TEST_F(OverwriteInputTest, RenderNumberedViews) {
  // -o v.png writes v_000.png … v_005.png: v_003.png is the scene's view 3. Nothing is written,
  // not even the views before it.
  ExpectRefused(
      {"render", "--scene", "images/scene.json", "-m", "material.json", "-o", "images/v.png"},
      "images/v_003.png", "images/v_003.png");
  ExpectRefused({"render", "--scene", "scene.json", "-m", "material.json", "--samples",
                 "samples.csv", "-o", "sub/../samples.csv"},
                "sub/../samples.csv", "samples.csv");
}

TEST_F(OverwriteInputTest, Compare) {
  ExpectRefused({"compare", "--scene", "images/scene.json", "-m", "material.json", "--metrics",
                 "images/view_0.exr"},
                "images/view_0.exr", "images/view_0.exr");
  // -o v.png names view 0's picture (view_0.exr) v_view_0.png: here view 4's file.
  fs::rename(dir_ / "images/view_4.png", dir_ / "images/v_view_0.png");
  std::string scene = ReadBytes(dir_ / "images/scene.json");
  scene.replace(scene.find("view_4.png"), 10, "v_view_0.png");
  std::ofstream(dir_ / "images/scene.json") << scene;
  ExpectRefused({"compare", "--scene", "images/scene.json", "-m", "material.json", "-o",
                 "images/v.png", "--metrics", "metrics.json"},
                "images/v_view_0.png", "images/v_view_0.png");
}

TEST_F(OverwriteInputTest, ImportDiligent) {
  testing::WriteDiligentFolder(dir_ / "d", [](int row, int col) {
    return (row - 31.5) * (row - 31.5) + (col - 31.5) * (col - 31.5) <= 25.0 * 25.0;
  });
  std::ofstream(dir_ / "d/normal_gt.txt") << "32 32 0 0 1\n";
  std::ofstream(dir_ / "d/001.png") << "a photograph";
  for (const std::string& victim :
       {"mask.png", "filenames.txt", "light_intensities.txt", "001.png"}) {
    ExpectRefused({"import", "diligent", "d", "-o", "d/" + victim}, "d/" + victim, "d/" + victim);
  }
}

TEST_F(OverwriteInputTest, ExportAndSynth) {
  ExpectRefused({"export", "material.json", "-f", "mtl", "-o", "./material.json"},
                "./material.json", "material.json");
  fs::create_hard_link(dir_ / "scene.json", dir_ / "hard.json");
  ExpectRefused({"synth", "--scene", "scene.json", "-m", "material.json", "-o", "hard.json"},
                "hard.json", "scene.json");
}

// Nor does one output of a run replace another (the second replaced the first, exit 0): refused
// naming both and the file, nothing written. A material with maps for export, first.
TEST_F(OverwriteInputTest, TwoOutputsOfOneRunAreNeverOneFile) {
  ExpectRefusedSaying(
      {"fit", "scene.json", "--samples", "samples.csv", "-q", "-o", "x.mtl", "--export", "mtl"},
      "x.mtl: the mtl export (--export mtl) would replace the material (-o), "
      "written to x.mtl by this run: give the outputs different names");
  ExpectRefusedSaying(
      {"fit", "images/scene.json", "--vary", "kd", "-q", "-o", "vm.obj", "--export", "mtl"},
      "vm.obj: the preview mesh of the mtl export (--export mtl) would replace "
      "the material (-o), written to vm.obj by this run");
  ExpectRefusedSaying({"compare", "--scene", "images/scene.json", "-m", "material.json", "-q", "-o",
                       "cmp.png", "--metrics", "./cmp_view_0.png"},
                      "./cmp_view_0.png: the metrics (--metrics) would replace the picture of "
                      "view 0 (-o), written to cmp_view_0.png by this run");
  const RunResult vary = RunPhongfit(
      {"fit", "images/scene.json", "--vary", "kd", "-q", "-o", "vm.json"}, {dir_.path()});
  ASSERT_LE(vary.exit_code, 1) << vary.err;
  ExpectRefusedSaying({"export", "vm.json", "-f", "mtl", "-o", "out.obj"},
                      "out.obj: the export (-o) would replace the preview mesh of the export "
                      "(-o), written to out.obj by this run");
}

TEST_F(OverwriteInputTest, AnOutputThatIsNoInputIsWritten) {
  // The check refuses inputs only: a new output is written beside them, and render --into-scene
  // replaces the views it is asked to replace.
  const RunResult r =
      RunPhongfit({"fit", "images/scene.json", "-q", "-o", "images/fit.json", "--export", "mtl"},
                  {dir_.path()});
  EXPECT_LE(r.exit_code, 1) << r.err;
  EXPECT_TRUE(fs::exists(dir_ / "images/fit.json"));
  EXPECT_TRUE(fs::exists(dir_ / "images/fit.mtl"));
  const RunResult render =
      RunPhongfit({"render", "--scene", "images/scene.json", "-m", "material.json", "--into-scene"},
                  {dir_.path()});
  EXPECT_EQ(render.exit_code, 0) << render.err;
}

}  // namespace
}  // namespace phongfit

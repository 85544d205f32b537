// `phongfit export` (cli/export_command.cc), run as the real binary.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "file_util.h"
#include "phongfit/core/export.h"
#include "phongfit/core/material_io.h"
#include "process_util.h"
#include "test_util.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;
using testing::RunPhongfitShell;
using testing::ScratchDir;

void WriteMaterial(const fs::path& path, const Material& m) {
  std::ofstream(path) << MaterialToJson(m).dump(2);
}

// The text after the first line (which names the program's version).
std::string Body(const std::string& text) { return text.substr(text.find('\n') + 1); }

TEST(ExportCommand, WritesWhatTheLibraryExports) {
  ScratchDir dir;
  const Material m = testing::MakeMaterial(2500.0);
  WriteMaterial(dir / "m.json", m);
  ExportOptions options;
  options.name = "steel";
  for (ExportFormat format : {ExportFormat::kMtl, ExportFormat::kGl}) {
    const std::string f(ToString(format));
    const auto run =
        RunPhongfitShell(dir.path(), "export m.json --name steel -f " + f + " -o m." + f);
    ASSERT_EQ(run.exit_code, 0) << run.err;
    const ExportResult expected = ExportMaterial(m, format, options);
    EXPECT_EQ(Body(ReadTextFile(dir / ("m." + f))), Body(expected.text)) << f;
    // Each warning on stderr, naming the input and the format.
    ASSERT_FALSE(expected.warnings.empty());
    for (const std::string& w : expected.warnings) {
      EXPECT_NE(run.err.find("phongfit: warning: m.json: " + f + ": " + w), std::string::npos)
          << run.err;
    }
  }
}

// Issue 28, item 5: a material whose fit is not usable is exported as asked, with a warning that
// names the reason (measured before: nothing but the format's warnings).
TEST(ExportCommand, SaysWhenTheFitIsNotUsable) {
  ScratchDir dir;
  const std::string scene = PHONGFIT_SOURCE_DIR "/data/example/scene.json";
  auto run = RunPhongfitShell(dir.path(), "synth --scene " + scene +
                                              " -m " PHONGFIT_SOURCE_DIR
                                              "/data/example/material.json -n 2000 -o s.csv");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  run = RunPhongfitShell(dir.path(),
                         "fit " + scene + " --samples s.csv --fix a=0 -o unusable.json -q");
  ASSERT_EQ(run.exit_code, 1) << run.err;
  run = RunPhongfitShell(dir.path(), "fit " + scene + " --samples s.csv -o usable.json -q");
  ASSERT_EQ(run.exit_code, 0) << run.err;

  run = RunPhongfitShell(dir.path(), "export unusable.json -f mtl -o unusable.mtl");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(fs::exists(dir / "unusable.mtl"));
  EXPECT_NE(run.err.find("phongfit: warning: unusable.json: the fit that made this material is "
                         "not usable (no scale is pinned"),
            std::string::npos)
      << run.err;
  run = RunPhongfitShell(dir.path(), "export usable.json -f mtl -o usable.mtl");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(run.err.find("not usable"), std::string::npos) << run.err;
  // A material written by hand has no fit to judge.
  WriteMaterial(dir / "m.json", testing::MakeMaterial(40.0));
  run = RunPhongfitShell(dir.path(), "export m.json -f mtl -o m.mtl");
  EXPECT_EQ(run.err.find("not usable"), std::string::npos) << run.err;
}

TEST(ExportCommand, StandardOutputByDefaultAndQuiet) {
  ScratchDir dir;
  WriteMaterial(dir / "m.json", testing::MakeMaterial(40.0));
  const auto run = RunPhongfitShell(dir.path(), "export m.json --format gltf -q");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(run.err, "");
  const nlohmann::json gltf = nlohmann::json::parse(run.out);
  EXPECT_EQ(gltf["materials"][0]["name"], "phongfit");
  EXPECT_DOUBLE_EQ(gltf["materials"][0]["pbrMetallicRoughness"]["roughnessFactor"].get<double>(),
                   ShininessToRoughness(40.0));
}

TEST(ExportCommand, BadInputExitsWithTwo) {
  ScratchDir dir;
  WriteMaterial(dir / "m.json", testing::MakeMaterial(40.0));
  auto run = RunPhongfitShell(dir.path(), "export m.json --name 'two words' -o m.mtl");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--name 'two words'"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir / "m.mtl"));

  run = RunPhongfitShell(dir.path(), "export m.json -o m.json");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("refusing to overwrite the input"), std::string::npos) << run.err;

  run = RunPhongfitShell(dir.path(), "export m.json --format obj");
  EXPECT_EQ(run.exit_code, 2);

  std::ofstream(dir / "bad.json") << R"({"kd": [0.5, -1, 0.5]})";
  run = RunPhongfitShell(dir.path(), "export bad.json");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("bad.json"), std::string::npos) << run.err;
}

}  // namespace
}  // namespace phongfit

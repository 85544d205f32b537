// `phongfit fit` over several scenes (cli/fit_batch.cc) and `fit --export`, run as the real
// binary.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "phongfit/core/material_io.h"
#include "phongfit/core/samples.h"
#include "phongfit/core/scene.h"
#include "phongfit/core/synth.h"
#include "process_util.h"
#include "test_util.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;
using testing::RunPhongfitShell;
using testing::ScratchDir;

// Writes <dir>/<name>.json naming <name>.csv, with noise-free samples of a material of the given
// shininess: a scene the fit recovers exactly.
void WriteScene(const fs::path& dir, const std::string& name, double shininess) {
  Scene scene = testing::SphereScene({testing::PointLight(2, 3, 4), testing::PointLight(-4, 1, 6)});
  scene.file = dir / (name + ".json");
  scene.samples = dir / (name + ".csv");
  SynthOptions options;
  options.num_samples = 800;
  options.seed = static_cast<uint64_t>(shininess);
  WriteSamplesCsv(*scene.samples, Synthesize(scene, testing::MakeMaterial(shininess), options));
  std::ofstream(scene.file) << SceneToJson(scene).dump(2);
}

void WriteText(const fs::path& path, const std::string& text) { std::ofstream(path) << text; }

nlohmann::json ReadJson(const fs::path& path) { return nlohmann::json::parse(ReadTextFile(path)); }

// The summary's rows as cells, without the header (no cell in these tests holds a comma).
std::vector<std::vector<std::string>> CsvRows(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream lines(text);
  std::string line;
  std::getline(lines, line);  // header
  while (std::getline(lines, line)) {
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream in(line);
    while (std::getline(in, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.push_back("");
    rows.push_back(cells);
  }
  return rows;
}

// A fit's output without what depends on the machine: the time and the thread count.
nlohmann::json WithoutTiming(nlohmann::json fit_json) {
  fit_json["fit"].erase("seconds");
  fit_json["fit"]["options"].erase("threads");
  return fit_json;
}

TEST(FitBatch, FitsEachSceneAndReportsTheWorstExitCode) {
  ScratchDir dir;
  WriteScene(dir.path(), "dull", 8.0);
  WriteScene(dir.path(), "shiny", 120.0);
  WriteText(dir / "broken.json", R"({"lights": 3})");
  const auto run = RunPhongfitShell(
      dir.path(),
      "fit shiny.json broken.json dull.json --output-dir out --summary out/summary.csv");
  EXPECT_EQ(run.exit_code, 2) << run.err;  // bad input in one scene
  EXPECT_TRUE(fs::exists(dir / "out/shiny.material.json"));
  EXPECT_TRUE(fs::exists(dir / "out/dull.material.json"));
  EXPECT_FALSE(fs::exists(dir / "out/broken.material.json"));
  EXPECT_NE(run.err.find("phongfit: error: broken.json: lights:"), std::string::npos) << run.err;
  EXPECT_EQ(run.err.find('\r'), std::string::npos) << "no progress bar when stderr is a file";
  EXPECT_NE(run.err.find("3 scenes, 1 failed"), std::string::npos) << run.err;

  // One row per scene, in the order given, whatever order they finished in.
  const auto rows = CsvRows(ReadTextFile(dir / "out/summary.csv"));
  ASSERT_EQ(rows.size(), 3u);
  for (const auto& row : rows) ASSERT_EQ(row.size(), 26u);
  EXPECT_EQ(rows[0][0], "shiny.json");
  EXPECT_EQ(rows[0][2], "ok");
  EXPECT_EQ(rows[0][3], "0");
  EXPECT_EQ(rows[0][4], "800");                      // samples
  EXPECT_NEAR(std::stod(rows[0][21]), 120.0, 1e-6);  // shininess
  EXPECT_EQ(rows[1][0], "broken.json");
  EXPECT_EQ(rows[1][2], "bad input");
  EXPECT_EQ(rows[1][3], "2");
  EXPECT_EQ(rows[1][4], "");
  EXPECT_NE(rows[1][25].find("lights: expected an array"), std::string::npos);
  EXPECT_EQ(rows[2][0], "dull.json");
  EXPECT_NEAR(std::stod(rows[2][21]), 8.0, 1e-6);
}

TEST(FitBatch, ResultsAreThoseOfSingleFits) {
  ScratchDir dir;
  for (double s : {5.0, 40.0, 300.0}) WriteScene(dir.path(), "s" + std::to_string(int(s)), s);
  // Two scenes at once with one thread each, against one scene alone with three threads.
  const auto batch = RunPhongfitShell(
      dir.path(), "fit s5.json s40.json s300.json --output-dir out --jobs 2 --threads 2 --quiet");
  ASSERT_EQ(batch.exit_code, 0) << batch.err;
  EXPECT_EQ(batch.err, "");  // --quiet and every fit usable
  for (const char* name : {"s5", "s40", "s300"}) {
    const auto single = RunPhongfitShell(dir.path(), std::string("fit ") + name + ".json -o " +
                                                         name + ".single.json --threads 3 -q");
    ASSERT_EQ(single.exit_code, 0) << single.err;
    const nlohmann::json a = ReadJson(dir / (std::string(name) + ".single.json"));
    const nlohmann::json b = ReadJson(dir / "out" / (std::string(name) + ".material.json"));
    EXPECT_EQ(WithoutTiming(a), WithoutTiming(b)) << name;  // to the last bit
    EXPECT_EQ(b["fit"]["options"]["threads"], 1);
  }
}

// One scene through the batch path writes what the single path writes (cli/fit_output.cc serves
// both): an image scene's statistics and its export, and an unusable fit's reasons in flags.
TEST(FitBatch, ABatchOfOneWritesWhatTheSingleFitWrites) {
  ScratchDir dir;
  for (const fs::directory_entry& entry :
       fs::directory_iterator(fs::path(PHONGFIT_SOURCE_DIR) / "data" / "images")) {
    fs::copy_file(entry.path(), dir / entry.path().filename().string());
  }
  auto without_timing = [](nlohmann::json json) {
    json["fit"]["images"].erase("seconds");
    return WithoutTiming(json);
  };
  const auto single = RunPhongfitShell(dir.path(), "fit scene.json -o one.json --export mtl -q");
  ASSERT_EQ(single.exit_code, 0) << single.err;
  const auto batch =
      RunPhongfitShell(dir.path(), "fit scene.json --output-dir out --export mtl -q");
  ASSERT_EQ(batch.exit_code, 0) << batch.err;
  const nlohmann::json one = ReadJson(dir / "one.json");
  ASSERT_TRUE(one["fit"].contains("images"));
  EXPECT_EQ(without_timing(one), without_timing(ReadJson(dir / "out/scene.material.json")));
  EXPECT_EQ(ReadTextFile(dir / "one.mtl"), ReadTextFile(dir / "out/scene.material.mtl"));

  // a = 0 alone pins no scale: not usable, the same file and the same reason either way.
  WriteScene(dir.path(), "a0", 40.0);
  const auto unusable_single = RunPhongfitShell(dir.path(), "fit a0.json --fix a=0 -o a0.out.json");
  const auto unusable_batch =
      RunPhongfitShell(dir.path(), "fit a0.json --fix a=0 --output-dir out -q");
  ASSERT_EQ(unusable_single.exit_code, 1) << unusable_single.err;
  ASSERT_EQ(unusable_batch.exit_code, 1) << unusable_batch.err;
  EXPECT_EQ(WithoutTiming(ReadJson(dir / "a0.out.json")),
            WithoutTiming(ReadJson(dir / "out/a0.material.json")));
  const std::string reason = "the fit is not usable: no scale is pinned";
  const size_t at = unusable_single.err.find("phongfit: " + reason);
  ASSERT_NE(at, std::string::npos) << unusable_single.err;
  const std::string line = unusable_single.err.substr(at, unusable_single.err.find('\n', at) - at);
  EXPECT_NE(line.find("--fix c=1"), std::string::npos) << line;
  EXPECT_NE(unusable_batch.err.find(line.substr(std::string("phongfit: ").size())),
            std::string::npos)
      << unusable_batch.err;
}

TEST(FitBatch, FolderGivesItsScenesButNotOutputs) {
  ScratchDir dir;
  fs::create_directory(dir / "scenes");
  WriteScene(dir / "scenes", "b", 20.0);
  WriteScene(dir / "scenes", "a", 60.0);
  // What an earlier run wrote beside the scenes is not a scene.
  WriteText(dir / "scenes/old.material.json", "{}");
  const auto run = RunPhongfitShell(dir.path(), "fit scenes --output-dir scenes --summary - -q");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto rows = CsvRows(run.out);  // --summary - is standard output
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0][0], "scenes/a.json");  // sorted by name
  EXPECT_EQ(rows[1][0], "scenes/b.json");
  EXPECT_EQ(rows[0][1], "scenes/a.material.json");
  EXPECT_TRUE(fs::exists(dir / "scenes/b.material.json"));
}

TEST(FitBatch, UnusableFitsExitWithOne) {
  ScratchDir dir;
  WriteScene(dir.path(), "a", 30.0);
  WriteScene(dir.path(), "b", 90.0);
  // One iteration cannot converge from the start the search finds.
  const auto run = RunPhongfitShell(
      dir.path(), "fit a.json b.json --output-dir out --summary out/s.csv --max-iterations 1");
  EXPECT_EQ(run.exit_code, 1) << run.err;
  const auto rows = CsvRows(ReadTextFile(dir / "out/s.csv"));
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0][2], "unusable");
  EXPECT_EQ(rows[0][10], "false");                       // converged
  EXPECT_TRUE(fs::exists(dir / "out/a.material.json"));  // written, as a single fit writes it
  EXPECT_NE(run.err.find("a.json: the fit is not usable"), std::string::npos) << run.err;
}

TEST(FitBatch, CommandLineProblemsAreReportedTogetherBeforeAnyFit) {
  ScratchDir dir;
  WriteScene(dir.path(), "a", 30.0);
  WriteScene(dir.path(), "b", 90.0);
  auto run = RunPhongfitShell(dir.path(), "fit a.json b.json -o x.json --truth a.json");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("several scenes need --output-dir"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("-o is for one scene"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("--truth is for one scene"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir / "x.json"));

  // Two scenes with one stem would overwrite each other's output.
  fs::create_directory(dir / "other");
  WriteScene(dir / "other", "a", 10.0);
  run = RunPhongfitShell(dir.path(), "fit a.json other/a.json --output-dir out");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("would both write out/a.material.json"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(FitBatch, SingleSceneBehaviourIsUnchanged) {
  ScratchDir dir;
  WriteScene(dir.path(), "a", 30.0);
  const auto run = RunPhongfitShell(dir.path(), "fit a.json");  // -o - by default
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const Material m = MaterialFromJson(nlohmann::json::parse(run.out), "stdout");
  EXPECT_NEAR(m.shininess, 30.0, 1e-6);
  EXPECT_NE(run.err.find("a.json: 800 samples"), std::string::npos) << run.err;
  EXPECT_EQ(RunPhongfitShell(dir.path(), "fit a.json --summary s.csv").exit_code, 2);
}

TEST(FitExport, WritesEachFormatBesideTheMaterial) {
  ScratchDir dir;
  WriteScene(dir.path(), "a", 300.0);
  const auto run = RunPhongfitShell(
      dir.path(), "fit a.json -o a.out.json --export mtl --export gl --export gltf");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string mtl = ReadTextFile(dir / "a.out.mtl");
  const std::string gl = ReadTextFile(dir / "a.out.gl.h");
  EXPECT_TRUE(fs::exists(dir / "a.out.gltf"));
  // The same text `phongfit export` writes from the material file.
  const auto exported = RunPhongfitShell(dir.path(), "export a.out.json --format mtl");
  ASSERT_EQ(exported.exit_code, 0) << exported.err;
  EXPECT_EQ(exported.out, mtl);
  // s = 300 is above GL's 128: clamped, and said so on stderr and in the file.
  EXPECT_NE(gl.find("GL_SHININESS, 128.0f"), std::string::npos);
  EXPECT_NE(run.err.find("phongfit: warning: a.out.json: gl: GL_SHININESS is limited"),
            std::string::npos)
      << run.err;
  EXPECT_NE(run.err.find("a.out.json: mtl: MTL has no light attenuation"), std::string::npos);

  // Exports need a file to sit beside.
  const auto to_stdout = RunPhongfitShell(dir.path(), "fit a.json --export mtl");
  EXPECT_EQ(to_stdout.exit_code, 2);
  EXPECT_NE(to_stdout.err.find("--export writes beside the material"), std::string::npos);
}

TEST(FitExport, BatchExportsEveryScene) {
  ScratchDir dir;
  WriteScene(dir.path(), "a", 30.0);
  WriteScene(dir.path(), "b", 90.0);
  const auto run =
      RunPhongfitShell(dir.path(), "fit a.json b.json --output-dir out --export gltf -q");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(run.err, "");  // --quiet: the export warnings stay in the files
  for (const char* name : {"a", "b"}) {
    const nlohmann::json gltf = ReadJson(dir / "out" / (std::string(name) + ".material.gltf"));
    EXPECT_FALSE(gltf["materials"][0]["extras"]["phongfit"]["warnings"].empty());
  }
}

}  // namespace
}  // namespace phongfit

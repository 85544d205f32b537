// Replays through the fuzz entry points (fuzz/fuzz_targets.h) every input that once made a
// fuzzer fail, kept in tests/data/fuzz/<parser>/, and the hand-written corpora, so a bug found
// by fuzzing stays fixed in the ordinary test run.
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include "fuzz_targets.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;
const fs::path kData = fs::path(PHONGFIT_SOURCE_DIR) / "tests" / "data";

using Target = std::function<int(const uint8_t*, size_t)>;

// Runs every file under `dir` whose name ends in `extension` (any, if empty) through `target`.
size_t Replay(const fs::path& dir, const std::string& extension, const Target& target) {
  size_t count = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (!entry.is_regular_file() || name == "README.md") continue;
    if (!extension.empty() && entry.path().extension() != extension) continue;
    std::ifstream in(entry.path(), std::ios::binary);
    std::ostringstream bytes;
    bytes << in.rdbuf();
    const std::string data = bytes.str();
    SCOPED_TRACE(entry.path().string());
    EXPECT_NO_THROW(target(reinterpret_cast<const uint8_t*>(data.data()), data.size()));
    ++count;
  }
  return count;
}

TEST(FuzzRegressionTest, SceneJson) {
  Replay(kData / "fuzz" / "scene_json", "", fuzz::FuzzSceneJson);
  EXPECT_GT(Replay(kData / "bad", ".json", fuzz::FuzzSceneJson), 0u);
  EXPECT_GT(Replay(kData / "good", ".json", fuzz::FuzzSceneJson), 0u);
}

TEST(FuzzRegressionTest, SamplesCsv) {
  Replay(kData / "fuzz" / "samples_csv", "", fuzz::FuzzSamplesCsv);
  EXPECT_GT(Replay(kData / "bad", ".csv", fuzz::FuzzSamplesCsv), 0u);
  EXPECT_GT(Replay(kData / "good", ".csv", fuzz::FuzzSamplesCsv), 0u);
}

TEST(FuzzRegressionTest, SamplesNpz) {
  Replay(kData / "fuzz" / "samples_npz", "", fuzz::FuzzSamplesNpz);
  EXPECT_GT(Replay(kData / "good", ".npz", fuzz::FuzzSamplesNpz), 0u);
}

TEST(FuzzRegressionTest, MaterialJson) {
  Replay(kData / "fuzz" / "material_json", "", fuzz::FuzzMaterialJson);
  EXPECT_GT(Replay(kData / "bad", ".json", fuzz::FuzzMaterialJson), 0u);
  EXPECT_GT(Replay(kData / "good", ".json", fuzz::FuzzMaterialJson), 0u);
}

}  // namespace
}  // namespace phongfit

// `phongfit fit --vary kd --shrink λ` through the binary (cli/fit_command.cc, cli/fit_varying.cc):
// --shrink 0 writes the very bytes of no --shrink, λ > 0 records its weight in material.json, and
// a value that is no number of samples (negative, nan, inf) or --shrink without --vary exits 2
// naming the flag, with nothing written. (The prior's maths: tests/varying_fit_test.cc.)
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include "phongfit/core/json_util.h"
#include "process_util.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;

class VaryingShrinkCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           (std::string("phongfit_varying_shrink_cli_test_") +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // The bundled image scene, rendered from the example's material (views as OpenEXR).
    nlohmann::json scene = ParseJsonFile(fs::path(PHONGFIT_SOURCE_DIR) / "data/images/scene.json");
    for (auto& view : scene["images"]["views"]) {
      std::string file = view["file"];
      view["file"] = fs::path(file).replace_extension(".exr").string();
    }
    std::ofstream(dir_ / "scene.json") << scene.dump(2);
    fs::copy_file(fs::path(PHONGFIT_SOURCE_DIR) / "data/example/material.json",
                  dir_ / "truth.json");
    ASSERT_EQ(Run("render --scene scene.json -m truth.json --into-scene"), 0) << err_;
  }

  int Run(const std::string& args) {
    const testing::RunResult run = testing::RunPhongfitShell(dir_, args);
    err_ = run.err;
    return run.exit_code;
  }

  std::string Bytes(const std::string& file) const {
    std::ifstream in(dir_ / file, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }

  fs::path dir_;
  std::string err_;
};

TEST_F(VaryingShrinkCliTest, ZeroIsNoShrink) {
  ASSERT_EQ(Run("fit scene.json --vary kd -q -o a.json --threads 1"), 0) << err_;
  ASSERT_EQ(Run("fit scene.json --vary kd --shrink 0 -q -o b.json --threads 1"), 0) << err_;
  for (const char* map : {".kd.exr", ".kd_se.exr", ".fitted.exr", ".kd.preview.png"}) {
    const std::string a = Bytes(std::string("a") + map), b = Bytes(std::string("b") + map);
    EXPECT_FALSE(a.empty()) << map;
    EXPECT_TRUE(a == b) << map;
  }
  // material.json likewise, but for the times and the files' names.
  nlohmann::json a = ParseJsonFile(dir_ / "a.json"), b = ParseJsonFile(dir_ / "b.json");
  for (nlohmann::json* json : {&a, &b}) {
    json->erase("maps");
    (*json)["fit"].erase("seconds");
    (*json)["fit"]["images"].erase("seconds");
  }
  EXPECT_EQ(a, b);
  EXPECT_FALSE(a["fit"].contains("shrinkage"));
}

TEST_F(VaryingShrinkCliTest, RecordsItsWeight) {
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

TEST_F(VaryingShrinkCliTest, RefusesWhatIsNoNumberOfSamples) {
  for (const char* bad : {"-1", "nan", "inf", "-inf"}) {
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

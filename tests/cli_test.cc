// The real binary, end to end: synth → fit → render, the JSON it writes and its exit codes.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "phongfit/core/samples.h"
#include "process_util.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;

using CommandRun = testing::RunResult;

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           (std::string("phongfit_cli_test_") +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  CommandRun Phongfit(const std::string& args) { return testing::RunPhongfitShell(dir_, args); }

  static std::string Slurp(const fs::path& path) {
    std::ifstream in(path);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  static std::string Example(const std::string& name) {
    return std::string(PHONGFIT_SOURCE_DIR) + "/data/example/" + name;
  }

  fs::path dir_;
};

TEST_F(CliTest, SynthFitRenderRoundTrip) {
  CommandRun run =
      Phongfit("synth --scene " + Example("scene.json") + " -m " + Example("material.json") +
               " -n 3000 --seed 3 -o " + Path("samples.csv"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const SampleSet synthesized = ReadSamplesCsv(Path("samples.csv"), 2);
  ASSERT_EQ(synthesized.size(), 3000u);

  run = Phongfit("fit " + Example("scene.json") + " --samples " + Path("samples.csv") +
                 " --truth " + Example("material.json") + " -o " + Path("fit.json"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.err.find("converged"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("rel. error"), std::string::npos) << run.err;  // --truth's table
  const nlohmann::json fit = nlohmann::json::parse(Slurp(Path("fit.json")));
  const nlohmann::json truth = nlohmann::json::parse(Slurp(Example("material.json")));
  EXPECT_EQ(fit["model"], "blinn-phong");
  for (const char* key : {"ka", "kd", "ks"}) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(fit[key][c].get<double>(), truth[key][c].get<double>(),
                  1e-6 * truth[key][c].get<double>());
    }
  }
  EXPECT_NEAR(fit["shininess"].get<double>(), 40.0, 40e-6);
  EXPECT_NEAR(fit["attenuation"]["linear"].get<double>(), 0.1, 1e-7);
  EXPECT_EQ(fit["attenuation"]["constant"].get<double>(), 1.0);
  const nlohmann::json& f = fit["fit"];
  for (const char* key : {"cost", "rmse", "iterations", "seconds", "samples", "converged",
                          "termination", "fixed", "options"}) {
    EXPECT_TRUE(f.contains(key)) << key;
  }
  EXPECT_EQ(f["samples"], 3000);
  EXPECT_EQ(f["converged"], true);
  EXPECT_TRUE(f["fixed"].contains("attenuation.constant"));
  EXPECT_EQ(f["options"]["loss"], "none");
  EXPECT_LT(f["rmse"].get<double>(), 1e-9);

  // Render the samples with the fitted material: the values come back.
  run = Phongfit("render --scene " + Example("scene.json") + " --samples " + Path("samples.csv") +
                 " -m " + Path("fit.json") + " -o " + Path("rendered.csv"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const SampleSet rendered = ReadSamplesCsv(Path("rendered.csv"), 2);
  ASSERT_EQ(rendered.size(), synthesized.size());
  for (size_t i = 0; i < rendered.size(); ++i) {
    EXPECT_EQ(rendered.position[i], synthesized.position[i]);
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(rendered.value[i][c], synthesized.value[i][c], 1e-9);
    }
  }
}

TEST_F(CliTest, FitToStandardOutputWithOptions) {
  // The example material as Phong, the model fitted: fitting Blinn-Phong samples with Phong is a
  // misfit that Huber hides by down-weighting the highlight, which makes the fit not usable
  // (kOutlierShift, fit/estimate_uncertainty.h).
  nlohmann::json phong = nlohmann::json::parse(std::ifstream(Example("material.json")));
  phong["model"] = "phong";
  std::ofstream(Path("phong.json")) << phong.dump();
  ASSERT_EQ(Phongfit("synth --scene " + Example("scene.json") + " -m " + Path("phong.json") +
                     " -n 2000 --noise 0.01 -o " + Path("samples.csv"))
                .exit_code,
            0);
  const CommandRun run =
      Phongfit("fit " + Example("scene.json") + " --samples " + Path("samples.csv") +
               " --model phong --loss huber --fix shininess=40 --fix a=1 -q -o -");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(run.err, "");  // --quiet
  const nlohmann::json fit = nlohmann::json::parse(run.out);
  EXPECT_EQ(fit["model"], "phong");
  EXPECT_EQ(fit["shininess"], 40.0);
  EXPECT_EQ(fit["fit"]["options"]["loss"], "huber");
  EXPECT_GT(fit["fit"]["options"]["loss_scale"].get<double>(), 0.0);
  // The library names the field (FitOptions::fixed); the command line's mapper of fields to
  // flags (cli/) writes it as --fix. Either until both are in.
  const std::string fixed_reason = fit["fit"]["fixed"]["shininess"];
  EXPECT_TRUE(fixed_reason == "fixed by --fix" || fixed_reason == "fixed by FitOptions::fixed")
      << fixed_reason;
  EXPECT_EQ(fit["fit"]["options"]["fix"]["attenuation.constant"], 1.0);
}

// The library names option fields (FitOptions::loss_scale, FitOptions::fixed[…] = …); whatever
// the command line prints or writes says the flags instead (cli/cli_flags.h).
TEST_F(CliTest, MessagesAndOutputsNameFlags) {
  CommandRun run = Phongfit("fit " + Example("scene.json") + " --fix kd=-1,0.5,0.5");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--fix kd.r=-1: must be >= 0"), std::string::npos) << run.err;
  EXPECT_EQ(run.err.find("FitOptions::"), std::string::npos) << run.err;

  // fit's flag for the exported name is --export-name (export's is --name).
  run = Phongfit("fit " + Example("scene.json") + " --export mtl --export-name 'two words' -o " +
                 Path("m.json"));
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--export-name 'two words'"), std::string::npos) << run.err;
  run = Phongfit("export " + Example("material.json") + " --name 'two words' -o " + Path("m.mtl"));
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--name 'two words'"), std::string::npos) << run.err;

  nlohmann::json phong = nlohmann::json::parse(std::ifstream(Example("material.json")));
  phong["model"] = "phong";
  std::ofstream(Path("phong.json")) << phong.dump();
  run = Phongfit("export " + Path("phong.json") + " -f mtl -o " + Path("phong.mtl"));
  EXPECT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.err.find("refit with --model blinn-phong"), std::string::npos) << run.err;

  // A fit that pins no scale: the reason, in material.json and on standard error, names --fix.
  ASSERT_EQ(Phongfit("synth --scene " + Example("scene.json") + " -m " + Example("material.json") +
                     " -n 2000 --noise 0.01 -o " + Path("samples.csv"))
                .exit_code,
            0);
  run = Phongfit("fit " + Example("scene.json") + " --samples " + Path("samples.csv") +
                 " --fix a=0 -o " + Path("a0.json"));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("e.g. --fix c=1"), std::string::npos) << run.err;
  const std::string json = Slurp(Path("a0.json"));
  EXPECT_NE(json.find("e.g. --fix c=1"), std::string::npos);
  EXPECT_EQ(json.find("FitOptions::"), std::string::npos);
}

TEST_F(CliTest, VersionAndHelp) {
  CommandRun run = Phongfit("--version");
  EXPECT_EQ(run.exit_code, 0);
  EXPECT_NE(run.out.find("phongfit "), std::string::npos);
  for (const char* command : {"synth", "fit", "render"}) {
    run = Phongfit(std::string(command) + " --help");
    EXPECT_EQ(run.exit_code, 0) << command;
    EXPECT_NE(run.out.find("Usage"), std::string::npos) << command;
  }
}

TEST_F(CliTest, BadInputExitsWithTwoAndOneLineReason) {
  CommandRun run = Phongfit("");
  EXPECT_EQ(run.exit_code, 2);
  run = Phongfit("fit " + Path("missing.json"));
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("missing.json"), std::string::npos) << run.err;

  std::ofstream(Path("scene.json")) << R"({"lights": [{"position": [1, 2, 3, 5]}]})";
  run = Phongfit("fit " + Path("scene.json"));
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("lights[0].position"), std::string::npos) << run.err;

  run = Phongfit("fit " + Example("scene.json") + " --fix gloss=1");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("gloss"), std::string::npos) << run.err;

  run = Phongfit("fit " + Example("scene.json") + " --loss l3");
  EXPECT_EQ(run.exit_code, 2);
}

TEST_F(CliTest, OutputNeverOverwritesInput) {
  ASSERT_EQ(Phongfit("synth --scene " + Example("scene.json") + " -m " + Example("material.json") +
                     " -n 100 -o " + Path("samples.csv"))
                .exit_code,
            0);
  const std::string before = Slurp(Path("samples.csv"));
  const CommandRun run = Phongfit("fit " + Example("scene.json") + " --samples " +
                                  Path("samples.csv") + " -o " + Path("samples.csv"));
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("refusing to overwrite"), std::string::npos) << run.err;
  EXPECT_EQ(Slurp(Path("samples.csv")), before);
}

TEST_F(CliTest, FailedRunLeavesExistingOutputUntouched) {
  std::ofstream(Path("fit.json")) << "previous";
  std::ofstream(Path("bad.csv")) << "light,px,py,pz,nx,ny,nz,r,g,b\n0,0,0,1,0,0,1,0.1,x,0.1\n";
  const CommandRun run = Phongfit("fit " + Example("scene.json") + " --samples " + Path("bad.csv") +
                                  " -o " + Path("fit.json"));
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("bad.csv:2:9"), std::string::npos) << run.err;
  EXPECT_EQ(Slurp(Path("fit.json")), "previous");
}

// What a newcomer meets (issue 12): the scene given either way in every command, synth's count
// under its own name, the example scene's missing samples explained, material.json in reading
// order with the standard errors beside the truth, and compare's pictures without a JSON dump.
TEST_F(CliTest, SceneIsPositionalOrFlagInEveryCommand) {
  const std::string scene = Example("scene.json");
  const std::string material = Example("material.json");
  ASSERT_EQ(
      Phongfit("synth " + scene + " -m " + material + " -n 500 -o " + Path("a.csv")).exit_code, 0);
  ASSERT_EQ(Phongfit("synth --scene " + scene + " -m " + material + " -n 500 -o " + Path("b.csv"))
                .exit_code,
            0);
  EXPECT_EQ(Slurp(Path("a.csv")), Slurp(Path("b.csv")));
  const std::string samples = " --samples " + Path("a.csv");
  for (const std::string& command :
       {"fit --scene " + scene + samples + " -q -o " + Path("f.json"),
        "check --scene " + scene + samples,
        "render " + scene + " -m " + material + samples + " -o " + Path("r.csv")}) {
    const CommandRun run = Phongfit(command);
    EXPECT_EQ(run.exit_code, 0) << command << "\n" << run.err;
  }
  const CommandRun none = Phongfit("render -m " + material + " -o " + Path("r.csv"));
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_NE(none.err.find("give scene.json as the first argument or with --scene"),
            std::string::npos)
      << none.err;
  const std::string other = Path("other.json");
  fs::copy_file(scene, other);
  const CommandRun two = Phongfit("check " + scene + " --scene " + other + samples);
  EXPECT_EQ(two.exit_code, 2);
  EXPECT_NE(two.err.find("two scenes"), std::string::npos) << two.err;
}

// Issue 28, item 5: a fit's reason for not being usable is said once, in the last line (the
// one -q keeps), not also as a warning above it (measured before: "no scale is pinned" twice).
TEST_F(CliTest, WhyAFitIsNotUsableIsSaidOnce) {
  ASSERT_EQ(Phongfit("synth --scene " + Example("scene.json") + " -m " + Example("material.json") +
                     " -n 2000 --seed 4 -o " + Path("samples.csv"))
                .exit_code,
            0);
  const std::string fit =
      "fit " + Example("scene.json") + " --samples " + Path("samples.csv") + " --fix a=0 -o ";
  CommandRun run = Phongfit(fit + Path("fit.json"));
  ASSERT_EQ(run.exit_code, 1) << run.err;
  const std::string reason = "no scale is pinned";
  size_t count = 0;
  for (size_t at = run.err.find(reason); at != std::string::npos;
       at = run.err.find(reason, at + 1)) {
    ++count;
  }
  EXPECT_EQ(count, 1u) << run.err;
  EXPECT_NE(run.err.find("phongfit: the fit is not usable: " + reason), std::string::npos)
      << run.err;
  // The other warnings stay.
  EXPECT_NE(run.err.find("warning: kd.r is not determined"), std::string::npos) << run.err;
  // -q: that line alone.
  run = Phongfit(fit + Path("fit.json") + " -q");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_EQ(run.err.rfind("phongfit: the fit is not usable: " + reason, 0), 0u) << run.err;
  EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
}

TEST_F(CliTest, SynthCountHasItsOwnNameAndTheOldOneWarns) {
  const std::string common =
      " --scene " + Example("scene.json") + " -m " + Example("material.json") + " --seed 2 ";
  ASSERT_EQ(Phongfit("synth" + common + "--count 400 -o " + Path("a.csv")).exit_code, 0);
  const CommandRun old = Phongfit("synth" + common + "--samples 400 -o " + Path("b.csv"));
  ASSERT_EQ(old.exit_code, 0) << old.err;
  EXPECT_NE(old.err.find("--samples is deprecated: it is -n, --count"), std::string::npos)
      << old.err;
  EXPECT_EQ(Slurp(Path("a.csv")), Slurp(Path("b.csv")));
  EXPECT_EQ(Phongfit("synth --help").out.find("--samples"), std::string::npos);
}

TEST_F(CliTest, TheExampleSceneAsShippedSaysToRunSynth) {
  const CommandRun run = Phongfit("fit " + Example("scene.json"));
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("does not exist: run phongfit synth first to make it, or pass --samples"),
            std::string::npos)
      << run.err;
}

TEST_F(CliTest, MaterialJsonReadsInOrderAndTruthShowsStandardErrors) {
  ASSERT_EQ(Phongfit("synth --scene " + Example("scene.json") + " -m " + Example("material.json") +
                     " -n 3000 --noise 0.01 --seed 3 -o " + Path("samples.csv"))
                .exit_code,
            0);
  const CommandRun run =
      Phongfit("fit " + Example("scene.json") + " --samples " + Path("samples.csv") + " --truth " +
               Example("material.json") + " -o " + Path("fit.json"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string text = Slurp(Path("fit.json"));
  size_t at = 0;
  for (const char* key :
       {"\"model\"", "\"ka\"", "\"kd\"", "\"ks\"", "\"shininess\"", "\"attenuation\"", "\"fit\""}) {
    const size_t found = text.find(key);
    ASSERT_NE(found, std::string::npos) << key;
    EXPECT_GE(found, at) << key << " is out of reading order:\n" << text.substr(0, 400);
    at = found;
  }
  // The table's header and a row with its standard error (the noise leaves one for kd.r), the
  // pinned attenuation.constant without.
  EXPECT_NE(run.err.find("std. error"), std::string::npos) << run.err;
  const nlohmann::json fit = nlohmann::json::parse(text);
  const double se = fit["fit"]["uncertainty"]["standard_error"]["kd.r"].get<double>();
  char expected[32];
  std::snprintf(expected, sizeof expected, "%.2e", se);
  const size_t row = run.err.find("\nkd.r ");
  ASSERT_NE(row, std::string::npos) << run.err;
  EXPECT_NE(run.err.substr(row, run.err.find('\n', row + 1) - row).find(expected),
            std::string::npos)
      << run.err;
  const size_t pinned = run.err.find("\nattenuation.constant ");
  ASSERT_NE(pinned, std::string::npos);
  EXPECT_NE(run.err.substr(pinned, run.err.find('\n', pinned + 1) - pinned).find(" - "),
            std::string::npos)
      << run.err;
}

// --max-pixels takes a whole number from 1 to 2^64 - 1, and a value outside says so in a line a
// person reads (issue 31, item 20: 0 was said to be outside "0.000000 to 1797…", 309 digits, and
// 2^64 was accepted).
TEST_F(CliTest, MaxPixelsOutsideItsRangeIsRefusedReadably) {
  for (const std::string value : {"0", "18446744073709551616", "1.5", "many"}) {
    SCOPED_TRACE(value);
    const CommandRun run = Phongfit("check " + Example("scene.json") + " --max-pixels " + value);
    EXPECT_EQ(run.exit_code, 2) << run.err;
    EXPECT_NE(run.err.find("--max-pixels"), std::string::npos) << run.err;
    EXPECT_NE(run.err.find("a whole number from 1 to 18446744073709551615"), std::string::npos)
        << run.err;
    EXPECT_NE(run.err.find(value), std::string::npos) << run.err;
    EXPECT_LT(run.err.size(), 300u) << run.err;
  }
  // The largest is taken (check goes on to the samples, which this folder lacks).
  const CommandRun largest =
      Phongfit("check -q " + Example("scene.json") + " --max-pixels 18446744073709551615");
  EXPECT_EQ(largest.err.find("--max-pixels"), std::string::npos) << largest.err;
}

}  // namespace
}  // namespace phongfit

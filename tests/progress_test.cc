#include "progress.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "process_util.h"

namespace phongfit {
namespace {

TEST(FormatProgressTest, BarPercentAndMegabytes) {
  const std::string text = FormatProgress("reading s.csv", 50ull << 20, 200ull << 20, 79);
  EXPECT_EQ(text.rfind("reading s.csv [", 0), 0u) << text;
  EXPECT_NE(text.find(" 25%  50 / 200 MB"), std::string::npos) << text;
  // A quarter of the bar is filled.
  const size_t open = text.find('['), close = text.find(']');
  const std::string bar = text.substr(open + 1, close - open - 1);
  EXPECT_EQ(std::count(bar.begin(), bar.end(), '#') * 4, static_cast<long>(bar.size()));
}

TEST(FormatProgressTest, NeverWiderThanTheTerminal) {
  const std::string label = "reading /a/very/long/path/" + std::string(200, 'x') + "/samples.csv";
  for (const int width : {20, 40, 79, 200}) {
    const std::string text = FormatProgress(label, 1, 2, width);
    EXPECT_LE(static_cast<int>(text.size()), std::max(width, 40)) << text;
    if (width >= 40) {
      EXPECT_NE(text.find("samples.csv"), std::string::npos) << "keeps the file's name: " << text;
    }
  }
}

TEST(FormatProgressTest, UnknownTotalShowsBytesOnly) {
  EXPECT_EQ(FormatProgress("reading -", 3ull << 20, 0, 79), "reading -  3 MB");
}

TEST(FormatProgressTest, DoneNeverExceedsTotal) {
  EXPECT_NE(FormatProgress("x", 300, 200, 79).find("100%"), std::string::npos);
}

TEST(ProgressBarTest, DisabledBarGivesNoCallback) {
  ProgressBar bar("x", /*enabled=*/false);
  EXPECT_FALSE(bar.active());
  EXPECT_FALSE(static_cast<bool>(bar.Callback()));
}

TEST(FormatProgressTest, CountsNameTheirUnit) {
  EXPECT_NE(FormatProgress("decoding", 12, 96, 80, ProgressUnit::kViews).find("12 / 96 views"),
            std::string::npos);
  EXPECT_EQ(FormatProgress("synth", 5, 0, 80, ProgressUnit::kSamples), "synth  5 samples");
}

TEST(FormatProgressTest, JsonLinesHoldEveryField) {
  const nlohmann::json line = nlohmann::json::parse(
      FormatProgressJson("reading \"a\".csv", 10, 20, ProgressUnit::kBytes, false));
  EXPECT_EQ(line["progress"], "reading \"a\".csv");
  EXPECT_EQ(line["unit"], "bytes");
  EXPECT_EQ(line["done"], 10);
  EXPECT_EQ(line["total"], 20);
  EXPECT_EQ(line["finished"], false);
}

// Through the binary: --log-json makes synth's and fit's progress JSON lines on standard error
// even where it is not a terminal (it is a file here), ending with a finished line of every
// sample or byte; -q silences them; without --log-json nothing is drawn into a file.
TEST(LogJsonTest, LongWorkReportsJsonLines) {
  testing::ScratchDir dir;
  const std::string data = std::string(PHONGFIT_SOURCE_DIR) + "/data/example/";
  const testing::RunResult synth =
      testing::RunPhongfit({"synth", data + "scene.json", "-m", data + "material.json", "-n",
                            "70000", "-o", (dir.path() / "s.csv").string(), "--log-json"});
  ASSERT_EQ(synth.exit_code, 0) << synth.err;
  auto last_line = [](const std::string& text, size_t* lines) {
    std::istringstream in(text);
    std::string line, last;
    *lines = 0;
    while (std::getline(in, line)) {
      // Every line is JSON (parse throws, failing the test, if not).
      EXPECT_FALSE(nlohmann::json::parse(line).is_null()) << line;
      last = line;
      ++*lines;
    }
    return last.empty() ? nlohmann::json() : nlohmann::json::parse(last);
  };
  size_t lines = 0;
  const nlohmann::json synth_end = last_line(synth.err, &lines);
  EXPECT_GE(lines, 2u);  // the start and the end
  EXPECT_EQ(synth_end["unit"], "samples");
  EXPECT_EQ(synth_end["done"], 70000);
  EXPECT_EQ(synth_end["finished"], true);

  const std::string samples = (dir.path() / "s.csv").string();
  const testing::RunResult fit = testing::RunPhongfit(
      {"fit", data + "scene.json", "--samples", samples, "--log-json", "-o", "-"});
  ASSERT_EQ(fit.exit_code, 0) << fit.err;
  // The fit's one-line summary follows the progress lines: only the JSON ones are checked.
  const std::string json_lines = fit.err.substr(0, fit.err.rfind('}') + 1);
  const nlohmann::json fit_end = last_line(json_lines, &lines);
  EXPECT_EQ(fit_end["unit"], "bytes");
  EXPECT_EQ(fit_end["done"], fit_end["total"]);
  EXPECT_EQ(fit_end["done"].get<uint64_t>(), std::filesystem::file_size(samples));

  const testing::RunResult quiet = testing::RunPhongfit(
      {"fit", data + "scene.json", "--samples", samples, "--log-json", "-q", "-o", "-"});
  EXPECT_EQ(quiet.err, "");
  const testing::RunResult plain =
      testing::RunPhongfit({"fit", data + "scene.json", "--samples", samples, "-o", "-"});
  EXPECT_EQ(plain.err.find('{'), std::string::npos) << plain.err;
}

// The views' decoding of an image scene is long work too: fit (uniform and --vary), check and
// compare report it as JSON lines of views, the last one finished with every view decoded.
TEST(LogJsonTest, ImageDecodingReportsViews) {
  testing::ScratchDir dir;
  const std::string scene = std::string(PHONGFIT_SOURCE_DIR) + "/data/images/scene.json";
  const size_t views = nlohmann::json::parse(std::ifstream(scene))["images"]["views"].size();
  ASSERT_GT(views, 1u);
  const std::string material = (dir.path() / "m.json").string();
  const std::vector<std::vector<std::string>> runs = {
      {"fit", scene, "--log-json", "-o", material},
      {"fit", scene, "--vary", "kd", "--log-json", "-o", (dir.path() / "v.json").string()},
      {"check", scene, "--log-json"},
      {"compare", scene, "-m", material, "--log-json", "--metrics",
       (dir.path() / "metrics.json").string()}};
  for (const std::vector<std::string>& args : runs) {
    const testing::RunResult run = testing::RunPhongfit(args);
    ASSERT_EQ(run.exit_code, 0) << args[0] << ": " << run.err;
    std::istringstream in(run.err);
    std::string line;
    nlohmann::json last;
    size_t lines = 0;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] != '{') continue;  // the commands' own summaries
      const nlohmann::json entry = nlohmann::json::parse(line);
      if (entry["unit"] != "views") continue;
      EXPECT_NE(entry["progress"].get<std::string>().find("views"), std::string::npos) << line;
      EXPECT_EQ(entry["total"], views) << line;
      last = entry;
      ++lines;
    }
    ASSERT_GE(lines, 1u) << args[0] << " reported no views: " << run.err;
    EXPECT_EQ(last["done"], views) << args[0];
    EXPECT_EQ(last["finished"], true) << args[0];
  }
}

}  // namespace
}  // namespace phongfit

// The boundary between the library's option fields and the command line's flags
// (cli/cli_flags.h): ToFlags' rules one by one, on every string of a JSON document, per command,
// and --fix's parser.
#include "cli_flags.h"

#include <glog/logging.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "commands.h"
#include "phongfit/core/model.h"
#include "phongfit/fit/fit_options.h"

namespace phongfit {
namespace {

TEST(ToFlags, HoldsBecomeFixWithTheNamesFixDocuments) {
  EXPECT_EQ(ToFlags("try FitOptions::fixed[attenuation.constant] = 0", FitFlags()),
            "try --fix a=0");
  EXPECT_EQ(ToFlags("FitOptions::fixed[attenuation.linear] = 1 and "
                    "FitOptions::fixed[attenuation.quadratic]=1",
                    FitFlags()),
            "--fix b=1 and --fix c=1");
  EXPECT_EQ(ToFlags("Try FitOptions::fixed[shininess] = VALUE with a guess", FitFlags()),
            "Try --fix s=VALUE with a guess");
  EXPECT_EQ(ToFlags("FitOptions::fixed[kd.r] = -1: must be >= 0", FitFlags()),
            "--fix kd.r=-1: must be >= 0");
  // Without a value, and the field itself.
  EXPECT_EQ(ToFlags("held by FitOptions::fixed[ks.b]", FitFlags()), "held by --fix ks.b");
  EXPECT_EQ(ToFlags("fixed by FitOptions::fixed", FitFlags()), "fixed by --fix");
  EXPECT_EQ(ToFlags("FitOptions::fixed: a = b = c = 0 makes", FitFlags()),
            "--fix: a = b = c = 0 makes");
}

TEST(ToFlags, FieldsBecomeTheirFlags) {
  EXPECT_EQ(ToFlags("FitOptions::loss_scale: must be >= 0 (0 = automatic), got -1", FitFlags()),
            "--loss-scale: must be >= 0 (0 = automatic), got -1");
  EXPECT_EQ(ToFlags("FitOptions::max_iterations: must be at least 1", FitFlags()),
            "--max-iterations: must be at least 1");
  EXPECT_EQ(ToFlags("FitOptions::num_threads: must be >= 0", FitFlags()),
            "--threads: must be >= 0");
  // FitOptions::loss is a whole name, not the start of FitOptions::loss_scale.
  EXPECT_EQ(ToFlags("FitOptions::loss, FitOptions::loss_scale", FitFlags()),
            "--loss, --loss-scale");
}

TEST(ToFlags, EnumeratorsAreSpeltAsTheFlagTakesThem) {
  EXPECT_EQ(ToFlags("(try FitOptions::loss = LossType::kHuber)", FitFlags()), "(try --loss huber)");
  EXPECT_EQ(ToFlags("refit with FitData::model = ShadingModel::kBlinnPhong for", FitFlags()),
            "refit with --model blinn-phong for");
  EXPECT_EQ(ToFlags("FitData::model = ShadingModel::kPhong.", FitFlags()), "--model phong.");
  EXPECT_EQ(ToFlags("FitOptions::loss_scale = 0.5", FitFlags()), "--loss-scale 0.5");
  // An enumerator is only rewritten as the value of a mapped field.
  EXPECT_EQ(ToFlags("LossType::kHuber", FitFlags()), "LossType::kHuber");
}

TEST(ToFlags, EachCommandHasItsOwnFlags) {
  const std::string name = "ExportOptions::name = 'two words': use letters";
  EXPECT_EQ(ToFlags(name, FitFlags()), "--export-name 'two words': use letters");
  EXPECT_EQ(ToFlags(name, ExportFlags()), "--name 'two words': use letters");
  EXPECT_EQ(ToFlags("SynthOptions::noise: must be", SynthFlags()), "--noise: must be");
  EXPECT_EQ(ToFlags("SynthOptions::num_samples: the number", SynthFlags()), "-n: the number");
  EXPECT_EQ(ToFlags("pass DiligentImportOptions::geometry = "
                    "DiligentImportOptions::Geometry::kSphere to use",
                    ImportFlags()),
            "pass --geometry sphere to use");
  // Where a command has no flag for a field, the field's name stays.
  EXPECT_EQ(ToFlags(name, CommonFlags()), name);
}

TEST(ToFlags, FieldsWithoutAFlagAndOtherTextStayAsWritten) {
  for (const std::string text :
       {std::string("FitOptions::function_tolerance: must be >= 0, got -1"),
        std::string("MyFitOptions::loss_scale"), std::string("a::b = c, x == y, [ka.r]"),
        std::string("FitOptions::fixed[unclosed"), std::string(""),
        std::string("the samples fall off with distance faster than 1/(a + b·d + c·d²)")}) {
    EXPECT_EQ(ToFlags(text, FitFlags()), text);
  }
  // Text already in flags is left alone, so mapping twice is mapping once.
  const std::string once = ToFlags("FitOptions::fixed[attenuation.constant] = 0", FitFlags());
  EXPECT_EQ(ToFlags(once, FitFlags()), once);
}

TEST(ToFlags, EveryStringOfAJsonDocumentButNotItsKeys) {
  nlohmann::json json = {
      {"fit",
       {{"fixed", {{"attenuation.constant", "fixed by FitOptions::fixed"}}},
        {"warnings", {"hold one, e.g. FitOptions::fixed[attenuation.quadratic] = 1", 3}},
        {"FitOptions::loss", 1.5}}}};
  ToFlagsInPlace(&json, FitFlags());
  EXPECT_EQ(json["fit"]["fixed"]["attenuation.constant"], "fixed by --fix");
  EXPECT_EQ(json["fit"]["warnings"][0], "hold one, e.g. --fix c=1");
  EXPECT_EQ(json["fit"]["warnings"][1], 3);
  EXPECT_EQ(json["fit"]["FitOptions::loss"], 1.5);
}

TEST(ToFlags, TheLibrarysOwnMessagesComeOutInFlags) {
  FitOptions options;
  options.loss_scale = -1.0;
  options.fixed[kLogShininess] = 0.0;
  std::vector<std::string> errors;
  ASSERT_FALSE(options.Check(&errors));
  ASSERT_EQ(errors.size(), 2u);
  EXPECT_EQ(ToFlags(errors[0], FitFlags()), "--fix s=0: must be > 0");
  EXPECT_EQ(ToFlags(errors[1], FitFlags()), "--loss-scale: must be >= 0 (0 = automatic), got -1");
}

TEST(ParseFixSpec, NamesAndValues) {
  FitOptions options;
  std::string error;
  EXPECT_TRUE(ParseFixSpec("kd=0.1,0.2,0.3", &options, &error));
  EXPECT_EQ(options.fixed[kKd + 2], 0.3);
  EXPECT_TRUE(ParseFixSpec("ks.g=0.5", &options, &error));
  EXPECT_EQ(options.fixed[kKs + 1], 0.5);
  EXPECT_TRUE(ParseFixSpec("quadratic=2", &options, &error));
  EXPECT_EQ(options.fixed[kAttQuadratic], 2.0);
  EXPECT_FALSE(ParseFixSpec("kd=0.1,0.2", &options, &error));
  EXPECT_NE(error.find("three"), std::string::npos);
  EXPECT_FALSE(ParseFixSpec("gloss=3", &options, &error));
  EXPECT_NE(error.find("gloss"), std::string::npos);
  EXPECT_FALSE(ParseFixSpec("kd", &options, &error));
  EXPECT_FALSE(ParseFixSpec("s=abc", &options, &error));
}

TEST(ParseFixSpec, RefusesConflictingHolds) {
  FitOptions options;
  std::string error;
  ASSERT_TRUE(ParseFixSpec("kd=0.5", &options, &error)) << error;
  EXPECT_FALSE(ParseFixSpec("kd=0.6", &options, &error));
  EXPECT_NE(error.find("kd.r is already held at 0.5"), std::string::npos) << error;
  EXPECT_FALSE(ParseFixSpec("kd.g=0.6", &options, &error));
  EXPECT_NE(error.find("--fix kd.g=0.6"), std::string::npos) << error;
  EXPECT_EQ(options.fixed[kKd + 1], 0.5);  // a refused spec changes nothing
  // The same value twice is no conflict; a single channel then the colour neither.
  EXPECT_TRUE(ParseFixSpec("kd.b=0.5", &options, &error)) << error;
  EXPECT_TRUE(ParseFixSpec("c=0", &options, &error)) << error;
  EXPECT_FALSE(ParseFixSpec("quadratic=1", &options, &error));
  FitOptions channel_first;
  ASSERT_TRUE(ParseFixSpec("ks.r=0.2", &channel_first, &error)) << error;
  EXPECT_FALSE(ParseFixSpec("ks=0.3", &channel_first, &error));
  EXPECT_EQ(channel_first.fixed.count(kKs + 1), 0u);
}

// Issue 28, item 5: under a command's -q, Ceres' ERROR lines (it writes "Terminating: …" at ERROR
// whatever the solver's logging type) do not print; without it they do, as before.
TEST(SetLibraryLogLevel, QuietLeavesOnlyFatalLines) {
  const int before = FLAGS_minloglevel;
  const auto logged = [](const std::vector<std::string>& args) {
    CLI::App command{"fit"};
    bool quiet = false;
    command.add_flag("-q,--quiet", quiet);
    std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 parses from the back
    command.parse(reversed);
    SetLibraryLogLevel(command);
    ::testing::internal::CaptureStderr();
    LOG(ERROR) << "Terminating: Number of consecutive invalid steps";
    return ::testing::internal::GetCapturedStderr();
  };
  EXPECT_EQ(logged({"-q"}).find("Terminating"), std::string::npos);
  EXPECT_EQ(logged({"--quiet"}).find("Terminating"), std::string::npos);
  EXPECT_NE(logged({}).find("Terminating"), std::string::npos);
  FLAGS_minloglevel = before;
}

}  // namespace
}  // namespace phongfit

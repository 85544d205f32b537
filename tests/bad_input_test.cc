// Bad input and faults, through the real binary: every malformed file in tests/data/bad/ gives
// exit code 2 and a message naming the file, the place (JSON path or CSV line and column) and
// the value; the exit codes of docs/errors.md; outputs that are never left truncated, never
// replace an input and leave no temporary behind, even when the run is killed by a signal; the
// progress bar only on a terminal.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <pty.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "process_util.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;

const fs::path kSourceDir = PHONGFIT_SOURCE_DIR;
const fs::path kBadDir = kSourceDir / "tests" / "data" / "bad";
const fs::path kGoodDir = kSourceDir / "tests" / "data" / "good";

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

void WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

using testing::kAddressSanitizer;
using testing::RunOptions;
using testing::RunPhongfit;
using testing::RunResult;

// A fresh directory for one test, removed afterwards.
class TempDir {
 public:
  TempDir() {
    std::string name = (fs::temp_directory_path() / "phongfit_bad_input_XXXXXX").string();
    path_ = ::mkdtemp(name.data());
  }
  ~TempDir() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  const fs::path& path() const { return path_; }
  fs::path operator/(const std::string& name) const { return path_ / name; }
  // Names in the directory that look like a leftover temporary output.
  std::vector<std::string> Temporaries() const {
    std::vector<std::string> found;
    for (const auto& entry : fs::directory_iterator(path_)) {
      const std::string name = entry.path().filename().string();
      if (name.find(".tmp.") != std::string::npos) found.push_back(name);
    }
    return found;
  }

 private:
  fs::path path_;
};

// ---------------------------------------------------------------------------------------------
// The corpus: one case per file of tests/data/bad/, run with that directory as the working
// directory so messages carry the bare file name.

struct BadCase {
  std::string file;                   // in tests/data/bad/
  std::vector<std::string> args;      // "{file}" stands for the file, "{tmp}" for a fresh dir
  std::vector<std::string> expected;  // substrings of standard error
  int exit_code = 2;
};

void PrintTo(const BadCase& c, std::ostream* os) { *os << c.file; }

std::vector<std::string> CheckSamples() {
  return {"check", "../good/scene.json", "--samples", "{file}"};
}
std::vector<std::string> CheckScene() { return {"check", "{file}"}; }
std::vector<std::string> CheckMaterial() { return {"check", "../good/scene.json", "-m", "{file}"}; }

const std::vector<BadCase>& Cases() {
  static const std::vector<BadCase> cases = {
      // samples.csv
      {"empty.csv", CheckSamples(), {"empty.csv: empty file: expected a header line"}},
      {"comments_only.csv", CheckSamples(), {"comments_only.csv: empty file"}},
      {"header_only.csv",
       CheckSamples(),
       {"header_only.csv:1: no samples: the file has a header but no rows"}},
      {"unknown_column.csv",
       CheckSamples(),
       {"unknown_column.csv:1:11 (column 'colour'): unknown column in header", "(got 'colour')"}},
      {"duplicate_column.csv",
       CheckSamples(),
       {"duplicate_column.csv:1:11 (column 'px'): duplicate column"}},
      {"missing_column.csv",
       CheckSamples(),
       {"missing_column.csv:1: header lacks the required column 'b'"}},
      {"partial_viewer.csv",
       CheckSamples(),
       {"partial_viewer.csv:1: header has some but not all of the columns vx, vy, vz"}},
      {"light_out_of_range.csv",
       CheckSamples(),
       {"light_out_of_range.csv:3:1 (column 'light'): expected a light index from 0 to 1",
        "(got '2')"}},
      {"light_negative.csv",
       CheckSamples(),
       {"light_negative.csv:3:1 (column 'light'): expected a light index", "(got '-1')"}},
      {"light_fraction.csv",
       CheckSamples(),
       {"light_fraction.csv:3:1 (column 'light'): expected a light index", "(got '0.5')"}},
      {"nan_lower.csv",
       CheckSamples(),
       {"nan_lower.csv:4:8 (column 'r'): expected a finite number (got 'nan')"}},
      {"nan_upper.csv",
       CheckSamples(),
       {"nan_upper.csv:2:6 (column 'ny'): expected a finite number (got 'NaN')"}},
      {"inf.csv",
       CheckSamples(),
       {"inf.csv:3:10 (column 'b'): expected a finite number (got 'Inf')"}},
      {"minus_infinity.csv",
       CheckSamples(),
       {"minus_infinity.csv:3:2 (column 'px'): expected a finite number (got '-infinity')"}},
      {"not_a_number.csv",
       CheckSamples(),
       {"not_a_number.csv:3:9 (column 'g'): expected a number (got 'abc')"}},
      {"decimal_comma.csv",
       CheckSamples(),
       {"decimal_comma.csv:3: expected 10 cells as in the header, got 4",
        "separated by ',' and decimals written with '.'"}},
      {"empty_cell.csv",
       CheckSamples(),
       {"empty_cell.csv:3:4 (column 'pz'): empty cell: expected a number (got '')"}},
      {"out_of_range.csv",
       CheckSamples(),
       {"out_of_range.csv:2:8 (column 'r'): number out of the range of a double (got '1e999')"}},
      {"too_few_cells.csv",
       CheckSamples(),
       {"too_few_cells.csv:3: expected 10 cells as in the header, got 9"}},
      {"too_many_cells.csv",
       CheckSamples(),
       {"too_many_cells.csv:3: expected 10 cells as in the header, got 11"}},
      {"truncated.csv",
       CheckSamples(),
       {"truncated.csv:4: expected 10 cells as in the header, got 5",
        "the last line is incomplete: is the file truncated?"}},
      {"zero_normal.csv",
       CheckSamples(),
       {"zero_normal.csv:3: normal (0, 0, 0) cannot be normalised"}},
      // A point 1e300 from its light: the distance was infinite, the fit's cost null.
      {"far_position.csv",
       {"fit", "../good/scene.json", "--samples", "{file}", "-o", "{tmp}/out.json"},
       {"far_position.csv:3: position (1e300, 0, 0.8) is too far out: its coordinates must lie "
        "within ±1e150"}},
      {"far_viewer.csv",
       CheckSamples(),
       {"far_viewer.csv:3: viewer (0, -2e200, 5) is too far out: its coordinates must lie "
        "within ±1e150"}},
      {"negative_weight.csv",
       CheckSamples(),
       {"negative_weight.csv:3:11 (column 'weight'): expected a non-negative weight (got '-0.5')"}},
      {"unterminated_quote.csv",
       CheckSamples(),
       {"unterminated_quote.csv:3:8: unterminated quote (got '\"0.31,0.22,0.17')"}},
      {"text_after_quote.csv",
       CheckSamples(),
       {"text_after_quote.csv:3:8: text after a closing quote (got '\"0.31\"x')"}},
      {"binary.csv",
       CheckSamples(),
       {"binary.csv:1:1 (column '\\x89PNG'): unknown column in header"}},
      {"utf16.csv", CheckSamples(), {"utf16.csv:1: the file is UTF-16 encoded"}},
      // scene.json
      {"scene_truncated.json",
       CheckScene(),
       {"scene_truncated.json:4:1: invalid JSON", "unexpected end of input"}},
      {"scene_empty.json", CheckScene(), {"scene_empty.json:1:1: invalid JSON"}},
      {"scene_top_array.json",
       CheckScene(),
       {"scene_top_array.json: (top level): expected an object (got [1,2,3])"}},
      {"scene_unknown_key.json",
       CheckScene(),
       {"scene_unknown_key.json: lightz: unknown field (known fields: ambient, lights"}},
      {"scene_light_unknown_key.json",
       CheckScene(),
       {"scene_light_unknown_key.json: lights[0].colour: unknown field"}},
      {"scene_missing_lights.json",
       CheckScene(),
       {"scene_missing_lights.json: lights: required field is missing"}},
      {"scene_no_lights.json",
       CheckScene(),
       {"scene_no_lights.json: lights: a scene needs at least one light (got [])"}},
      {"scene_lights_object.json",
       CheckScene(),
       {"scene_lights_object.json: lights: expected an array (got {\"position\":[2,3,4,1]})"}},
      {"scene_position_length.json",
       CheckScene(),
       {"scene_position_length.json: lights[0].position: expected an array of 4 numbers (got "
        "[0,0,1])"}},
      {"scene_light_w.json",
       CheckScene(),
       {"scene_light_w.json: lights[1].position: w (the 4th number) must be 0 (directional) or 1 "
        "(point) (got [1,2,3,0.5])"}},
      {"scene_far_light.json",
       CheckScene(),
       {"scene_far_light.json: lights[1].position: a point's coordinates must lie within ±1e150",
        "(got [1e+300,3,4,1])"}},
      {"scene_zero_direction.json",
       CheckScene(),
       {"scene_zero_direction.json: lights[0].position: a directional light needs a non-zero "
        "direction (got [0,0,0,0])"}},
      {"scene_number_as_string.json",
       CheckScene(),
       {"scene_number_as_string.json: lights[0].position[2]: expected a number (got \"1\")"}},
      {"scene_negative_intensity.json",
       CheckScene(),
       {"scene_negative_intensity.json: lights[0].diffuse[1]: expected a non-negative number "
        "(got -0.5)"}},
      {"scene_negative_ambient.json",
       CheckScene(),
       {"scene_negative_ambient.json: ambient[1]: expected a non-negative number (got -0.1)"}},
      {"scene_radius_zero.json",
       CheckScene(),
       {"scene_radius_zero.json: geometry.sphere.radius: expected a positive number (got 0)"}},
      {"scene_radius_negative.json",
       CheckScene(),
       {"scene_radius_negative.json: geometry.sphere.radius: expected a positive number (got "
        "-2)"}},
      {"scene_center_length.json",
       CheckScene(),
       {"scene_center_length.json: geometry.sphere.center: expected an array of 3 numbers (got "
        "[0,0])"}},
      {"scene_duplicate_key.json",
       CheckScene(),
       {"scene_duplicate_key.json: lights[0].position: duplicate key"}},
      {"scene_duplicate_top_key.json",
       CheckScene(),
       {"scene_duplicate_top_key.json: ambient: duplicate key"}},
      {"scene_deep.json",
       CheckScene(),
       {"scene_deep.json: lights[0][0][0]", "nested deeper than 64 levels"}},
      {"scene_overflow.json",
       CheckScene(),
       {"scene_overflow.json:1:37: invalid JSON: number overflow parsing '1e999'"}},
      {"scene_nan.json", CheckScene(), {"scene_nan.json:1:33: invalid JSON", "invalid literal"}},
      {"scene_trailing_garbage.json",
       CheckScene(),
       {"scene_trailing_garbage.json:2:1: invalid JSON", "expected end of input"}},
      {"scene_bad_utf8.json",
       CheckScene(),
       {"scene_bad_utf8.json:1:22: invalid JSON", "ill-formed UTF-8", "caf\\xe9"}},
      {"scene_viewer_w.json",
       CheckScene(),
       {"scene_viewer_w.json: viewer: w (the 4th number) must be 0 (directional) or 1 (point) "
        "(got [0,0,5,2])"}},
      {"scene_viewer_zero.json",
       CheckScene(),
       {"scene_viewer_zero.json: viewer: a directional viewer needs a non-zero direction"}},
      {"scene_samples_empty.json",
       CheckScene(),
       {"scene_samples_empty.json: samples: expected a file name (got \"\")"}},
      {"scene_samples_type.json",
       CheckScene(),
       {"scene_samples_type.json: samples: expected a string (got 3)"}},
      {"scene_samples_missing.json",
       CheckScene(),
       {"scene_samples_missing.json: samples: the file no_such_samples.csv does not exist"}},
      {"scene_samples_directory.json", CheckScene(), {".: is a directory, not a file"}},
      {"scene_samples_bad_rows.json",
       CheckScene(),
       {"light_out_of_range.csv:3:1 (column 'light')", "(got '2')"}},
      // material.json
      {"material_missing_kd.json",
       CheckMaterial(),
       {"material_missing_kd.json: kd: required field is missing"}},
      {"material_model.json",
       CheckMaterial(),
       {"material_model.json: model: expected one of \"blinn-phong\", \"phong\", "
        "\"normalized-blinn-phong\" (got "
        "\"cook-torrance\")"}},
      {"material_shininess_zero.json",
       CheckMaterial(),
       {"material_shininess_zero.json: shininess: expected a positive number (got 0)"}},
      {"material_shininess_string.json",
       CheckMaterial(),
       {"material_shininess_string.json: shininess: expected a number (got \"40\")"}},
      {"material_negative_ks.json",
       CheckMaterial(),
       {"material_negative_ks.json: ks[1]: expected a non-negative number (got -0.01)"}},
      {"material_ks_length.json",
       CheckMaterial(),
       {"material_ks_length.json: ks: expected an array of 3 numbers (got [0.5,0.5])"}},
      {"material_attenuation_zero.json",
       CheckMaterial(),
       {"material_attenuation_zero.json: attenuation: constant, linear and quadratic cannot all "
        "be 0"}},
      {"material_attenuation_unknown.json",
       CheckMaterial(),
       {"material_attenuation_unknown.json: attenuation.cubic: unknown field (known fields: "
        "constant, linear, quadratic)"}},
      {"material_attenuation_negative.json",
       CheckMaterial(),
       {"material_attenuation_negative.json: attenuation.linear: expected a non-negative number "
        "(got -0.1)"}},
      {"material_duplicate_key.json",
       CheckMaterial(),
       {"material_duplicate_key.json: kd: duplicate key"}},
      {"material_unknown_key.json",
       CheckMaterial(),
       {"material_unknown_key.json: roughness: unknown field"}},
      {"material_truncated.json",
       CheckMaterial(),
       {"material_truncated.json:1:17: invalid JSON", "unexpected end of input"}},
      // Valid as a file, but renders to infinities: refused before anything is written.
      {"material_huge.json",
       {"render", "--scene", "../good/scene.json", "-m", "{file}", "--samples",
        "../good/samples.csv", "-o", "{tmp}/out.csv"},
       {"out.csv: not written: sample 0's r is inf"}},
  };
  return cases;
}

class BadInputTest : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadInputTest, ExitsWithTwoAndNamesFilePlaceAndValue) {
  const BadCase& c = GetParam();
  ASSERT_TRUE(fs::exists(kBadDir / c.file)) << c.file;
  TempDir tmp;
  std::vector<std::string> args;
  for (std::string a : c.args) {
    if (a == "{file}") a = c.file;
    if (a.rfind("{tmp}", 0) == 0) a = tmp.path().string() + a.substr(5);
    args.push_back(a);
  }
  const RunResult r = RunPhongfit(args, {kBadDir});
  EXPECT_EQ(r.exit_code, c.exit_code) << r.err;
  EXPECT_EQ(r.err.rfind("phongfit: error: ", 0), 0u) << r.err;
  for (const std::string& expected : c.expected) {
    EXPECT_NE(r.err.find(expected), std::string::npos) << "expected '" << expected << "' in:\n"
                                                       << r.err;
  }
  // One message, one line; nothing written anywhere.
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_TRUE(fs::is_empty(tmp.path()));
}

INSTANTIATE_TEST_SUITE_P(Corpus, BadInputTest, ::testing::ValuesIn(Cases()),
                         [](const ::testing::TestParamInfo<BadCase>& info) {
                           std::string name = info.param.file;
                           for (char& ch : name) {
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           }
                           return name;
                         });

TEST(BadInputCorpusTest, EveryFileHasACase) {
  std::set<std::string> covered;
  for (const BadCase& c : Cases()) covered.insert(c.file);
  for (const auto& entry : fs::directory_iterator(kBadDir)) {
    EXPECT_TRUE(covered.count(entry.path().filename().string()))
        << entry.path() << " has no case in bad_input_test.cc";
  }
}

TEST(BadInputTest, OddButValidSamplesAreRead) {
  // BOM, CRLF, quoted cells, '+', comments and blank lines, reordered columns, slightly negative
  // values (dark-frame subtraction), a viewer and weights.
  const RunResult r =
      RunPhongfit({"check", "../good/scene.json", "--samples", "odd_but_valid.csv"}, {kGoodDir});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("odd_but_valid.csv: 3 samples"), std::string::npos) << r.err;
}

TEST(BadInputTest, LineWithoutEndIsRefusedWithoutReadingItAll) {
  TempDir tmp;
  WriteFile(tmp / "long.csv", "light,px,py,pz,nx,ny,nz,r,g,b\n" + std::string(20 << 20, '1'));
  const RunResult r = RunPhongfit(
      {"check", (kGoodDir / "scene.json").string(), "--samples", (tmp / "long.csv").string()});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("long.csv:2: line longer than 16 MiB"), std::string::npos) << r.err;
}

// ---------------------------------------------------------------------------------------------
// Exit codes (docs/errors.md).

TEST(ExitCodeTest, ZeroWhenAllIsWell) {
  const RunResult r = RunPhongfit(
      {"check", "scene.json", "--samples", "samples.csv", "-m", "material.json"}, {kGoodDir});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("scene.json: ok: 2 light(s); samples.csv: 3 samples"), std::string::npos);
}

TEST(ExitCodeTest, OneWhenTheFitIsNotUsable) {
  TempDir tmp;
  const std::string scene = (kGoodDir / "scene.json").string();
  ASSERT_EQ(RunPhongfit({"synth", "--scene", scene, "-m", (kGoodDir / "material.json").string(),
                         "-n", "2000", "--noise", "0.05", "-o", (tmp / "samples.csv").string()})
                .exit_code,
            0);
  const RunResult r = RunPhongfit({"fit", scene, "--samples", (tmp / "samples.csv").string(),
                                   "--max-iterations", "1", "-o", (tmp / "fit.json").string()});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("the fit is not usable"), std::string::npos) << r.err;
  // The result is still written, complete and marked as not converged.
  EXPECT_NE(ReadFile(tmp / "fit.json").find("\"converged\": false"), std::string::npos);
}

TEST(ExitCodeTest, TwoForBadUsage) {
  const std::string scene = (kGoodDir / "scene.json").string();
  const std::string material = (kGoodDir / "material.json").string();
  const std::string samples = (kGoodDir / "samples.csv").string();
  struct Usage {
    std::vector<std::string> args;
    std::string expected;
  };
  const std::vector<Usage> usages = {
      {{}, "A subcommand is required"},
      {{"frobnicate"}, "unknown subcommand 'frobnicate' (known: synth, fit, render,"},
      {{"fit"}, "no scene: give scene.json as an argument or with --scene"},
      {{"fit", "no_such_scene.json"}, "no_such_scene.json"},
      {{"fit", scene, "--samples", samples, "--max-iterations", "0"}, "--max-iterations"},
      {{"fit", scene, "--samples", samples, "--loss", "bogus"}, "--loss"},
      {{"fit", scene, "--samples", samples, "--fix", "kd=abc"},
       "--fix kd=abc: 'abc' is not a number"},
      {{"fit", scene, "--samples", samples, "--fix", "roughness=1"},
       "unknown parameter 'roughness'"},
      {{"synth", "--scene", scene, "-m", material, "-n", "-5", "-o", "x.csv"},
       "not in range 1 to 1000000000"},
      {{"synth", "--scene", scene, "-m", material, "-n", "0", "-o", "x.csv"},
       "not in range 1 to 1000000000"},
      {{"synth", "--scene", scene, "-m", material, "--noise", "-1", "-o", "x.csv"},
       "--noise: must be >= 0, got -1\n"},
      // The allowed range in words, not DBL_MAX in 300 digits.
      {{"fit", scene, "--samples", samples, "--threads", "-1"},
       "--threads: must be >= 0, got -1\n"},
      {{"fit", scene, "--samples", samples, "--loss-scale", "-0.5"},
       "--loss-scale: must be >= 0, got -0.5\n"},
      {{"synth", "--scene", scene, "-m", material, "-o", ""}, "output file name is empty"},
      {{"synth", "--scene", scene, "-m", material, "-o", "/no/such/dir/x.csv"},
       "/no/such/dir/x.csv: directory /no/such/dir does not exist"},
      {{"synth", "--scene", scene, "-m", material, "-o", "/tmp"},
       "/tmp: is a directory; expected a file name to write"},
  };
  for (const Usage& u : usages) {
    const RunResult r = RunPhongfit(u.args);
    std::string command;
    for (const std::string& a : u.args) command += " " + a;
    EXPECT_EQ(r.exit_code, 2) << command << "\n" << r.err;
    EXPECT_NE(r.err.find(u.expected), std::string::npos) << command << "\n" << r.err;
  }
}

TEST(ExitCodeTest, TwoWhenOutOfMemory) {
  // An input too large for the machine, not a bug: the allocation for 10⁹ samples cannot succeed
  // under a 1 GiB limit.
  RunOptions options;
  options.memory_limit_mb = 1024;
  const RunResult r = RunPhongfit({"synth", "--scene", (kGoodDir / "scene.json").string(), "-m",
                                   (kGoodDir / "material.json").string(), "-n", "1000000000", "-o",
                                   "/tmp/phongfit_never_written.csv"},
                                  options);
  if (kAddressSanitizer) {
    // AddressSanitizer's operator new aborts on failure instead of throwing std::bad_alloc, so
    // what can be checked here is that the run fails and writes nothing.
    EXPECT_NE(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("out of memory"), std::string::npos) << r.err;
  } else {
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("phongfit: error: out of memory"), std::string::npos) << r.err;
  }
  EXPECT_FALSE(fs::exists("/tmp/phongfit_never_written.csv"));
}

// ---------------------------------------------------------------------------------------------
// Outputs: atomic, never over an input, no temporaries left.

TEST(OutputTest, RefusesToOverwriteAnInputUnderAnyName) {
  TempDir tmp;
  for (const char* name : {"scene.json", "material.json", "samples.csv"}) {
    fs::copy_file(kGoodDir / name, tmp / name);
  }
  fs::create_directory(tmp / "sub");
  fs::create_symlink(tmp / "samples.csv", tmp / "link.csv");
  fs::create_hard_link(tmp / "material.json", tmp / "hard.json");
  struct Attempt {
    std::vector<std::string> args;
    std::string victim;
  };
  const std::vector<Attempt> attempts = {
      {{"fit", "scene.json", "--samples", "samples.csv", "-o", "scene.json"}, "scene.json"},
      {{"fit", "scene.json", "--samples", "samples.csv", "-o", "./samples.csv"}, "samples.csv"},
      {{"fit", "scene.json", "--samples", "samples.csv", "-o", "sub/../samples.csv"},
       "samples.csv"},
      {{"fit", "scene.json", "--samples", "samples.csv", "-o", "link.csv"}, "samples.csv"},
      {{"fit", "scene.json", "--samples", "samples.csv", "--truth", "material.json", "-o",
        "hard.json"},
       "material.json"},
      {{"render", "--scene", "scene.json", "-m", "material.json", "--samples", "samples.csv", "-o",
        "samples.csv"},
       "samples.csv"},
      {{"render", "--scene", "scene.json", "-m", "material.json", "--samples", "samples.csv", "-o",
        "material.json"},
       "material.json"},
      {{"synth", "--scene", "scene.json", "-m", "material.json", "-o", "scene.json"}, "scene.json"},
  };
  for (const Attempt& a : attempts) {
    const std::string before = ReadFile(tmp / a.victim);
    const RunResult r = RunPhongfit(a.args, {tmp.path()});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("refusing to overwrite the input file"), std::string::npos) << r.err;
    EXPECT_EQ(ReadFile(tmp / a.victim), before);
    EXPECT_TRUE(tmp.Temporaries().empty());
  }
}

TEST(OutputTest, FailedRunLeavesExistingOutputUntouched) {
  TempDir tmp;
  const std::string previous = "a previous, good output\n";
  WriteFile(tmp / "out.csv", previous);
  const std::string scene = (kGoodDir / "scene.json").string();
  // Fails after reading its inputs: the last row of the samples is bad.
  RunResult r = RunPhongfit(
      {"render", "--scene", scene, "-m", (kGoodDir / "material.json").string(), "--samples",
       (kBadDir / "truncated.csv").string(), "-o", (tmp / "out.csv").string()});
  EXPECT_EQ(r.exit_code, 2);
  // Fails while writing: the rendered values are infinite.
  r = RunPhongfit({"render", "--scene", scene, "-m", (kBadDir / "material_huge.json").string(),
                   "--samples", (kGoodDir / "samples.csv").string(), "-o",
                   (tmp / "out.csv").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(ReadFile(tmp / "out.csv"), previous);
  EXPECT_TRUE(tmp.Temporaries().empty());
}

// Sends `signal_number` to a synth run once its temporary output exists, i.e. in the middle of
// writing; the run must die of the signal, leave the previous output as it was and remove its
// temporary. Returns false if the run finished before the temporary was seen (too fast to catch).
bool InterruptWhileWriting(int signal_number, int num_samples) {
  TempDir tmp;
  const std::string previous = "a previous, good output\n";
  WriteFile(tmp / "out.csv", previous);
  bool signalled = false;
  RunOptions options;
  options.while_alive = [&](pid_t pid) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (std::chrono::steady_clock::now() < deadline) {
      if (!tmp.Temporaries().empty()) {
        ::kill(pid, signal_number);
        signalled = true;
        return;
      }
      siginfo_t info{};
      if (::waitid(P_PID, pid, &info, WEXITED | WNOHANG | WNOWAIT) == 0 && info.si_pid == pid) {
        return;  // finished already
      }
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  };
  const RunResult r = RunPhongfit({"synth", "--scene", (kGoodDir / "scene.json").string(), "-m",
                                   (kGoodDir / "material.json").string(), "-n",
                                   std::to_string(num_samples), "-o", (tmp / "out.csv").string()},
                                  options);
  if (!signalled) {
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return false;
  }
  EXPECT_EQ(r.signal, signal_number) << "exit code " << r.exit_code << ": " << r.err;
  EXPECT_EQ(ReadFile(tmp / "out.csv"), previous);
  EXPECT_TRUE(tmp.Temporaries().empty());
  return true;
}

TEST(OutputTest, SignalDuringWriteRemovesTheTemporary) {
  for (const int signal_number : {SIGTERM, SIGINT, SIGHUP}) {
    bool caught = false;
    for (int n = 200000; n <= 3200000 && !caught; n *= 4) {
      caught = InterruptWhileWriting(signal_number, n);
    }
    EXPECT_TRUE(caught) << "never caught a run while it wrote (signal " << signal_number << ")";
  }
}

// ---------------------------------------------------------------------------------------------
// The progress bar: on a terminal only, and not with --quiet.

// Runs the binary on a pseudo-terminal; returns all it printed.
std::string RunOnTerminal(const std::vector<std::string>& args) {
  std::vector<std::string> argv_strings = {PHONGFIT_BINARY};
  argv_strings.insert(argv_strings.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_strings) argv.push_back(a.data());
  argv.push_back(nullptr);
  int master = -1;
  const pid_t pid = ::forkpty(&master, nullptr, nullptr, nullptr);
  if (pid == 0) {
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  std::string output;
  char buffer[4096];
  while (true) {
    const ssize_t n = ::read(master, buffer, sizeof(buffer));
    if (n > 0) {
      output.append(buffer, n);
    } else if (n < 0 && errno == EINTR) {
      continue;
    } else {
      break;  // EIO once the child has closed the terminal
    }
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  ::close(master);
  return output;
}

TEST(ProgressTest, ShownOnATerminalOnly) {
  TempDir tmp;
  const std::string scene = (kGoodDir / "scene.json").string();
  const std::string samples = (tmp / "samples.csv").string();
  ASSERT_EQ(RunPhongfit({"synth", "--scene", scene, "-m", (kGoodDir / "material.json").string(),
                         "-n", "30000", "-o", samples})
                .exit_code,
            0);
  const std::string shown = RunOnTerminal({"check", scene, "--samples", samples});
  EXPECT_NE(shown.find("samples.csv ["), std::string::npos) << shown;
  EXPECT_NE(shown.find("100%"), std::string::npos) << shown;
  EXPECT_NE(shown.find("\r\033[K"), std::string::npos) << "the bar is not erased: " << shown;

  const std::string quiet = RunOnTerminal({"check", scene, "--samples", samples, "--quiet"});
  EXPECT_EQ(quiet.find("samples.csv ["), std::string::npos) << quiet;
  EXPECT_EQ(quiet.find('%'), std::string::npos) << quiet;
  // fit -q reads the same CSV without a bar too (it showed one).
  const std::string quiet_fit =
      RunOnTerminal({"fit", scene, "--samples", samples, "-q", "-o", (tmp / "fit.json").string()});
  EXPECT_EQ(quiet_fit.find("samples.csv ["), std::string::npos) << quiet_fit;

  const RunResult piped = RunPhongfit({"check", scene, "--samples", samples});
  EXPECT_EQ(piped.exit_code, 0);
  EXPECT_EQ(piped.err.find('\r'), std::string::npos) << piped.err;
  EXPECT_EQ(piped.err.find('%'), std::string::npos) << piped.err;
}

}  // namespace
}  // namespace phongfit

#include "phongfit/core/samples.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <glm/geometric.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "phongfit/core/error.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;

SampleSet Parse(const std::string& text, size_t num_lights = 2) {
  std::istringstream in(text);
  return ParseSamplesCsv(in, "s.csv", num_lights);
}

std::string ErrorOf(const std::string& text) {
  try {
    Parse(text);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

const char kHeader[] = "light,px,py,pz,nx,ny,nz,r,g,b\n";

TEST(ParseSamplesCsvTest, ReadsRowsAndNormalisesNormals) {
  const SampleSet s = Parse(std::string(kHeader) + "1,1,2,3,0,0,2,0.5,-0.01,0.25\n");
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s.light[0], 1);
  EXPECT_EQ(s.position[0], glm::dvec3(1, 2, 3));
  EXPECT_EQ(s.normal[0], glm::dvec3(0, 0, 1));
  EXPECT_EQ(s.value[0], (Rgb{0.5, -0.01, 0.25}));  // slightly negative values are kept
  EXPECT_TRUE(s.weight.empty());
  EXPECT_TRUE(s.viewer.empty());
}

// Random rows read two ways, bit for bit: as plain numbers and commas (the fast path, each cell
// parsed where it lies) and written so that every row takes the general path (SplitCells, then
// each cell): a space after a comma, a quoted cell, a '+', a CRLF, a tab. Numbers of every form:
// shortest round-trip, fixed and exponent notation, integers, leading '.', signed zeros.
TEST(ParseSamplesCsvTest, PlainRowsParseAsTheGeneralPathDoes) {
  const unsigned seed = static_cast<unsigned>(::testing::UnitTest::GetInstance()->random_seed());
  SCOPED_TRACE("seed " + std::to_string(seed) + " (gtest --gtest_random_seed)");
  std::mt19937_64 random(seed);
  const auto number = [&](std::string* out) {
    const double x = std::ldexp(std::uniform_real_distribution<double>(-1, 1)(random),
                                std::uniform_int_distribution<int>(-40, 40)(random));
    char buffer[64];
    switch (random() % 6) {
      case 0:
        std::snprintf(buffer, sizeof(buffer), "%.17g", x);
        break;
      case 1:
        std::snprintf(buffer, sizeof(buffer), "%.6f", x);
        break;
      case 2:
        std::snprintf(buffer, sizeof(buffer), "%.12e", x);
        break;
      case 3:
        std::snprintf(buffer, sizeof(buffer), "%d", static_cast<int>(random() % 2000) - 1000);
        break;
      case 4:
        std::snprintf(buffer, sizeof(buffer), "%s.%u", random() % 2 ? "-" : "",
                      static_cast<unsigned>(random() % 100000));
        break;
      default:
        std::snprintf(buffer, sizeof(buffer), "%s", random() % 2 ? "-0" : "0.0");
    }
    *out += buffer;
  };
  std::string plain = "light,px,py,pz,nx,ny,nz,r,g,b,weight\n", general = plain;
  for (int i = 0; i < 2000; ++i) {
    std::string cells[11];
    cells[0] = std::to_string(random() % 2);
    for (int c = 1; c < 11; ++c) number(&cells[c]);
    cells[4] = "1" + std::to_string(random() % 9);   // a normal with a direction
    if (cells[10][0] == '-') cells[10].erase(0, 1);  // a weight not below 0
    const int changed = static_cast<int>(random() % 11);
    for (int c = 0; c < 11; ++c) {
      plain += (c > 0 ? "," : "") + cells[c];
      std::string cell = cells[c];
      if (c == changed) {
        switch (i % 5) {
          case 0:
            cell = " " + cell;
            break;
          case 1:
            cell = "\"" + cell + "\"";
            break;
          case 2:
            cell = cell[0] == '-' ? cell + "\t" : "+" + cell;
            break;
          case 3:
            cell = cell + " ";
            break;
          default:
            cell = "\t" + cell;
        }
      }
      general += (c > 0 ? "," : "") + cell;
    }
    plain += "\n";
    general += i % 7 == 0 ? "\r\n" : "\n";
  }
  const SampleSet a = Parse(plain), b = Parse(general);
  ASSERT_EQ(a.size(), 2000u);
  ASSERT_EQ(b.size(), 2000u);
  EXPECT_EQ(std::memcmp(a.position.data(), b.position.data(), a.size() * 24), 0);
  EXPECT_EQ(std::memcmp(a.normal.data(), b.normal.data(), a.size() * 24), 0);
  EXPECT_EQ(std::memcmp(a.value.data(), b.value.data(), a.size() * 24), 0);
  EXPECT_EQ(std::memcmp(a.weight.data(), b.weight.data(), a.size() * 8), 0);
  EXPECT_EQ(a.light, b.light);
}

TEST(ParseSamplesCsvTest, SpreadsheetExportsAreRead) {
  const std::string plain = std::string(kHeader) + "0,0,0,1,0,0,1,0.5,0.25,1\n";
  const std::string odd =
      "\xEF\xBB\xBF\"light\",\"px\",py,pz,nx,ny,nz,r,g,b\r\n\r\n"
      "\"0\", 0 ,+0,1,0,0,1,\"0.5\",2.5e-1,1\r\n";
  const SampleSet a = Parse(plain), b = Parse(odd);
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(a.value[0], b.value[0]);
  EXPECT_EQ(a.position[0], b.position[0]);
}

TEST(ParseSamplesCsvTest, ErrorsNameLineColumnAndValue) {
  EXPECT_EQ(ErrorOf(std::string(kHeader) + "0,0,0,1,0,0,1,0.5,NAN,1\n"),
            "s.csv:2:9 (column 'g'): expected a finite number (got 'NAN')");
  EXPECT_EQ(ErrorOf(std::string(kHeader) + "2,0,0,1,0,0,1,0.5,0.5,1\n"),
            "s.csv:2:1 (column 'light'): expected a light index from 0 to 1 (the scene's lights, "
            "counted from 0) (got '2')");
  EXPECT_EQ(ErrorOf(kHeader), "s.csv:1: no samples: the file has a header but no rows");
  EXPECT_EQ(ErrorOf(""),
            "s.csv: empty file: expected a header line (light,px,py,pz,nx,ny,nz,r,g,b)");
  EXPECT_EQ(ErrorOf(std::string(kHeader) + "0,0,0,1,0,0,1,0.5,0.5,1\n0,0,0"),
            "s.csv:3: expected 10 cells as in the header, got 3 (the last line is incomplete: is "
            "the file truncated?)");
}

TEST(ParseSamplesCsvTest, LinesAcrossBlockBoundariesAreWhole) {
  // Rows of varying length over several read blocks (the first is 64 KiB, then they grow).
  std::string text = kHeader;
  size_t rows = 0;
  while (text.size() < (3u << 20)) {
    text += std::to_string(rows % 2) + ",0,0," + std::to_string(rows) + ",0,0,1," +
            std::string(rows % 17, '0') + "0.5,0.25," + std::to_string(rows) + "\n";
    ++rows;
  }
  const SampleSet s = Parse(text);
  ASSERT_EQ(s.size(), rows);
  for (size_t i = 0; i < rows; ++i) {
    ASSERT_EQ(s.position[i].z, static_cast<double>(i)) << i;
    ASSERT_EQ(s.value[i][2], static_cast<double>(i)) << i;
  }
}

// The text is parsed a block (4 MiB) at a time in pieces on several threads: rows, their order
// and their row numbers, and the first error in the file, whatever the thread count — with
// comment and blank lines anywhere (runs of them too), rows of any length, a viewer
// and a weight, and a last line without its '\n'.
TEST(ParseSamplesCsvTest, ParallelPiecesGiveTheFilesRowsAndFirstError) {
  std::string text = "light,px,py,pz,nx,ny,nz,r,g,b,vx,vy,vz,weight\n";
  std::vector<size_t> line_of_row;  // each row's line number, for the errors below
  size_t line = 1;
  for (size_t i = 0; text.size() < (11u << 20); ++i) {
    if (i % 1000 == 7) {  // a comment line, a blank one, now and then a run of them
      const size_t run = i % 50000 == 7 ? 3000 : 1;
      for (size_t k = 0; k < run; ++k) text += k % 2 ? "\n" : "# a comment, 1,2,3\n", ++line;
    }
    text += std::to_string(i % 2) + ",0,0," + std::to_string(i) + ",0,0,1," +
            std::string(i % 23, '0') + "0.5,0.25," + std::to_string(i) + ",0,0,9," +
            std::to_string(i % 5) + "\n";
    line_of_row.push_back(++line);
  }
  text.pop_back();  // the last line unterminated
  const size_t rows = line_of_row.size();
  for (int threads : {1, 2, 3, 8}) {
    SCOPED_TRACE("threads " + std::to_string(threads));
    struct Rows : SampleSink {
      void Begin(size_t, bool, bool) override {}
      void Add(const SampleRow& row) override {
        ASSERT_EQ(row.row, index.size());
        index.push_back(row.row);
        z.push_back(row.position.z);
        b.push_back(row.value[2]);
        ASSERT_NE(row.viewer, nullptr);
        viewer_z.push_back(row.viewer->z);
        weight.push_back(row.weight);
      }
      std::vector<size_t> index;
      std::vector<double> z, b, viewer_z, weight;
    } sink;
    std::istringstream in(text);
    ASSERT_EQ(ParseSamplesCsv(in, "s.csv", 2, &sink, nullptr, threads), rows);
    ASSERT_EQ(sink.z.size(), rows);
    for (size_t i = 0; i < rows; ++i) {
      ASSERT_EQ(sink.z[i], static_cast<double>(i)) << i;
      ASSERT_EQ(sink.b[i], static_cast<double>(i)) << i;
      ASSERT_EQ(sink.viewer_z[i], 9.0) << i;
      ASSERT_EQ(sink.weight[i], static_cast<double>(i % 5)) << i;
    }
    // Two bad rows far apart (in different blocks; in one block, different pieces; in one
    // piece): the first is the one named.
    for (const auto& [first, second] : {std::pair<size_t, size_t>{70001, 95000},
                                        {100000, 140000},
                                        {60000, 60001},
                                        {rows - 1, rows - 1}}) {
      std::string bad = text;
      for (size_t row : {second, first}) {  // from the end, so the first's place is unchanged
        // Row r's line starts after the (line_of_row[r] − 1)th '\n'.
        size_t at = 0;
        for (size_t l = 1; l < line_of_row[row]; ++l) at = bad.find('\n', at) + 1;
        bad.insert(at, "x");
      }
      std::istringstream bad_in(bad);
      SampleSet ignored;
      SampleSetSink ignored_sink(&ignored);
      try {
        ParseSamplesCsv(bad_in, "s.csv", 2, &ignored_sink, nullptr, threads);
        ADD_FAILURE() << "no error for rows " << first << ", " << second;
      } catch (const InputError& e) {
        const std::string expected = "s.csv:" + std::to_string(line_of_row[first]) +
                                     ":1 (column 'light'): expected a number";
        EXPECT_EQ(std::string(e.what()).substr(0, expected.size()), expected);
      }
    }
  }
  // A last line cut short is named as such in a later block too.
  EXPECT_NE(ErrorOf(text.substr(0, text.rfind(','))).find("the last line is incomplete"),
            std::string::npos);
}

TEST(SamplesCsvFileTest, RoundTripIsExactAndReportsProgress) {
  SampleSet samples;
  for (int i = 0; i < 50000; ++i) {
    samples.light.push_back(i % 3);
    samples.position.emplace_back(0.1 * i, -1.0 / (i + 1), 3.0);
    samples.normal.emplace_back(0.6, 0.0, 0.8);
    samples.value.push_back({1.0 / 3.0 + i, -1e-3, 2.5e-300});
    samples.weight.push_back(0.5 + i % 2);
  }
  std::string name = (fs::temp_directory_path() / "phongfit_samples_XXXXXX").string();
  const fs::path dir = ::mkdtemp(name.data());
  const fs::path path = dir / "s.csv";
  WriteSamplesCsv(path, samples);
  uint64_t last_done = 0, last_total = 0, calls = 0;
  const SampleSet back = ReadSamplesCsv(path, 3, [&](uint64_t done, uint64_t total) {
    EXPECT_GE(done, last_done);
    last_done = done;
    last_total = total;
    ++calls;
  });
  EXPECT_GT(calls, 1u);
  EXPECT_EQ(last_total, fs::file_size(path));
  EXPECT_EQ(last_done, last_total);
  ASSERT_EQ(back.size(), samples.size());
  for (size_t i = 0; i < samples.size(); ++i) {
    ASSERT_EQ(back.light[i], samples.light[i]);
    ASSERT_EQ(back.position[i], samples.position[i]);
    ASSERT_EQ(back.value[i], samples.value[i]);
    ASSERT_EQ(back.weight[i], samples.weight[i]);
    ASSERT_NEAR(glm::length(back.normal[i] - samples.normal[i]), 0.0, 1e-15);
  }
  fs::remove_all(dir);
}

// File-level tests: the whole path through ReadSamplesCsv and WriteSamplesCsv.
class SamplesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("phongfit_samples_test_" +
            std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path Write(const std::string& text) {
    const fs::path path = dir_ / "samples.csv";
    std::ofstream(path, std::ios::binary) << text;
    return path;
  }

  // The message of the InputError reading `text` throws.
  std::string ErrorOf(const std::string& text, size_t num_lights = 2) {
    try {
      ReadSamplesCsv(Write(text), num_lights);
    } catch (const InputError& e) {
      return e.what();
    }
    ADD_FAILURE() << "no error for:\n" << text;
    return "";
  }

  fs::path dir_;
};

TEST_F(SamplesTest, RoundTripIsExact) {
  SampleSet samples;
  samples.light = {0, 1};
  samples.position = {{0.1, 0.2, 0.3}, {1.0 / 3.0, -2.0, 1e-300}};
  samples.normal = {{0.0, 0.0, 1.0}, {0.6, 0.0, 0.8}};
  samples.value = {{0.1, 0.2, 0.30000000000000004}, {1e10, -1e-5, 0.0}};
  samples.weight = {1.0, 0.25};
  samples.viewer = {{0, 0, 5}, {1, 2, 3}};
  const fs::path path = dir_ / "out.csv";
  WriteSamplesCsv(path, samples);
  const SampleSet back = ReadSamplesCsv(path, 2);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back.light, samples.light);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(back.position[i], samples.position[i]);
    EXPECT_EQ(back.value[i], samples.value[i]);
    EXPECT_EQ(back.viewer[i], samples.viewer[i]);
    EXPECT_EQ(back.weight[i], samples.weight[i]);
  }
  // No temporary file is left beside the output.
  size_t files = 0;
  for (const auto& entry : fs::directory_iterator(dir_)) files += entry.is_regular_file();
  EXPECT_EQ(files, 1u);
}

TEST_F(SamplesTest, ColumnsByNameInAnyOrderAndNormalsNormalised) {
  const SampleSet s = ReadSamplesCsv(
      Write("# a comment\nb,g,r,nz,ny,nx,pz,py,px,light\n0.3,0.2,0.1,2,0,0,1,2,3,1\n\n"), 2);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s.light[0], 1);
  EXPECT_EQ(s.position[0], glm::dvec3(3, 2, 1));
  EXPECT_EQ(s.normal[0], glm::dvec3(0, 0, 1));
  EXPECT_EQ(s.value[0], (Rgb{0.1, 0.2, 0.3}));
  EXPECT_TRUE(s.weight.empty());
  EXPECT_TRUE(s.viewer.empty());
}

TEST_F(SamplesTest, WindowsLineEndingsAndSpaces) {
  const SampleSet s = ReadSamplesCsv(
      Write("light, px, py, pz, nx, ny, nz, r, g, b\r\n0, 0, 0, 1, 0, 0, 1, 0.5, 0.5, 0.5\r\n"), 1);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s.value[0][2], 0.5);
}

TEST_F(SamplesTest, ErrorsNameFileLineColumnAndValue) {
  const std::string header = "light,px,py,pz,nx,ny,nz,r,g,b\n";
  std::string e = ErrorOf(header + "0,0,0,1,0,0,1,0.5,abc,0.5\n");
  EXPECT_NE(e.find("samples.csv:2:9"), std::string::npos) << e;
  EXPECT_NE(e.find("'g'"), std::string::npos) << e;
  EXPECT_NE(e.find("abc"), std::string::npos) << e;

  e = ErrorOf(header + "0,0,0,1,0,0,1,0.5,0.5,0.5\n2,0,0,1,0,0,1,0.5,0.5,0.5\n");
  EXPECT_NE(e.find(":3:1"), std::string::npos) << e;
  EXPECT_NE(e.find("light index from 0 to 1"), std::string::npos) << e;

  e = ErrorOf(header + "0,0,0,1,0,0,0,0.5,0.5,0.5\n");
  EXPECT_NE(e.find("cannot be normalised"), std::string::npos) << e;

  e = ErrorOf(header + "0,0,0,1,0,0,1,nan,0.5,0.5\n");
  EXPECT_NE(e.find("finite"), std::string::npos) << e;

  e = ErrorOf(header + "0,0,0,1,0,0,1,0.5,0.5\n");
  EXPECT_NE(e.find("expected 10 cells as in the header, got 9"), std::string::npos) << e;

  e = ErrorOf("light,px,py,pz,nx,ny,nz,r,g\n");
  EXPECT_NE(e.find("'b'"), std::string::npos) << e;

  e = ErrorOf("light,px,py,pz,nx,ny,nz,r,g,b,colour\n");
  EXPECT_NE(e.find("unknown column"), std::string::npos) << e;

  e = ErrorOf(header);
  EXPECT_NE(e.find("no samples"), std::string::npos) << e;

  e = ErrorOf("");
  EXPECT_NE(e.find("empty file"), std::string::npos) << e;

  e = ErrorOf("light,px,py,pz,nx,ny,nz,r,g,b,vx\n");
  EXPECT_NE(e.find("vx, vy, vz"), std::string::npos) << e;

  e = ErrorOf(header.substr(0, header.size() - 1) + ",weight\n0,0,0,1,0,0,1,0.5,0.5,0.5,-1\n");
  EXPECT_NE(e.find("non-negative weight"), std::string::npos) << e;
}

TEST_F(SamplesTest, MissingFile) {
  try {
    ReadSamplesCsv(dir_ / "nope.csv", 1);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("nope.csv: cannot open"), std::string::npos);
  }
}

// ---- SampleView: columns read in place ----

// Ten rows as interleaved records (light, p, n, rgb, weight), the way a packed record array holds
// them: every double column has a stride of 84 bytes and most are unaligned.
struct ViewRows {
  static constexpr size_t kRecord = sizeof(int32_t) + 10 * sizeof(double);
  std::vector<unsigned char> bytes = std::vector<unsigned char>(10 * kRecord);
  SampleView view;

  ViewRows() {
    view.size = 10;
    view.light32 = {bytes.data(), kRecord};
    StridedColumn<double>* columns[] = {&view.px, &view.py, &view.pz, &view.nx, &view.ny,
                                        &view.nz, &view.r,  &view.g,  &view.b,  &view.weight};
    for (size_t c = 0; c < 10; ++c) {
      *columns[c] = {bytes.data() + sizeof(int32_t) + c * sizeof(double), kRecord};
    }
    for (size_t i = 0; i < 10; ++i) {
      Set(i, 0, static_cast<double>(i % 2));  // light
      for (int c = 1; c <= 10; ++c) Set(i, c, 0.5);
      Set(i, 6, 2.0);  // nz: not unit
    }
  }
  // Column c (0 light, 1 … 9 px … b, 10 weight) of row i.
  void Set(size_t i, int c, double x) {
    unsigned char* at = bytes.data() + i * kRecord;
    if (c == 0) {
      const auto light = static_cast<int32_t>(x);
      std::memcpy(at, &light, sizeof(light));
    } else {
      std::memcpy(at + sizeof(int32_t) + (c - 1) * sizeof(double), &x, sizeof(x));
    }
  }
  std::string ErrorOf(size_t num_lights = 2) const {
    try {
      CheckSampleView(view, num_lights);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
};

TEST(SampleViewTest, ReadsUnalignedStridedColumns) {
  ViewRows rows;
  rows.Set(3, 2, -1.25);  // py
  EXPECT_EQ(rows.ErrorOf(), "");
  EXPECT_EQ(rows.view.Light(3), 1);
  EXPECT_EQ(rows.view.Position(3), glm::dvec3(0.5, -1.25, 0.5));
  EXPECT_EQ(rows.view.Normal(3), glm::dvec3(0.5, 0.5, 2.0));  // as given
  EXPECT_EQ(rows.view.Weight(3), 0.5);
  EXPECT_FALSE(rows.view.HasViewer());
}

TEST(SampleViewTest, NormalisesAsTheCsvReaderDoes) {
  const SampleSet csv = Parse(std::string(kHeader) + "0,0,0,0,0.5,0.5,2,1,1,1\n");
  glm::dvec3 n;
  ASSERT_TRUE(NormalizeNormal({0.5, 0.5, 2.0}, &n));
  EXPECT_EQ(n, csv.normal[0]);  // to the bit
  EXPECT_FALSE(NormalizeNormal({0.0, 1e-13, 0.0}, &n));
  EXPECT_FALSE(NormalizeNormal({NAN, 0.0, 1.0}, &n));
}

TEST(SampleViewTest, ErrorsNameTheColumnRowAndValue) {
  {
    ViewRows rows;
    rows.Set(4, 4, NAN);  // nx
    EXPECT_EQ(rows.ErrorOf(), "samples: column 'nx', row 4: expected a finite number (got nan)");
  }
  {
    ViewRows rows;
    rows.Set(7, 0, 2);
    EXPECT_EQ(rows.ErrorOf(),
              "samples: column 'light', row 7: expected a light index from 0 to 1 (the scene's "
              "lights, counted from 0) (got 2)");
    EXPECT_EQ(rows.ErrorOf(0), "samples: column 'light', row 0: the scene has no lights (got 0)");
  }
  {
    ViewRows rows;
    for (int c = 4; c <= 6; ++c) rows.Set(2, c, 0.0);
    EXPECT_EQ(rows.ErrorOf(), "samples: row 2: normal (0, 0, 0) cannot be normalised");
  }
  {
    ViewRows rows;
    rows.Set(6, 1, -1e300);  // px: its distance to a light would be infinite
    EXPECT_EQ(rows.ErrorOf(),
              "samples: row 6: position (-1e+300, 0.5, 0.5) is too far out: its coordinates must "
              "lie within ±1e150, for the distances between points and their squares to be "
              "finite numbers");
  }
  {
    ViewRows rows;
    rows.Set(5, 10, -0.5);
    EXPECT_EQ(rows.ErrorOf(),
              "samples: column 'weight', row 5: expected a non-negative weight (got -0.5)");
  }
  {
    ViewRows rows;
    rows.view.g = {};
    EXPECT_EQ(rows.ErrorOf(), "samples: lacks the required column 'g'");
    rows.view.g = rows.view.r;
    rows.view.light32 = {};
    EXPECT_EQ(rows.ErrorOf(), "samples: lacks the required column 'light'");
  }
  {
    ViewRows rows;
    rows.view.vx = rows.view.px;
    EXPECT_EQ(rows.ErrorOf(), "samples: has some but not all of the columns vx, vy, vz");
    rows.view.vy = rows.view.py, rows.view.vz = rows.view.pz;
    EXPECT_EQ(rows.ErrorOf(), "");
    rows.view.size = 0;
    rows.view.name = "arrays";
    EXPECT_EQ(rows.ErrorOf(), "arrays: no samples: the columns are empty");
  }
}

}  // namespace
}  // namespace phongfit

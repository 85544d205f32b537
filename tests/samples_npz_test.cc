// Samples as a NumPy archive (src/samples_npz.cc, src/samples_npz_read.cc): the .npz round trip is
// exact and gives the CSV path's rows bit for bit; what NumPy writes (np.savez_compressed, mixed
// dtypes, either byte order) is read; every malformed archive is a clear error naming the file and
// the array, exit 2.
#include <gtest/gtest.h>
#include <zlib.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "phongfit/core/error.h"
#include "phongfit/core/samples.h"
#include "phongfit/core/synth.h"
#include "phongfit/fit/fit_data.h"
#include "process_util.h"
#include "test_util.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;
using testing::PointLight;
using testing::RunPhongfit;
using testing::SameBits;
using testing::ScratchDir;
using testing::SphereScene;

const fs::path kGoodDir = fs::path(PHONGFIT_SOURCE_DIR) / "tests" / "data" / "good";

void ExpectSameSamples(const SampleSet& a, const SampleSet& b) {
  EXPECT_TRUE(SameBits(a.light, b.light));
  EXPECT_TRUE(SameBits(a.position, b.position));
  EXPECT_TRUE(SameBits(a.normal, b.normal));
  EXPECT_TRUE(SameBits(a.value, b.value));
  EXPECT_TRUE(SameBits(a.weight, b.weight));
  EXPECT_TRUE(SameBits(a.viewer, b.viewer));
}

SampleSet Synthetic(bool extras) {
  const Scene scene = SphereScene({PointLight(2, 3, 4), PointLight(-4, 1, 6, {0.9, 0.7, 0.5})});
  SynthOptions synth;
  synth.num_samples = 10000;  // more than one block of rows (4096)
  synth.noise = 0.01;
  SampleSet samples = Synthesize(scene, testing::MakeMaterial(40.0), synth);
  if (extras) {
    for (size_t i = 0; i < samples.size(); ++i) {
      samples.weight.push_back(0.5 + (i % 7) * 0.125);
      samples.viewer.push_back({1e-3 * i, -0.25, 5.0 + 1e-7 * i});
    }
  }
  return samples;
}

TEST(SamplesNpzTest, RoundTripIsExactAndMatchesTheCsvPath) {
  ScratchDir dir;
  for (bool extras : {false, true}) {
    const SampleSet samples = Synthetic(extras);
    WriteSamples(dir / "s.npz", samples);
    WriteSamples(dir / "s.csv", samples);
    // The format by content: the archive under a CSV name is read as one.
    fs::copy_file(dir / "s.npz", dir / "archive.csv", fs::copy_options::overwrite_existing);
    const SampleSet from_npz = ReadSamples(dir / "s.npz", 2);
    const SampleSet from_csv = ReadSamples(dir / "s.csv", 2);
    const SampleSet by_content = ReadSamples(dir / "archive.csv", 2);
    // The written rows come back exactly (normals are renormalised: equal to rounding).
    EXPECT_TRUE(SameBits(from_npz.light, samples.light));
    EXPECT_TRUE(SameBits(from_npz.position, samples.position));
    EXPECT_TRUE(SameBits(from_npz.value, samples.value));
    EXPECT_TRUE(SameBits(from_npz.weight, samples.weight));
    EXPECT_TRUE(SameBits(from_npz.viewer, samples.viewer));
    ExpectSameSamples(from_npz, from_csv);
    ExpectSameSamples(by_content, from_csv);
  }
}

// Rows a block of the reader (src/samples_npz_read.cc kBlockRows), in both ways of reading.
constexpr size_t kBlockRows = 8192;

// The rows of an archive of several blocks are the same on any number of threads, and of several
// problems the one a reader of one column and one row at a time meets first is reported: a
// block's columns are read before its rows are checked. The same error for a sink that takes
// blocks in any order (the fit's, FitDataBuilder) as for one that takes rows in order.
TEST(SamplesNpzTest, ThreadsGiveTheSameRowsAndTheFirstError) {
  ScratchDir dir;
  const Scene scene = SphereScene({PointLight(2, 3, 4), PointLight(-4, 1, 6, {0.9, 0.7, 0.5})});
  SynthOptions synth;
  synth.num_samples = 100000;  // 13 blocks, the last part full
  SampleSet samples = Synthesize(scene, testing::MakeMaterial(40.0), synth);
  for (size_t i = 0; i < samples.size(); ++i) samples.viewer.push_back({1e-3 * i, -0.25, 5.0});
  WriteSamples(dir / "good.npz", samples);
  const SampleSet one = [&] {
    SampleSet out;
    SampleSetSink sink(&out);
    ReadSamplesNpz(dir / "good.npz", 2, &sink, nullptr, 1);
    return out;
  }();
  ExpectSameSamples(one, ReadSamples(dir / "good.npz", 2));
  EXPECT_TRUE(SameBits(one.position, samples.position));
  for (int threads : {2, 3, 8}) {
    SampleSet out;
    SampleSetSink sink(&out);
    EXPECT_EQ(ReadSamplesNpz(dir / "good.npz", 2, &sink, nullptr, threads), samples.size());
    ExpectSameSamples(out, one);
  }
  // A sink that fails stops the reading (the thread that reads ahead too) with its error.
  struct FailingSink : SampleSink {
    void Begin(size_t, bool, bool) override {}
    void Add(const SampleRow& row) override {
      if (row.row == 40000) throw std::runtime_error("sink full");
    }
  };
  for (int threads : {1, 2}) {
    FailingSink failing;
    EXPECT_THROW(ReadSamplesNpz(dir / "good.npz", 2, &failing, nullptr, threads),
                 std::runtime_error);
  }
  struct Case {
    std::string name;
    std::vector<std::pair<size_t, int>> problems;  // row, what: 0 zero normal, 1 light, 2 NaN px
    std::string message;
    size_t first_row;  // the row of the error reported
  };
  static_assert(65536 % kBlockRows == 0 && kBlockRows > 8000);
  const std::vector<Case> cases = {
      // Two row problems in one block, jobs apart, and a column's in the next block.
      {"rows",
       {{65536 + 8200, 2}, {65536 + 6465, 1}, {65536 + 4465, 0}},
       "arrays nx, ny, nz, row 70001:",
       65536 + 4465},
      // A column's problem in the block beats an earlier row's in it.
      {"column_first", {{70001, 0}, {65536 + 7000, 2}}, "array 'px', row 72536:", 72536},
      // The earlier block's row problem beats a later block's column.
      {"block_first", {{65535, 1}, {65536, 2}}, "array 'light', row 65535:", 65535},
  };
  for (const Case& c : cases) {
    SampleSet bad = samples;
    for (const auto& [row, what] : c.problems) {
      if (what == 0) bad.normal[row] = glm::dvec3(0.0);
      if (what == 1) bad.light[row] = 7;
      if (what == 2) bad.position[row].x = NAN;
    }
    const fs::path file = dir / (c.name + ".npz");
    WriteSamples(file, bad);
    for (int threads : {1, 2, 3}) {
      SCOPED_TRACE(c.name + ", threads " + std::to_string(threads));
      SampleSet out;
      SampleSetSink sink(&out);
      try {
        ReadSamplesNpz(file, 2, &sink, nullptr, threads);
        ADD_FAILURE() << "no error";
      } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find(c.message), std::string::npos) << e.what();
      }
      // The blocks before the failing one, and no more, were handed on (as a serial reader
      // hands them on before it meets the error).
      EXPECT_EQ(out.size(), c.first_row / kBlockRows * kBlockRows);
      FitDataBuilder builder(scene, ShadingModel::kBlinnPhong);
      ASSERT_TRUE(builder.TakesBlocks());
      try {
        ReadSamplesNpz(file, 2, &builder, nullptr, threads);
        ADD_FAILURE() << "no error";
      } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find(c.message), std::string::npos) << e.what();
      }
    }
  }
}

// Where the blocks are read in any order, each member's CRC is made of its blocks' CRCs: a
// damaged byte in any block, the last too, is found; the lights read ahead must be the lights the
// blocks read (here the sink rewrites one in the file between the two).
TEST(SamplesNpzTest, BlocksInAnyOrderFindDamageAndChange) {
  ScratchDir dir;
  const Scene scene = SphereScene({PointLight(2, 3, 4), PointLight(-4, 1, 6, {0.9, 0.7, 0.5})});
  SynthOptions synth;
  synth.num_samples = 3 * kBlockRows + 100;  // 4 blocks, the last short
  const SampleSet samples = Synthesize(scene, testing::MakeMaterial(40.0), synth);
  const fs::path good = dir / "good.npz";
  WriteSamples(good, samples);
  std::string bytes;
  {
    std::ifstream in(good, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  // Where the data of the member holding array `name` start (after its .npy header, format 1.0).
  auto data_of = [&](const std::string& name) {
    const size_t magic = bytes.find("\x93NUMPY", bytes.find(name + ".npy"));
    return magic + 10 + static_cast<unsigned char>(bytes[magic + 8]) +
           256 * static_cast<unsigned char>(bytes[magic + 9]);
  };
  for (size_t row : {size_t{5}, kBlockRows + 17, 3 * kBlockRows + 99}) {
    SCOPED_TRACE("row " + std::to_string(row));
    std::string damaged = bytes;
    damaged[data_of("g") + row * 8] ^= 0x01;  // the lowest bit of g's row: still finite
    const fs::path file = dir / "damaged.npz";
    std::ofstream(file, std::ios::binary) << damaged;
    for (int threads : {1, 2}) {
      FitDataBuilder builder(scene, ShadingModel::kBlinnPhong);
      try {
        ReadSamplesNpz(file, 2, &builder, nullptr, threads);
        ADD_FAILURE() << "no error";
      } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("array 'g': CRC mismatch"), std::string::npos)
            << e.what();
      }
    }
  }
  // A builder that, told the lights, changes row 2 * kBlockRows + 3's light in the file.
  struct ChangingSink : FitDataBuilder {
    ChangingSink(const Scene& scene, fs::path file, uint64_t at)
        : FitDataBuilder(scene, ShadingModel::kBlinnPhong), file(std::move(file)), at(at) {}
    void BeginBlocks(const std::vector<int32_t>* lights_ahead, int num_threads) override {
      ASSERT_NE(lights_ahead, nullptr);
      std::fstream f(file, std::ios::binary | std::ios::in | std::ios::out);
      f.seekp(static_cast<std::streamoff>(at));
      const char other = static_cast<char>(1 - (*lights_ahead)[2 * kBlockRows + 3]);
      f.write(&other, 1);
      FitDataBuilder::BeginBlocks(lights_ahead, num_threads);
    }
    fs::path file;
    uint64_t at;
  };
  const fs::path file = dir / "changing.npz";
  fs::copy_file(good, file);
  ChangingSink changing(scene, file, data_of("light") + (2 * kBlockRows + 3) * 8);
  try {
    ReadSamplesNpz(file, 2, &changing, nullptr, 2);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("array 'light', row 16387: changed while the archive "
                                         "was read"),
              std::string::npos)
        << e.what();
  }
}

// The fixture np.savez_compressed wrote (deflated; light uint8, px float32, py big-endian float64,
// pz float16, normals int16/int32/int64, weight uint16): each value as NumPy holds it.
TEST(SamplesNpzTest, ReadsWhatNumPyWrites) {
  const SampleSet s = ReadSamples(kGoodDir / "samples_mixed_dtypes.npz", 2);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s.light, (std::vector<int32_t>{0, 1, 0}));
  EXPECT_EQ(s.position[1].x, static_cast<double>(0.6f));
  EXPECT_EQ(s.position[2].y, 0.8);
  EXPECT_EQ(s.position[1].z, 0.7998046875);  // float16(0.8)
  EXPECT_EQ(s.normal[1], glm::dvec3(0.6, 0.0, 0.8));
  EXPECT_EQ(s.normal[2], glm::dvec3(-0.6, 0.8, 0.0));
  EXPECT_EQ(s.value[2][2], -0.001);
  EXPECT_EQ(s.weight, (std::vector<double>{1.0, 2.0, 0.0}));
  EXPECT_TRUE(s.viewer.empty());
}

// A large deflated archive (many inflate calls a column) from NumPy itself, where it is installed.
TEST(SamplesNpzTest, CompressedArchiveFromNumPyMatchesTheCsvPath) {
  if (std::system("/usr/bin/python3 -c 'import numpy' 2>/dev/null") != 0) {
    GTEST_SKIP() << "python3 with numpy is not installed (apt-get install python3-numpy)";
  }
  ScratchDir dir;
  const SampleSet samples = Synthetic(true);
  WriteSamples(dir / "s.npz", samples);
  WriteSamples(dir / "s.csv", samples);
  const std::string script =
      "import numpy as np; d = np.load('" + (dir / "s.npz").string() + "'); np.savez_compressed('" +
      (dir / "c.npz").string() +
      "', **{k: (d[k].astype('>i4') if k == 'light' else d[k]) for k in d.files})";
  ASSERT_EQ(std::system(("/usr/bin/python3 -c \"" + script + "\"").c_str()), 0);
  ExpectSameSamples(ReadSamples(dir / "c.npz", 2), ReadSamples(dir / "s.csv", 2));
}

// Hand-built archives: a .npy array and a stored zip of such members.
std::string Npy(const std::string& descr, const std::string& shape, const std::string& data) {
  std::string dict = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': " + shape + ", }";
  dict.append(64 - (10 + dict.size() + 1) % 64, ' ');
  dict += '\n';
  std::string out = "\x93NUMPY\x01";
  out += '\0';
  out += static_cast<char>(dict.size() & 0xFF);
  out += static_cast<char>(dict.size() >> 8);
  return out + dict + data;
}

std::string F8(std::vector<double> values) {
  return std::string(reinterpret_cast<const char*>(values.data()), values.size() * 8);
}

void Put(std::string* s, uint64_t x, int bytes) {
  for (int k = 0; k < bytes; ++k) s->push_back(static_cast<char>((x >> (8 * k)) & 0xFF));
}

// With `last_extra`, the last member's central entry carries it as its extra field and gives both
// sizes as 0xFFFFFFFF, for a zip64 field in it to hold.
std::string Zip(const std::vector<std::pair<std::string, std::string>>& members,
                const std::string& last_extra = "") {
  std::string out, directory;
  for (const auto& [name, data] : members) {
    const bool last = &name == &members.back().first;
    const std::string extra = last ? last_extra : "";
    const uint64_t central_size = extra.empty() ? data.size() : 0xFFFFFFFF;
    const uint32_t crc =
        static_cast<uint32_t>(crc32(0, reinterpret_cast<const Bytef*>(data.data()), data.size()));
    const uint64_t offset = out.size();
    Put(&out, 0x04034b50, 4), Put(&out, 20, 2), Put(&out, 0, 2), Put(&out, 0, 2);
    Put(&out, 0, 4), Put(&out, crc, 4), Put(&out, data.size(), 4), Put(&out, data.size(), 4);
    Put(&out, name.size(), 2), Put(&out, 0, 2);
    out += name + data;
    Put(&directory, 0x02014b50, 4), Put(&directory, 20, 2), Put(&directory, 20, 2);
    Put(&directory, 0, 2), Put(&directory, 0, 2), Put(&directory, 0, 4), Put(&directory, crc, 4);
    Put(&directory, central_size, 4), Put(&directory, central_size, 4);
    Put(&directory, name.size(), 2), Put(&directory, extra.size(), 2), Put(&directory, 0, 2);
    Put(&directory, 0, 2), Put(&directory, 0, 2), Put(&directory, 0, 4), Put(&directory, offset, 4);
    directory += name + extra;
  }
  const uint64_t directory_offset = out.size();
  out += directory;
  Put(&out, 0x06054b50, 4), Put(&out, 0, 4), Put(&out, members.size(), 2);
  Put(&out, members.size(), 2), Put(&out, directory.size(), 4), Put(&out, directory_offset, 4);
  Put(&out, 0, 2);
  return out;
}

// The ten required arrays of two rows, with `change` applied (name → member; "" removes it).
std::string Archive(const std::vector<std::pair<std::string, std::string>>& change,
                    const std::string& last_extra = "") {
  std::vector<std::pair<std::string, std::string>> members;
  const std::vector<std::pair<std::string, std::vector<double>>> columns = {
      {"light", {0, 1}}, {"px", {0, 0.6}}, {"py", {0, 0}},    {"pz", {1, 0.8}},  {"nx", {0, 0.6}},
      {"ny", {0, 0}},    {"nz", {1, 0.8}}, {"r", {0.2, 0.3}}, {"g", {0.2, 0.3}}, {"b", {0.2, 0.3}}};
  for (const auto& [name, values] : columns) {
    std::string member = Npy("<f8", "(2,)", F8(values));
    bool removed = false;
    for (const auto& [changed, replacement] : change) {
      if (changed == name) member = replacement, removed = replacement.empty();
    }
    if (!removed) members.emplace_back(name + ".npy", member);
  }
  for (const auto& [changed, replacement] : change) {
    bool known = false;
    for (const auto& column : columns) known = known || column.first == changed;
    if (!known) members.emplace_back(changed + ".npy", replacement);
  }
  return Zip(members, last_extra);
}

TEST(SamplesNpzTest, HandBuiltArchiveIsRead) {
  ScratchDir dir;
  std::ofstream(dir / "ok.npz", std::ios::binary) << Archive({});
  const SampleSet s = ReadSamples(dir / "ok.npz", 2);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s.normal[1], glm::dvec3(0.6, 0.0, 0.8));
}

struct BadArchive {
  std::string name;
  std::string bytes;
  std::string message;  // what the error must say, after "FILE: "
};

std::vector<BadArchive> BadArchives() {
  const std::string good = Archive({});
  return {
      {"wrong_dtype", Archive({{"px", Npy("<U3", "(2,)", std::string(24, 'a'))}}),
       "array 'px': dtype '<U3' is not a number type"},
      {"complex_dtype", Archive({{"r", Npy("<c16", "(2,)", std::string(32, '\0'))}}),
       "array 'r': dtype '<c16' is not a number type"},
      {"missing_column", Archive({{"nx", ""}}), "no array 'nx'"},
      {"unknown_column", Archive({{"rr", Npy("<f8", "(2,)", F8({0, 0}))}}), "unknown array 'rr'"},
      {"ragged", Archive({{"py", Npy("<f8", "(3,)", F8({0, 0, 0}))}}),
       "array 'py' has 3 rows, array 'light' 2"},
      {"two_dimensions", Archive({{"pz", Npy("<f8", "(2, 1)", F8({1, 1}))}}),
       "array 'pz': shape (2, 1): expected one dimension"},
      {"short_data", Archive({{"g", Npy("<f8", "(2,)", F8({0.2}))}}),
       "array 'g': holds 8 bytes of data for its shape (2,)"},
      // 2^61 + 1 rows of 8 bytes: the product wraps around to the 8 bytes present.
      {"forged_shape", Archive({{"px", Npy("<f8", "(2305843009213693953,)", F8({0}))}}),
       "array 'px': holds 8 bytes of data"},
      {"not_finite", Archive({{"b", Npy("<f8", "(2,)", F8({0.2, NAN}))}}),
       "array 'b', row 1: expected a finite number"},
      {"far_position", Archive({{"px", Npy("<f8", "(2,)", F8({0, 1e300}))}}),
       "arrays px, py, pz, row 1: position (1e+300, 0, 0.8) is too far out: its coordinates "
       "must lie within ±1e150"},
      {"light_fraction", Archive({{"light", Npy("<f8", "(2,)", F8({0, 0.5}))}}),
       "array 'light', row 1: expected a light index from 0 to 1"},
      {"truncated", good.substr(0, good.size() / 2), "no zip end record"},
      {"empty", "", "too short for a zip file"},
      {"damaged",
       [&] {
         std::string bytes = good;
         // A byte of px's data (its member follows light's; the .npy header, format 1.0, says its
         // length after the magic).
         const size_t px = bytes.find("\x93NUMPY", bytes.find("\x93NUMPY") + 1);
         const size_t header = static_cast<unsigned char>(bytes[px + 8]);
         bytes[px + 10 + header + 3] ^= 0x55;
         return bytes;
       }(),
       "CRC mismatch"},
      // A zip64 field (id 1) claiming 16 bytes, both sizes, in an extra field of 12 that holds
      // one: the second size was read past the end of the central directory.
      {"zip64_extra_overrun",
       [] {
         std::string extra;
         Put(&extra, 0x0001, 2);
         Put(&extra, 16, 2);
         Put(&extra, Npy("<f8", "(2,)", F8({0.2, 0.3})).size(), 8);
         return Archive({}, extra);
       }(),
       "zip central directory is damaged (entry 9): its zip64 field claims 16 bytes, and the "
       "extra field holds 8 after its header"},
  };
}

// The library's error, and the command line's: exit 2 with the file and the array named.
TEST(SamplesNpzTest, MalformedArchivesAreClearErrors) {
  ScratchDir dir;
  for (const BadArchive& bad : BadArchives()) {
    SCOPED_TRACE(bad.name);
    const fs::path file = dir / (bad.name + ".npz");
    std::ofstream(file, std::ios::binary) << bad.bytes;
    try {
      ReadSamples(file, 2);
      ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()).rfind(file.string() + ": ", 0), 0u) << e.what();
      EXPECT_NE(std::string(e.what()).find(bad.message), std::string::npos) << e.what();
    }
    const testing::RunResult r =
        RunPhongfit({"fit", (kGoodDir / "scene.json").string(), "--samples", file.string(), "-q",
                     "-o", (dir / "out.json").string()});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find(bad.name + ".npz"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(bad.message), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "out.json"));
  }
}

// synth writes .npz by its name, fit reads it: the same fit as from the CSV, to the last bit; and
// a CSV on standard input gives it too.
TEST(SamplesNpzTest, SynthAndFitThroughTheCommandLine) {
  ScratchDir dir;
  const std::string scene = (fs::path(PHONGFIT_SOURCE_DIR) / "data" / "example" / "scene.json");
  const std::string material =
      (fs::path(PHONGFIT_SOURCE_DIR) / "data" / "example" / "material.json");
  for (const std::string name : {"s.csv", "s.npz"}) {
    ASSERT_EQ(RunPhongfit({"synth", "--scene", scene, "-m", material, "-n", "3000", "--seed", "3",
                           "-o", (dir / name).string()})
                  .exit_code,
              0);
  }
  auto fit = [&](const std::string& samples) {
    const testing::RunResult r = RunPhongfit({"fit", scene, "--samples", samples, "-q", "-o", "-"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    nlohmann::json json = nlohmann::json::parse(r.out);
    json["fit"].erase("seconds");
    return json;
  };
  EXPECT_EQ(fit((dir / "s.csv").string()), fit((dir / "s.npz").string()));
  const testing::RunResult piped =
      testing::RunPhongfitShell(dir.path(), "fit " + scene + " --samples - -q -o - < s.csv");
  ASSERT_EQ(piped.exit_code, 0) << piped.err;
  nlohmann::json json = nlohmann::json::parse(piped.out);
  json["fit"].erase("seconds");
  EXPECT_EQ(json, fit((dir / "s.csv").string()));
}

}  // namespace
}  // namespace phongfit

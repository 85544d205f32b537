// FitData (include/phongfit/fit/fit_data.h): the in-place sort by light is the stable order, and
// the samples file read straight into the fit's arrays (FitDataBuilder) gives BuildFitData's data
// of the same rows, bit for bit, and so the same fit.
#include "phongfit/fit/fit_data.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <numeric>
#include <random>
#include <sstream>
#include <utility>
#include <vector>

#include "phongfit/core/samples.h"
#include "phongfit/core/synth.h"
#include "phongfit/fit/fit.h"
#include "test_util.h"

namespace phongfit {
namespace {

using testing::ExpectSameData;
using testing::PointLight;
using testing::SameBits;
using testing::SphereScene;

// Samples of three lights in random order, each row's values telling its original index.
FitData ShuffledData(size_t n, bool weighted) {
  FitData data;
  data.lighting.resize(3);
  data.light_directional = {0, 1, 0};
  std::mt19937 random(7);
  for (size_t i = 0; i < n; ++i) {
    SampleGeometry g;
    g.n_dot_l = static_cast<double>(i);
    g.spec_base = 0.5;
    g.distance = 2.0 + static_cast<double>(i);
    data.Add(g, static_cast<int32_t>(random() % 3), {1.0 * i, 2.0 * i, 3.0 * i},
             weighted ? 1.0 + static_cast<double>(i) : 1.0);
  }
  return data;
}

TEST(FitDataTest, SortByLightIsTheStableOrder) {
  for (bool weighted : {false, true}) {
    FitData data = ShuffledData(10007, weighted);
    std::vector<size_t> order(data.size());
    std::iota(order.begin(), order.end(), size_t{0});
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t a, size_t b) { return data.light[a] < data.light[b]; });
    const FitData before = data;
    data.SortByLight();
    ASSERT_EQ(data.size(), before.size());
    ASSERT_EQ(data.weight.size(), weighted ? before.size() : 0u);
    for (size_t k = 0; k < order.size(); ++k) {
      const size_t i = order[k];
      ASSERT_EQ(data.light[k], before.light[i]) << k;
      ASSERT_EQ(data.n_dot_l[k], before.n_dot_l[i]) << k;
      ASSERT_EQ(data.distance[k], before.distance[i]) << k;
      ASSERT_EQ(data.log_spec[k], before.log_spec[i]) << k;
      ASSERT_EQ(data.spec_base[k], before.spec_base[i]) << k;
      ASSERT_EQ(data.observed[k], before.observed[i]) << k;
      if (weighted) ASSERT_EQ(data.weight[k], before.weight[i]) << k;
    }
  }
}

// Each row's place in light order, counted and placed in chunks on several threads, is the stable
// order's, for random sizes (one chunk, several, a last one short) and numbers of lights (one,
// a few, more lights than a chunk has rows), in uint32_t and size_t places, on 1, 2, 3 threads
// and every core.
TEST(FitDataTest, PlacesInLightOrderAreTheStableOrder) {
  const unsigned seed = std::random_device{}();
  std::printf("seed %u\n", seed);
  std::mt19937 random(seed);
  const std::pair<size_t, size_t> cases[] = {
      {0, 3}, {1, 1}, {1000, 7}, {65536 * 3 + 17, 1}, {65536 * 9 + 5, 96}, {300001, 200000}};
  for (const auto& [n, num_lights] : cases) {
    SCOPED_TRACE("seed " + std::to_string(seed) + ", " + std::to_string(n) + " rows, " +
                 std::to_string(num_lights) + " lights");
    std::vector<int32_t> light(n);
    // Runs of one light as well as scattered rows: a chunk's boundary inside a run tests the order
    // across chunks.
    for (size_t i = 0; i < n; ++i) {
      light[i] =
          random() % 4 == 0 && i > 0 ? light[i - 1] : static_cast<int32_t>(random() % num_lights);
    }
    std::vector<size_t> order(n);
    std::iota(order.begin(), order.end(), size_t{0});
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t a, size_t b) { return light[a] < light[b]; });
    std::vector<size_t> expected(n);
    for (size_t k = 0; k < n; ++k) expected[order[k]] = k;
    for (int threads : {1, 2, 3, 0}) {
      const std::vector<uint32_t> narrow = PlacesInLightOrder<uint32_t>(light, num_lights, threads);
      const std::vector<size_t> wide = PlacesInLightOrder<size_t>(light, num_lights, threads);
      ASSERT_EQ(wide, expected) << threads << " threads";
      ASSERT_TRUE(std::equal(narrow.begin(), narrow.end(), expected.begin(), expected.end()))
          << threads << " threads";
    }
  }
}

// A CSV of several lights with weights (some 0), per-row viewers and a row at its light: read
// into a SampleSet and built, or read straight into FitData, the same bits and the same fit.
TEST(FitDataTest, BuilderFromCsvIsBuildFitDataBitForBit) {
  const Scene scene = SphereScene({PointLight(2, 3, 4), PointLight(-4, 1, 6, {0.9, 0.7, 0.5}),
                                   testing::DirectionalLight(0, 1, 1)});
  SynthOptions synth;
  synth.num_samples = 4000;
  synth.noise = 0.01;
  SampleSet samples = Synthesize(scene, testing::MakeMaterial(40.0), synth);
  for (bool with_extras : {false, true}) {
    SampleSet input = samples;
    if (with_extras) {
      for (size_t i = 0; i < input.size(); ++i) {
        input.weight.push_back(i % 17 == 0 ? 0.0 : 0.5 + (i % 5) * 0.25);
        input.viewer.push_back({0.1 * (i % 3), 0.0, 5.0});
      }
      input.position[3] = glm::dvec3(2, 3, 4);  // at light 0's position: dropped if lit by it
      input.light[3] = 0;
    }
    const std::filesystem::path file =
        std::filesystem::path(::testing::TempDir()) / "fit_data_test_samples.csv";
    WriteSamplesCsv(file, input);
    const SampleSet read = ReadSamplesCsv(file, scene.lights.size());
    const FitData built = BuildFitData(scene, read, ShadingModel::kPhong);
    FitDataBuilder builder(scene, ShadingModel::kPhong);
    const size_t rows = ReadSamplesCsv(file, scene.lights.size(), &builder);
    const FitData direct = builder.Finish();
    EXPECT_EQ(rows, input.size());
    if (with_extras) EXPECT_GT(direct.dropped, 0u);
    ExpectSameData(built, direct);
    // The same file many times over (several 4 MiB blocks of the reader, each parsed and built
    // in pieces on several threads), and the same rows from an .npz (read on several threads), the
    // same bits.
    SampleSet big = input;
    for (int copy = 0; copy < 30; ++copy) {
      for (size_t i = 0; i < input.size(); ++i) {
        big.light.push_back(input.light[i]);
        big.position.push_back(input.position[i] * (1.0 + 1e-3 * copy));
        big.normal.push_back(input.normal[i]);
        big.value.push_back(input.value[i]);
        if (with_extras)
          big.weight.push_back(input.weight[i]), big.viewer.push_back(input.viewer[i]);
      }
    }
    const std::filesystem::path npz = file.string() + ".npz";
    WriteSamplesCsv(file, big);
    WriteSamplesNpz(npz, big);
    const FitData big_built =
        BuildFitData(scene, ReadSamples(npz, scene.lights.size()), ShadingModel::kPhong, 1);
    for (int threads : {1, 2, 3}) {
      for (const std::filesystem::path& path : {file, npz}) {
        SCOPED_TRACE(path.string() + ", threads " + std::to_string(threads));
        FitDataBuilder big_builder(scene, ShadingModel::kPhong);
        EXPECT_EQ(ReadSamples(path, scene.lights.size(), &big_builder, nullptr, threads),
                  big.size());
        ExpectSameData(big_built, big_builder.Finish());
      }
    }
    std::filesystem::remove(npz);
    FitOptions options;
    options.num_threads = 1;
    const auto fit = [&](const FitData& data) {
      nlohmann::json json = FitResultToJson(FitMaterial(data, options));
      json["fit"].erase("seconds");
      return json.dump();
    };
    EXPECT_EQ(fit(built), fit(direct));
    std::filesystem::remove(file);
  }
}

// BuildFitData spreads the rows over threads in chunks: over many chunks, with rows dropped in
// some of them and weights that are all 1 (kept: none) or not, every thread count gives what a
// FitDataBuilder handed the rows one by one gives, bit for bit.
TEST(FitDataTest, AnyThreadCountGivesTheBuildersBits) {
  const Scene scene = SphereScene({PointLight(2, 3, 4), testing::DirectionalLight(0, 1, 1)});
  SynthOptions synth;
  synth.num_samples = 100000;  // about 6 chunks of kSampleChunkSize
  synth.noise = 0.01;
  const SampleSet samples = Synthesize(scene, testing::MakeMaterial(40.0), synth);
  // Weights: none; all 1; some 0 and others; others only where a row is dropped (none kept).
  for (int weights = 0; weights < 4; ++weights) {
    SampleSet input = samples;
    if (weights > 0) {
      input.weight.assign(input.size(), 1.0);
      if (weights == 2) {
        for (size_t i = 0; i < input.size(); i += 997) input.weight[i] = 0.0;
        for (size_t i = 1; i < input.size(); i += 3) input.weight[i] = 0.25;
      }
    }
    for (size_t i = 5; i < input.size(); i += 20011) {  // at light 0: its geometry is undefined
      input.position[i] = glm::dvec3(2, 3, 4);
      input.light[i] = 0;
      if (weights == 3) input.weight[i] = 0.5;
    }
    std::vector<SampleRow> rows(input.size());
    for (size_t i = 0; i < input.size(); ++i) {
      rows[i].light = input.light[i];
      rows[i].position = input.position[i];
      rows[i].normal = input.normal[i];
      rows[i].value = input.value[i];
      rows[i].weight = input.Weight(i);
      rows[i].row = i;
    }
    FitDataBuilder builder(scene, ShadingModel::kBlinnPhong);
    builder.Begin(input.size(), false, !input.weight.empty());
    for (const SampleRow& row : rows) builder.Add(row);
    const FitData one_by_one = builder.Finish();
    EXPECT_GT(one_by_one.dropped, 0u);
    EXPECT_EQ(one_by_one.weight.empty(), weights != 2);
    for (int threads : {1, 2, 3, 7}) {
      SCOPED_TRACE("weights " + std::to_string(weights) + ", threads " + std::to_string(threads));
      ExpectSameData(BuildFitData(scene, input, ShadingModel::kBlinnPhong, threads), one_by_one);
    }
    // The same rows as an .npz read by blocks on several threads (FitDataBuilder::AddBlock, each
    // row to its place in light order), against the rows read in order (the readers renormalise
    // the normals) built one thread.
    const std::filesystem::path npz =
        std::filesystem::path(::testing::TempDir()) / "fit_data_test_threads.npz";
    WriteSamplesNpz(npz, input);
    const FitData read_in_order =
        BuildFitData(scene, ReadSamples(npz, scene.lights.size()), ShadingModel::kBlinnPhong, 1);
    EXPECT_EQ(read_in_order.dropped, one_by_one.dropped);
    for (int threads : {1, 2, 3}) {
      SCOPED_TRACE("weights " + std::to_string(weights) + ", .npz, threads " +
                   std::to_string(threads));
      FitDataBuilder from_file(scene, ShadingModel::kBlinnPhong);
      EXPECT_EQ(ReadSamples(npz, scene.lights.size(), &from_file, nullptr, threads), input.size());
      ExpectSameData(from_file.Finish(), read_in_order);
    }
    std::filesystem::remove(npz);
    // Blocks handed on out of order, with the lights ahead (each row to its place) or without
    // (each row to its place in file order, sorted at Finish): the same bits.
    for (bool ahead : {true, false}) {
      SCOPED_TRACE("weights " + std::to_string(weights) + (ahead ? ", ahead" : ", not ahead"));
      FitDataBuilder blocks(scene, ShadingModel::kBlinnPhong);
      blocks.Begin(input.size(), false, !input.weight.empty());
      blocks.BeginBlocks(ahead ? &input.light : nullptr, 2);
      blocks.SizeBlocks(input.size());
      constexpr size_t kBlock = 7001;
      std::vector<size_t> order((input.size() + kBlock - 1) / kBlock);
      std::iota(order.begin(), order.end(), 0);
      std::shuffle(order.begin(), order.end(), std::mt19937(11));
      for (size_t b : order) {
        const size_t first = b * kBlock;
        blocks.AddBlock(first, &rows[first], std::min(kBlock, input.size() - first));
      }
      ExpectSameData(blocks.Finish(), one_by_one);
    }
  }
}

}  // namespace
}  // namespace phongfit

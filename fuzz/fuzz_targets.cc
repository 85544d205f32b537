#include "fuzz_targets.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <glm/geometric.hpp>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "phongfit/core/error.h"
#include "phongfit/core/json_util.h"
#include "phongfit/core/material_io.h"
#include "phongfit/core/samples.h"
#include "phongfit/core/scene.h"

namespace phongfit::fuzz {

namespace {

void Require(bool property, const char* what) {
  if (!property) throw std::logic_error(std::string("fuzz property violated: ") + what);
}

bool Finite(const Rgb& v) {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}
bool NonNegative(const Rgb& v) { return v[0] >= 0.0 && v[1] >= 0.0 && v[2] >= 0.0; }

void CheckMaterial(const Material& m) {
  Require(Finite(m.ka) && Finite(m.kd) && Finite(m.ks), "material values are finite");
  Require(NonNegative(m.ka) && NonNegative(m.kd) && NonNegative(m.ks),
          "reflectances are non-negative");
  Require(std::isfinite(m.shininess) && m.shininess > 0.0, "shininess is positive");
  const Attenuation& a = m.attenuation;
  Require(a.constant >= 0.0 && a.linear >= 0.0 && a.quadratic >= 0.0 &&
              a.constant + a.linear + a.quadratic > 0.0,
          "attenuation is non-negative and not all zero");
}

}  // namespace

int FuzzSceneJson(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const Scene scene = SceneFromJson(ParseJsonText(text, "scene.json"), "dir/scene.json");
    Require(!scene.lights.empty(), "a scene has a light");
    for (const Light& light : scene.lights) {
      Require(light.position.w == 0.0 || light.position.w == 1.0, "light w is 0 or 1");
      Require(NonNegative(light.diffuse) && NonNegative(light.specular) && Finite(light.diffuse) &&
                  Finite(light.specular),
              "light colours are finite and non-negative");
    }
    Require(NonNegative(scene.ambient) && Finite(scene.ambient), "ambient is non-negative");
    if (scene.sphere) Require(scene.sphere->radius > 0.0, "the radius is positive");
    // What was read writes back to a file that reads back.
    SceneFromJson(ParseJsonText(SceneToJson(scene).dump(), "again.json"), "dir/scene.json");
  } catch (const InputError&) {
  }
  return 0;
}

namespace {

// What every parsed sample set must hold, whichever file it came from.
void CheckSamples(const SampleSet& samples, size_t num_lights) {
  Require(samples.size() > 0, "a sample set is not empty");
  Require(samples.position.size() == samples.size() && samples.normal.size() == samples.size() &&
              samples.value.size() == samples.size(),
          "the arrays have one entry per sample");
  Require(samples.weight.empty() || samples.weight.size() == samples.size(),
          "weights: none or one per sample");
  Require(samples.viewer.empty() || samples.viewer.size() == samples.size(),
          "viewers: none or one per sample");
  for (size_t i = 0; i < samples.size(); ++i) {
    Require(samples.light[i] >= 0 && static_cast<size_t>(samples.light[i]) < num_lights,
            "light indices are in range");
    Require(std::abs(glm::length(samples.normal[i]) - 1.0) < 1e-9, "normals are unit");
    Require(Finite(samples.value[i]), "values are finite");
    Require(samples.Weight(i) >= 0.0 && std::isfinite(samples.Weight(i)), "weights are finite");
  }
}

// A sink that takes blocks (as the fit's FitDataBuilder does), keeping the rows in a SampleSet at
// the places the reader gives: the readers' block paths must hand on every row once, at its
// place, with the light they said ahead.
class BlockSink : public SampleSink {
 public:
  void Begin(size_t, bool has_viewer, bool has_weight) override {
    has_viewer_ = has_viewer;
    has_weight_ = has_weight;
  }
  void Add(const SampleRow& row) override {  // a deflated archive's rows come in order
    Require(!blocks_, "a sink that took blocks gets no rows one by one");
    SizeBlocks(samples_.size() + 1);
    Put(samples_.size() - 1, row);
    ++handed_;
  }
  bool TakesBlocks() const override { return true; }
  void BeginBlocks(const std::vector<int32_t>* lights_ahead, int /*num_threads*/) override {
    blocks_ = true;
    if (lights_ahead != nullptr) ahead_ = *lights_ahead;
  }
  void SizeBlocks(size_t rows) override {
    Require(rows >= samples_.size(), "SizeBlocks only grows");
    samples_.light.resize(rows, -1);
    samples_.position.resize(rows);
    samples_.normal.resize(rows);
    samples_.value.resize(rows);
    if (has_viewer_) samples_.viewer.resize(rows);
    if (has_weight_) samples_.weight.resize(rows);
  }
  void AddBlock(size_t first, const SampleRow* rows, size_t n) override {
    std::lock_guard<std::mutex> lock(mutex_);  // the checks of what was handed on
    for (size_t k = 0; k < n; ++k) {
      Require(first + k < samples_.size(), "a block lies inside SizeBlocks' rows");
      Require(samples_.light[first + k] == -1, "each row is handed on once");
      Require(ahead_.empty() || ahead_[first + k] == rows[k].light, "lights ahead hold");
      Put(first + k, rows[k]);
    }
    handed_ += n;
  }
  SampleSet Finish() {
    Require(handed_ == samples_.size(), "every row is handed on");
    return std::move(samples_);
  }

 private:
  void Put(size_t i, const SampleRow& row) {
    samples_.light[i] = row.light;
    samples_.position[i] = row.position;
    samples_.normal[i] = row.normal;
    samples_.value[i] = row.value;
    if (has_viewer_) samples_.viewer[i] = *row.viewer;
    if (has_weight_) samples_.weight[i] = row.weight;
  }

  SampleSet samples_;
  std::vector<int32_t> ahead_;
  bool has_viewer_ = false, has_weight_ = false, blocks_ = false;
  size_t handed_ = 0;
  std::mutex mutex_;
};

// Read in order (SampleSetSink) and by blocks (BlockSink) on 2 threads: both fail, or both give
// the same rows to the bit (the weights kept where the input has them).
template <typename Read>
void CheckBothWays(const Read& read, size_t num_lights) {
  SampleSet in_order, by_blocks;
  bool in_order_failed = false, by_blocks_failed = false;
  try {
    SampleSetSink sink(&in_order);
    Require(read(&sink) == in_order.size(), "every row read is handed on");
  } catch (const InputError&) {
    in_order_failed = true;
  }
  try {
    BlockSink sink;
    const size_t rows = read(&sink);
    by_blocks = sink.Finish();
    Require(rows == by_blocks.size(), "every row read is handed on");
  } catch (const InputError&) {
    by_blocks_failed = true;
  }
  Require(in_order_failed == by_blocks_failed, "both ways fail alike");
  if (in_order_failed) return;
  CheckSamples(in_order, num_lights);
  const auto same = [](const auto& a, const auto& b) {
    return a.size() == b.size() &&
           (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])) == 0);
  };
  Require(same(in_order.light, by_blocks.light) && same(in_order.position, by_blocks.position) &&
              same(in_order.normal, by_blocks.normal) && same(in_order.value, by_blocks.value) &&
              same(in_order.viewer, by_blocks.viewer) && same(in_order.weight, by_blocks.weight),
          "both ways give the same rows");
}

}  // namespace

int FuzzSamplesCsv(const uint8_t* data, size_t size) {
  constexpr size_t kNumLights = 3;
  const std::string text(reinterpret_cast<const char*>(data), size);
  CheckBothWays(
      [&](SampleSink* sink) {
        std::istringstream in(text);
        return ParseSamplesCsv(in, "samples.csv", kNumLights, sink, nullptr, 2);
      },
      kNumLights);
  return 0;
}

int FuzzSamplesNpz(const uint8_t* data, size_t size) {
  constexpr size_t kNumLights = 3;
  // The reader reads a file by position: the input goes to one temporary file, rewritten per run.
  // Removed when the process exits normally (the regression test; libFuzzer's time limit), so
  // runs leave no files behind.
  struct TemporaryFile {
    std::string name = (std::filesystem::temp_directory_path() / "phongfit_fuzz_XXXXXX.npz");
    TemporaryFile() {
      const int fd = ::mkstemps(name.data(), 4);
      if (fd >= 0) ::close(fd);
    }
    ~TemporaryFile() { std::remove(name.c_str()); }
  };
  static const TemporaryFile file;
  const std::string& path = file.name;
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  CheckBothWays(
      [&](SampleSink* sink) { return ReadSamplesNpz(path, kNumLights, sink, nullptr, 2); },
      kNumLights);
  return 0;
}

int FuzzMaterialJson(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const Material m = MaterialFromJson(ParseJsonText(text, "material.json"), "material.json");
    CheckMaterial(m);
    const Material again = MaterialFromJson(MaterialToJson(m), "again.json");
    Require(again.kd == m.kd && again.ks == m.ks && again.shininess == m.shininess,
            "a material survives a round trip");
  } catch (const InputError&) {
  }
  return 0;
}

}  // namespace phongfit::fuzz

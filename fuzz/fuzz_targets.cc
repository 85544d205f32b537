#include "fuzz_targets.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <glm/geometric.hpp>
#include <sstream>
#include <stdexcept>
#include <string>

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

}  // namespace

int FuzzSamplesCsv(const uint8_t* data, size_t size) {
  constexpr size_t kNumLights = 3;
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    CheckSamples(ParseSamplesCsv(in, "samples.csv", kNumLights), kNumLights);
  } catch (const InputError&) {
  }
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
  try {
    SampleSet samples;
    SampleSetSink sink(&samples);
    const size_t rows = ReadSamplesNpz(path, kNumLights, &sink);
    Require(rows == samples.size(), "every row read is handed on");
    CheckSamples(samples, kNumLights);
  } catch (const InputError&) {
  }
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

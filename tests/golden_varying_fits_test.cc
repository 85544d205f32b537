// Per-pixel fits do not change by accident (golden_fits_test.cc does the same for the uniform
// fit). A fixed corpus of per-pixel fits (fit/varying_fit.h) of random scenes (pixel_trial.h):
// --vary kd, kd,ks and kd,ks,shininess, noise-free and with 1% relative noise, with shrinkage, on
// two threads. Each result is reduced to a fingerprint of every number, flag and parameter name
// in VaryingFitToJson and of every map value (the bits of each double; not the seconds or the
// message texts), held against tests/data/golden_varying_fits.json. A restructure must leave
// every bit as it was; a deliberate change of the numerics rerecords the file
// (PHONGFIT_GOLDEN_WRITE=1 build/tests/golden_varying_fits_test) and says so in its commit.
// Recordings are of one kernel and one build, as golden_fits_test's.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "golden.h"
#include "phongfit/core/synth.h"
#include "phongfit/fit/varying_fit.h"
#include "pixel_trial.h"

namespace phongfit {
namespace {

using testing::Canonical;
using testing::Fnv1a;
using testing::Hex;

const char* const kGoldenPath = PHONGFIT_SOURCE_DIR "/tests/data/golden_varying_fits.json";

// Every map value's bits, in pixel order, one line each.
std::string MapsText(const MaterialMaps& maps) {
  std::string text;
  auto rgb = [&](const char* name, const std::vector<Rgb>& map) {
    for (size_t p = 0; p < map.size(); ++p) {
      for (int c = 0; c < 3; ++c) text += std::string(name) + "=" + Hex(map[p][c]) + "\n";
    }
  };
  rgb("kd", maps.kd);
  rgb("kd_se", maps.kd_standard_error);
  rgb("ks", maps.ks);
  rgb("ks_se", maps.ks_standard_error);
  for (double s : maps.shininess) text += "s=" + Hex(s) + "\n";
  for (double s : maps.shininess_standard_error) text += "s_se=" + Hex(s) + "\n";
  for (uint8_t f : maps.fitted) text += "fitted=" + std::to_string(f) + "\n";
  return text;
}

nlohmann::json Fingerprint(const VaryingFitResult& result) {
  std::string text;
  Canonical(VaryingFitToJson(result, {}), "", &text);
  nlohmann::json f;
  f["hash"] = Fnv1a(text);
  f["maps"] = Fnv1a(MapsText(result.maps));
  f["cost"] = Hex(result.cost);
  f["shininess"] = Hex(result.material.shininess);
  f["iterations"] = result.iterations;
  f["pixels_fitted"] = result.pixels_fitted;
  f["usable"] = result.usable;
  return f;
}

nlohmann::json FitCorpus() {
  nlohmann::json cases;
  int kept = 0;
  for (uint64_t seed = 5000000; kept < 24 && seed < 5000200; ++seed) {
    testing::PixelTrial t;
    if (!testing::MakePixelTrial(seed, &t)) continue;
    VaryingParameters vary;
    vary.kd = true;
    vary.ks = t.vary_ks || kept % 3 == 2;
    vary.shininess = kept % 6 == 5;
    FitOptions options;
    options.num_threads = kept % 8 == 7 ? 2 : 1;
    if (kept % 5 == 4 && !vary.shininess) vary.shrink = 2.0;
    SampleSet samples = t.samples;
    const bool noisy = kept % 4 == 1;
    if (noisy) {
      Random random(seed);
      for (Rgb& v : samples.value) {
        for (double& x : v) x *= 1.0 + 0.01 * random.Normal();
      }
    }
    std::string name = "random " + std::to_string(seed) + (noisy ? " noisy" : "") + " vary kd" +
                       (vary.ks ? ",ks" : "") + (vary.shininess ? ",shininess" : "");
    if (vary.shrink > 0.0) name += " shrink 2";
    if (options.num_threads == 2) name += " 2 threads";
    try {
      const PixelFitData data =
          BuildPixelFitData(t.trial.scene, samples, t.pixel, static_cast<int>(testing::kPixels), 1,
                            t.trial.truth.model, 1);
      cases[name] = Fingerprint(FitVaryingMaterial(data, options, vary));
    } catch (const std::exception& e) {
      cases[name] = {{"threw", e.what()}};
    }
    ++kept;
  }
  return cases;
}

TEST(GoldenVaryingFitsTest, EveryFitIsBitIdenticalToTheRecording) {
  testing::ExpectMatchesRecording(kGoldenPath, PHONGFIT_GOLDEN_BUILD, FitCorpus);
}

}  // namespace
}  // namespace phongfit

// Fits do not change by accident. A fixed corpus of fits (random noise-free and noisy scenes, the
// benchmark's sphere at the multi-start's subset size, robust losses, user holds, Phong) is run
// and each result is reduced to a fingerprint of every number, flag and parameter name in
// FitResultToJson (the bits of each double; not the seconds, the message texts or the echoed
// options); the generic path (normalised Blinn-Phong) has cases of its own. The fingerprints are
// held against tests/data/golden_fits.json, recorded before the fit layer was restructured: a
// restructure must leave every bit as it was. A deliberate change of the numerics rerecords the
// file (PHONGFIT_GOLDEN_WRITE=1 build/tests/golden_fits_test) and says so in its commit.
//
// The recorded bits are those of the kernel the processor ran (sample_cost.cc picks AVX2 + FMA or
// the baseline at run time, and the two round differently) and of one compiler configuration (the
// README's Release build; another optimisation level may order the kernels' simd reductions
// otherwise); on another kind of processor or build the comparison is not possible and the test
// says so.
#include <gtest/gtest.h>

#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "phongfit/core/synth.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_data.h"
#include "random_trial.h"
#include "test_util.h"

namespace phongfit {
namespace {

const char* const kGoldenPath = PHONGFIT_SOURCE_DIR "/tests/data/golden_fits.json";

std::string Hex(double x) {
  uint64_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  char text[32];
  std::snprintf(text, sizeof text, "%016" PRIx64, bits);
  return text;
}

// Every leaf of `j` under `path`, one "path=value" line each, in key order: doubles by their
// bits, strings only as present (their wording may change; which keys exist may not).
void Canonical(const nlohmann::json& j, const std::string& path, std::string* out) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (it.key() == "seconds" || it.key() == "options" || it.key() == "termination") continue;
      Canonical(it.value(), path + "." + it.key(), out);
    }
  } else if (j.is_array()) {
    for (size_t i = 0; i < j.size(); ++i)
      Canonical(j[i], path + "[" + std::to_string(i) + "]", out);
  } else if (j.is_number_float()) {
    *out += path + "=" + Hex(j.get<double>()) + "\n";
  } else if (j.is_number()) {
    *out += path + "=" + std::to_string(j.get<int64_t>()) + "\n";
  } else if (j.is_boolean()) {
    *out += path + "=" + (j.get<bool>() ? "true" : "false") + "\n";
  } else if (j.is_string()) {
    *out += path + "=string\n";
  } else {
    *out += path + "=null\n";
  }
}

std::string Fnv1a(const std::string& text) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : text) h = (h ^ c) * 1099511628211ull;
  char hex[32];
  std::snprintf(hex, sizeof hex, "%016" PRIx64, h);
  return hex;
}

struct Case {
  std::string name;
  FitData data;
  FitOptions options;
};

FitData AddNoise(FitData data, double relative, uint64_t seed) {
  Random random(seed);
  for (Rgb& v : data.observed) {
    for (double& x : v) x *= 1.0 + relative * random.Normal();
  }
  return data;
}

// The generic path (fit/generic_fit.cc), on the normalised Blinn-Phong model, which has no
// analytic kernel: noise-free and noisy, a robust loss, a user hold, and values and lights far
// from unit scale.
void AddGenericCases(const FitOptions& one_thread, std::vector<Case>* cases) {
  const Scene three = testing::SphereScene({testing::PointLight(2.0, 3.0, 4.0),
                                            testing::PointLight(-4.0, 1.0, 6.0, {0.9, 0.7, 0.5}),
                                            testing::PointLight(1.0, -3.0, 2.5, {0.4, 0.6, 1.0})});
  const Scene one = testing::SphereScene({testing::PointLight(2.0, 3.0, 4.0)});
  const Material truth =
      testing::MakeMaterial(40.0, {1.0, 0.1, 0.05}, ShadingModel::kNormalizedBlinnPhong);
  cases->push_back({"normalized exact", testing::SynthFitData(three, truth, 6000), one_thread});
  cases->push_back(
      {"normalized 1% noise", testing::SynthFitData(one, truth, 5000, 0.01, 8), one_thread});
  cases->push_back({"normalized absolute noise",
                    testing::SynthFitData(three, truth, 5000, 0.01, 9, NoiseMode::kAbsolute),
                    one_thread});
  {
    FitData outliers = testing::SynthFitData(one, truth, 5000, 0.01, 10);
    for (size_t i = 0; i < outliers.size(); i += 37) {
      for (double& x : outliers.observed[i]) x *= 3.0;
    }
    FitOptions huber = one_thread;
    huber.loss = LossType::kHuber;
    cases->push_back({"normalized outliers huber", std::move(outliers), huber});
  }
  {
    FitOptions shininess = one_thread;
    shininess.fixed[kLogShininess] = 30.0;
    cases->push_back(
        {"normalized holds s=30", testing::SynthFitData(one, truth, 5000, 0.01, 11), shininess});
  }
  // Far from unit scale (issue 28, items 6 to 8): the same rows' values ×1e-12 (ka, kd, ks
  // then 1e-12 of the truth's), and the lights ×1e-8 (the reflectances 1e8 times the truth's).
  {
    FitData small = testing::SynthFitData(three, truth, 6000);
    for (Rgb& v : small.observed) {
      for (double& x : v) x *= 1e-12;
    }
    cases->push_back({"normalized values 1e-12", std::move(small), one_thread});
    FitData dim = testing::SynthFitData(three, truth, 6000);
    for (SampleLighting& l : dim.lighting) {
      for (Rgb* rgb : {&l.ambient, &l.diffuse, &l.specular}) {
        for (double& x : *rgb) x *= 1e-8;
      }
    }
    cases->push_back({"normalized lights 1e-8", std::move(dim), one_thread});
  }
}

std::vector<Case> Corpus() {
  std::vector<Case> cases;
  FitOptions one_thread;
  one_thread.num_threads = 1;
  // Random scenes, noise-free and with 1% relative noise.
  int kept = 0;
  for (uint64_t seed = 1000; kept < 60 && seed < 1200; ++seed) {
    testing::Trial trial;
    if (!testing::MakeTrial(seed, 3000, &trial)) continue;
    FitData data = BuildFitData(trial.scene, trial.samples, trial.truth.model);
    if (kept % 2 == 1) {
      cases.push_back(
          {"random " + std::to_string(seed) + " noisy", AddNoise(data, 0.01, seed), one_thread});
    }
    cases.push_back({"random " + std::to_string(seed), std::move(data), one_thread});
    ++kept;
  }
  // The benchmark's sphere (bench/bench_data.h) at 20000 samples: above the multi-start's
  // subset threshold.
  const Scene scene = testing::SphereScene({testing::PointLight(2.0, 3.0, 4.0)});
  const Material truth = testing::MakeMaterial(40.0);
  cases.push_back(
      {"sphere 1% noise", testing::SynthFitData(scene, truth, 20000, 0.01), one_thread});
  cases.push_back({"sphere exact", testing::SynthFitData(scene, truth, 20000), one_thread});
  cases.push_back({"sphere absolute noise",
                   testing::SynthFitData(scene, truth, 5000, 0.01, 2, NoiseMode::kAbsolute),
                   one_thread});
  {
    FitData outliers = testing::SynthFitData(scene, truth, 5000, 0.01, 3);
    for (size_t i = 0; i < outliers.size(); i += 37) {
      for (double& x : outliers.observed[i]) x *= 3.0;
    }
    for (LossType loss : {LossType::kNone, LossType::kHuber, LossType::kCauchy}) {
      FitOptions options = one_thread;
      options.loss = loss;
      cases.push_back({"outliers " + std::string(ToString(loss)), outliers, options});
    }
  }
  {
    FitOptions holds = one_thread;
    holds.fixed[kAttConstant] = 0.0;
    holds.fixed[kAttQuadratic] = 1.0;
    cases.push_back({"holds a=0 c=1", testing::SynthFitData(scene, truth, 5000, 0.01, 4), holds});
    FitOptions shininess = one_thread;
    shininess.fixed[kLogShininess] = 30.0;
    cases.push_back({"holds s=30", testing::SynthFitData(scene, truth, 5000, 0.01, 5), shininess});
  }
  const Material phong = testing::MakeMaterial(25.0, {1.0, 0.1, 0.05}, ShadingModel::kPhong);
  cases.push_back(
      {"phong 1% noise", testing::SynthFitData(scene, phong, 5000, 0.01, 6), one_thread});
  {
    FitOptions threads;
    threads.num_threads = 2;
    cases.push_back(
        {"sphere 2 threads", testing::SynthFitData(scene, truth, 40000, 0.01, 7), threads});
  }
  AddGenericCases(one_thread, &cases);
  return cases;
}

nlohmann::json Fingerprint(const FitResult& result) {
  std::string text;
  Canonical(FitResultToJson(result), "", &text);
  nlohmann::json f;
  f["hash"] = Fnv1a(text);
  f["cost"] = Hex(result.cost);
  f["shininess"] = Hex(result.material.shininess);
  f["kd.r"] = Hex(result.material.kd[0]);
  f["iterations"] = result.iterations;
  f["usable"] = result.usable;
  return f;
}

std::string Kernel() {
#if defined(__x86_64__) && defined(__GNUC__)
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") ? "avx2+fma" : "baseline";
#else
  return "baseline";
#endif
}

// Every fit of the corpus, fingerprinted.
nlohmann::json FitCorpus() {
  nlohmann::json cases;
  for (const Case& c : Corpus()) {
    try {
      cases[c.name] = Fingerprint(FitMaterial(c.data, c.options));
    } catch (const std::exception& e) {
      cases[c.name] = {{"threw", e.what()}};
    }
  }
  return cases;
}

TEST(GoldenFitsTest, EveryFitIsBitIdenticalToTheRecording) {
  nlohmann::json now;
  now["kernel"] = Kernel();
  now["build"] = PHONGFIT_GOLDEN_BUILD;
  if (std::getenv("PHONGFIT_GOLDEN_WRITE") != nullptr) {
    now["cases"] = FitCorpus();
    std::ofstream(kGoldenPath) << now.dump(1) << "\n";
    GTEST_SKIP() << "recorded " << now["cases"].size() << " fits in " << kGoldenPath;
  }
  std::ifstream in(kGoldenPath);
  ASSERT_TRUE(in) << "cannot read " << kGoldenPath;
  const nlohmann::json golden = nlohmann::json::parse(in);
  // Before fitting: a comparison that cannot be made costs nothing (40 s under the sanitizers).
  if (golden["kernel"] != now["kernel"]) {
    GTEST_SKIP() << "the recording is of the " << golden["kernel"] << " kernel; this processor "
                 << "runs the " << now["kernel"] << " one, whose bits differ: no comparison";
  }
  if (golden["build"] != now["build"]) {
    GTEST_SKIP() << "the recording is of a " << golden["build"] << " build; this one is "
                 << now["build"] << ", whose bits differ (tests/CMakeLists.txt): no comparison";
  }
  now["cases"] = FitCorpus();
  ASSERT_EQ(golden["cases"].size(), now["cases"].size());
  int differ = 0;
  for (auto it = golden["cases"].begin(); it != golden["cases"].end(); ++it) {
    ASSERT_TRUE(now["cases"].contains(it.key())) << it.key();
    const nlohmann::json& got = now["cases"][it.key()];
    if (got != it.value()) {
      ++differ;
      ADD_FAILURE() << it.key() << ":\n  recorded " << it.value().dump() << "\n  now      "
                    << got.dump();
    }
  }
  std::printf("%d of %zu fits differ from the recording\n", differ, golden["cases"].size());
}

}  // namespace
}  // namespace phongfit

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

#include "golden.h"
#include "phongfit/core/synth.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_data.h"
#include "random_trial.h"
#include "test_util.h"

namespace phongfit {
namespace {

using testing::Canonical;
using testing::Fnv1a;
using testing::Hex;
using testing::Kernel;

const char* const kGoldenPath = PHONGFIT_SOURCE_DIR "/tests/data/golden_fits.json";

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
  testing::ExpectMatchesRecording(kGoldenPath, PHONGFIT_GOLDEN_BUILD, FitCorpus);
}

}  // namespace
}  // namespace phongfit

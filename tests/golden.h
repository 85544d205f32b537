// The golden fits' fingerprints (golden_fits_test.cc, golden_varying_fits_test.cc): a fit's JSON
// reduced to one line per leaf, doubles by their bits, hashed; and the kernel the processor runs,
// whose bits the recordings are of.
#ifndef PHONGFIT_TESTS_GOLDEN_H_
#define PHONGFIT_TESTS_GOLDEN_H_

#include <gtest/gtest.h>

#include <cinttypes>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

namespace phongfit::testing {

inline std::string Hex(double x) {
  uint64_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  char text[32];
  std::snprintf(text, sizeof text, "%016" PRIx64, bits);
  return text;
}

// Every leaf of `j` under `path`, one "path=value" line each, in key order: doubles by their
// bits, strings only as present (their wording may change; which keys exist may not).
inline void Canonical(const nlohmann::json& j, const std::string& path, std::string* out) {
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

inline std::string Fnv1a(const std::string& text) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : text) h = (h ^ c) * 1099511628211ull;
  char hex[32];
  std::snprintf(hex, sizeof hex, "%016" PRIx64, h);
  return hex;
}

inline std::string Kernel() {
#if defined(__x86_64__) && defined(__GNUC__)
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") ? "avx2+fma" : "baseline";
#else
  return "baseline";
#endif
}

// The test of a golden corpus: `corpus()`'s fingerprints (a JSON object, case name → fingerprint)
// held against the recording at `path`, made on processors running the same kernel and by the
// same `build` (tests/CMakeLists.txt); with PHONGFIT_GOLDEN_WRITE set, recorded there instead.
inline void ExpectMatchesRecording(const char* path, const char* build,
                                   const std::function<nlohmann::json()>& corpus) {
  nlohmann::json now;
  now["kernel"] = Kernel();
  now["build"] = build;
  if (std::getenv("PHONGFIT_GOLDEN_WRITE") != nullptr) {
    now["cases"] = corpus();
    std::ofstream(path) << now.dump(1) << "\n";
    GTEST_SKIP() << "recorded " << now["cases"].size() << " fits in " << path;
  }
  std::ifstream in(path);
  ASSERT_TRUE(in) << "cannot read " << path;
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
  now["cases"] = corpus();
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

}  // namespace phongfit::testing

#endif  // PHONGFIT_TESTS_GOLDEN_H_

// libFuzzer program for the samples .npz reader; see fuzz_targets.h and .ci/fuzz.
#include <cstddef>
#include <cstdint>

#include "fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return phongfit::fuzz::FuzzSamplesNpz(data, size);
}

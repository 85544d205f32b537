// The parsers' fuzz entry points, shared by the libFuzzer programs beside this file and by
// tests/fuzz_regression_test.cc (which replays every input that once found a bug). Each parses
// `data` as its file type and returns 0 both for valid input and for one rejected with an
// InputError; anything else is a bug: another exception escapes (std::logic_error where a
// property of the parsed value fails), or a sanitizer stops the program.
#ifndef PHONGFIT_FUZZ_FUZZ_TARGETS_H_
#define PHONGFIT_FUZZ_FUZZ_TARGETS_H_

#include <cstddef>
#include <cstdint>

namespace phongfit::fuzz {

int FuzzSceneJson(const uint8_t* data, size_t size);
int FuzzSamplesCsv(const uint8_t* data, size_t size);
int FuzzSamplesNpz(const uint8_t* data, size_t size);
int FuzzMaterialJson(const uint8_t* data, size_t size);

}  // namespace phongfit::fuzz

#endif  // PHONGFIT_FUZZ_FUZZ_TARGETS_H_

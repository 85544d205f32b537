// Synthetic samples: points drawn uniformly over the scene's sphere, kept where the viewer sees
// them and their light lights them, rendered with the model and perturbed by Gaussian noise.
#ifndef PHONGFIT_CORE_SYNTH_H_
#define PHONGFIT_CORE_SYNTH_H_

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "phongfit/core/model.h"
#include "phongfit/core/samples.h"
#include "phongfit/core/scene.h"

namespace phongfit {

enum class NoiseMode { kRelative, kAbsolute };

struct SynthOptions {
  // Number of samples to draw.
  size_t num_samples = 1000;
  // Standard deviation of the Gaussian noise: relative to each value (kRelative) or in the
  // values' units (kAbsolute). 0 gives exact renderings.
  double noise = 0.0;
  NoiseMode noise_mode = NoiseMode::kRelative;
  // Seed of the random generator; a given seed gives the same samples on every platform (the
  // generator is std::mt19937_64, whose output the standard fixes, with our own transforms).
  uint64_t seed = 1;
  // Told the samples drawn so far and num_samples, every 2^16 samples and at the end (the
  // command line's progress); null: nothing is told.
  ProgressCallback progress;

  // Appends every problem to `errors`; returns true if there was none.
  bool Check(std::vector<std::string>* errors) const;
};

// Draws the samples. Lights are chosen uniformly per sample. Throws InputError if the scene has no
// sphere, or if some light lights no visible point of it.
SampleSet Synthesize(const Scene& scene, const Material& material, const SynthOptions& options);

// A deterministic, portable random stream (see SynthOptions::seed).
class Random {
 public:
  explicit Random(uint64_t seed);
  double Uniform();  // [0, 1)
  double Normal();   // standard normal, by the Box-Muller transform
 private:
  std::mt19937_64 engine_;
};

}  // namespace phongfit

#endif  // PHONGFIT_CORE_SYNTH_H_

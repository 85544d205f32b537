// The columns of a sample file (samples.csv's header names, the .npz archive's array names) and
// the checks every reader applies to one row's numbers, so that the CSV and the .npz reader accept
// exactly the same rows and build them the same way, bit for bit.
#ifndef PHONGFIT_SRC_SAMPLE_COLUMNS_H_
#define PHONGFIT_SRC_SAMPLE_COLUMNS_H_

#include <array>
#include <cmath>
#include <filesystem>
#include <string>
#include <string_view>

#include "phongfit/core/samples.h"

namespace phongfit {

enum Column {
  kLight,
  kPx,
  kPy,
  kPz,
  kNx,
  kNy,
  kNz,
  kR,
  kG,
  kB,
  kVx,
  kVy,
  kVz,
  kWeight,
  kNumColumns
};
constexpr std::array<std::string_view, kNumColumns> kColumnNames = {
    "light", "px", "py", "pz", "nx", "ny", "nz", "r", "g", "b", "vx", "vy", "vz", "weight"};
constexpr int kNumRequired = kVx;  // light … b

// What can be wrong with a row whose numbers are all finite.
enum class RowProblem { kNone, kLight, kNormal, kFarPosition, kFarViewer, kNegativeWeight };

// Checks a row's numbers (`row` by Column; the optional columns read only where present) and
// fills `out`: the light an index below num_lights, the normal normalised, the position and
// viewer within ±kMaxCoordinate (util/normalize.h), the weight ≥ 0.
// `viewer` receives the viewer position that out->viewer points to.
RowProblem MakeSampleRow(const std::array<double, kNumColumns>& row, bool has_viewer,
                         bool has_weight, size_t num_lights, SampleRow* out, glm::dvec3* viewer);

// A row's kFarPosition or kFarViewer problem, its three numbers as the reader shows them:
// "position (X, Y, Z) is too far out: its coordinates must lie within ±1e150, …".
std::string FarPointProblem(RowProblem problem, std::string_view x, std::string_view y,
                            std::string_view z);

// Whether a light column's value indexes one of `num_lights` lights (a whole number in range).
inline bool IsLightIndex(double light, size_t num_lights) {
  return light >= 0 && light == std::floor(light) && light < static_cast<double>(num_lights);
}

// What a cell's value should have been, in the CSV reader's and CheckSampleView's messages.
constexpr std::string_view kFiniteProblem = "expected a finite number";
constexpr std::string_view kWeightProblem = "expected a non-negative weight";
constexpr std::string_view kNormalProblem = "cannot be normalised";

// Why a light index is refused, for messages.
std::string LightIndexExpectation(size_t num_lights);

// Refuses (InputError naming `path` and the sample) samples with a value that is not finite: no
// NaN or infinity leaves the tool. Called by every writer before anything is written.
void CheckSamplesWritable(const std::filesystem::path& path, const SampleSet& samples);

}  // namespace phongfit

#endif  // PHONGFIT_SRC_SAMPLE_COLUMNS_H_

// SampleSet and the checks every sample reader shares: a normal normalised (NormalizeNormal), one
// row's numbers checked and made a SampleRow (MakeSampleRow, with the messages of its problems),
// the rows gathered into a SampleSet (SampleSetSink), a caller's columns checked as a file is
// (CheckSampleView), and samples written as CSV once every value is finite (WriteSamplesCsv).
// The CSV reader is samples_csv.cc, the .npz reader and writer samples_npz_read.cc and
// samples_npz.cc.
#include "phongfit/core/samples.h"

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <glm/geometric.hpp>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "file_util.h"
#include "phongfit/core/error.h"
#include "sample_columns.h"
#include "util/format.h"
#include "util/normalize.h"
#include "util/parallel.h"

namespace phongfit {

namespace fs = std::filesystem;

bool NormalizeNormal(const glm::dvec3& n, glm::dvec3* unit) {
  const double n_length = glm::length(n);
  // A normal shorter than this carries no direction we could trust after normalisation.
  if (!(n_length > 1e-12) || !std::isfinite(n_length)) return false;
  *unit = n / n_length;
  return true;
}

void SampleSet::Reserve(size_t n) {
  light.reserve(n);
  position.reserve(n);
  normal.reserve(n);
  value.reserve(n);
}

std::string FarPointProblem(RowProblem problem, std::string_view x, std::string_view y,
                            std::string_view z) {
  return std::string(problem == RowProblem::kFarPosition ? "position (" : "viewer (") +
         std::string(x) + ", " + std::string(y) + ", " + std::string(z) + ") is too far out: its " +
         std::string(kCoordinateRange);
}

std::string LightIndexExpectation(size_t num_lights) {
  return num_lights == 0 ? "the scene has no lights"
                         : "expected a light index from 0 to " + std::to_string(num_lights - 1) +
                               " (the scene's lights, counted from 0)";
}

RowProblem MakeSampleRow(const std::array<double, kNumColumns>& row, bool has_viewer,
                         bool has_weight, size_t num_lights, SampleRow* out, glm::dvec3* viewer) {
  const double light = row[kLight];
  if (!IsLightIndex(light, num_lights)) return RowProblem::kLight;
  if (!NormalizeNormal({row[kNx], row[kNy], row[kNz]}, &out->normal)) return RowProblem::kNormal;
  if (!IsWithinCoordinateRange(row[kPx], row[kPy], row[kPz])) return RowProblem::kFarPosition;
  if (has_viewer && !IsWithinCoordinateRange(row[kVx], row[kVy], row[kVz])) {
    return RowProblem::kFarViewer;
  }
  // Observed values may be slightly negative (dark-frame subtraction, noise): least squares
  // takes them as they are.
  if (has_weight && row[kWeight] < 0.0) return RowProblem::kNegativeWeight;
  out->light = static_cast<int32_t>(light);
  out->position = glm::dvec3(row[kPx], row[kPy], row[kPz]);
  out->value = {row[kR], row[kG], row[kB]};
  out->viewer = nullptr;
  if (has_viewer) {
    *viewer = glm::dvec3(row[kVx], row[kVy], row[kVz]);
    out->viewer = viewer;
  }
  out->weight = has_weight ? row[kWeight] : 1.0;
  return RowProblem::kNone;
}

void SampleSetSink::Begin(size_t expected_rows, bool has_viewer, bool has_weight) {
  samples_->Reserve(expected_rows);
  if (has_viewer) samples_->viewer.reserve(expected_rows);
  if (has_weight) samples_->weight.reserve(expected_rows);
  has_viewer_ = has_viewer;
  has_weight_ = has_weight;
}

void SampleSetSink::Add(const SampleRow& row) {
  samples_->light.push_back(row.light);
  samples_->position.push_back(row.position);
  samples_->normal.push_back(row.normal);
  samples_->value.push_back(row.value);
  if (has_viewer_) samples_->viewer.push_back(*row.viewer);
  if (has_weight_) samples_->weight.push_back(row.weight);
}

void CheckSampleView(const SampleView& view, size_t num_lights) {
  auto fail = [&](const std::string& what) { throw InputError(view.name + ": " + what); };
  auto fail_cell = [&](std::string_view column, size_t row, std::string_view what,
                       const std::string& value) {
    fail("column '" + std::string(column) + "', row " + std::to_string(row) + ": " +
         std::string(what) + " (got " + value + ")");
  };
  if (view.light.present() == view.light32.present()) {
    fail(view.light.present() ? "the light column is given twice (64- and 32-bit)"
                              : "lacks the required column 'light'");
  }
  const std::array<const StridedColumn<double>*, kNumColumns> columns = {
      nullptr, &view.px, &view.py, &view.pz, &view.nx, &view.ny, &view.nz,
      &view.r, &view.g,  &view.b,  &view.vx, &view.vy, &view.vz, &view.weight};
  for (int c = kPx; c < kNumRequired; ++c) {
    if (!columns[c]->present()) {
      fail("lacks the required column '" + std::string(kColumnNames[c]) + "'");
    }
  }
  const int num_viewer = view.vx.present() + view.vy.present() + view.vz.present();
  if (num_viewer != 0 && num_viewer != 3) fail("has some but not all of the columns vx, vy, vz");
  if (view.size == 0) fail("no samples: the columns are empty");
  // Column by column: each is read in one sequential sweep.
  for (size_t i = 0; i < view.size; ++i) {
    const int64_t light = view.Light(i);
    if (light < 0 || static_cast<uint64_t>(light) >= num_lights) {
      fail_cell("light", i, LightIndexExpectation(num_lights), std::to_string(light));
    }
  }
  for (int c = kPx; c < kNumColumns; ++c) {
    if (!columns[c]->present()) continue;
    const StridedColumn<double>& column = *columns[c];
    for (size_t i = 0; i < view.size; ++i) {
      if (!std::isfinite(column[i])) {
        fail_cell(kColumnNames[c], i, kFiniteProblem, FormatShortest(column[i]));
      }
    }
  }
  for (size_t i = 0; i < view.size; ++i) {
    glm::dvec3 n;
    if (!NormalizeNormal(view.Normal(i), &n)) {
      fail("row " + std::to_string(i) + ": normal (" + FormatShortest(view.nx[i]) + ", " +
           FormatShortest(view.ny[i]) + ", " + FormatShortest(view.nz[i]) + ") " +
           std::string(kNormalProblem));
    }
    const auto check_point = [&](const glm::dvec3& p, RowProblem problem) {
      if (!IsWithinCoordinateRange(p.x, p.y, p.z)) {
        fail("row " + std::to_string(i) + ": " +
             FarPointProblem(problem, FormatShortest(p.x), FormatShortest(p.y),
                             FormatShortest(p.z)));
      }
    };
    check_point(view.Position(i), RowProblem::kFarPosition);
    if (view.HasViewer()) check_point(view.ViewerAt(i), RowProblem::kFarViewer);
    if (view.Weight(i) < 0.0)
      fail_cell("weight", i, kWeightProblem, FormatShortest(view.Weight(i)));
  }
}

void CheckValuesFinite(const std::string& what, const std::vector<Rgb>& values) {
  for (size_t i = 0; i < values.size(); ++i) {
    for (int c = 0; c < 3; ++c) {
      if (!std::isfinite(values[i][c])) {
        throw InputError(what + ": sample " + std::to_string(i) + "'s " +
                         std::string(kColumnNames[kR + c]) + " is " + std::to_string(values[i][c]) +
                         " (are the material's or the lights' values too large?)");
      }
    }
  }
}

void CheckSamplesWritable(const fs::path& path, const SampleSet& samples) {
  // No NaN or infinity leaves the tool: refuse before anything is written.
  CheckValuesFinite(path.string() + ": not written", samples.value);
}

void WriteSamplesCsv(const fs::path& path, const SampleSet& samples) {
  CheckSamplesWritable(path, samples);
  WriteFileAtomically(path, [&](std::ostream& out) {
    const bool has_viewer = !samples.viewer.empty();
    const bool has_weight = !samples.weight.empty();
    out << "light,px,py,pz,nx,ny,nz,r,g,b" << (has_viewer ? ",vx,vy,vz" : "")
        << (has_weight ? ",weight" : "") << "\n";
    std::string line;
    for (size_t i = 0; i < samples.size(); ++i) {
      line.clear();
      line += std::to_string(samples.light[i]);
      auto add = [&](double x) {
        line += ',';
        AppendShortest(&line, x);  // shortest exact
      };
      const glm::dvec3& p = samples.position[i];
      const glm::dvec3& n = samples.normal[i];
      add(p.x), add(p.y), add(p.z), add(n.x), add(n.y), add(n.z);
      for (double v : samples.value[i]) add(v);
      if (has_viewer) add(samples.viewer[i].x), add(samples.viewer[i].y), add(samples.viewer[i].z);
      if (has_weight) add(samples.weight[i]);
      line += '\n';
      out << line;
    }
  });
}

}  // namespace phongfit

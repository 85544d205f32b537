// A set of reflectance measurements, one per row: a surface point and normal, the light that lit
// it, and the observed RGB value; optionally a per-row viewer position and a weight. Stored as flat
// arrays. samples.csv is its file form (columns by name; see the README).
#ifndef PHONGFIT_CORE_SAMPLES_H_
#define PHONGFIT_CORE_SAMPLES_H_

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <functional>
#include <glm/vec3.hpp>
#include <istream>
#include <string>
#include <vector>

#include "phongfit/core/model.h"

namespace phongfit {

struct SampleSet {
  std::vector<int32_t> light;        // index into the scene's lights
  std::vector<glm::dvec3> position;  // surface point p
  std::vector<glm::dvec3> normal;    // unit normal n
  std::vector<Rgb> value;            // observed r, g, b
  std::vector<double> weight;        // empty: every row has weight 1
  std::vector<glm::dvec3> viewer;    // per-row viewer position; empty: the scene's viewer

  size_t size() const { return light.size(); }
  void Reserve(size_t n);
  double Weight(size_t i) const { return weight.empty() ? 1.0 : weight[i]; }
};

// A normal as the fit takes it: n/|n|. Returns false where n is not finite or shorter than 1e-12,
// too short to carry a direction we could trust after normalisation. The CSV reader and
// SampleView's users normalise through here, so both give the same bits.
bool NormalizeNormal(const glm::dvec3& n, glm::dvec3* unit);

// One column of numbers held elsewhere (a NumPy array, a memory-mapped file): element i is at
// byte data + i·stride, aligned or not. Not owned: the memory must outlive every use of the view.
template <typename T>
struct StridedColumn {
  const void* data = nullptr;         // null: the column is absent
  std::ptrdiff_t stride = sizeof(T);  // bytes from one element to the next

  bool present() const { return data != nullptr; }
  T operator[](size_t i) const {
    T x;  // memcpy: a packed record's field may be unaligned
    std::memcpy(&x, static_cast<const char*>(data) + static_cast<std::ptrdiff_t>(i) * stride,
                sizeof(T));
    return x;
  }
};

// Samples read in place from columns the caller holds, named and meant as samples.csv's columns:
// the fit (BuildFitData), rendering (RenderSampleView) and CheckSampleView read them without
// copying them into a SampleSet. Normals need not be unit: they are normalised as they are read
// (NormalizeNormal), as the CSV reader does.
struct SampleView {
  size_t size = 0;                   // rows; every present column has at least as many
  std::string name = "samples";      // stands for the columns in messages
  StridedColumn<int64_t> light;      // the light index, as 64-bit integers …
  StridedColumn<int32_t> light32;    // … or as 32-bit ones: exactly one of the two is present
  StridedColumn<double> px, py, pz;  // surface point p
  StridedColumn<double> nx, ny, nz;  // normal n
  StridedColumn<double> r, g, b;     // observed values
  StridedColumn<double> vx, vy, vz;  // per-row viewer position: all three or none
  StridedColumn<double> weight;      // absent: every row has weight 1

  int64_t Light(size_t i) const { return light.present() ? light[i] : light32[i]; }
  glm::dvec3 Position(size_t i) const { return {px[i], py[i], pz[i]}; }
  glm::dvec3 Normal(size_t i) const { return {nx[i], ny[i], nz[i]}; }  // as given, not unit
  Rgb Value(size_t i) const { return {r[i], g[i], b[i]}; }
  bool HasViewer() const { return vx.present(); }
  glm::dvec3 ViewerAt(size_t i) const { return {vx[i], vy[i], vz[i]}; }
  double Weight(size_t i) const { return weight.present() ? weight[i] : 1.0; }
};

// Checks a view as ParseSamplesCsv checks a file: the required columns present (light, px … b),
// the viewer's three together or none, at least one row, every number finite, light an index
// into the scene's `num_lights` lights, every normal normalisable, every weight >= 0. Throws
// InputError naming the view, the column, the row (counted from 0) and the value.
void CheckSampleView(const SampleView& view, size_t num_lights);

// InputError unless every channel of every value is finite (no NaN or infinity leaves the tool: a
// light or material value near 1e308 overflows a double): "<what>: sample i's r is inf (are the
// material's or the lights' values too large?)", i counted from 0. The sample writers refuse with
// it before writing anything; Python's render() and synth() before returning.
void CheckValuesFinite(const std::string& what, const std::vector<Rgb>& values);

// One row of samples as a reader hands it on, checked: light a valid index, normal of unit length,
// weight ≥ 0 (1 where the input has no weight column). `viewer` is null where the input has no
// viewer columns. `row` counts the data rows from 0 (for messages).
struct SampleRow {
  int32_t light = 0;
  glm::dvec3 position{0.0};
  glm::dvec3 normal{0.0};
  Rgb value{};
  double weight = 1.0;
  const glm::dvec3* viewer = nullptr;
  size_t row = 0;
};

// Where a reader puts the rows it reads, one at a time in file order, so that what consumes them
// (a SampleSet, or the fit's arrays directly: FitDataBuilder in fit_data.h) holds no second copy.
class SampleSink {
 public:
  virtual ~SampleSink() = default;
  // Called once before the first row: about how many rows follow (an over-estimate, for reserving;
  // 0 if unknown) and which optional columns the input has.
  virtual void Begin(size_t expected_rows, bool has_viewer, bool has_weight) = 0;
  virtual void Add(const SampleRow& row) = 0;
  // Rows rows[0 … n−1], in order, as n calls of Add would hand them on (the rows' viewers stay
  // valid for the call only). The readers hand on the blocks they parse in parallel this way.
  // (FitDataBuilder takes an .npz's blocks and a CSV's pieces by AddBlock instead.)
  virtual void AddBatch(const SampleRow* rows, size_t n) {
    for (size_t i = 0; i < n; ++i) Add(rows[i]);
  }

  // Blocks in any order. A sink that says TakesBlocks() is instead given its rows with AddBlock,
  // from the reader's threads at once, the blocks in any order (an .npz of stored arrays), or a
  // CSV's pieces of a block at once. After Begin comes BeginBlocks, then SizeBlocks and AddBlock:
  // every row of [0, rows) of the last SizeBlocks(rows) is handed on once, by the time the reader
  // returns.
  virtual bool TakesBlocks() const { return false; }
  // `lights_ahead`: every row's light in file order, all the input's rows (so that a sink can
  // place each row where its light's rows go, without sorting them afterwards), or null (a CSV; an
  // .npz with a light out of range, which the blocks' reading meets). A row handed on later has
  // the light given here (the reader checks). Valid for the call only. `num_threads`: the threads
  // the blocks will come from, which the sink may use here for its own set-up.
  virtual void BeginBlocks(const std::vector<int32_t>* /*lights_ahead*/, int /*num_threads*/) {}
  // Rows below `rows` may be handed on next (rows only grows); never called during an AddBlock.
  virtual void SizeBlocks(size_t /*rows*/) {}
  // Rows first … first + n − 1 of the input (numbered from 0 in file order). Concurrent calls
  // hand on disjoint blocks; the rows' viewers stay valid for the call only.
  virtual void AddBlock(size_t /*first*/, const SampleRow* /*rows*/, size_t /*n*/) {}
};

// A SampleSink that appends to a SampleSet.
class SampleSetSink : public SampleSink {
 public:
  explicit SampleSetSink(SampleSet* samples) : samples_(samples) {}
  void Begin(size_t expected_rows, bool has_viewer, bool has_weight) override;
  void Add(const SampleRow& row) override;

 private:
  SampleSet* samples_;
  bool has_viewer_ = false, has_weight_ = false;
};

// Told how far reading has come: bytes read so far and the input's size (0 if unknown). Called
// once per block read (about every MiB), so it may do some work; the library prints nothing.
using ProgressCallback = std::function<void(uint64_t bytes_done, uint64_t bytes_total)>;

// Reads samples.csv. `num_lights` bounds the light column. Throws InputError naming the file,
// line, column and value for any malformed cell, for an empty file and for a file without rows.
// The file is streamed: memory holds the samples and one block of text, not the whole text.
//
// The format: a header naming the columns (any order; light, px, py, pz, nx, ny, nz, r, g, b
// required, vx, vy, vz and weight optional), then one row per sample. Blank lines and lines
// starting with '#' are skipped; cells may be quoted ("1.5"); '\r\n' line ends and a UTF-8 byte
// order mark are accepted. Numbers must be finite; light an integer index into the scene's
// lights; the normal non-zero (it is normalised); weight non-negative. r, g, b may be negative.
SampleSet ReadSamplesCsv(const std::filesystem::path& path, size_t num_lights,
                         const ProgressCallback& progress = nullptr);

// The same from a stream; `name` stands for the file in messages.
SampleSet ParseSamplesCsv(std::istream& in, const std::string& name, size_t num_lights,
                          const ProgressCallback& progress = nullptr);

// The same, handing each row to `sink` instead of keeping a SampleSet. Returns the number of rows.
// The text is parsed a block at a time on up to `num_threads` threads (0: every core), each
// block's rows handed on in file order with AddBatch (to a sink that TakesBlocks, each piece of the
// block by the thread that parsed it, AddBlock); the first malformed row in file order is the one
// reported, as a reader of one row at a time would report it, after the blocks before its own.
size_t ReadSamplesCsv(const std::filesystem::path& path, size_t num_lights, SampleSink* sink,
                      const ProgressCallback& progress = nullptr, int num_threads = 0);
size_t ParseSamplesCsv(std::istream& in, const std::string& name, size_t num_lights,
                       SampleSink* sink, const ProgressCallback& progress = nullptr,
                       int num_threads = 0);

// Reads samples from a NumPy archive (.npz): one 1-D array a column, named like samples.csv's
// columns (light.npy, px.npy, …; the same required and optional ones, nothing unknown), of any
// float or integer dtype, all of one length; stored (np.savez) or deflated (np.savez_compressed).
// The same checks as the CSV's and the same rows, bit for bit, for the same numbers. Streamed: the
// arrays are read a block of rows at a time. Throws InputError naming the file and the array (and
// the row) for a missing, unknown, ragged, non-numeric, truncated or damaged array, on up to
// `num_threads` threads (0: every core):
// - a sink that TakesBlocks(), where every array is stored: the light array is read first
//   (BeginBlocks), then each block of rows (its columns read, converted and checked) is handed on
//   by the thread that read it (AddBlock), the blocks spread over the threads; the error reported
//   is the first block's that has one (in it, as below), and a damaged array's CRC after all
//   blocks;
// - any other: a block's columns are read, and its rows checked, on every thread, the next block
//   on a thread of its own while `sink` takes the last; the error reported is the one a reader of
//   one column and one row at a time would meet first, after the blocks before it.
size_t ReadSamplesNpz(const std::filesystem::path& path, size_t num_lights, SampleSink* sink,
                      const ProgressCallback& progress = nullptr, int num_threads = 0);

// Any samples file: "-" is a CSV on standard input; a file that starts as a zip archive, or whose
// name ends in .npz, is read by ReadSamplesNpz; anything else by ReadSamplesCsv.
size_t ReadSamples(const std::filesystem::path& path, size_t num_lights, SampleSink* sink,
                   const ProgressCallback& progress = nullptr, int num_threads = 0);
SampleSet ReadSamples(const std::filesystem::path& path, size_t num_lights,
                      const ProgressCallback& progress = nullptr);

// Writes the archive np.savez writes (atomically): light as int64, every other column float64
// (exact), stored. Refused where it would exceed 4 GiB (that needs zip64): write CSV then.
void WriteSamplesNpz(const std::filesystem::path& path, const SampleSet& samples);
// WriteSamplesNpz for a name ending in .npz, else WriteSamplesCsv.
void WriteSamples(const std::filesystem::path& path, const SampleSet& samples);

// Writes samples.csv (atomically, see file_util.h); each number in the shortest form that reads
// back to the same double, so a round trip through the file is exact.
void WriteSamplesCsv(const std::filesystem::path& path, const SampleSet& samples);

}  // namespace phongfit

#endif  // PHONGFIT_CORE_SAMPLES_H_

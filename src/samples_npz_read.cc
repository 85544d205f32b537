// Samples as a NumPy archive (.npz): a zip file of .npy arrays, one a column, named like
// samples.csv's columns (light.npy, px.npy, …). np.savez stores the members; np.savez_compressed
// deflates them (zlib). The reader streams: every column is read a block of rows at a time (a
// read position in the file, or an inflate stream, a column), converted to double and handed on
// a block at a time, so memory holds a block a thread, not the arrays; where every member is
// stored, a sink that takes blocks in any order (the fit's) is handed each block by the thread
// that read it, the blocks read where they lie in the file on every thread. Only what NumPy writes
// is read: 1-D arrays of float (2, 4, 8 bytes) or integer (1, 2, 4, 8 bytes, signed or not) dtypes,
// either byte order; zip64 sizes and offsets; no encryption and no other compression.
#include <zlib.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "npy_array.h"
#include "npz_zip.h"
#include "phongfit/core/error.h"
#include "phongfit/core/samples.h"
#include "sample_columns.h"
#include "util/format.h"
#include "util/huge_pages.h"
#include "util/parallel.h"

namespace phongfit {

namespace fs = std::filesystem;

namespace {

using npz::ArchiveFile;
using npz::ElementAsDouble;
using npz::NpyColumn;
using npz::OpenColumn;
using npz::ReadCentralDirectory;
using npz::ZipEntry;

// A block of checked rows (and their viewers), and the archive bytes read up to it.
struct NpzBlock {
  std::vector<SampleRow> rows;
  std::vector<glm::dvec3> viewers;
  uint64_t consumed = 0;
};

// What a block's reading needs besides its rows: each column's values as doubles, and its bytes
// as stored where they are not float64 in this machine's byte order.
struct ColumnScratch {
  std::array<std::vector<double>, kNumColumns> values;
  std::array<std::vector<unsigned char>, kNumColumns> bytes;
};

// The archive's columns, and what every block's rows are checked against.
struct NpzColumns {
  const ArchiveFile& file;
  std::vector<NpyColumn*> present;
  bool has_viewer = false, has_weight = false;
  size_t num_lights = 0;
};

// Rows a block, for either way of reading (so that both report the same row's error): a block's
// columns and rows (about 1.8 MB) stay in a core's cache between the reading and the sink (read +
// build of 1e6 rows on 2 threads, bench/read_bench: 0.083 s with 8192, 0.099 s with 32768).
constexpr size_t kBlockRows = 8192;
// Rows a job of a block's checks where a block's reading is spread over threads: 4 jobs a block,
// so two threads share it evenly.
constexpr size_t kRowsPerJob = 2048;

// Reads the `count` rows from `begin` into `block`: each column's bytes by read(column, out, n)
// (its columns at once, each its own member, on `fill_threads` threads), then its rows checked in
// jobs. ParallelFor rethrows the lowest column's or job's error: the one a reader of one column
// and one row at a time would meet first. Where `lights_ahead` is given, each row's light must be
// the one it holds (the archive was not changed while it was read).
template <typename ReadColumn>
void FillBlock(const NpzColumns& in, uint64_t begin, size_t count, int fill_threads,
               const std::vector<int32_t>* lights_ahead, const ReadColumn& read,
               ColumnScratch* scratch, NpzBlock* block) {
  const ArchiveFile& file = in.file;
  block->rows.resize(count);
  if (in.has_viewer) block->viewers.resize(count);
  ParallelFor(in.present.size(), fill_threads, [&](size_t j) {
    NpyColumn* c = in.present[j];
    std::vector<double>& v = scratch->values[c->column];
    v.resize(count);
    if (c->type.kind == 'f' && c->type.size == 8 && !c->type.swap) {
      read(*c, v.data(), count * 8);  // np.savez's float64: as stored
    } else {
      std::vector<unsigned char>& bytes = scratch->bytes[c->column];
      bytes.resize(count * c->type.size);
      read(*c, bytes.data(), bytes.size());
      for (size_t k = 0; k < count; ++k) {
        v[k] = ElementAsDouble(c->type, &bytes[k * c->type.size]);
      }
    }
    for (size_t k = 0; k < count; ++k) {
      if (!std::isfinite(v[k])) {
        file.Fail("array '" + c->array + "', row " + std::to_string(begin + k) +
                  ": expected a finite number (got " + FormatShort(v[k]) + ")");
      }
    }
  });
  ParallelFor((count + kRowsPerJob - 1) / kRowsPerJob, fill_threads, [&](size_t job) {
    std::array<double, kNumColumns> row{};
    const size_t end = std::min(count, (job + 1) * kRowsPerJob);
    for (size_t k = job * kRowsPerJob; k < end; ++k) {
      for (const NpyColumn* c : in.present) row[c->column] = scratch->values[c->column][k];
      SampleRow& out = block->rows[k];
      glm::dvec3* viewer = in.has_viewer ? &block->viewers[k] : nullptr;
      const auto at = [&] { return ", row " + std::to_string(begin + k); };
      const RowProblem problem =
          MakeSampleRow(row, in.has_viewer, in.has_weight, in.num_lights, &out, viewer);
      switch (problem) {
        case RowProblem::kNone:
          break;
        case RowProblem::kLight:
          file.Fail("array 'light'" + at() + ": " + LightIndexExpectation(in.num_lights) +
                    " (got " + FormatShort(row[kLight]) + ")");
        case RowProblem::kNormal:
          file.Fail("arrays nx, ny, nz" + at() + ": normal (" + FormatShort(row[kNx]) + ", " +
                    FormatShort(row[kNy]) + ", " + FormatShort(row[kNz]) +
                    ") cannot be normalised");
        case RowProblem::kFarPosition:
        case RowProblem::kFarViewer: {
          const bool position = problem == RowProblem::kFarPosition;
          const int first = position ? kPx : kVx;
          file.Fail(std::string(position ? "arrays px, py, pz" : "arrays vx, vy, vz") + at() +
                    ": " +
                    FarPointProblem(problem, FormatShort(row[first]), FormatShort(row[first + 1]),
                                    FormatShort(row[first + 2])));
        }
        case RowProblem::kNegativeWeight:
          file.Fail("array 'weight'" + at() + ": expected a non-negative weight (got " +
                    FormatShort(row[kWeight]) + ")");
      }
      if (lights_ahead != nullptr && (*lights_ahead)[begin + k] != out.light) {
        file.Fail("array 'light'" + at() + ": changed while the archive was read");
      }
      out.row = static_cast<size_t>(begin + k);
    }
  });
}

// Every row's light (ReadSamplesNpz's first pass where the sink TakesBlocks), or nothing where a
// light is out of range: the blocks' reading then meets it and says where, in its order. Read in
// chunks spread over `threads` threads, without the CRC: the blocks' reading checks it, and that
// each row's light is the one read here.
std::optional<std::vector<int32_t>> ReadLightsAhead(const NpyColumn& c, uint64_t rows,
                                                    size_t num_lights, int threads) {
  std::vector<int32_t> light;
  light.reserve(static_cast<size_t>(rows));
  AdviseHugePages(light);
  PrefaultForWriting(light, threads);  // written whole: its pages at once
  light.resize(static_cast<size_t>(rows));
  constexpr size_t kChunk = 65536;
  // np.savez's int64 compared as it is (the same test as IsLightIndex of its double: the indices
  // in range are exact either way); any other dtype through its double.
  const bool int64 = c.type.kind == 'i' && c.type.size == 8 && !c.type.swap;
  const auto count_lights = static_cast<int64_t>(std::min<size_t>(num_lights, INT32_MAX));
  std::atomic<bool> out_of_range{false};
  const size_t num_chunks = static_cast<size_t>((rows + kChunk - 1) / kChunk);
  ParallelFor(num_chunks, threads, [&](size_t chunk) {
    // Read in pieces through a buffer on the stack (8 bytes an element at most: a dtype's size is
    // checked when the archive is opened), not one on the heap a chunk, whose fresh pages would
    // fault in each time.
    constexpr size_t kPiece = 2048;
    unsigned char bytes[kPiece * 8];
    const uint64_t chunk_begin = chunk * uint64_t{kChunk};
    const uint64_t chunk_end = std::min<uint64_t>(rows, chunk_begin + kChunk);
    for (uint64_t begin = chunk_begin; begin < chunk_end; begin += kPiece) {
      if (out_of_range.load(std::memory_order_relaxed)) return;
      const size_t count = static_cast<size_t>(std::min<uint64_t>(kPiece, chunk_end - begin));
      c.reader->ReadStoredAt(c.reader->produced() + begin * c.type.size, bytes, count * c.type.size,
                             /*crc=*/false);
      int32_t* out = &light[begin];
      bool in_range = true;
      if (int64) {
        for (size_t k = 0; k < count; ++k) {
          int64_t l;
          std::memcpy(&l, &bytes[k * 8], 8);
          in_range = in_range && l >= 0 && l < count_lights;
          out[k] = static_cast<int32_t>(l);
        }
      } else {
        for (size_t k = 0; k < count && in_range; ++k) {
          const double l = ElementAsDouble(c.type, &bytes[k * c.type.size]);
          in_range = IsLightIndex(l, num_lights);
          if (in_range) out[k] = static_cast<int32_t>(l);
        }
      }
      if (!in_range) out_of_range = true;
    }
  });
  if (out_of_range) return std::nullopt;
  return light;
}

// ReadSamplesNpz for a sink that TakesBlocks, where every member is stored: the lights ahead, then
// blocks of rows read where they lie in the file, each by one thread from start to AddBlock, the
// blocks spread over `threads` threads; each column's CRC from its blocks' CRCs once all are read.
void ReadBlocksAnyOrder(const NpzColumns& in, uint64_t rows, SampleSink* sink,
                        const ProgressCallback& progress, int threads) {
  const std::optional<std::vector<int32_t>> lights_ahead =
      ReadLightsAhead(*in.present[0], rows, in.num_lights, threads);  // present[0] is the light
  sink->BeginBlocks(lights_ahead ? &*lights_ahead : nullptr, threads);
  sink->SizeBlocks(static_cast<size_t>(rows));
  const size_t num_blocks = static_cast<size_t>((rows + kBlockRows - 1) / kBlockRows);
  std::vector<std::array<uint32_t, kNumColumns>> crc(num_blocks);
  // One scratch a thread at most: a job takes a free one (or makes one) and gives it back.
  std::mutex mutex;
  std::vector<std::unique_ptr<std::pair<ColumnScratch, NpzBlock>>> free_scratch;
  uint64_t consumed = 0;
  // Blocks after the lowest that failed are skipped: its error is the one reported.
  std::atomic<size_t> first_failed{num_blocks};
  ParallelFor(num_blocks, threads, [&](size_t b) {
    if (b > first_failed.load()) return;
    try {
      std::unique_ptr<std::pair<ColumnScratch, NpzBlock>> scratch;
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (!free_scratch.empty()) {
          scratch = std::move(free_scratch.back());
          free_scratch.pop_back();
        }
      }
      if (!scratch) scratch = std::make_unique<std::pair<ColumnScratch, NpzBlock>>();
      const uint64_t begin = uint64_t{b} * kBlockRows;
      const size_t count = static_cast<size_t>(std::min<uint64_t>(kBlockRows, rows - begin));
      uint64_t bytes = 0;
      FillBlock(
          in, begin, count, 1, lights_ahead ? &*lights_ahead : nullptr,
          [&](const NpyColumn& c, void* out, size_t n) {
            crc[b][c.column] =
                c.reader->ReadStoredAt(c.reader->produced() + begin * c.type.size, out, n);
            bytes += n;
          },
          &scratch->first, &scratch->second);
      sink->AddBlock(static_cast<size_t>(begin), scratch->second.rows.data(), count);
      std::lock_guard<std::mutex> lock(mutex);
      consumed += bytes;
      if (progress) progress(consumed, in.file.size());
      free_scratch.push_back(std::move(scratch));
    } catch (...) {
      for (size_t seen = first_failed.load();
           b < seen && !first_failed.compare_exchange_weak(seen, b);) {
      }
      throw;
    }
  });
  // Every block read: each column's CRC, its blocks' combined in order (all but the last are
  // equally long, so one operator joins them).
  for (const NpyColumn* c : in.present) {
    const uint64_t block_bytes = kBlockRows * c->type.size;
    const uLong join = crc32_combine_gen64(static_cast<z_off64_t>(block_bytes));
    uLong whole = crc[0][c->column];
    for (size_t b = 1; b < num_blocks; ++b) {
      const uint64_t n = std::min<uint64_t>(kBlockRows, rows - uint64_t{b} * kBlockRows);
      whole = n == kBlockRows ? crc32_combine_op(whole, crc[b][c->column], join)
                              : crc32_combine64(whole, crc[b][c->column],
                                                static_cast<z_off64_t>(n * c->type.size));
    }
    c->reader->CheckRest(static_cast<uint32_t>(whole), rows * c->type.size);
  }
}

// The hand-over of blocks between a thread that fills them and one that uses them, through
// `slots` buffers: block b lives in slot b mod slots.
class BlockPipeline {
 public:
  explicit BlockPipeline(size_t slots) : blocks_(slots), ready_(slots, false) {}

  // The filler: block b's slot once it is free (the user is done with block b − slots), or null
  // where the user stopped.
  NpzBlock* Free(size_t b) {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return stopped_ || !ready_[b % blocks_.size()]; });
    return stopped_ ? nullptr : &blocks_[b % blocks_.size()];
  }
  void Ready(size_t b) { Set(b, true); }
  void Fail(std::exception_ptr error) {
    std::lock_guard<std::mutex> lock(mutex_);
    error_ = std::move(error);
    changed_.notify_all();
  }
  // The user: block b once it is filled; rethrows the filler's error where it failed first.
  const NpzBlock& Next(size_t b) {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return error_ != nullptr || ready_[b % blocks_.size()]; });
    if (!ready_[b % blocks_.size()]) std::rethrow_exception(error_);
    return blocks_[b % blocks_.size()];
  }
  void Done(size_t b) { Set(b, false); }
  void Stop() {
    std::lock_guard<std::mutex> lock(mutex_);
    stopped_ = true;
    changed_.notify_all();
  }

 private:
  void Set(size_t b, bool ready) {
    std::lock_guard<std::mutex> lock(mutex_);
    ready_[b % blocks_.size()] = ready;
    changed_.notify_all();
  }

  std::vector<NpzBlock> blocks_;
  std::vector<bool> ready_;
  std::exception_ptr error_;
  bool stopped_ = false;
  std::mutex mutex_;
  std::condition_variable changed_;
};

}  // namespace

// ReadSamplesNpz is one function: the archive's checks, then the choice of a way of reading whose
// closures share its locals (the columns, the scratch, the sink).
size_t ReadSamplesNpz(const fs::path& path, size_t num_lights, SampleSink* sink,
                      const ProgressCallback& progress, int num_threads) {
  const ArchiveFile file(path);
  const std::vector<ZipEntry> entries = ReadCentralDirectory(file);
  std::array<std::optional<NpyColumn>, kNumColumns> columns;
  std::string names;  // the archive's arrays, for messages
  for (const ZipEntry& entry : entries) {
    std::string array = entry.name;
    if (array.size() > 4 && array.substr(array.size() - 4) == ".npy")
      array.resize(array.size() - 4);
    names += (names.empty() ? "" : ", ") + Printable(array, 40);
    int found = -1;
    for (int c = 0; c < kNumColumns; ++c) {
      if (array == kColumnNames[c]) found = c;
    }
    if (found < 0) {
      file.Fail("unknown array '" + Printable(array, 40) +
                "' (known: light, px, py, pz, nx, ny, nz, r, g, b, vx, vy, vz, weight)");
    }
    if (columns[found]) file.Fail("array '" + array + "' appears twice");
    NpyColumn& column = columns[found].emplace();
    column.column = found;
    column.array = array;
    OpenColumn(file, entry, &column);
  }
  for (int c = 0; c < kNumRequired; ++c) {
    if (!columns[c]) {
      file.Fail("no array '" + std::string(kColumnNames[c]) + "' (required: light, px, py, pz, " +
                "nx, ny, nz, r, g, b; the archive has: " + (names.empty() ? "none" : names) + ")");
    }
  }
  const int num_viewer =
      columns[kVx].has_value() + columns[kVy].has_value() + columns[kVz].has_value();
  if (num_viewer != 0 && num_viewer != 3) {
    file.Fail("the archive has some but not all of the arrays vx, vy, vz");
  }
  const bool has_viewer = num_viewer == 3, has_weight = columns[kWeight].has_value();
  const uint64_t rows = columns[kLight]->rows;
  for (const auto& c : columns) {
    if (c && c->rows != rows) {
      file.Fail("array '" + c->array + "' has " + std::to_string(c->rows) +
                " rows, array 'light' " + std::to_string(rows) + ": every array needs one a row");
    }
  }
  if (rows == 0) file.Fail("no samples: the arrays have no rows");

  sink->Begin(static_cast<size_t>(rows), has_viewer, has_weight);
  const int threads = ResolveThreadCount(num_threads);
  NpzColumns in{file, {}, has_viewer, has_weight, num_lights};
  for (auto& c : columns) {
    if (c) in.present.push_back(&*c);
  }
  if (sink->TakesBlocks() && std::all_of(in.present.begin(), in.present.end(),
                                         [](const NpyColumn* c) { return c->reader->stored(); })) {
    ReadBlocksAnyOrder(in, rows, sink, progress, threads);
    return static_cast<size_t>(rows);
  }
  // Otherwise blocks in order, a block of rows handed on at once (AddBatch), two blocks in flight
  // where the next is read ahead.
  ColumnScratch scratch;
  const auto fill = [&](uint64_t begin, int fill_threads, NpzBlock* block) {
    const size_t count = static_cast<size_t>(std::min<uint64_t>(kBlockRows, rows - begin));
    FillBlock(
        in, begin, count, fill_threads, nullptr,
        [](const NpyColumn& c, void* out, size_t n) { c.reader->Read(out, n); }, &scratch, block);
    block->consumed = 0;
    for (const NpyColumn* c : in.present) block->consumed += c->reader->consumed();
  };
  auto hand_on = [&](const NpzBlock& block) {
    sink->AddBatch(block.rows.data(), block.rows.size());
    if (progress) progress(block.consumed, file.size());
  };
  if (threads == 1 || rows <= kBlockRows) {
    NpzBlock block;
    for (uint64_t begin = 0; begin < rows; begin += kBlockRows) {
      fill(begin, threads, &block);
      hand_on(block);
    }
    return static_cast<size_t>(rows);
  }
  // A pipeline of two: the next block is read on a thread of its own (and its checks on the
  // threads left) while this one hands the last to the sink. The sink sees the same blocks in the
  // same order, and an error of the reading is rethrown where a serial reader would throw it:
  // after the blocks before it.
  BlockPipeline pipeline(2);
  std::thread reader([&] {
    for (uint64_t begin = 0, b = 0; begin < rows; begin += kBlockRows, ++b) {
      NpzBlock* block = pipeline.Free(b);
      if (block == nullptr) return;  // the sink failed: stop
      try {
        fill(begin, std::max(1, threads - 1), block);
      } catch (...) {
        pipeline.Fail(std::current_exception());
        return;
      }
      pipeline.Ready(b);
    }
  });
  try {
    for (uint64_t begin = 0, b = 0; begin < rows; begin += kBlockRows, ++b) {
      const NpzBlock& block = pipeline.Next(b);  // rethrows the reader's error
      hand_on(block);
      pipeline.Done(b);
    }
  } catch (...) {
    pipeline.Stop();
    reader.join();
    throw;
  }
  reader.join();
  return static_cast<size_t>(rows);
}

}  // namespace phongfit

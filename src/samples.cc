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

namespace {

// What a cell's value should have been, in the CSV reader's and CheckSampleView's messages.
constexpr std::string_view kFiniteProblem = "expected a finite number";
constexpr std::string_view kWeightProblem = "expected a non-negative weight";
constexpr std::string_view kNormalProblem = "cannot be normalised";

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

class CsvContext {
 public:
  explicit CsvContext(std::string file) : file_(std::move(file)) {}
  [[noreturn]] void Fail(size_t line, const std::string& what) const {
    throw InputError(file_ + ":" + std::to_string(line) + ": " + what);
  }
  [[noreturn]] void FailCell(size_t line, size_t column, std::string_view name,
                             const std::string& what, std::string_view cell) const {
    throw InputError(file_ + ":" + std::to_string(line) + ":" + std::to_string(column + 1) +
                     (name.empty() ? "" : " (column '" + Printable(name) + "')") + ": " + what +
                     " (got '" + Printable(cell, 40) + "')");
  }

 private:
  std::string file_;
};

// Splits a line on commas into `cells` (views into `line`, trimmed). A cell may be quoted as
// spreadsheets write it ("1.5", a "" inside stands for one quote); the view is then what is
// between the quotes. Quoted line breaks are not supported: no cell of samples.csv needs one.
void SplitCells(std::string_view line, size_t line_number, const CsvContext& context,
                std::vector<std::string_view>* cells) {
  cells->clear();
  size_t start = 0;
  while (true) {
    size_t comma = line.find(',', start);
    std::string_view cell = Trim(line.substr(start, comma - start));
    if (!cell.empty() && cell.front() == '"') {
      // Find the closing quote from the opening one, skipping "" pairs.
      const size_t open = line.find('"', start);
      size_t close = open + 1;
      while (true) {
        close = line.find('"', close);
        if (close == std::string_view::npos) {
          context.FailCell(line_number, cells->size(), "", "unterminated quote", line.substr(open));
        }
        if (close + 1 < line.size() && line[close + 1] == '"') {
          close += 2;
          continue;
        }
        break;
      }
      cell = line.substr(open + 1, close - open - 1);
      comma = line.find(',', close);
      const std::string_view after = Trim(line.substr(close + 1, comma - close - 1));
      if (!after.empty()) {
        context.FailCell(line_number, cells->size(), "", "text after a closing quote",
                         line.substr(open, comma - open));
      }
    }
    cells->push_back(cell);
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
}

// Reads a stream in large blocks and hands out its lines, so that a file of any size costs one
// block of memory (and one line, if a line is longer than a block).
class LineReader {
 public:
  // A block is parsed in pieces on several threads (ParseCsv): 4 MiB, about 23,000 rows of
  // ~180 bytes, makes the threads' start-up (25 µs a thread, measured) noise beside the block's
  // parse (tens of milliseconds).
  static constexpr size_t kBlockSize = size_t{4} << 20;
  // The first block: small inputs (most scenes' samples, every fuzz input) need no more.
  static constexpr size_t kFirstBlockSize = size_t{64} << 10;
  // A bound on one line: a file without line breaks (a binary file, an image given as samples)
  // is rejected here instead of being read whole into memory.
  static constexpr size_t kMaxLineLength = size_t{16} << 20;

  LineReader(std::istream& in, const CsvContext& context, uint64_t total_bytes,
             const ProgressCallback& progress)
      : in_(in),
        context_(context),
        total_bytes_(total_bytes),
        progress_(progress),
        capacity_(kFirstBlockSize),
        buffer_(new char[capacity_]) {}

  // The next line without its '\n' (and without a UTF-8 byte order mark at the start of the
  // file); false at the end of the input. *terminated tells whether a '\n' ended the line.
  bool Next(std::string_view* line, bool* terminated) {
    while (true) {
      const char* begin = buffer_.get() + begin_;
      const auto* newline = static_cast<const char*>(std::memchr(begin, '\n', end_ - begin_));
      if (newline != nullptr) {
        *line = std::string_view(begin, newline - begin);
        *terminated = true;
        begin_ += line->size() + 1;
        return Finish(line);
      }
      if (eof_) {
        if (begin_ == end_) return false;
        *line = std::string_view(begin, end_ - begin_);
        *terminated = false;
        begin_ = end_;
        return Finish(line);
      }
      Refill();
    }
  }

  // Every whole line the buffer holds, at once (reading a block first if it holds none), without
  // the last '\n'; at the end of the input, what is left. False when nothing is left.
  // *terminated tells whether a '\n' ended the last line. The caller counts the lines (its parse
  // meets every '\n') and tells line_number() with AdvanceLines.
  bool NextLines(std::string_view* lines, bool* terminated) {
    while (true) {
      const std::string_view rest(buffer_.get() + begin_, end_ - begin_);
      const size_t last = rest.rfind('\n');
      if (last != std::string_view::npos || (eof_ && !rest.empty())) {
        *terminated = last != std::string_view::npos;
        *lines = *terminated ? rest.substr(0, last) : rest;
        begin_ += *terminated ? last + 1 : rest.size();
        return true;
      }
      if (eof_) return false;
      Refill();
    }
  }

  size_t line_number() const { return line_number_; }
  void AdvanceLines(size_t n) { line_number_ += n; }

 private:
  bool Finish(std::string_view* line) {
    ++line_number_;
    if (line_number_ == 1 && line->substr(0, 3) == "\xEF\xBB\xBF") line->remove_prefix(3);
    return true;
  }

  void Refill() {
    // Move the unfinished line to the front, grow the buffer if it fills it, read a block.
    std::memmove(buffer_.get(), buffer_.get() + begin_, end_ - begin_);
    end_ -= begin_;
    begin_ = 0;
    // Grow while blocks are small or a line fills the buffer.
    if (capacity_ - end_ < capacity_ / 2 || (capacity_ < kBlockSize && bytes_read_ > 0)) {
      if (capacity_ >= kMaxLineLength) {
        context_.Fail(line_number_ + 1, "line longer than " + std::to_string(kMaxLineLength >> 20) +
                                            " MiB: is this a CSV file?");
      }
      std::unique_ptr<char[]> bigger(new char[capacity_ * 2]);  // not zeroed: it is read into
      std::memcpy(bigger.get(), buffer_.get(), end_);
      buffer_ = std::move(bigger);
      capacity_ *= 2;
    }
    in_.read(buffer_.get() + end_, static_cast<std::streamsize>(capacity_ - end_));
    const auto count = static_cast<size_t>(in_.gcount());
    if (in_.bad()) context_.Fail(line_number_ + 1, "read failed");
    end_ += count;
    bytes_read_ += count;
    if (count == 0 || in_.eof()) eof_ = true;
    if (progress_) progress_(bytes_read_, total_bytes_);
  }

  std::istream& in_;
  const CsvContext& context_;
  const uint64_t total_bytes_;
  const ProgressCallback& progress_;
  size_t capacity_;
  std::unique_ptr<char[]> buffer_;
  size_t begin_ = 0;  // the unread part of buffer_ is [begin_, end_)
  size_t end_ = 0;
  bool eof_ = false;
  uint64_t bytes_read_ = 0;
  size_t line_number_ = 0;
};

enum class NumberStatus { kOk, kNotANumber, kOutOfRange };

// A decimal number as C, Python and spreadsheets write it: an optional sign, digits with an
// optional point and exponent, or nan / inf / infinity in any case (std::from_chars' grammar
// plus a leading '+').
NumberStatus ParseNumber(std::string_view cell, double* x) {
  if (!cell.empty() && cell.front() == '+') {
    cell.remove_prefix(1);
    if (!cell.empty() && cell.front() == '-') return NumberStatus::kNotANumber;  // "+-1"
  }
  if (cell.empty()) return NumberStatus::kNotANumber;
  const char* end = cell.data() + cell.size();
  const auto result = std::from_chars(cell.data(), end, *x);
  if (result.ptr != end) return NumberStatus::kNotANumber;
  if (result.ec == std::errc::result_out_of_range) return NumberStatus::kOutOfRange;
  if (result.ec != std::errc()) return NumberStatus::kNotANumber;
  return NumberStatus::kOk;
}

// Where each known column is in the file, from its header line.
struct CsvHeader {
  std::array<int, kNumColumns> position_of{};  // the column's cell index; -1 where absent
  std::array<int, kNumColumns> column_of{};    // cell i's column (every cell is a known column)
  size_t num_cells = 0;                        // every row has as many
  size_t line_number = 0;
  size_t bytes = 0;  // the header line with its '\n', for sizing the arrays
  bool has_viewer = false;
  bool has_weight = false;
};

// Skips leading blank and comment lines to the header and maps its columns: every required
// column once, the viewer's three together or none, nothing unknown.
bool IsBlankOrComment(std::string_view line) {
  const std::string_view trimmed = Trim(line);
  return trimmed.empty() || trimmed.front() == '#';
}

CsvHeader ReadHeader(LineReader* reader, const CsvContext& context, const std::string& name,
                     std::vector<std::string_view>* cells) {
  std::string_view line;
  bool terminated = true;
  bool has_header = false;
  while (reader->Next(&line, &terminated)) {
    if (!IsBlankOrComment(line)) {
      has_header = true;
      break;
    }
  }
  if (!has_header) {
    throw InputError(name + ": empty file: expected a header line (light,px,py,pz,nx,ny,nz,r,g,b)");
  }
  CsvHeader header;
  header.line_number = reader->line_number();
  if (line.substr(0, 2) == "\xFF\xFE" || line.substr(0, 2) == "\xFE\xFF") {
    context.Fail(header.line_number, "the file is UTF-16 encoded: save it as UTF-8 (or ASCII)");
  }
  header.bytes = line.size() + 1;

  SplitCells(line, header.line_number, context, cells);
  header.position_of.fill(-1);
  for (size_t i = 0; i < cells->size(); ++i) {
    const std::string_view cell = (*cells)[i];
    int found = -1;
    for (int c = 0; c < kNumColumns; ++c) {
      if (cell == kColumnNames[c]) found = c;
    }
    if (found < 0) {
      context.FailCell(header.line_number, i, cell,
                       "unknown column in header (known: light, px, "
                       "py, pz, nx, ny, nz, r, g, b, vx, vy, vz, weight)",
                       cell);
    }
    if (header.position_of[found] >= 0)
      context.FailCell(header.line_number, i, cell, "duplicate column", cell);
    header.position_of[found] = static_cast<int>(i);
    header.column_of[i] = found;  // i < kNumColumns: every cell is a distinct known column
  }
  for (int c = 0; c < kNumRequired; ++c) {
    if (header.position_of[c] < 0) {
      context.Fail(header.line_number,
                   "header lacks the required column '" + std::string(kColumnNames[c]) + "'");
    }
  }
  const int num_viewer = (header.position_of[kVx] >= 0) + (header.position_of[kVy] >= 0) +
                         (header.position_of[kVz] >= 0);
  if (num_viewer != 0 && num_viewer != 3) {
    context.Fail(header.line_number, "header has some but not all of the columns vx, vy, vz");
  }
  header.has_viewer = num_viewer == 3;
  header.has_weight = header.position_of[kWeight] >= 0;
  header.num_cells = cells->size();
  return header;
}

// The number of rows to reserve for the whole file, from the length of its first row, so the arrays
// never grow by copying (which would hold them twice); over-reserving costs address space only, as
// pages never written are never resident. Rows are at least 20 bytes ("0,0,0,0,0,0,1,0,0,0").
size_t ExpectedRows(const CsvHeader& header, std::string_view first_row, uint64_t total_bytes) {
  if (total_bytes == 0) return 0;  // unknown (a pipe)
  const uint64_t row_bytes = std::max<uint64_t>(first_row.size() + 1, 20);
  return (total_bytes - std::min(total_bytes, uint64_t{header.bytes})) / row_bytes * 5 / 4 + 16;
}

// The row's cells as numbers, by known column, into `row`: as many cells as the header, each a
// finite number.
void ParseRowCells(std::string_view line, size_t line_number, bool terminated,
                   const CsvHeader& header, const CsvContext& context,
                   std::vector<std::string_view>* cells, std::array<double, kNumColumns>* row) {
  SplitCells(line, line_number, context, cells);
  if (cells->size() != header.num_cells) {
    context.Fail(line_number,
                 "expected " + std::to_string(header.num_cells) + " cells as in the header, got " +
                     std::to_string(cells->size()) +
                     (terminated ? "" : " (the last line is incomplete: is the file truncated?)") +
                     (line.find(';') == std::string_view::npos
                          ? ""
                          : " (cells are separated by ',' and decimals written with '.')"));
  }
  for (int c = 0; c < kNumColumns; ++c) {
    const int i = header.position_of[c];
    if (i < 0) continue;
    const std::string_view cell = (*cells)[i];
    switch (ParseNumber(cell, &(*row)[c])) {
      case NumberStatus::kOk:
        break;
      case NumberStatus::kNotANumber:
        context.FailCell(line_number, i, kColumnNames[c],
                         cell.empty() ? "empty cell: expected a number" : "expected a number",
                         cell);
      case NumberStatus::kOutOfRange:
        context.FailCell(line_number, i, kColumnNames[c], "number out of the range of a double",
                         cell);
    }
    if (!std::isfinite((*row)[c]))
      context.FailCell(line_number, i, kColumnNames[c], std::string(kFiniteProblem), cell);
  }
}

// The common row, parsed where it lies: `num_cells` plain numbers, each ended by a single comma
// (the last by the line's end), with nothing to trim or unquote and no '+'. Each cell is parsed
// by std::from_chars from its first character, which stops at the comma: the same value the
// general path (SplitCells, then ParseNumber of the cell) gives, without splitting the line first
// (SplitCells was 14% of a CSV's reading). False for anything else, and for a value that is not
// finite: the general path then parses the line again and says what is wrong.
bool ParsePlainRow(std::string_view line, const CsvHeader& header,
                   std::array<double, kNumColumns>* row) {
  const char* p = line.data();
  const char* const end = p + line.size();
  for (size_t i = 0; i < header.num_cells; ++i) {
    // A cell the general path would trim, unquote or strip of its '+' (or an empty one).
    if (p == end || *p == ' ' || *p == '\t' || *p == '"' || *p == '+') return false;
    double& x = (*row)[header.column_of[i]];
    const auto result = std::from_chars(p, end, x);
    if (result.ec != std::errc() || !std::isfinite(x)) return false;
    p = result.ptr;
    if (i + 1 == header.num_cells) return p == end;
    if (p == end || *p != ',') return false;
    ++p;
  }
  return false;
}

// Checks what a row's numbers mean (a light of the scene, a normal that has a direction, a
// weight not below 0) and makes it a SampleRow (its viewer in `viewer`).
void CheckRow(const std::array<double, kNumColumns>& row, size_t line_number,
              const CsvHeader& header, size_t num_lights, const CsvContext& context,
              const std::vector<std::string_view>& cells, SampleRow* out, glm::dvec3* viewer) {
  const std::array<int, kNumColumns>& position_of = header.position_of;
  const RowProblem problem =
      MakeSampleRow(row, header.has_viewer, header.has_weight, num_lights, out, viewer);
  switch (problem) {
    case RowProblem::kNone:
      return;
    case RowProblem::kLight:
      context.FailCell(line_number, position_of[kLight], "light", LightIndexExpectation(num_lights),
                       cells[position_of[kLight]]);
    case RowProblem::kNormal:
      context.Fail(line_number, "normal (" + Printable(cells[position_of[kNx]], 30) + ", " +
                                    Printable(cells[position_of[kNy]], 30) + ", " +
                                    Printable(cells[position_of[kNz]], 30) + ") " +
                                    std::string(kNormalProblem));
    case RowProblem::kFarPosition:
    case RowProblem::kFarViewer: {
      const int first = problem == RowProblem::kFarPosition ? kPx : kVx;
      context.Fail(line_number, FarPointProblem(problem, Printable(cells[position_of[first]], 30),
                                                Printable(cells[position_of[first + 1]], 30),
                                                Printable(cells[position_of[first + 2]], 30)));
    }
    case RowProblem::kNegativeWeight:
      context.FailCell(line_number, position_of[kWeight], "weight", std::string(kWeightProblem),
                       cells[position_of[kWeight]]);
  }
}

// One line as a checked row (its viewer in `viewer`); throws InputError naming `line_number`
// where it is malformed.
void ParseRow(std::string_view line, size_t line_number, bool terminated, const CsvHeader& header,
              size_t num_lights, const CsvContext& context, std::vector<std::string_view>* cells,
              SampleRow* out, glm::dvec3* viewer) {
  std::array<double, kNumColumns> row{};
  if (ParsePlainRow(line, header, &row) &&
      MakeSampleRow(row, header.has_viewer, header.has_weight, num_lights, out, viewer) ==
          RowProblem::kNone) {
    return;
  }
  // The general path, which also makes the message of a malformed row.
  ParseRowCells(line, line_number, terminated, header, context, cells, &row);
  CheckRow(row, line_number, header, num_lights, context, *cells, out, viewer);
}

// A block of whole lines parsed in pieces on several threads, its rows in file order. Each piece
// parses its lines into rows of its own, counting them as it goes (nothing is counted before the
// parse: a pass over the block to number its lines cost as much as splitting its cells), and
// stops at its first malformed row. The lowest piece's is the file's first: its line is numbered
// then, and parsed again to throw the error a reader of one line at a time gives.
class BlockParser {
 public:
  // Pieces of at least this many bytes (about 180 rows): smaller ones cost more to start than
  // to parse.
  static constexpr size_t kMinPieceBytes = size_t{32} << 10;

  BlockParser(const CsvHeader& header, size_t num_lights, const CsvContext& context,
              int num_threads)
      : header_(header),
        num_lights_(num_lights),
        context_(context),
        num_threads_(ResolveThreadCount(num_threads)) {}

  // Parses `lines` (whose first line is numbered `first_line`; `terminated`: a '\n' ended the
  // last) and returns how many rows it holds, for Gather or HandOn; the first malformed row in
  // file order is thrown. *num_lines gets the lines it holds, blank and comment lines too.
  size_t Parse(std::string_view lines, size_t first_line, bool terminated, size_t* num_lines) {
    // Piece boundaries at line starts, about evenly spaced.
    const size_t max_pieces = std::max<size_t>(1, lines.size() / kMinPieceBytes);
    const size_t num_pieces = std::min<size_t>(4 * static_cast<size_t>(num_threads_), max_pieces);
    pieces_.resize(num_pieces);
    size_t begin = 0, used = 0;
    for (size_t k = 1; k <= num_pieces && begin <= lines.size(); ++k) {
      size_t end = k == num_pieces ? lines.size() : lines.find('\n', k * lines.size() / num_pieces);
      if (end == std::string_view::npos) end = lines.size();
      if (end < begin) continue;  // a line longer than a piece: the next piece starts after it
      pieces_[used].begin = begin;
      pieces_[used].text = lines.substr(begin, end - begin);
      ++used;
      begin = end + 1;
    }
    pieces_.resize(used);
    ParallelFor(pieces_.size(), num_threads_,
                [&](size_t k) { ParsePiece(&pieces_[k], terminated || k + 1 < pieces_.size()); });
    size_t n = 0;
    *num_lines = 0;
    for (const Piece& piece : pieces_) {
      if (piece.error_at != std::string_view::npos) {
        Rethrow(lines, first_line, piece, terminated);
      }
      n += piece.rows.size();
      *num_lines += piece.lines;
    }
    return n;
  }

  // The last Parse's rows one after another, numbered from first_row (a copy; HandOn hands each
  // piece on as it is), valid until the next Parse.
  const SampleRow* Gather(size_t first_row) {
    size_t n = 0;
    for (const Piece& piece : pieces_) n += piece.rows.size();
    if (rows_.size() < n) rows_.resize(n);
    if (header_.has_viewer && viewers_.size() < n) viewers_.resize(n);
    size_t k = 0;
    for (const Piece& piece : pieces_) {
      for (size_t i = 0; i < piece.rows.size(); ++i, ++k) {
        rows_[k] = piece.rows[i];
        rows_[k].row = first_row + k;
        if (header_.has_viewer) {
          viewers_[k] = piece.viewers[i];
          rows_[k].viewer = &viewers_[k];
        }
      }
    }
    return rows_.data();
  }

  // The last Parse's rows to a sink that TakesBlocks, numbered from first_row: each piece as one
  // block (sink->AddBlock), the pieces on the parser's threads.
  void HandOn(size_t first_row, SampleSink* sink) {
    std::vector<size_t> first(pieces_.size() + 1, first_row);
    for (size_t k = 0; k < pieces_.size(); ++k) first[k + 1] = first[k] + pieces_[k].rows.size();
    sink->SizeBlocks(first.back());
    ParallelFor(pieces_.size(), num_threads_, [&](size_t k) {
      Piece& piece = pieces_[k];
      for (size_t i = 0; i < piece.rows.size(); ++i) {
        piece.rows[i].row = first[k] + i;
        piece.rows[i].viewer = header_.has_viewer ? &piece.viewers[i] : nullptr;
      }
      sink->AddBlock(first[k], piece.rows.data(), piece.rows.size());
    });
  }

 private:
  struct Piece {
    std::string_view text;
    size_t begin = 0;  // where text starts in the block
    std::vector<SampleRow> rows;
    std::vector<glm::dvec3> viewers;
    size_t lines = 0;                          // lines parsed
    size_t error_at = std::string_view::npos;  // where in text the malformed row starts
  };

  void ParseLine(std::string_view line, size_t line_number, bool terminated,
                 std::vector<std::string_view>* cells, SampleRow* out, glm::dvec3* viewer) const {
    ParseRow(line, line_number, terminated, header_, num_lights_, context_, cells, out, viewer);
  }

  // The lines of a piece, without their numbers (0 in what a malformed row throws: the error is
  // made again, numbered, by Rethrow).
  void ParsePiece(Piece* piece, bool terminated) const {
    piece->rows.clear();
    piece->viewers.clear();
    piece->lines = 0;
    piece->error_at = std::string_view::npos;
    std::vector<std::string_view> cells;
    const std::string_view text = piece->text;
    size_t offset = 0;
    while (true) {
      const size_t newline = text.find('\n', offset);
      const std::string_view line = text.substr(offset, newline - offset);
      ++piece->lines;
      if (!IsBlankOrComment(line)) {
        SampleRow out;
        glm::dvec3 viewer;
        try {
          ParseLine(line, 0, terminated || newline != std::string_view::npos, &cells, &out,
                    &viewer);
        } catch (const InputError&) {
          piece->error_at = offset;
          return;
        }
        piece->rows.push_back(out);
        if (header_.has_viewer) piece->viewers.push_back(viewer);
      }
      if (newline == std::string_view::npos) return;
      offset = newline + 1;
    }
  }

  // The error of `piece`'s malformed row, with its line's number.
  [[noreturn]] void Rethrow(std::string_view lines, size_t first_line, const Piece& piece,
                            bool terminated) const {
    const size_t at = piece.begin + piece.error_at;
    const size_t newline = lines.find('\n', at);
    std::vector<std::string_view> cells;
    SampleRow out;
    glm::dvec3 viewer;
    ParseLine(lines.substr(at, newline - at),
              first_line + static_cast<size_t>(std::count(lines.begin(), lines.begin() + at, '\n')),
              terminated || newline != std::string_view::npos, &cells, &out, &viewer);
    throw std::logic_error("a malformed CSV row parsed the second time");  // parsing is pure
  }

  const CsvHeader& header_;
  const size_t num_lights_;
  const CsvContext& context_;
  const int num_threads_;
  std::vector<Piece> pieces_;
  std::vector<SampleRow> rows_;
  std::vector<glm::dvec3> viewers_;
};

size_t ParseCsv(std::istream& in, const std::string& name, size_t num_lights, uint64_t total_bytes,
                const ProgressCallback& progress, int num_threads, SampleSink* sink) {
  const CsvContext context(name);
  LineReader reader(in, context, total_bytes, progress);
  std::vector<std::string_view> cells;
  const CsvHeader header = ReadHeader(&reader, context, name, &cells);
  // A sink that takes blocks is handed each piece by the thread that parsed it (HandOn).
  const bool blocks = sink->TakesBlocks();
  // The first row alone: its length sizes the arrays (ExpectedRows).
  std::string_view line;
  bool terminated = true;
  size_t rows = 0;
  while (rows == 0 && reader.Next(&line, &terminated)) {
    if (IsBlankOrComment(line)) continue;
    sink->Begin(ExpectedRows(header, line, total_bytes), header.has_viewer, header.has_weight);
    SampleRow first;
    glm::dvec3 viewer;
    ParseRow(line, reader.line_number(), terminated, header, num_lights, context, &cells, &first,
             &viewer);
    if (blocks) {
      sink->BeginBlocks(nullptr, ResolveThreadCount(num_threads));
      sink->SizeBlocks(1);
      sink->AddBlock(0, &first, 1);
    } else {
      sink->Add(first);
    }
    ++rows;
  }
  if (rows == 0) {
    context.Fail(reader.line_number(), "no samples: the file has a header but no rows");
  }
  BlockParser parser(header, num_lights, context, num_threads);
  std::string_view lines;
  while (true) {
    const size_t first_line = reader.line_number() + 1;
    if (!reader.NextLines(&lines, &terminated)) break;
    size_t num_lines = 0;
    const size_t n = parser.Parse(lines, first_line, terminated, &num_lines);
    reader.AdvanceLines(num_lines);
    if (blocks) {
      parser.HandOn(rows, sink);
    } else {
      sink->AddBatch(parser.Gather(rows), n);
    }
    rows += n;
  }
  return rows;
}

}  // namespace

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

size_t ParseSamplesCsv(std::istream& in, const std::string& name, size_t num_lights,
                       SampleSink* sink, const ProgressCallback& progress, int num_threads) {
  return ParseCsv(in, name, num_lights, 0, progress, num_threads, sink);
}

SampleSet ParseSamplesCsv(std::istream& in, const std::string& name, size_t num_lights,
                          const ProgressCallback& progress) {
  SampleSet samples;
  SampleSetSink sink(&samples);
  ParseSamplesCsv(in, name, num_lights, &sink, progress);
  return samples;
}

size_t ReadSamplesCsv(const fs::path& path, size_t num_lights, SampleSink* sink,
                      const ProgressCallback& progress, int num_threads) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw InputError(path.string() + ": is a directory, not a file");
  std::ifstream stream(path, std::ios::binary);
  if (!stream) {
    throw InputError(path.string() + ": cannot open for reading: " + std::strerror(errno));
  }
  // The size sizes the arrays and the progress bar; 0 (unknown: a pipe) is fine.
  const uintmax_t size = fs::is_regular_file(path, ec) ? fs::file_size(path, ec) : 0;
  return ParseCsv(stream, path.string(), num_lights, ec ? 0 : size, progress, num_threads, sink);
}

SampleSet ReadSamplesCsv(const fs::path& path, size_t num_lights,
                         const ProgressCallback& progress) {
  SampleSet samples;
  SampleSetSink sink(&samples);
  ReadSamplesCsv(path, num_lights, &sink, progress);
  return samples;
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

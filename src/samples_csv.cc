// The samples.csv reader: the header line mapped to the known columns, each row's cells parsed
// (a fast path for plain numbers, a general one that unquotes and says what is wrong) and checked
// as every reader checks a row (sample_columns.h), blocks of lines parsed in pieces on several
// threads in file order (BlockParser), and the public CSV entry points (ReadSamplesCsv,
// ParseSamplesCsv). The lines and cells come from csv_lines.h.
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

#include "csv_lines.h"
#include "phongfit/core/error.h"
#include "phongfit/core/samples.h"
#include "sample_columns.h"
#include "util/format.h"
#include "util/normalize.h"
#include "util/parallel.h"

namespace phongfit {

namespace fs = std::filesystem;

namespace {

using csv::CsvContext;
using csv::LineReader;
using csv::NumberStatus;
using csv::ParseNumber;
using csv::SplitCells;
using csv::Trim;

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

}  // namespace phongfit

// The text layer of the samples.csv reader: a stream handed out a line, or a block of whole
// lines, at a time (LineReader: one block of memory for a file of any size), a line split on
// commas into trimmed, unquoted cells (SplitCells), a cell as a number (ParseNumber), and the
// file-and-line messages of its errors (CsvContext).
#ifndef PHONGFIT_SRC_CSV_LINES_H_
#define PHONGFIT_SRC_CSV_LINES_H_

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <istream>
#include <memory>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "phongfit/core/error.h"
#include "phongfit/core/samples.h"
#include "util/format.h"

namespace phongfit::csv {

inline std::string_view Trim(std::string_view s) {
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
inline void SplitCells(std::string_view line, size_t line_number, const CsvContext& context,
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
inline NumberStatus ParseNumber(std::string_view cell, double* x) {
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

}  // namespace phongfit::csv

#endif  // PHONGFIT_SRC_CSV_LINES_H_

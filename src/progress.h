// Progress of long work (reading samples, decoding views, synthesising) on standard error: a bar
// drawn only where standard error is a terminal (never into a log file or a pipe), redrawn at
// most ten times a second, erased when done; or, with --log-json, one JSON object a line for
// scripts, at most one a second and one when the work ends:
//   {"progress": "reading s.csv", "unit": "bytes", "done": 1048576, "total": 8388608,
//    "finished": false}
// The library never creates one; the command line hands one to the work as a ProgressCallback.
#ifndef PHONGFIT_SRC_PROGRESS_H_
#define PHONGFIT_SRC_PROGRESS_H_

#include <chrono>
#include <cstdint>
#include <string>

#include "phongfit/core/samples.h"

namespace phongfit {

// What is counted: bytes (shown in MB), views, samples or scenes.
enum class ProgressUnit { kBytes, kViews, kSamples, kScenes };

// How progress is shown, for the whole run: bars on a terminal (the default) or JSON lines.
enum class ProgressStyle { kTerminal, kJsonLines };
void SetProgressStyle(ProgressStyle style);
ProgressStyle GetProgressStyle();

// The bar's text for `done` of `total` (total 0: unknown, no bar), `width` columns at most:
// "samples.csv [#########.........]  45%  812 / 1794 MB", "... 12 / 96 views".
std::string FormatProgress(const std::string& label, uint64_t done, uint64_t total, int width,
                           ProgressUnit unit = ProgressUnit::kBytes);
// One JSON line (without the newline) for `done` of `total`.
std::string FormatProgressJson(const std::string& label, uint64_t done, uint64_t total,
                               ProgressUnit unit, bool finished);

class ProgressBar {
 public:
  // Nothing unless `enabled` (false for -q, and for the reads of a batch, which has its own);
  // then JSON lines where the style is kJsonLines, else a bar where standard error is a terminal.
  ProgressBar(std::string label, bool enabled, ProgressUnit unit = ProgressUnit::kBytes);
  ~ProgressBar();  // erases the bar, or prints the last JSON line
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  bool active() const { return active_; }
  void Update(uint64_t done, uint64_t total);
  // A callback for readers; valid while this bar lives.
  ProgressCallback Callback();

  static bool StderrIsTerminal();

 private:
  std::string label_;
  ProgressUnit unit_;
  bool json_;
  bool active_;
  bool drawn_ = false;
  uint64_t done_ = 0, total_ = 0;
  std::chrono::steady_clock::time_point last_draw_{};
};

}  // namespace phongfit

#endif  // PHONGFIT_SRC_PROGRESS_H_

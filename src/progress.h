// A progress bar on standard error for long reads: drawn only where standard error is a terminal
// (never into a log file or a pipe), redrawn at most ten times a second, erased when done. The
// library never creates one; the command line hands one to readers as a ProgressCallback.
#ifndef PHONGFIT_SRC_PROGRESS_H_
#define PHONGFIT_SRC_PROGRESS_H_

#include <chrono>
#include <cstdint>
#include <string>

#include "phongfit/core/samples.h"

namespace phongfit {

// The bar's text for `done` of `total` bytes (total 0: unknown, no bar), `width` columns at most:
// "samples.csv [#########.........]  45%  812 / 1794 MB".
std::string FormatProgress(const std::string& label, uint64_t done, uint64_t total, int width);

class ProgressBar {
 public:
  // Draws nothing unless `enabled` and standard error is a terminal.
  ProgressBar(std::string label, bool enabled);
  ~ProgressBar();  // erases the bar
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  bool active() const { return active_; }
  void Update(uint64_t done, uint64_t total);
  // A callback for readers; valid while this bar lives.
  ProgressCallback Callback();

  static bool StderrIsTerminal();

 private:
  std::string label_;
  bool active_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point last_draw_{};
};

}  // namespace phongfit

#endif  // PHONGFIT_SRC_PROGRESS_H_

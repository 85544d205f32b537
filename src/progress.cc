#include "progress.h"

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <nlohmann/json.hpp>

namespace phongfit {

namespace {

std::string Megabytes(uint64_t bytes) { return std::to_string(bytes >> 20); }

std::atomic<ProgressStyle> style{ProgressStyle::kTerminal};

const char* UnitName(ProgressUnit unit) {
  switch (unit) {
    case ProgressUnit::kBytes:
      return "bytes";
    case ProgressUnit::kViews:
      return "views";
    case ProgressUnit::kSamples:
      return "samples";
    case ProgressUnit::kScenes:
      return "scenes";
  }
  return "";
}

// "812 / 1794 MB", "12 / 96 views"; only `done` where total is 0.
std::string Amount(uint64_t done, uint64_t total, ProgressUnit unit) {
  if (unit == ProgressUnit::kBytes) {
    return total == 0 ? Megabytes(done) + " MB"
                      : Megabytes(done) + " / " + Megabytes(total) + " MB";
  }
  const std::string count =
      total == 0 ? std::to_string(done) : std::to_string(done) + " / " + std::to_string(total);
  return count + " " + UnitName(unit);
}

}  // namespace

void SetProgressStyle(ProgressStyle new_style) { style = new_style; }
ProgressStyle GetProgressStyle() { return style; }

std::string FormatProgressJson(const std::string& label, uint64_t done, uint64_t total,
                               ProgressUnit unit, bool finished) {
  const nlohmann::ordered_json line = {{"progress", label},
                                       {"unit", UnitName(unit)},
                                       {"done", done},
                                       {"total", total},
                                       {"finished", finished}};
  return line.dump();
}

std::string FormatProgress(const std::string& full_label, uint64_t done, uint64_t total, int width,
                           ProgressUnit unit) {
  // A long path keeps its end, the file's name.
  const size_t max_label = static_cast<size_t>(std::max(width / 2, 10));
  const std::string label = full_label.size() <= max_label
                                ? full_label
                                : "..." + full_label.substr(full_label.size() - (max_label - 3));
  if (total == 0) return label + "  " + Amount(done, 0, unit);
  done = std::min(done, total);
  const std::string numbers = Amount(done, total, unit);
  const int percent =
      static_cast<int>(100 * static_cast<double>(done) / static_cast<double>(total));
  std::string percent_text = std::to_string(percent) + "%";
  percent_text.insert(0, 4 - std::min<size_t>(4, percent_text.size()), ' ');
  // label + " [" + bar + "] " + percent + "  " + numbers
  const int fixed = static_cast<int>(label.size() + 4 + percent_text.size() + 2 + numbers.size());
  const int bar_width = std::clamp(width - fixed, 0, 40);
  std::string text = label;
  if (bar_width >= 10) {  // narrower than this, a bar says nothing the percentage does not
    const int filled = static_cast<int>(bar_width * static_cast<double>(done) / total);
    text += " [" + std::string(filled, '#') + std::string(bar_width - filled, '.') + "]";
  }
  return text + " " + percent_text + "  " + numbers;
}

bool ProgressBar::StderrIsTerminal() { return ::isatty(STDERR_FILENO) == 1; }

ProgressBar::ProgressBar(std::string label, bool enabled, ProgressUnit unit)
    : label_(std::move(label)),
      unit_(unit),
      json_(style == ProgressStyle::kJsonLines),
      active_(enabled && (json_ || StderrIsTerminal())) {}

ProgressBar::~ProgressBar() {
  if (json_ && active_) {
    // The last line says the work ended, with what was done (all of it, or less on an error); a
    // total unknown until then (standard input) is what was done.
    const uint64_t total = total_ == 0 ? done_ : total_;
    std::fprintf(stderr, "%s\n", FormatProgressJson(label_, done_, total, unit_, true).c_str());
  } else if (drawn_) {
    std::fprintf(stderr, "\r\033[K");  // back to the line's start, erase it
  }
}

void ProgressBar::Update(uint64_t done, uint64_t total) {
  if (!active_) return;
  done_ = done;
  total_ = total;
  const auto now = std::chrono::steady_clock::now();
  const bool finished = total != 0 && done >= total;
  if (json_) {
    // A line a second at most (scripts want news, not a flood); the end is the destructor's.
    if (finished || (drawn_ && now - last_draw_ < std::chrono::seconds(1))) return;
    last_draw_ = now;
    std::fprintf(stderr, "%s\n", FormatProgressJson(label_, done, total, unit_, false).c_str());
    std::fflush(stderr);
    drawn_ = true;
    return;
  }
  if (drawn_ && !finished && now - last_draw_ < std::chrono::milliseconds(100)) return;
  last_draw_ = now;
  winsize size{};
  const int width = ::ioctl(STDERR_FILENO, TIOCGWINSZ, &size) == 0 && size.ws_col > 0
                        ? static_cast<int>(size.ws_col) - 1  // the last column would wrap
                        : 79;
  std::fprintf(stderr, "\r%s\033[K", FormatProgress(label_, done, total, width, unit_).c_str());
  std::fflush(stderr);
  drawn_ = true;
}

ProgressCallback ProgressBar::Callback() {
  if (!active_) return nullptr;
  return [this](uint64_t done, uint64_t total) { Update(done, total); };
}

}  // namespace phongfit

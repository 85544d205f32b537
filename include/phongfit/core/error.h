// The user-input error channel: an exception whose message names the file, the place in it (JSON
// path, CSV line and column, command-line flag) and the offending value. Programmer invariants use
// assert() instead; main() catches InputError once and exits with kExitBadInput.
#ifndef PHONGFIT_CORE_ERROR_H_
#define PHONGFIT_CORE_ERROR_H_

#include <cstdio>
#include <stdexcept>
#include <string>
#include <string_view>

namespace phongfit {

// Process exit codes, documented in the README.
enum ExitCode : int {
  kExitOk = 0,
  kExitFitUnusable = 1,  // the fit ran but its result is not usable (did not converge, etc.)
  kExitBadInput = 2,     // bad command line, file or value
  kExitInternal = 3,     // a bug: an unexpected exception
};

class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

// `text` made safe to quote in a message: control characters and bytes outside ASCII (a stray
// binary file, a broken encoding) are written as \xNN, and long text is cut to `max_length`.
inline std::string Printable(std::string_view text, size_t max_length = 60) {
  std::string out;
  for (const char c : text.substr(0, max_length)) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte >= 0x20 && byte < 0x7f) {
      out += c;
    } else {
      char escaped[5];
      std::snprintf(escaped, sizeof(escaped), "\\x%02x", byte);
      out += escaped;
    }
  }
  if (text.size() > max_length) out += "...";
  return out;
}

}  // namespace phongfit

#endif  // PHONGFIT_CORE_ERROR_H_

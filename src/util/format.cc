#include "util/format.h"

#include <charconv>
#include <sstream>

namespace phongfit {

void AppendShortest(std::string* out, double x) {
  // 32 characters hold the longest double, "-2.2250738585072014e-308" (24).
  char buffer[32];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof(buffer), x);
  out->append(buffer, end);
}

std::string FormatShortest(double x) {
  std::string text;
  AppendShortest(&text, x);
  return text;
}

std::string FormatShortest(float x) {
  char buffer[32];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof(buffer), x);
  return std::string(buffer, end);
}

std::string FormatShort(double x) {
  std::ostringstream out;
  out.precision(3);
  out << x;
  return out.str();
}

}  // namespace phongfit

// Numbers as text, in the two ways phongfit writes them: exactly (files read back: CSV, MTL, GL,
// the summary CSV) and briefly (messages a person reads).
#ifndef PHONGFIT_UTIL_FORMAT_H_
#define PHONGFIT_UTIL_FORMAT_H_

#include <string>

namespace phongfit {

// The shortest decimal that reads back to the same double (std::to_chars): no digit more than
// the value needs, none fewer, on every platform.
std::string FormatShortest(double x);
// The same for a float (a GL literal is a float: its shortest form is shorter than the double's).
std::string FormatShortest(float x);
// Appends FormatShortest(x) to `out` without a temporary string: for the CSV writer's rows.
void AppendShortest(std::string* out, double x);

// A number with 3 significant digits (as printf's %.3g), for messages.
std::string FormatShort(double x);

}  // namespace phongfit

#endif  // PHONGFIT_UTIL_FORMAT_H_

// The boundary between the library's options and the command line's flags, both ways:
// - in: ParseFixSpec turns a --fix NAME=VALUE into FitOptions::fixed;
// - out: ToFlags rewrites what the library says about its option fields into the flags that set
//   them, for every message, warning and reason the command line prints or writes.
//
// The library refers to an option as `Struct::field` (FitOptions::loss_scale), to a value of an
// enumerated option by its enumerator (FitOptions::loss = LossType::kHuber) and to a hold as
// `FitOptions::fixed[NAME] = VALUE`, NAME as ParameterName prints it. ToFlags' rules, applied
// left to right at each reference a FlagTable knows:
//   FitOptions::fixed[NAME] = VALUE   →  --fix SHORT=VALUE
//   FitOptions::fixed[NAME]           →  --fix SHORT
//     SHORT: ka.r … ks.b as they are; shininess → s; attenuation.constant / linear / quadratic →
//     a / b / c (the names --fix documents and the README uses)
//   REF = ENUMERATOR                  →  FLAG value   (LossType::kHuber → huber, …)
//   REF = VALUE                       →  FLAG VALUE
//   REF                               →  FLAG
// A field no flag sets (FitOptions::function_tolerance) is left as written: the command line
// cannot have caused it, and the name is the truest pointer for whoever reports it.
#ifndef PHONGFIT_CLI_CLI_FLAGS_H_
#define PHONGFIT_CLI_CLI_FLAGS_H_

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "phongfit/fit/fit_options.h"

namespace phongfit {

struct FlagName {
  std::string_view reference;  // "FitOptions::loss_scale"
  std::string_view flag;       // "--loss-scale"
};
using FlagTable = std::vector<FlagName>;

// The references each command's messages can carry, with that command's flags (ExportOptions::name
// is --export-name for fit, --name for export).
const FlagTable& FitFlags();
const FlagTable& ExportFlags();
const FlagTable& SynthFlags();
const FlagTable& ImportFlags();
// FitOptions' flags alone: for the commands that read what fit reads (check, render, compare).
const FlagTable& CommonFlags();

// `message` with the references of `flags` rewritten by the rules above.
std::string ToFlags(std::string_view message, const FlagTable& flags);
// ToFlags on every string value of `json` (not on keys: they are the output's field names).
void ToFlagsInPlace(nlohmann::json* json, const FlagTable& flags);

// Parses "NAME=VALUE" for --fix into `options->fixed`. NAME is ka, kd, ks (VALUE one number for
// all channels, or "r,g,b"), ka.r … ks.b, shininess (or s), a / b / c (or constant / linear /
// quadratic, or attenuation.constant …). Returns false and sets `error` on a malformed spec, or on
// one that holds an entry an earlier spec holds at another value.
bool ParseFixSpec(std::string_view spec, FitOptions* options, std::string* error);

}  // namespace phongfit

#endif  // PHONGFIT_CLI_CLI_FLAGS_H_

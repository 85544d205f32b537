#include "phongfit/fit/fit_options.h"

#include <cmath>
#include <utility>

#include "util/format.h"

namespace phongfit {

std::string_view ToString(LossType loss) {
  switch (loss) {
    case LossType::kHuber:
      return "huber";
    case LossType::kCauchy:
      return "cauchy";
    case LossType::kNone:
      break;
  }
  return "none";
}

std::optional<LossType> ParseLossType(std::string_view name) {
  if (name == "none") return LossType::kNone;
  if (name == "huber") return LossType::kHuber;
  if (name == "cauchy") return LossType::kCauchy;
  return std::nullopt;
}

std::string ParameterName(int index) {
  static const char* kChannel[] = {"r", "g", "b"};
  if (index >= kKa && index < kKa + 3) return std::string("ka.") + kChannel[index - kKa];
  if (index >= kKd && index < kKd + 3) return std::string("kd.") + kChannel[index - kKd];
  if (index >= kKs && index < kKs + 3) return std::string("ks.") + kChannel[index - kKs];
  switch (index) {
    case kLogShininess:
      return "shininess";
    case kAttConstant:
      return "attenuation.constant";
    case kAttLinear:
      return "attenuation.linear";
    case kAttQuadratic:
      return "attenuation.quadratic";
    default:
      return "parameter " + std::to_string(index);
  }
}

// Messages name the fields (FitOptions::loss_scale) and holds as FitOptions::fixed[NAME] = VALUE:
// the command line rewrites them into its flags (cli/cli_flags.h), another caller reads them as
// they are.
bool FitOptions::Check(std::vector<std::string>* errors) const {
  const size_t before = errors->size();
  for (const auto& [index, value] : fixed) {
    if (index < 0 || index >= kNumParameters) {
      errors->push_back("FitOptions::fixed: unknown parameter index " + std::to_string(index));
      continue;
    }
    const std::string hold =
        "FitOptions::fixed[" + ParameterName(index) + "] = " + FormatShortest(value);
    if (!std::isfinite(value)) {
      errors->push_back(hold + ": must be finite");
    } else if (index == kLogShininess ? !(value > 0.0) : value < 0.0) {
      errors->push_back(hold + ": must be " + (index == kLogShininess ? "> 0" : ">= 0"));
    }
  }
  auto fixed_zero = [&](int i) {
    const auto it = fixed.find(i);
    return it != fixed.end() && it->second == 0.0;
  };
  if (fixed_zero(kAttConstant) && fixed_zero(kAttLinear) && fixed_zero(kAttQuadratic)) {
    errors->push_back(
        "FitOptions::fixed: a = b = c = 0 makes the attenuation 1/(a + b·d + c·d²) infinite");
  }
  if (loss_scale < 0.0 || !std::isfinite(loss_scale)) {
    errors->push_back("FitOptions::loss_scale: must be >= 0 (0 = automatic), got " +
                      FormatShortest(loss_scale));
  }
  if (max_iterations < 1) {
    errors->push_back("FitOptions::max_iterations: must be at least 1, got " +
                      std::to_string(max_iterations));
  }
  for (const auto& [name, tolerance] :
       {std::pair<const char*, double>{"function_tolerance", function_tolerance},
        {"parameter_tolerance", parameter_tolerance},
        {"gradient_tolerance", gradient_tolerance}}) {
    if (!(tolerance >= 0.0)) {
      errors->push_back(std::string("FitOptions::") + name + ": must be >= 0, got " +
                        FormatShortest(tolerance));
    }
  }
  if (num_threads < 0) {
    errors->push_back("FitOptions::num_threads: must be >= 0 (0 = all cores), got " +
                      std::to_string(num_threads));
  }
  return errors->size() == before;
}

nlohmann::json FitOptions::ToJson() const {
  nlohmann::json out;
  out["loss"] = std::string(ToString(loss));
  out["loss_scale"] = loss_scale;
  nlohmann::json fixed_json = nlohmann::json::object();
  for (const auto& [index, value] : fixed) fixed_json[ParameterName(index)] = value;
  out["fix"] = fixed_json;
  out["max_iterations"] = max_iterations;
  out["function_tolerance"] = function_tolerance;
  out["parameter_tolerance"] = parameter_tolerance;
  out["gradient_tolerance"] = gradient_tolerance;
  out["threads"] = num_threads;
  return out;
}

bool AddHold(std::string_view name, const std::vector<double>& values, FitOptions* options,
             std::string* error) {
  // Holds θ entries first..first+count-1 at `values` (one for all, or one each). A second hold of
  // the same entry at another value is refused, not resolved by order: either choice would fit a
  // material the user did not ask for without a word (kd=0.5 then kd.r=0.6, say).
  auto hold = [&](int first, int count) {
    if (values.size() != 1 && values.size() != static_cast<size_t>(count)) {
      *error = count == 3 ? "give one value or three (r,g,b)" : "expected a single value";
      return false;
    }
    for (int k = 0; k < count; ++k) {
      const double value = values[values.size() == 1 ? 0 : k];
      const auto it = options->fixed.find(first + k);
      if (it != options->fixed.end() && it->second != value) {
        *error = ParameterName(first + k) + " is already held at " + FormatShortest(it->second) +
                 " by an earlier hold";
        return false;
      }
    }
    for (int k = 0; k < count; ++k) options->fixed[first + k] = values[values.size() == 1 ? 0 : k];
    return true;
  };
  if (name == "ka") return hold(kKa, 3);
  if (name == "kd") return hold(kKd, 3);
  if (name == "ks") return hold(kKs, 3);
  if (name == "shininess" || name == "s") return hold(kLogShininess, 1);
  if (name == "a" || name == "constant" || name == "attenuation.constant") {
    return hold(kAttConstant, 1);
  }
  if (name == "b" || name == "linear" || name == "attenuation.linear") return hold(kAttLinear, 1);
  if (name == "c" || name == "quadratic" || name == "attenuation.quadratic") {
    return hold(kAttQuadratic, 1);
  }
  for (int i = 0; i < kLogShininess; ++i) {
    if (name == ParameterName(i)) return hold(i, 1);
  }
  *error = "unknown parameter '" + std::string(name) +
           "' (known: ka, kd, ks, ka.r … ks.b, shininess, a, b, c)";
  return false;
}

}  // namespace phongfit

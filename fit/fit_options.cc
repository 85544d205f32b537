#include "fit_options.h"

#include <charconv>
#include <cmath>
#include <sstream>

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

std::string FormatShort(double x) {
  std::ostringstream out;
  out.precision(3);
  out << x;
  return out.str();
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

bool FitOptions::Check(std::vector<std::string>* errors) const {
  const size_t before = errors->size();
  for (const auto& [index, value] : fixed) {
    const std::string name = ParameterName(index);
    if (index < 0 || index >= kNumParameters) {
      errors->push_back("--fix: unknown parameter index " + std::to_string(index));
    } else if (!std::isfinite(value)) {
      errors->push_back("--fix " + name + ": value must be finite");
    } else if (index == kLogShininess ? !(value > 0.0) : value < 0.0) {
      errors->push_back("--fix " + name + "=" + std::to_string(value) + ": must be " +
                        (index == kLogShininess ? "> 0" : ">= 0"));
    }
  }
  auto fixed_zero = [&](int i) {
    const auto it = fixed.find(i);
    return it != fixed.end() && it->second == 0.0;
  };
  if (fixed_zero(kAttConstant) && fixed_zero(kAttLinear) && fixed_zero(kAttQuadratic)) {
    errors->push_back("--fix: a = b = c = 0 makes the attenuation 1/(a + b·d + c·d²) infinite");
  }
  if (loss_scale < 0.0 || !std::isfinite(loss_scale)) {
    errors->push_back("--loss-scale: must be >= 0 (0 = automatic), got " +
                      std::to_string(loss_scale));
  }
  if (max_iterations < 1) errors->push_back("--max-iterations: must be at least 1");
  if (!(function_tolerance >= 0.0) || !(parameter_tolerance >= 0.0) ||
      !(gradient_tolerance >= 0.0)) {
    errors->push_back("tolerances must be >= 0");
  }
  if (num_threads < 0) errors->push_back("--threads: must be >= 0 (0 = all cores)");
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

namespace {

bool ParseDouble(std::string_view text, double* x) {
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), *x);
  return ec == std::errc() && end == text.data() + text.size() && !text.empty();
}

}  // namespace

bool ParseFixSpec(std::string_view spec, FitOptions* options, std::string* error) {
  const size_t eq = spec.find('=');
  if (eq == std::string_view::npos) {
    *error = "--fix " + std::string(spec) + ": expected NAME=VALUE";
    return false;
  }
  const std::string_view name = spec.substr(0, eq);
  const std::string_view value_text = spec.substr(eq + 1);
  std::vector<double> values;
  size_t start = 0;
  while (true) {
    const size_t comma = value_text.find(',', start);
    double x;
    if (!ParseDouble(value_text.substr(start, comma - start), &x)) {
      *error = "--fix " + std::string(spec) + ": '" + std::string(value_text) + "' is not a number";
      return false;
    }
    values.push_back(x);
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  // Holds θ entries first..first+count-1 at `values` (one for all, or one each). A second --fix
  // of the same entry at another value is refused, not resolved by order: either choice would
  // fit a material the user did not ask for without a word (kd=0.5 then kd.r=0.6, say).
  auto hold = [&](int first, int count) {
    for (int k = 0; k < count; ++k) {
      const double value = values[values.size() == 1 ? 0 : k];
      const auto it = options->fixed.find(first + k);
      if (it != options->fixed.end() && it->second != value) {
        *error = "--fix " + std::string(spec) + ": " + ParameterName(first + k) +
                 " is already held at " + nlohmann::json(it->second).dump() +
                 " by an earlier --fix";
        return false;
      }
    }
    for (int k = 0; k < count; ++k) options->fixed[first + k] = values[values.size() == 1 ? 0 : k];
    return true;
  };
  auto colour = [&](int base) {
    if (values.size() != 1 && values.size() != 3) {
      *error = "--fix " + std::string(spec) + ": give one value or three (r,g,b)";
      return false;
    }
    return hold(base, 3);
  };
  auto scalar = [&](int index) {
    if (values.size() != 1) {
      *error = "--fix " + std::string(spec) + ": expected a single value";
      return false;
    }
    return hold(index, 1);
  };
  if (name == "ka") return colour(kKa);
  if (name == "kd") return colour(kKd);
  if (name == "ks") return colour(kKs);
  if (name == "shininess" || name == "s") return scalar(kLogShininess);
  if (name == "a" || name == "constant" || name == "attenuation.constant")
    return scalar(kAttConstant);
  if (name == "b" || name == "linear" || name == "attenuation.linear") return scalar(kAttLinear);
  if (name == "c" || name == "quadratic" || name == "attenuation.quadratic") {
    return scalar(kAttQuadratic);
  }
  for (int i = 0; i < kLogShininess; ++i) {
    if (name == ParameterName(i)) return scalar(i);
  }
  *error = "--fix " + std::string(spec) + ": unknown parameter '" + std::string(name) +
           "' (known: ka, kd, ks, ka.r … ks.b, shininess, a, b, c)";
  return false;
}

}  // namespace phongfit

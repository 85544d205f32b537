#include "cli_flags.h"

#include <cctype>
#include <charconv>
#include <initializer_list>

#include "phongfit/core/model.h"

namespace phongfit {
namespace {

FlagTable Concat(std::initializer_list<const FlagTable*> tables) {
  FlagTable out;
  for (const FlagTable* table : tables) out.insert(out.end(), table->begin(), table->end());
  return out;
}

struct Enumerator {
  std::string name;  // as the library writes it: "LossType::kHuber"
  std::string text;  // as the flag takes it: "huber"
};

const std::vector<Enumerator>& Enumerators() {
  static const std::vector<Enumerator> kEnumerators = {
      {"LossType::kNone", std::string(ToString(LossType::kNone))},
      {"LossType::kHuber", std::string(ToString(LossType::kHuber))},
      {"LossType::kCauchy", std::string(ToString(LossType::kCauchy))},
      {"ShadingModel::kBlinnPhong", std::string(ToString(ShadingModel::kBlinnPhong))},
      {"ShadingModel::kPhong", std::string(ToString(ShadingModel::kPhong))},
      {"ShadingModel::kNormalizedBlinnPhong",
       std::string(ToString(ShadingModel::kNormalizedBlinnPhong))},
      {"DiligentImportOptions::Geometry::kNormals", "normals"},
      {"DiligentImportOptions::Geometry::kSphere", "sphere"},
      {"DiligentImportOptions::Views::kAll", "all"},
      {"DiligentImportOptions::Views::kOdd", "odd"},
      {"DiligentImportOptions::Views::kEven", "even"},
  };
  return kEnumerators;
}

constexpr std::string_view kFixedPrefix = "FitOptions::fixed[";

bool IsIdentifierChar(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_';
}

// Whether `reference` stands at `at` in `text` as a whole name: no identifier character just
// before or after it (FitOptions::loss is not the start of FitOptions::loss_scale).
bool ReferenceAt(std::string_view text, size_t at, std::string_view reference) {
  if (text.compare(at, reference.size(), reference) != 0) return false;
  if (at > 0 && IsIdentifierChar(text[at - 1])) return false;
  const size_t end = at + reference.size();
  return end == text.size() || !IsIdentifierChar(text[end]) || reference.back() == '[';
}

// Where the value starts if " = " (spaces optional) follows `at`, else npos.
size_t ValueAfterAssignment(std::string_view text, size_t at) {
  size_t i = at;
  while (i < text.size() && text[i] == ' ') ++i;
  if (i >= text.size() || text[i] != '=' || (i + 1 < text.size() && text[i + 1] == '=')) {
    return std::string_view::npos;
  }
  ++i;
  while (i < text.size() && text[i] == ' ') ++i;
  return i;
}

// The name --fix documents for θ entry NAME (ParameterName's spelling).
std::string_view ShortFixName(std::string_view name) {
  if (name == "shininess") return "s";
  if (name == "attenuation.constant") return "a";
  if (name == "attenuation.linear") return "b";
  if (name == "attenuation.quadratic") return "c";
  return name;  // ka.r … ks.b, and whatever else (as written)
}

}  // namespace

const FlagTable& CommonFlags() {
  static const FlagTable kFlags = {
      {"FitData::model", "--model"},  // the model fitted is the data's (fit_data.h)
      {"FitOptions::fixed", "--fix"},
      {"FitOptions::loss", "--loss"},
      {"FitOptions::loss_scale", "--loss-scale"},
      {"FitOptions::max_iterations", "--max-iterations"},
      {"FitOptions::num_threads", "--threads"},
      {"ImageLimits::max_pixels", "--max-pixels"},  // image_io.h
  };
  return kFlags;
}

const FlagTable& FitFlags() {
  static const FlagTable kOwn = {{"ExportOptions::name", "--export-name"}};
  static const FlagTable kFlags = Concat({&CommonFlags(), &kOwn});
  return kFlags;
}

const FlagTable& ExportFlags() {
  static const FlagTable kOwn = {{"ExportOptions::name", "--name"}};
  static const FlagTable kFlags = Concat({&CommonFlags(), &kOwn});
  return kFlags;
}

const FlagTable& SynthFlags() {
  static const FlagTable kOwn = {
      {"SynthOptions::num_samples", "-n"},
      {"SynthOptions::noise", "--noise"},
      {"SynthOptions::noise_mode", "--noise-mode"},
      {"SynthOptions::seed", "--seed"},
  };
  static const FlagTable kFlags = Concat({&CommonFlags(), &kOwn});
  return kFlags;
}

const FlagTable& ImportFlags() {
  static const FlagTable kOwn = {
      {"DiligentImportOptions::views", "--views"},
      {"DiligentImportOptions::geometry", "--geometry"},
      {"DiligentImportOptions::normals_out", "--normals-out"},
  };
  static const FlagTable kFlags = Concat({&CommonFlags(), &kOwn});
  return kFlags;
}

std::string ToFlags(std::string_view message, const FlagTable& flags) {
  std::string out;
  out.reserve(message.size());
  size_t i = 0;
  while (i < message.size()) {
    // FitOptions::fixed[NAME] (= VALUE) → --fix SHORT(=VALUE); VALUE is copied as it stands.
    if (ReferenceAt(message, i, kFixedPrefix)) {
      const size_t name_begin = i + kFixedPrefix.size();
      const size_t close = message.find(']', name_begin);
      if (close != std::string_view::npos) {
        out += "--fix ";
        out += ShortFixName(message.substr(name_begin, close - name_begin));
        i = close + 1;
        const size_t value = ValueAfterAssignment(message, i);
        if (value != std::string_view::npos) {
          out += '=';
          i = value;
        }
        continue;
      }
      out += message[i++];  // no closing bracket: not a hold
      continue;
    }
    const FlagName* match = nullptr;
    for (const FlagName& flag : flags) {
      if (ReferenceAt(message, i, flag.reference)) {
        match = &flag;
        break;
      }
    }
    if (match == nullptr) {
      out += message[i++];
      continue;
    }
    // REF (= VALUE) → FLAG( VALUE), an enumerator as the flag spells it.
    out += match->flag;
    i += match->reference.size();
    const size_t value = ValueAfterAssignment(message, i);
    if (value == std::string_view::npos) continue;
    out += ' ';
    i = value;
    for (const Enumerator& e : Enumerators()) {
      if (ReferenceAt(message, i, e.name)) {
        out += e.text;
        i += e.name.size();
        break;
      }
    }
  }
  return out;
}

void ToFlagsInPlace(nlohmann::json* json, const FlagTable& flags) {
  if (json->is_string()) {
    *json = ToFlags(json->get_ref<const std::string&>(), flags);
  } else if (json->is_structured()) {
    for (nlohmann::json& value : *json) ToFlagsInPlace(&value, flags);
  }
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
  std::string why;
  if (!AddHold(name, values, options, &why)) {
    *error = "--fix " + std::string(spec) + ": " + why;
    return false;
  }
  return true;
}

}  // namespace phongfit

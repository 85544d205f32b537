#include "fit_output.h"

#include <cmath>
#include <cstdio>

#include "commands.h"
#include "file_util.h"
#include "phongfit/core/error.h"

namespace phongfit {
namespace {

bool IsFinite(const Material& m) {
  bool finite = std::isfinite(m.shininess) && std::isfinite(m.attenuation.constant) &&
                std::isfinite(m.attenuation.linear) && std::isfinite(m.attenuation.quadratic);
  for (int c = 0; c < 3; ++c) {
    finite = finite && std::isfinite(m.ka[c]) && std::isfinite(m.kd[c]) && std::isfinite(m.ks[c]);
  }
  return finite;
}

}  // namespace

// material.json's keys in the order a reader wants them: the material as MaterialToJson lists it,
// its maps, then the fit's report. nlohmann::json keeps keys sorted (fit, ka, kd, ks, model, …);
// the text alone is reordered, so FitResultToJson, and the golden fingerprints taken of it, stay as
// they are.
nlohmann::ordered_json InReadingOrder(const nlohmann::json& json) {
  static const char* const kMaterialKeys[] = {"model",     "ka",          "kd",  "ks",
                                              "shininess", "attenuation", "maps"};
  nlohmann::ordered_json out = nlohmann::ordered_json::object();
  for (const char* key : kMaterialKeys) {
    if (json.contains(key)) out[key] = json[key];
  }
  for (auto it = json.begin(); it != json.end(); ++it) {
    if (!out.contains(it.key())) out[it.key()] = it.value();
  }
  return out;
}

std::filesystem::path ExportPathFor(const std::filesystem::path& output, ExportFormat format) {
  std::filesystem::path path = output;
  path.replace_extension();
  path += std::string(FileExtension(format));
  return path;
}

std::string ExportRole(ExportFormat format) {
  const std::string name(ToString(format));
  return name + " export (--export " + name + ")";
}

void CheckExportPaths(const std::filesystem::path& output, const FitOutputOptions& options) {
  for (ExportFormat format : options.exports) CheckNotAnInput(ExportPathFor(output, format));
}

void PrintFitWarnings(const std::vector<std::string>& warnings, const std::string& verdict,
                      const FlagTable& flags) {
  const std::string reason =
      verdict.rfind(kNotUsable, 0) == 0 ? verdict.substr(kNotUsable.size()) : verdict;
  for (const std::string& warning : warnings) {
    const std::string line = ToFlags(warning, flags);
    if (!reason.empty() && line.find(reason) != std::string::npos) continue;
    std::fprintf(stderr, "warning: %s\n", line.c_str());
  }
}

WrittenFit WriteSceneFit(const SceneFit& fit, const Scene& scene,
                         const std::filesystem::path& output, const FitOutputOptions& options,
                         const std::string& label) {
  const FitResult& result = fit.result;
  WrittenFit out;
  if (!IsFinite(result.material)) {
    out.exit_code = kExitFitUnusable;
    out.message = std::string(kNotUsable) + "it ended at non-finite parameters (" +
                  ToFlags(result.termination, *options.flags) + ")";
    return out;
  }
  nlohmann::json json = SceneFitToJson(fit, scene);
  ToFlagsInPlace(&json, *options.flags);
  const std::string text = InReadingOrder(json).dump(2) + "\n";
  // material.json and its exports land together or not at all.
  OutputSet outputs;
  outputs.Add(
      output, [&](std::ostream& stream) { stream << text; }, "material (-o)");
  for (ExportFormat format : options.exports) {
    const std::vector<std::string> lines =
        AddExport(result.material, format, options.export_options, ExportPathFor(output, format),
                  ExportRole(format), label, *options.flags, &outputs);
    out.export_warnings.insert(out.export_warnings.end(), lines.begin(), lines.end());
  }
  outputs.Commit();
  out.written = true;
  if (!result.IsUsable()) {
    out.exit_code = kExitFitUnusable;
    out.message = std::string(kNotUsable) + ToFlags(result.UnusableReason(), *options.flags);
  }
  return out;
}

}  // namespace phongfit

#include "fit_varying.h"

#include <cstdio>
#include <optional>

#include "commands.h"
#include "file_util.h"
#include "fit_output.h"
#include "phongfit/core/error.h"
#include "phongfit/fit/fit_scene.h"
#include "phongfit/image/material_maps_io.h"
#include "phongfit/image/mesh.h"
#include "progress.h"

namespace phongfit {

namespace fs = std::filesystem;

namespace {

void PrintReport(const VaryingFitConfig& config, const SceneVaryingFit& fit,
                 const std::string& verdict) {
  const ImageLoadStats& s = fit.image_stats;
  const VaryingFitResult& r = fit.result;
  std::fprintf(stderr, "%s: %zu views, %zu samples from images, read in %.3f s\n",
               config.scene.c_str(), s.views, s.total.samples, s.seconds);
  const bool texels = r.maps.space == MapSpace::kTexels;
  const char* unit = texels ? "texel" : "pixel";
  std::string ks_pixels =
      r.vary.ks ? ", ks of " + std::to_string(r.pixels_fitted_ks) + " of them" : "";
  if (r.vary.shininess) ks_pixels += ", s of " + std::to_string(r.pixels_fitted_shininess);
  std::fprintf(stderr,
               "%s: %s per %s: %zu of %zu %ss fitted%s, %d iterations, %.3f s, rmse %.6g "
               "(one material: %.6g), %s\n",
               config.scene.c_str(),
               r.vary.shininess ? "kd, ks, s"
               : r.vary.ks      ? "kd, ks"
                                : "kd",
               unit, r.pixels_fitted, r.pixels, unit, ks_pixels.c_str(), r.iterations, r.seconds,
               r.rmse, r.uniform_rmse, r.converged ? "converged" : "NOT converged");
  if (r.vary.shrink > 0.0) {
    std::fprintf(stderr,
                 "%s: shrunk towards the shared material by %g pseudo-samples a %s: cost %.6g "
                 "(%.6g without), the prior's %.6g\n",
                 config.scene.c_str(), r.vary.shrink, unit, r.cost, r.unshrunk_cost, r.prior_cost);
  }
  PrintFitWarnings(r.warnings, verdict, *config.flags);
}

}  // namespace

WrittenVaryingFit FitAndWriteVarying(const VaryingFitConfig& config) {
  if (config.output == "-" || config.output.empty()) {
    throw InputError("--vary writes its maps beside material.json: give -o FILE");
  }
  const Scene scene = ReadScene(config.scene);
  const fs::path output(config.output);
  // No output may replace an input (file_util.h): checked before the fit, for material.json and
  // every map beside it.
  NoteSceneInputs(scene);
  CheckNotAnInput(output);
  for (const fs::path& path : MaterialMapPaths(output)) CheckNotAnInput(path);
  for (ExportFormat format : config.exports) {
    if (format == ExportFormat::kGl) {
      throw InputError(
          "--export gl: the OpenGL snippet has no textures, and --vary fits maps: "
          "export gltf or mtl");
    }
    const fs::path path = ExportPathFor(output, format);
    CheckNotAnInput(path);
    for (const fs::path& texture : ExportTexturePaths(path)) CheckNotAnInput(texture);
  }
  WrittenVaryingFit out;
  {
    ProgressBar views("decoding " + config.scene + "'s views", config.progress && !config.quiet,
                      ProgressUnit::kViews);
    out.fit = FitSceneVarying(scene, config.model, config.options, config.vary, config.map_size,
                              views.Callback());
  }
  const VaryingFitResult& result = out.fit.result;
  const std::vector<MapFile> maps = EncodeMaterialMaps(result.maps, output);
  std::vector<std::pair<std::string, std::string>> names;
  for (const MapFile& map : maps) names.emplace_back(map.name, map.path.filename().string());
  nlohmann::json json = SceneVaryingFitToJson(out.fit, scene, names);
  ToFlagsInPlace(&json, *config.flags);
  // material.json and its maps land together or not at all.
  OutputSet outputs;
  const std::string text = InReadingOrder(json).dump(2) + "\n";
  outputs.Add(
      output, [&](std::ostream& stream) { stream << text; }, "material (-o)");
  for (const MapFile& map : maps) {
    outputs.Add(
        map.path, [&](std::ostream& stream) { stream << map.bytes; }, map.name + " map");
  }
  // Texture-space maps are exported on the scene's mesh, whose UVs they are in.
  std::optional<TriangleMesh> mesh;
  if (!config.exports.empty() && result.maps.space == MapSpace::kTexels &&
      scene.images->geometry.type == ImageGeometry::Type::kMesh) {
    mesh = ReadMesh(scene.images->geometry.mesh);
  }
  for (ExportFormat format : config.exports) {
    const std::vector<std::string> lines =
        AddExport(result.material, format, config.export_options, ExportPathFor(output, format),
                  ExportRole(format), config.scene, *config.flags, &outputs, &result.maps,
                  mesh ? &*mesh : nullptr);
    out.export_warnings.insert(out.export_warnings.end(), lines.begin(), lines.end());
  }
  outputs.Commit();
  if (!result.usable) {
    out.exit_code = kExitFitUnusable;
    out.message = std::string(kNotUsable) + ToFlags(result.unusable_reason, *config.flags);
  }
  return out;
}

FitResult SummaryOf(const VaryingFitResult& fit) {
  FitResult summary;
  summary.material = fit.material;
  summary.cost = fit.cost;
  summary.initial_cost = fit.initial_cost;
  summary.rmse = fit.rmse;
  summary.iterations = fit.iterations;
  summary.seconds = fit.seconds;
  summary.samples = fit.samples;
  summary.converged = fit.converged;
  summary.termination = fit.termination;
  summary.warnings = fit.warnings;
  summary.usable = fit.usable;
  return summary;
}

int RunFitVarying(const VaryingFitConfig& config) {
  const WrittenVaryingFit written = FitAndWriteVarying(config);
  if (!config.quiet) {
    PrintReport(config, written.fit, written.message);
    for (const std::string& line : written.export_warnings) {
      std::fprintf(stderr, "%s\n", line.c_str());
    }
  }
  if (written.exit_code != kExitOk) std::fprintf(stderr, "phongfit: %s\n", written.message.c_str());
  return written.exit_code;
}

}  // namespace phongfit

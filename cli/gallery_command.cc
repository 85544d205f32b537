// phongfit gallery: the classic illustration of the model. Spheres rendered in rows of no
// ambient, strong white ambient and coloured ambient light, across shininess, under one point
// light, tiled into one sRGB PNG (the README's picture).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "phongfit/core/error.h"
#include "phongfit/core/scene.h"
#include "phongfit/image/error_map.h"
#include "phongfit/image/image_io.h"
#include "phongfit/image/image_render.h"
#include "phongfit/image/image_scene.h"

namespace phongfit {
namespace {

struct GalleryConfig {
  std::string output;
  int size = 96;  // pixels a sphere
  std::string model = "blinn-phong";
};

int RunGallery(const GalleryConfig& config) {
  if (config.size < 8 || config.size > 1024) {
    throw InputError("--size: must be from 8 to 1024, got " + std::to_string(config.size));
  }
  const std::vector<Rgb> ambients = {{0.0, 0.0, 0.0}, {0.6, 0.6, 0.6}, {0.55, 0.3, 0.1}};
  const std::vector<double> shininess = {1, 4, 16, 64, 256, 1024};
  const int n = config.size;
  // A pinhole camera at (0, 0, 5) that frames the unit sphere with a small margin; a white point
  // light up and to the right.
  const double focal = 0.5 * n * std::sqrt(24.0) / 1.15;
  const nlohmann::json scene_json = {
      {"lights", {{{"position", {2.5, 3.0, 4.0, 1.0}}}}},
      {"images",
       {{"size", {n, n}},
        {"views", {{{"file", "unused.png"}, {"light", 0}}}},
        {"camera",
         {{"pinhole",
           {{"fx", focal},
            {"fy", focal},
            {"cx", 0.5 * (n - 1)},
            {"cy", 0.5 * (n - 1)},
            {"position", {0, 0, 5}},
            {"look_at", {0, 0, 0}},
            {"up", {0, 1, 0}}}}}},
        {"geometry", {{"sphere", {{"center", {0, 0, 0}}, {"radius", 1}}}}},
        {"encoding", "srgb"}}}};
  Scene scene = SceneFromJson(scene_json, "gallery.json");
  const PixelGeometry geometry = ComputePixelGeometry(*scene.images, n, n);

  Material material;
  material.model = *ParseShadingModel(config.model);
  material.ka = {0.35, 0.35, 0.35};
  material.kd = {0.55, 0.2, 0.15};
  material.ks = {0.5, 0.5, 0.5};
  material.attenuation = {1.0, 0.0, 0.02};

  // The rows' and columns' names in margins of the picture itself.
  const std::vector<std::string> row_names = {"no ambient", "white ambient", "orange ambient"};
  int left = 0;
  for (const std::string& name : row_names) left = std::max(left, LabelWidth(name) + 8);
  constexpr int kTop = 18;
  ImageRgb tiled;
  tiled.Resize(left + n * static_cast<int>(shininess.size()),
               kTop + n * static_cast<int>(ambients.size()));
  // The columns' shininess above them (numbers only, so that they fit over small spheres), and
  // what they are in the corner.
  DrawLabel("shininess", 4, kTop - 5, &tiled);
  for (size_t column = 0; column < shininess.size(); ++column) {
    char name[32];
    std::snprintf(name, sizeof(name), "%g", shininess[column]);
    DrawLabel(name, left + static_cast<int>(column) * n + (n - LabelWidth(name)) / 2, kTop - 5,
              &tiled);
  }
  for (size_t row = 0; row < ambients.size(); ++row) {
    DrawLabel(row_names[row], 4, kTop + static_cast<int>(row) * n + n / 2 + 4, &tiled);
    scene.ambient = ambients[row];
    for (size_t column = 0; column < shininess.size(); ++column) {
      material.shininess = shininess[column];
      const ImageRgb view = PredictViews(scene, geometry, material)[0];
      for (int y = 0; y < n; ++y) {
        for (int x = 0; x < n; ++x) {
          const float* from = view.Pixel(static_cast<size_t>(y) * n + x);
          float* to = tiled.Pixel((kTop + row * n + y) * static_cast<size_t>(tiled.width) + left +
                                  column * n + x);
          // Linear values to sRGB codes; beyond 1 the picture saturates, as a camera would.
          for (int c = 0; c < 3; ++c) to[c] = static_cast<float>(LinearToSrgb(from[c]));
        }
      }
    }
  }
  WriteIntegerImage(config.output, tiled, 8);
  return kExitOk;
}

}  // namespace

Command AddGalleryCommand(CLI::App& parent) {
  auto config_ptr = std::make_shared<GalleryConfig>();
  GalleryConfig& config = *config_ptr;
  CLI::App* cmd = parent.add_subcommand(
      "gallery", "Render spheres across shininess (columns) and ambient light (rows) to a PNG");
  cmd->add_option("-o,--output", config.output, "PNG to write")->required();
  cmd->add_option("--size", config.size, "pixels a sphere")->capture_default_str();
  cmd->add_option("--model", config.model, "shading model")
      ->check(CLI::IsMember(ShadingModelNames()))
      ->capture_default_str();
  return {cmd, [config_ptr] { return RunGallery(*config_ptr); }};
}

}  // namespace phongfit

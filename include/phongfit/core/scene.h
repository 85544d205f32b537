// scene.json: the lights, the ambient light, the viewer, the geometry used to synthesise samples
// and where the measured samples are. The README documents every field.
#ifndef PHONGFIT_CORE_SCENE_H_
#define PHONGFIT_CORE_SCENE_H_

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

#include "phongfit/core/image_spec.h"
#include "phongfit/core/json_util.h"
#include "phongfit/core/model.h"

namespace phongfit {

struct SphereGeometry {
  glm::dvec3 center{0.0, 0.0, 0.0};
  double radius = 1.0;
};

struct Scene {
  std::filesystem::path file;  // where it was read from; relative paths resolve against it
  Rgb ambient{0.0, 0.0, 0.0};  // La
  std::vector<Light> lights;
  Viewer viewer;
  std::optional<SphereGeometry> sphere;          // geometry for `synth`
  std::optional<std::filesystem::path> samples;  // samples CSV, resolved against `file`
  std::optional<ImageSetSpec> images;            // photographs to fit from (image_spec.h)

  bool HasPointLight() const;
};

// Reads and checks a scene file; throws InputError naming the file, JSON path and value.
Scene ReadScene(const std::filesystem::path& path);
Scene SceneFromJson(const nlohmann::json& json, const std::filesystem::path& file);
nlohmann::json SceneToJson(const Scene& scene);

// Parses one light {"position", "diffuse", "specular"}: a "lights" entry or a view's inline light.
Light LightFromJson(const JsonNode& node);

}  // namespace phongfit

#endif  // PHONGFIT_CORE_SCENE_H_

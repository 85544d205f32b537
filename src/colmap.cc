#include "phongfit/image/colmap.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <glm/geometric.hpp>
#include <sstream>
#include <string_view>

#include "file_util.h"
#include "phongfit/core/error.h"
#include "phongfit/core/json_util.h"
#include "phongfit/core/scene.h"

namespace phongfit {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// One line of a COLMAP text file, split at blanks, with what an error needs to say where.
class TextLine {
 public:
  TextLine(const fs::path& file, int number, const std::string& text)
      : file_(file), number_(number), text_(text) {
    std::istringstream in(text);
    for (std::string token; in >> token;) tokens_.push_back(token);
  }
  size_t size() const { return tokens_.size(); }
  const std::string& operator[](size_t i) const { return tokens_[i]; }
  // The text after the first `count` tokens, without its surrounding blanks.
  std::string Rest(size_t count) const {
    size_t pos = 0;
    for (size_t i = 0; i < count; ++i) {
      pos = text_.find_first_not_of(" \t", pos);
      pos = text_.find_first_of(" \t", pos);
    }
    const size_t begin = text_.find_first_not_of(" \t\r", pos);
    const size_t end = text_.find_last_not_of(" \t\r");
    return begin == std::string::npos ? "" : text_.substr(begin, end - begin + 1);
  }
  [[noreturn]] void Fail(const std::string& what) const {
    throw InputError(file_.string() + ":" + std::to_string(number_) + ": " + what);
  }
  double Number(size_t i, const char* name) const {
    const std::string& token = tokens_[i];
    double x = 0.0;
    const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), x);
    if (ec != std::errc() || end != token.data() + token.size() || !std::isfinite(x)) {
      Fail(std::string(name) + ": expected a finite number, got \"" + token + "\"");
    }
    return x;
  }
  int64_t Integer(size_t i, const char* name) const {
    const std::string& token = tokens_[i];
    int64_t x = 0;
    const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), x);
    if (ec != std::errc() || end != token.data() + token.size()) {
      Fail(std::string(name) + ": expected a whole number, got \"" + token + "\"");
    }
    return x;
  }

 private:
  const fs::path& file_;
  int number_;
  std::string text_;
  std::vector<std::string> tokens_;
};

std::ifstream OpenText(const fs::path& path) {
  NoteInput(path);  // no output of the run may replace it (file_util.h)
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot open the file");
  return in;
}

bool IsComment(const std::string& line) {
  const size_t first = line.find_first_not_of(" \t\r");
  return first != std::string::npos && line[first] == '#';
}

bool IsBlank(const std::string& line) {
  return line.find_first_not_of(" \t\r") == std::string::npos;
}

// The model's parameters (after WIDTH HEIGHT) as phongfit's pinhole camera with distortion.
Camera CameraFromModel(const TextLine& line, const std::string& model) {
  struct Model {
    const char* name;
    std::vector<const char*> params;
  };
  static const Model kModels[] = {
      {"SIMPLE_PINHOLE", {"f", "cx", "cy"}},
      {"PINHOLE", {"fx", "fy", "cx", "cy"}},
      {"SIMPLE_RADIAL", {"f", "cx", "cy", "k"}},
      {"RADIAL", {"f", "cx", "cy", "k1", "k2"}},
      {"OPENCV", {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"}},
  };
  const Model* found = nullptr;
  for (const Model& m : kModels) {
    if (model == m.name) found = &m;
  }
  if (found == nullptr) {
    line.Fail("camera model " + model +
              " is not supported (SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV are)");
  }
  if (line.size() != 4 + found->params.size()) {
    line.Fail(model + " takes " + std::to_string(found->params.size()) + " parameters, got " +
              std::to_string(line.size() >= 4 ? line.size() - 4 : 0));
  }
  std::map<std::string, double> p;
  for (size_t i = 0; i < found->params.size(); ++i) {
    p[found->params[i]] = line.Number(4 + i, found->params[i]);
  }
  Camera camera;
  camera.type = Camera::Type::kPinhole;
  const bool one_focal = p.count("f") > 0;
  camera.fx = one_focal ? p["f"] : p["fx"];
  camera.fy = one_focal ? p["f"] : p["fy"];
  if (!(camera.fx > 0.0) || !(camera.fy > 0.0)) {
    line.Fail("the focal length must be positive, got " + std::to_string(camera.fx) + ", " +
              std::to_string(camera.fy));
  }
  // COLMAP's pixel (0, 0) is the top-left pixel's corner, phongfit's (OpenCV's) its centre.
  camera.cx = p["cx"] - 0.5;
  camera.cy = p["cy"] - 0.5;
  Distortion& d = camera.distortion;
  d.k1 = p.count("k") ? p["k"] : p["k1"];  // absent entries of the map read as 0
  d.k2 = p["k2"];
  d.p1 = p["p1"];
  d.p2 = p["p2"];
  return camera;
}

}  // namespace

std::map<int64_t, ColmapCamera> ReadColmapCameras(const fs::path& path) {
  std::ifstream in = OpenText(path);
  std::map<int64_t, ColmapCamera> cameras;
  std::string text;
  for (int number = 1; std::getline(in, text); ++number) {
    if (IsComment(text) || IsBlank(text)) continue;
    const TextLine line(path, number, text);
    if (line.size() < 4) line.Fail("expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS…");
    const int64_t id = line.Integer(0, "CAMERA_ID");
    ColmapCamera camera;
    camera.line = number;
    const int64_t width = line.Integer(2, "WIDTH"), height = line.Integer(3, "HEIGHT");
    // As scene.json's "size" bounds a view.
    if (width < 1 || width > 32768 || height < 1 || height > 32768) {
      line.Fail("WIDTH and HEIGHT must be whole numbers of pixels in [1, 32768], got " +
                std::to_string(width) + " " + std::to_string(height));
    }
    camera.width = static_cast<int>(width);
    camera.height = static_cast<int>(height);
    camera.camera = CameraFromModel(line, line[1]);
    const auto [it, inserted] = cameras.emplace(id, camera);
    if (!inserted) {
      line.Fail("camera " + std::to_string(id) + " is given twice (first on line " +
                std::to_string(it->second.line) + ")");
    }
  }
  if (cameras.empty()) throw InputError(path.string() + ": lists no camera");
  return cameras;
}

std::vector<ColmapImage> ReadColmapImages(const fs::path& path,
                                          const std::map<int64_t, ColmapCamera>& cameras) {
  std::ifstream in = OpenText(path);
  std::vector<ColmapImage> images;
  std::map<int64_t, int> id_line;
  std::string text;
  // Each image is two lines, the second (its 2D points, not read) possibly empty: a blank line is
  // skipped only where an image line is expected.
  bool expect_image = true;
  for (int number = 1; std::getline(in, text); ++number) {
    if (IsComment(text)) continue;
    if (!expect_image) {
      expect_image = true;
      continue;
    }
    if (IsBlank(text)) continue;
    expect_image = false;
    const TextLine line(path, number, text);
    if (line.size() < 10) line.Fail("expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME");
    ColmapImage image;
    image.line = number;
    image.id = line.Integer(0, "IMAGE_ID");
    double q[4];
    const char* q_names[4] = {"QW", "QX", "QY", "QZ"};
    for (int i = 0; i < 4; ++i) q[i] = line.Number(1 + i, q_names[i]);
    const glm::dvec3 t(line.Number(5, "TX"), line.Number(6, "TY"), line.Number(7, "TZ"));
    image.camera_id = line.Integer(8, "CAMERA_ID");
    image.name = line.Rest(9);
    const auto [it, inserted] = id_line.emplace(image.id, number);
    if (!inserted) {
      line.Fail("image " + std::to_string(image.id) + " is given twice (first on line " +
                std::to_string(it->second) + ")");
    }
    const auto camera = cameras.find(image.camera_id);
    if (camera == cameras.end()) {
      line.Fail("image " + std::to_string(image.id) + " (" + image.name + ") names camera " +
                std::to_string(image.camera_id) + ", which cameras.txt does not list");
    }
    // Divided by its largest component before it is normalised, so that the squares neither
    // overflow (components of 1e160) nor underflow (1e-160): any quaternion but zero says a
    // rotation.
    const double largest =
        std::max({std::abs(q[0]), std::abs(q[1]), std::abs(q[2]), std::abs(q[3])});
    if (!(largest > 0.0)) line.Fail("the quaternion QW QX QY QZ has zero norm");
    for (double& component : q) component /= largest;
    const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    const double w = q[0] / norm, x = q[1] / norm, y = q[2] / norm, z = q[3] / norm;
    image.camera = camera->second.camera;
    SetWorldToCamera({1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)},
                     {2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)},
                     {2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)}, t,
                     &image.camera);
    images.push_back(image);
  }
  if (images.empty()) throw InputError(path.string() + ": lists no image");
  return images;
}

namespace {

std::string RelativeTo(const fs::path& path, const fs::path& scene_file) {
  const fs::path absolute = fs::absolute(path).lexically_normal();
  const fs::path base = fs::absolute(scene_file).parent_path().lexically_normal();
  const fs::path rel = absolute.lexically_relative(base);
  return (rel.empty() ? absolute : rel).generic_string();
}

}  // namespace

void SetWorldToCamera(const glm::dvec3& r0, const glm::dvec3& r1, const glm::dvec3& r2,
                      const glm::dvec3& t, Camera* camera) {
  camera->axis_right = r0;
  camera->axis_down = r1;
  camera->axis_forward = r2;
  camera->center = -(t.x * r0 + t.y * r1 + t.z * r2);
}

json PosedImagesToScene(const std::vector<PosedImage>& images, int width, int height,
                        const PosedImportOptions& options, const fs::path& scene_file,
                        const std::string& source) {
  // The lights file, checked as the scene will check it (LightFromJson), so that its errors name
  // it and not the scene written from it.
  const json lights_json = ParseJsonFile(options.lights);
  const JsonNode root(lights_json, options.lights.string(), "");
  root.CheckObject({"ambient", "lights", "views", "default"});
  const JsonNode lights = root["lights"];
  lights.CheckArray();
  if (lights.size() == 0) lights.Fail("expected at least one light");
  for (size_t i = 0; i < lights.size(); ++i) LightFromJson(lights[i]);
  auto check_light = [&](const JsonNode& node) {
    if (node.value().is_object()) {
      LightFromJson(node);
    } else if (!node.value().is_number_unsigned() ||
               node.value().get<uint64_t>() >= lights.size()) {
      node.Fail("expected an index into \"lights\" (of " + std::to_string(lights.size()) +
                ") or a light object");
    }
  };
  const bool has_default = root.Has("default");
  if (has_default) check_light(root["default"]);
  std::map<std::string, bool> named;  // the names "views" gives, and whether an image has each
  if (root.Has("views")) {
    const JsonNode views = root["views"];
    if (!views.value().is_object()) views.Fail("expected an object: image NAME → light");
    for (const auto& [name, value] : views.value().items()) {
      check_light(views[name]);
      named[name] = false;
    }
  }

  json scene;
  if (root.Has("ambient")) scene["ambient"] = root["ambient"].value();
  scene["lights"] = lights.value();
  json& block = scene["images"];
  block["views"] = json::array();
  for (const PosedImage& image : images) {
    json view;
    view["file"] = RelativeTo(options.images_dir / image.name, scene_file);
    const auto light = named.find(image.name);
    if (light != named.end()) {
      view["light"] = root["views"][image.name].value();
      light->second = true;
    } else if (has_default) {
      view["light"] = root["default"].value();
    } else {
      throw InputError(image.where + ": image " + image.name + " has no light: " +
                       options.lights.string() + " gives it none in \"views\" and no \"default\"");
    }
    view["camera"] = CameraToJson(image.camera);
    block["views"].push_back(view);
  }
  for (const auto& [name, used] : named) {
    // A name that matches no image is a typo, or the lights of another model.
    if (!used) root["views"][name].Fail("no image of " + source + " has this name");
  }
  block["size"] = {width, height};
  json geometry = options.geometry;
  if (geometry.contains("mesh") && geometry["mesh"].is_string()) {
    geometry["mesh"] = RelativeTo(geometry["mesh"].get<std::string>(), scene_file);
  }
  block["geometry"] = geometry;
  return scene;
}

json ImportColmap(const fs::path& sparse_dir, const ColmapImportOptions& options,
                  const fs::path& scene_file) {
  const fs::path cameras_path = sparse_dir / "cameras.txt";
  const fs::path images_path = sparse_dir / "images.txt";
  const std::map<int64_t, ColmapCamera> cameras = ReadColmapCameras(cameras_path);
  const std::vector<ColmapImage> images = ReadColmapImages(images_path, cameras);
  std::vector<PosedImage> posed;
  const ColmapCamera* first = nullptr;
  for (const ColmapImage& image : images) {
    const ColmapCamera& camera = cameras.at(image.camera_id);
    if (first == nullptr) first = &camera;
    if (camera.width != first->width || camera.height != first->height) {
      throw InputError(images_path.string() + ":" + std::to_string(image.line) + ": image " +
                       std::to_string(image.id) + "'s camera (" + cameras_path.string() + ":" +
                       std::to_string(camera.line) + ") is " + std::to_string(camera.width) + "x" +
                       std::to_string(camera.height) + ", the first image's " +
                       std::to_string(first->width) + "x" + std::to_string(first->height) +
                       ": phongfit's views share one size");
    }
    posed.push_back(
        {image.name, image.camera, images_path.string() + ":" + std::to_string(image.line)});
  }
  return PosedImagesToScene(posed, first->width, first->height, options, scene_file,
                            images_path.string());
}

}  // namespace phongfit

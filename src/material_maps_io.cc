#include "phongfit/image/material_maps_io.h"

#include <algorithm>
#include <cmath>
#include <functional>

#include "phongfit/core/error.h"
#include "phongfit/core/json_util.h"
#include "phongfit/image/image_io.h"

namespace phongfit {

namespace fs = std::filesystem;

namespace {

// json_path's name without ".json": material.json → material.
std::string Stem(const fs::path& json_path) {
  std::string name = json_path.filename().string();
  const std::string suffix = ".json";
  if (name.size() > suffix.size() &&
      name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
    name.resize(name.size() - suffix.size());
  }
  return name;
}

ImageRgb ToImage(const MaterialMaps& maps, const std::function<Rgb(size_t)>& value) {
  ImageRgb image;
  image.Resize(maps.width, maps.height);
  for (size_t p = 0; p < maps.NumPixels(); ++p) {
    const Rgb v = value(p);
    for (int c = 0; c < 3; ++c) image.Pixel(p)[c] = static_cast<float>(v[c]);
  }
  return image;
}

// The maps' files: key, suffix after the stem, and whether it is the 8-bit preview.
struct MapName {
  const char* key;
  const char* suffix;
};
constexpr MapName kMapNames[] = {{"kd", ".kd.exr"},
                                 {"kd_standard_error", ".kd_se.exr"},
                                 {"fitted", ".fitted.exr"},
                                 {"kd_preview", ".kd.preview.png"}};

fs::path MapPath(const fs::path& json_path, const std::string& key) {
  for (const MapName& name : kMapNames) {
    if (key == name.key) return json_path.parent_path() / (Stem(json_path) + name.suffix);
  }
  return {};
}

}  // namespace

std::vector<fs::path> MaterialMapPaths(const fs::path& json_path) {
  std::vector<fs::path> paths;
  for (const MapName& name : kMapNames) paths.push_back(MapPath(json_path, name.key));
  return paths;
}

std::vector<MapFile> EncodeMaterialMaps(const MaterialMaps& maps, const fs::path& json_path) {
  std::vector<MapFile> files;
  if (maps.empty()) return files;
  auto add = [&](const std::string& name, const ImageRgb& image, bool preview) {
    MapFile file;
    file.name = name;
    file.path = MapPath(json_path, name);
    file.bytes = preview ? EncodeIntegerImage(image, 8, file.path) : EncodeExr(image, file.path);
    files.push_back(std::move(file));
  };
  add("kd", ToImage(maps, [&](size_t p) { return maps.kd[p]; }), false);
  if (!maps.kd_standard_error.empty()) {
    add("kd_standard_error", ToImage(maps, [&](size_t p) { return maps.kd_standard_error[p]; }),
        false);
  }
  if (!maps.fitted.empty()) {
    add("fitted",
        ToImage(maps,
                [&](size_t p) {
                  const double f = maps.fitted[p] ? 1.0 : 0.0;
                  return Rgb{f, f, f};
                }),
        false);
  }
  // The preview: kd as an sRGB picture (values above 1 clip), for eyes, not for reading back.
  add("kd_preview",
      ToImage(maps,
              [&](size_t p) {
                Rgb v = maps.kd[p];
                for (double& x : v) x = LinearToSrgb(std::clamp(x, 0.0, 1.0));
                return v;
              }),
      true);
  return files;
}

void CheckMapsSize(const MaterialMaps& maps, int width, int height, const std::string& what,
                   const std::string& against) {
  if (maps.empty() || (maps.width == width && maps.height == height)) return;
  throw InputError(what + ": the maps are " + std::to_string(maps.width) + "×" +
                   std::to_string(maps.height) + " pixels, but " + against + " are " +
                   std::to_string(width) + "×" + std::to_string(height));
}

MaterialMaps ReadMaterialMaps(const nlohmann::json& material, const fs::path& json_path) {
  MaterialMaps maps;
  const JsonNode root(material, json_path.string(), "");
  if (!root.Has("maps")) return maps;
  const JsonNode node = root["maps"];
  node.CheckObject({"kd", "kd_standard_error", "fitted", "kd_preview"});
  if (!node.Has("kd")) node.Fail("expected a \"kd\" map");
  const fs::path dir = json_path.parent_path();
  auto read = [&](const char* key) {
    const JsonNode entry = node[key];
    const fs::path file = dir / entry.String();
    ImageRgb image;
    try {
      image = ReadImage(file);
    } catch (const InputError& e) {
      entry.Fail(e.what());
    }
    if (maps.width == 0) {
      maps.width = image.width;
      maps.height = image.height;
    } else if (image.width != maps.width || image.height != maps.height) {
      entry.Fail(file.string() + " is " + std::to_string(image.width) + "×" +
                 std::to_string(image.height) + ", the kd map " + std::to_string(maps.width) + "×" +
                 std::to_string(maps.height));
    }
    return image;
  };
  auto channels = [](const ImageRgb& image) {
    std::vector<Rgb> out(image.NumPixels());
    for (size_t p = 0; p < out.size(); ++p) {
      for (int c = 0; c < 3; ++c) out[p][c] = image.Pixel(p)[c];
    }
    return out;
  };
  maps.kd = channels(read("kd"));
  for (size_t p = 0; p < maps.kd.size(); ++p) {
    for (int c = 0; c < 3; ++c) {
      // A reflectance is finite and non-negative (as material.json's kd).
      if (!(std::isfinite(maps.kd[p][c]) && maps.kd[p][c] >= 0.0)) {
        node["kd"].Fail("pixel (" + std::to_string(p % maps.width) + ", " +
                        std::to_string(p / maps.width) + ") channel " + std::to_string(c) + " is " +
                        std::to_string(maps.kd[p][c]) + ": a reflectance must be finite and >= 0");
      }
    }
  }
  if (node.Has("kd_standard_error")) maps.kd_standard_error = channels(read("kd_standard_error"));
  if (node.Has("fitted")) {
    const ImageRgb fitted = read("fitted");
    maps.fitted.resize(fitted.NumPixels());
    for (size_t p = 0; p < maps.fitted.size(); ++p) maps.fitted[p] = fitted.Pixel(p)[0] > 0.5f;
  }
  return maps;
}

MaterialMaps ReadMaterialMaps(const fs::path& json_path) {
  return ReadMaterialMaps(ParseJsonFile(json_path), json_path);
}

}  // namespace phongfit

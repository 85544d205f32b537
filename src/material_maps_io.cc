#include "phongfit/image/material_maps_io.h"

#include <algorithm>
#include <cmath>
#include <functional>

#include "phongfit/core/error.h"
#include "phongfit/core/json_util.h"
#include "phongfit/image/image_io.h"
#include "phongfit/image/mesh.h"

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

}  // namespace

Rgb SrgbEncoded(const Rgb& linear) {
  Rgb v = linear;
  for (double& x : v) x = LinearToSrgb(std::clamp(x, 0.0, 1.0));
  return v;
}

namespace {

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
                                 {"ks", ".ks.exr"},
                                 {"ks_standard_error", ".ks_se.exr"},
                                 {"shininess", ".shininess.exr"},
                                 {"shininess_standard_error", ".shininess_se.exr"},
                                 {"fitted", ".fitted.exr"},
                                 {"kd_preview", ".kd.preview.png"},
                                 {"ks_preview", ".ks.preview.png"}};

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
  auto add_map = [&](const std::string& name, const std::vector<Rgb>& map) {
    if (!map.empty()) add(name, ToImage(maps, [&](size_t p) { return map[p]; }), false);
  };
  add_map("kd", maps.kd);
  add_map("kd_standard_error", maps.kd_standard_error);
  add_map("ks", maps.ks);
  add_map("ks_standard_error", maps.ks_standard_error);
  // One value per pixel, in all three channels (any reader's channel gives it).
  auto add_scalar_map = [&](const std::string& name, const std::vector<double>& map) {
    if (!map.empty())
      add(name, ToImage(maps, [&](size_t p) { return Rgb{map[p], map[p], map[p]}; }), false);
  };
  add_scalar_map("shininess", maps.shininess);
  add_scalar_map("shininess_standard_error", maps.shininess_standard_error);
  if (!maps.fitted.empty()) {
    // The bits as a number (0 to 7), exact in a float.
    add("fitted",
        ToImage(maps,
                [&](size_t p) {
                  const double f = maps.fitted[p];
                  return Rgb{f, f, f};
                }),
        false);
  }
  // The previews: kd and ks as sRGB pictures (values above 1 clip), for eyes, not for reading
  // back.
  auto add_preview = [&](const std::string& name, const std::vector<Rgb>& map) {
    if (map.empty()) return;
    add(name, ToImage(maps, [&](size_t p) { return SrgbEncoded(map[p]); }), true);
  };
  add_preview("kd_preview", maps.kd);
  add_preview("ks_preview", maps.ks);
  return files;
}

void CheckMapsSize(const MaterialMaps& maps, int width, int height, const std::string& what,
                   const std::string& against) {
  // Texture-space maps have a size of their own: any view reads them through its UVs.
  if (maps.empty() || maps.space == MapSpace::kTexels ||
      (maps.width == width && maps.height == height)) {
    return;
  }
  throw InputError(what + ": the maps are " + std::to_string(maps.width) + "×" +
                   std::to_string(maps.height) + " pixels, but " + against + " are " +
                   std::to_string(width) + "×" + std::to_string(height));
}

MaterialMaps ReadMaterialMaps(const nlohmann::json& material, const fs::path& json_path) {
  MaterialMaps maps;
  const JsonNode root(material, json_path.string(), "");
  if (!root.Has("maps")) return maps;
  const JsonNode node = root["maps"];
  node.CheckObject({"space", "kd", "kd_standard_error", "ks", "ks_standard_error", "shininess",
                    "shininess_standard_error", "fitted", "kd_preview", "ks_preview"});
  if (!node.Has("kd") && !node.Has("ks") && !node.Has("shininess")) {
    node.Fail("expected a \"kd\", \"ks\" or \"shininess\" map");
  }
  if (node.Has("space")) {
    const std::string space = node["space"].String();
    if (space == "uv") {
      maps.space = MapSpace::kTexels;
    } else if (space != "pixels") {
      node["space"].Fail(
          "expected \"pixels\" (the views' pixels) or \"uv\" (texture space), got \"" + space +
          "\"");
    }
  }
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
  auto reflectance = [&](const char* key) {
    std::vector<Rgb> map = channels(read(key));
    for (size_t p = 0; p < map.size(); ++p) {
      for (int c = 0; c < 3; ++c) {
        // A reflectance is finite and non-negative (as material.json's kd and ks).
        if (!(std::isfinite(map[p][c]) && map[p][c] >= 0.0)) {
          node[key].Fail("pixel (" + std::to_string(p % maps.width) + ", " +
                         std::to_string(p / maps.width) + ") channel " + std::to_string(c) +
                         " is " + std::to_string(map[p][c]) +
                         ": a reflectance must be finite and >= 0");
        }
      }
    }
    return map;
  };
  if (node.Has("kd")) maps.kd = reflectance("kd");
  if (node.Has("ks")) maps.ks = reflectance("ks");
  // A one-value map (the shininess): every channel of a pixel holds the value.
  auto scalar = [&](const char* key, bool shininess) {
    const ImageRgb image = read(key);
    std::vector<double> out(image.NumPixels());
    for (size_t p = 0; p < out.size(); ++p) {
      const float* v = image.Pixel(p);
      const std::string where =
          "pixel (" + std::to_string(p % maps.width) + ", " + std::to_string(p / maps.width) + ")";
      if (v[1] != v[0] || v[2] != v[0]) {
        node[key].Fail(where + " has channels " + std::to_string(v[0]) + ", " +
                       std::to_string(v[1]) + ", " + std::to_string(v[2]) + ": a " + key +
                       " map holds one value per pixel (all channels alike)");
      }
      out[p] = v[0];
      // A shininess is finite and > 0 (as material.json's); an error finite and >= 0.
      const bool valid = std::isfinite(out[p]) && (shininess ? out[p] > 0.0 : out[p] >= 0.0);
      if (!valid) {
        node[key].Fail(where + " is " + std::to_string(out[p]) +
                       (shininess ? ": a shininess must be finite and > 0"
                                  : ": a standard error must be finite and >= 0"));
      }
    }
    return out;
  };
  if (node.Has("shininess")) maps.shininess = scalar("shininess", true);
  if (node.Has("shininess_standard_error")) {
    maps.shininess_standard_error = scalar("shininess_standard_error", false);
  }
  if (node.Has("kd_standard_error")) maps.kd_standard_error = channels(read("kd_standard_error"));
  if (node.Has("ks_standard_error")) maps.ks_standard_error = channels(read("ks_standard_error"));
  if (node.Has("fitted")) {
    const ImageRgb fitted = read("fitted");
    maps.fitted.resize(fitted.NumPixels());
    for (size_t p = 0; p < maps.fitted.size(); ++p) {
      // The bits as a number; a map of an older fit holds 0 or 1 (kd alone).
      const float value = fitted.Pixel(p)[0];
      if (!(value >= 0.0f && value <= MaterialMaps::kFittedAll && value == std::round(value))) {
        node["fitted"].Fail("pixel (" + std::to_string(p % maps.width) + ", " +
                            std::to_string(p / maps.width) + ") is " + std::to_string(value) +
                            ": expected 0 to 7 (bit 1 kd fitted, bit 2 ks, bit 4 shininess)");
      }
      maps.fitted[p] = static_cast<uint8_t>(value);
    }
  }
  return maps;
}

std::vector<fs::path> ExportTexturePaths(const fs::path& output) {
  fs::path stem = output;
  stem.replace_extension();
  std::vector<fs::path> paths;
  for (const char* suffix : {".kd.png", ".ks.png", ".obj", ".ns.png", ".roughness.png"}) {
    paths.push_back(fs::path(stem.string() + suffix));
  }
  return paths;
}

namespace {

// `mesh` as the textures' mesh: its UVs turned to glTF's convention (v down from the image's
// top), repeating as the fit's texels do.
ExportMesh TexturedMeshOf(const TriangleMesh& mesh) {
  ExportMesh out;
  out.description = "the scene's mesh " + mesh.file.filename().string() + " (" +
                    std::to_string(mesh.NumTriangles()) + " triangles), in the maps' UV space";
  out.repeat = true;
  out.position.reserve(mesh.position.size());
  for (const glm::dvec3& p : mesh.position) {
    out.position.push_back(
        {static_cast<float>(p.x), static_cast<float>(p.y), static_cast<float>(p.z)});
  }
  for (const glm::dvec3& n : mesh.normal) {
    out.normal.push_back(
        {static_cast<float>(n.x), static_cast<float>(n.y), static_cast<float>(n.z)});
  }
  for (const glm::dvec2& uv : mesh.uv) {
    out.uv.push_back({static_cast<float>(uv.x), static_cast<float>(1.0 - uv.y)});
  }
  out.triangle = mesh.triangle;
  return out;
}

}  // namespace

TexturedExport ExportWithMaps(const Material& material, const MaterialMaps& maps,
                              ExportFormat format, const ExportOptions& options,
                              const fs::path& output, const TriangleMesh* mesh) {
  if (format == ExportFormat::kGl) {
    throw InputError(output.string() +
                     ": the OpenGL snippet has no textures, and the material varies per pixel: "
                     "export gltf or mtl");
  }
  const std::vector<fs::path> paths = ExportTexturePaths(output);
  TexturedExport out;
  ExportTextures textures;
  textures.width = maps.width;
  textures.height = maps.height;
  std::vector<std::string> clipped;
  // Texture-space maps go on the mesh whose UVs they are in, where the caller has it.
  ExportMesh textured_mesh;
  if (maps.space == MapSpace::kTexels) {
    if (mesh != nullptr && mesh->HasUvs()) {
      textured_mesh = TexturedMeshOf(*mesh);
      textures.mesh = &textured_mesh;
    } else {
      clipped.push_back(
          "the maps are textures in the scene's UV space; without its mesh they are shown on a "
          "preview quad (export from fit --vary with the scene to put them on the mesh)");
    }
  }
  auto add_texture = [&](const char* name, const std::vector<Rgb>& map, const fs::path& path,
                         std::string* uri) {
    if (map.empty()) return;
    size_t above = 0;
    for (const Rgb& v : map) above += std::max({v[0], v[1], v[2]}) > 1.0;
    if (above > 0) {
      clipped.push_back(std::to_string(above) + " pixels of the " + name +
                        " map have a component above 1: its 8-bit texture clips them to 1");
    }
    MapFile file;
    file.name = name;
    file.path = path;
    file.bytes =
        EncodeIntegerImage(ToImage(maps, [&](size_t p) { return SrgbEncoded(map[p]); }), 8, path);
    out.files.push_back(std::move(file));
    *uri = path.filename().string();
  };
  add_texture("kd", maps.kd, paths[0], &textures.kd);
  add_texture("ks", maps.ks, paths[1], &textures.ks);
  if (!maps.shininess.empty()) {
    // Linear values (a shininess and a roughness are no colours: no sRGB curve).
    MapFile file;
    if (format == ExportFormat::kMtl) {
      // map_Ns multiplies Ns: the texture is s over the largest s, 16 bits so that s keeps
      // 1/65535 of that largest value (8 bits would round s = 20 of a map reaching 2000 by 20%).
      textures.shininess_scale = *std::max_element(maps.shininess.begin(), maps.shininess.end());
      file.name = "ns";
      file.path = paths[3];
      file.bytes = EncodeIntegerImage(ToImage(maps,
                                              [&](size_t p) {
                                                const double v =
                                                    maps.shininess[p] / textures.shininess_scale;
                                                return Rgb{v, v, v};
                                              }),
                                      16, file.path);
      textures.shininess = file.path.filename().string();
    } else {
      file.name = "roughness";
      file.path = paths[4];
      file.bytes = EncodeIntegerImage(
          ToImage(maps,
                  [&](size_t p) {
                    return Rgb{0.0, ShininessToRoughness(maps.shininess[p]), 0.0};
                  }),
          8, file.path);
      textures.roughness = file.path.filename().string();
    }
    out.files.push_back(std::move(file));
  }
  out.result = ExportMaterial(material, format, options, &textures);
  out.result.warnings.insert(out.result.warnings.end(), clipped.begin(), clipped.end());
  if (format == ExportFormat::kMtl) {
    MapFile obj;
    obj.name = "obj";
    obj.path = paths[2];
    obj.bytes = ExportPreviewObj(textures, output.filename().string(), options);
    out.files.push_back(std::move(obj));
  }
  return out;
}

MaterialMaps ReadMaterialMaps(const fs::path& json_path) {
  return ReadMaterialMaps(ParseJsonFile(json_path), json_path);
}

}  // namespace phongfit

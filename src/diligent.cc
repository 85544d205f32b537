#include "phongfit/image/diligent.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "file_util.h"
#include "phongfit/core/error.h"
#include "phongfit/core/model.h"
#include "phongfit/image/image_io.h"
#include "util/normalize.h"

namespace phongfit {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using Lines = std::vector<std::pair<int, std::string>>;

// The non-empty lines of a text file that are not comments, with their 1-based numbers in the
// file. Lines end in \n, \r\n or a lone \r (classic Mac OS, as some of the data set's copies
// have); a UTF-8 byte order mark at the start is skipped.
Lines ReadLines(const fs::path& path) {
  std::string text = ReadTextFile(path);  // notes the file as an input (file_util.h)
  if (text.compare(0, 3, "\xEF\xBB\xBF") == 0) text.erase(0, 3);
  Lines lines;
  int number = 1;
  size_t begin = 0;
  while (begin < text.size()) {
    const size_t end = std::min(text.find_first_of("\r\n", begin), text.size());
    const std::string line = text.substr(begin, end - begin);
    if (line.find_first_not_of(" \t") != std::string::npos && line[0] != '#') {
      lines.emplace_back(number, line);
    }
    begin = end + (text.compare(end, 2, "\r\n") == 0 ? 2 : 1);
    ++number;
  }
  return lines;
}

struct Triple {
  int line = 0;  // in the file, from 1
  std::array<double, 3> v{};
};

std::vector<Triple> ReadTriples(const fs::path& path) {
  std::vector<Triple> rows;
  for (const auto& [number, line] : ReadLines(path)) {
    std::istringstream in(line);
    Triple row{number, {}};
    std::array<double, 3>& v = row.v;
    std::string rest;
    if (!(in >> v[0] >> v[1] >> v[2]) || (in >> rest) || !std::isfinite(v[0]) ||
        !std::isfinite(v[1]) || !std::isfinite(v[2])) {
      throw InputError(path.string() + ":" + std::to_string(number) +
                       ": expected three numbers (got \"" + line + "\")");
    }
    rows.push_back(row);
  }
  return rows;
}

// "(1e+308, 1e+308, 1e+308)" in the shortest form that reads back.
std::string TripleText(const std::array<double, 3>& v) {
  return "(" + json(v[0]).dump() + ", " + json(v[1]).dump() + ", " + json(v[2]).dump() + ")";
}

std::string RelativeTo(const fs::path& path, const fs::path& scene_file) {
  const fs::path absolute = fs::absolute(path).lexically_normal();
  const fs::path rel = absolute.lexically_relative(fs::absolute(scene_file).parent_path());
  // Relative where that is the shorter name (a scene beside its data moves with it); absolute
  // where the relative path would climb to the root and down again.
  if (rel.empty() || rel.generic_string().size() >= absolute.generic_string().size()) {
    return absolute.generic_string();
  }
  return rel.generic_string();
}

// Throws, naming the file and both fractions, where a sphere cannot stand for the object in
// `mask_file`: its mask is not a disc (kMinDiscOverlap).
void CheckDisc(const fs::path& mask_file, const MaskCircle& circle) {
  if (circle.mask_inside >= kMinDiscOverlap && circle.circle_inside >= kMinDiscOverlap) return;
  std::ostringstream out;
  out.precision(4);
  out << mask_file.string() << ": the mask is not a disc, so a sphere fitted to it is not the "
      << "object's geometry: " << circle.mask_inside << " of its pixels lie inside the circle "
      << "fitted to it (centre " << circle.u << ", " << circle.v << " px, radius " << circle.radius
      << " px) and " << circle.circle_inside << " of the circle's pixels inside the mask (both "
      << "must be at least " << kMinDiscOverlap << "); give the object's normals instead";
  throw InputError(out.str());
}

// images.geometry for the options (see DiligentImportOptions::geometry).
json ImportGeometry(const fs::path& dir, const fs::path& scene_file,
                    const DiligentImportOptions& options) {
  using Geometry = DiligentImportOptions::Geometry;
  const fs::path mask_file = dir / "mask.png";
  json geometry;
  if (options.geometry == Geometry::kSphere) {
    const MaskCircle circle = FitCircleToMask(mask_file);
    CheckDisc(mask_file, circle);
    geometry["sphere"] = {{"center_px", {circle.u, circle.v}}, {"radius_px", circle.radius}};
    return geometry;
  }
  const fs::path text = dir / options.normals_file;
  const fs::path png = dir / "Normal_gt.png";
  const fs::path mat = dir / "Normal_gt.mat";
  if (fs::exists(text)) {
    // Float normals, more precise than the PNG's codes: converted for the scene to read.
    fs::path out = options.normals_out.value_or(scene_file);
    if (!options.normals_out) out.replace_extension(".normals.exr");
    WriteExr(out, ReadDiligentNormals(dir, options.normals_file));
    geometry["maps"]["normal"] = RelativeTo(out, scene_file);
  } else if (fs::exists(png)) {
    if (options.normals_out) {
      throw InputError(png.string() +
                       ": the scene names this normal map as it is, so there is "
                       "no normal_gt.txt to write as " +
                       options.normals_out->string());
    }
    geometry["maps"]["normal"] = RelativeTo(png, scene_file);
  } else if (fs::exists(mat)) {
    throw InputError(mat.string() + ": a MATLAB file, which phongfit does not read; convert it " +
                     "to " + text.string() + " (one line \"row col nx ny nz\" per mask pixel, " +
                     "row and column 0-based from the top left; docs/diligent.md shows how) or " +
                     "to a 16-bit " + png.filename().string() + " coding n as (n + 1)/2");
  } else if (options.geometry == Geometry::kNormals) {
    throw InputError(dir.string() + ": no ground-truth normals (normal_gt.txt, Normal_gt.png) " +
                     "for DiligentImportOptions::geometry = "
                     "DiligentImportOptions::Geometry::kNormals");
  } else {
    throw InputError(dir.string() + ": no ground-truth normals (normal_gt.txt, Normal_gt.png, " +
                     "Normal_gt.mat): pass "
                     "DiligentImportOptions::geometry = DiligentImportOptions::Geometry::kSphere "
                     "to use a sphere fitted to the mask, " +
                     "right only for a spherical object");
  }
  return geometry;
}

}  // namespace

MaskCircle FitCircleToMask(const fs::path& mask_path) {
  const ImageRgb mask = ReadImage(mask_path);
  auto in_mask = [&](long row, long col) {
    if (row < 0 || col < 0 || row >= mask.height || col >= mask.width) return false;
    const float* m = mask.Pixel(static_cast<size_t>(row) * mask.width + col);
    return m[0] > 0.0f || m[1] > 0.0f || m[2] > 0.0f;
  };
  double sum_u = 0.0, sum_v = 0.0;
  size_t count = 0;
  for (int row = 0; row < mask.height; ++row) {
    for (int col = 0; col < mask.width; ++col) {
      if (!in_mask(row, col)) continue;
      sum_u += col;
      sum_v += row;
      ++count;
    }
  }
  if (count == 0) throw InputError(mask_path.string() + ": the mask is empty");
  MaskCircle circle{sum_u / count, sum_v / count, std::sqrt(count / M_PI)};
  // The circle's pixels, over its bounding box whether in the image or not.
  size_t in_circle = 0, in_both = 0;
  const long row_end = std::lround(circle.v + circle.radius) + 1;
  const long col_end = std::lround(circle.u + circle.radius) + 1;
  for (long row = std::lround(circle.v - circle.radius) - 1; row <= row_end; ++row) {
    for (long col = std::lround(circle.u - circle.radius) - 1; col <= col_end; ++col) {
      if (std::hypot(col - circle.u, row - circle.v) > circle.radius) continue;
      ++in_circle;
      if (in_mask(row, col)) ++in_both;
    }
  }
  circle.mask_inside = static_cast<double>(in_both) / count;
  circle.circle_inside = in_circle > 0 ? static_cast<double>(in_both) / in_circle : 0.0;
  return circle;
}

ImageRgb ReadDiligentNormals(const fs::path& dir, const fs::path& file) {
  const ImageRgb mask = ReadImage(dir / "mask.png");
  ImageRgb normals;
  normals.Resize(mask.width, mask.height);
  const fs::path path = dir / file;
  for (const auto& [number, line] : ReadLines(path)) {
    std::istringstream in(line);
    long row = -1, col = -1;
    double n[3];
    std::string rest;
    const bool parsed =
        static_cast<bool>(in >> row >> col >> n[0] >> n[1] >> n[2]) && !(in >> rest);
    if (!parsed || row < 0 || col < 0 || row >= mask.height || col >= mask.width ||
        !std::isfinite(n[0]) || !std::isfinite(n[1]) || !std::isfinite(n[2])) {
      throw InputError(path.string() + ":" + std::to_string(number) +
                       ": expected \"row col nx ny nz\" inside the " + std::to_string(mask.width) +
                       "x" + std::to_string(mask.height) + " mask (got \"" + line + "\")");
    }
    float* p = normals.Pixel(static_cast<size_t>(row) * mask.width + col);
    for (int c = 0; c < 3; ++c) p[c] = static_cast<float>(n[c]);
  }
  return normals;
}

json ImportDiligent(const fs::path& dir, const fs::path& scene_file,
                    const DiligentImportOptions& options) {
  if (!fs::is_directory(dir)) throw InputError(dir.string() + ": not a directory");
  const fs::path names_file = dir / "filenames.txt";
  const fs::path directions_file = dir / "light_directions.txt";
  const fs::path intensities_file = dir / "light_intensities.txt";
  const fs::path mask_file = dir / "mask.png";
  const auto names = ReadLines(names_file);
  const auto directions = ReadTriples(directions_file);
  const auto intensities = ReadTriples(intensities_file);
  if (names.empty()) throw InputError(names_file.string() + ": lists no images");
  // The photographs and the mask are the data set, whether this reads them or not; the scene (and
  // the normal map written before it) must replace none of them, nor the lists read above.
  for (const auto& [number, name] : names) NoteInput(dir / name);
  NoteInput(mask_file);
  CheckNotAnInput(scene_file);
  if (directions.size() != names.size() || intensities.size() != names.size()) {
    throw InputError(dir.string() + ": filenames.txt lists " + std::to_string(names.size()) +
                     " images but light_directions.txt has " + std::to_string(directions.size()) +
                     " and light_intensities.txt " + std::to_string(intensities.size()) + " lines");
  }

  json scene;
  scene["description"] = "DiLiGenT object imported by `phongfit import diligent` from " +
                         fs::absolute(dir).lexically_normal().generic_string();
  scene["ambient"] = {0.0, 0.0, 0.0};
  scene["lights"] = json::array();
  json views = json::array();
  for (size_t i = 0; i < names.size(); ++i) {
    const auto& d = directions[i].v;
    const std::string direction_at = directions_file.string() + ":" +
                                     std::to_string(directions[i].line) + ": the light direction " +
                                     TripleText(d);
    if (!(std::hypot(d[0], d[1], d[2]) > 0.0)) {
      throw InputError(direction_at + " must be non-zero");
    }
    // The scene normalises d (util/normalize.h): a direction of 1e308 would have none, and its
    // view would be lost without a word.
    if (!LengthSquaredIsNormal(d[0], d[1], d[2])) {
      throw InputError(direction_at + " cannot be normalised: its squared length " +
                       (std::hypot(d[0], d[1], d[2]) > 1.0 ? "overflows" : "underflows") +
                       " a double (give it as a unit vector)");
    }
    scene["lights"].push_back({{"position", {d[0], d[1], d[2], 0.0}}, {"diffuse", {1, 1, 1}}});
    const size_t number = i + 1;
    const bool odd = number % 2 == 1;
    if ((options.views == DiligentImportOptions::Views::kOdd && !odd) ||
        (options.views == DiligentImportOptions::Views::kEven && odd)) {
      continue;
    }
    const auto& intensity = intensities[i].v;
    const std::string intensity_at = intensities_file.string() + ":" +
                                     std::to_string(intensities[i].line) + ": the intensities " +
                                     TripleText(intensity);
    Rgb scale;
    for (int c = 0; c < 3; ++c) {
      if (!(intensity[c] > 0.0)) throw InputError(intensity_at + " must be positive");
      scale[c] = 1.0 / intensity[c];
      // A subnormal intensity (1e-320) has no finite reciprocal: the scale would be written as
      // null.
      if (!std::isfinite(scale[c])) {
        throw InputError(intensity_at + " are too small: 1/" + json(intensity[c]).dump() +
                         ", the view's scale, is not a finite double");
      }
    }
    views.push_back(
        {{"file", RelativeTo(dir / names[i].second, scene_file)}, {"light", i}, {"scale", scale}});
  }

  json images;
  images["views"] = views;
  images["camera"]["orthographic"] = {{"direction", {0, 0, 1}}, {"up", {0, 1, 0}}};
  images["geometry"] = ImportGeometry(dir, scene_file, options);
  images["mask"] = RelativeTo(mask_file, scene_file);
  images["encoding"] = "linear";
  scene["images"] = images;
  return scene;
}

}  // namespace phongfit

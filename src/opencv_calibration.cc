#include "phongfit/image/opencv_calibration.h"

#include <cfloat>
#include <cmath>
#include <cstdio>
#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "file_util.h"
#include "phongfit/core/error.h"

namespace phongfit {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// OpenCV's log silenced while a file is read: every problem reaches the user once, as the
// InputError that names the file, not also as OpenCV's own lines on stderr.
class QuietOpenCvLog {
 public:
  QuietOpenCvLog()
      : previous_(cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT)) {}
  ~QuietOpenCvLog() { cv::utils::logging::setLogLevel(previous_); }
  QuietOpenCvLog(const QuietOpenCvLog&) = delete;
  QuietOpenCvLog& operator=(const QuietOpenCvLog&) = delete;

 private:
  cv::utils::logging::LogLevel previous_;
};

// A node's value for a message: a number or string as written, otherwise its kind.
std::string Describe(const cv::FileNode& node) {
  if (node.isInt()) return std::to_string(static_cast<int>(node));
  if (node.isReal()) {
    char text[32];
    std::snprintf(text, sizeof(text), "%.17g", static_cast<double>(node));
    return text;
  }
  if (node.isString()) return "\"" + Printable(static_cast<std::string>(node)) + "\"";
  if (node.isMap()) return "a map";
  if (node.isSeq()) return "a sequence of " + std::to_string(node.size());
  return "nothing";
}

std::string Describe(double x) {
  if (std::isnan(x)) return "nan";  // printf's may be "-nan"
  char text[32];
  std::snprintf(text, sizeof(text), "%.17g", x);
  return text;
}

// FileStorage's parsers (OpenCV 4.6) recurse once per level of nesting, so a file nested 100,000
// deep (200 KB) overflows the stack, and loop forever on a base64 matrix whose header is blank:
// the text is checked for both first. No calibration or poses file nests more than 4 levels; 64
// is the limit scene.json has too.
constexpr int kMaxNesting = 64;

std::string NestingProblem(int line) {
  return "line " + std::to_string(line) + ": nested deeper than " + std::to_string(kMaxNesting) +
         " levels (no calibration or poses file nests more than 4)";
}

// Base64 data, which the parsers may never finish reading, are refused wherever they appear.
std::string Base64Problem(std::string_view text, size_t at, int line) {
  for (const std::string_view marker : {"!!binary", "$base64$"}) {
    if (text.compare(at, marker.size(), marker) == 0) {
      return "line " + std::to_string(line) + ": base64 data (" + std::string(marker) +
             ") is not read: write the matrices as text (cv::FileStorage without its BASE64 flag)";
    }
  }
  return "";
}

// XML: elements open at once (a tag opens one, its end tag or "/>" closes it).
std::string XmlStructureProblem(std::string_view text) {
  int depth = 0, line = 1;
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '\n') ++line;
    if (std::string problem = Base64Problem(text, i, line); !problem.empty()) return problem;
    if (text[i] != '<' || i + 1 >= text.size()) continue;
    const char next = text[i + 1];
    const bool opens = next != '/' && next != '?' && next != '!';
    if (next == '/') --depth;
    // To the tag's end, quotes skipped (an attribute may hold '>').
    char quote = 0;
    size_t end = i + 1;
    for (; end < text.size() && (quote != 0 || text[end] != '>'); ++end) {
      if (text[end] == '\n') ++line;
      if (quote == 0 && (text[end] == '"' || text[end] == '\'')) {
        quote = text[end];
      } else if (text[end] == quote) {
        quote = 0;
      }
    }
    if (opens && text[end - 1] != '/' && ++depth > kMaxNesting) return NestingProblem(line);
    i = end;
  }
  return "";
}

// YAML and JSON: the block levels open at a line's start (one per deeper indentation, and one per
// "- " or "? " that opens a compact one: "- - - a" is 3 deep) plus the flow levels ([ and {) open.
// An upper bound (a bracket inside a block scalar counts too), as a limit needs.
std::string YamlStructureProblem(std::string_view text) {
  std::vector<size_t> indents;  // of the block levels open
  int block = 0, flow = 0, line = 1;
  char quote = 0;
  bool line_start = true;
  for (size_t i = 0; i < text.size(); ++i) {
    if (line_start && quote == 0 && flow == 0) {
      line_start = false;
      size_t indent = 0;
      while (i < text.size() && text[i] == ' ') ++i, ++indent;
      if (i < text.size() && text[i] != '\n' && text[i] != '\r' && text[i] != '#') {
        while (!indents.empty() && indents.back() > indent) indents.pop_back();
        if (indents.empty() || indents.back() < indent) indents.push_back(indent);
        block = static_cast<int>(indents.size());
        while (i + 1 < text.size() && (text[i] == '-' || text[i] == '?') && text[i + 1] == ' ') {
          if (++block > kMaxNesting) return NestingProblem(line);
          i += 2;
          while (i < text.size() && text[i] == ' ') ++i;
        }
        if (block > kMaxNesting) return NestingProblem(line);
      }
      if (i >= text.size()) break;
    }
    const char c = text[i];
    if (std::string problem = Base64Problem(text, i, line); !problem.empty()) return problem;
    if (c == '\n') {
      ++line;
      line_start = true;
    } else if (quote != 0) {
      if (c == '\\' && quote == '"') {
        ++i;  // an escaped character (a line break is not one)
        if (i < text.size() && text[i] == '\n') --i;
      } else if (c == quote) {
        quote = 0;
      }
    } else if ((c == '"' || c == '\'') &&
               (i == 0 ||
                std::string_view(" \t\n[{,:").find(text[i - 1]) != std::string_view::npos)) {
      quote = c;  // only where a scalar may start: "don't" holds no quote
    } else if (c == '#' &&
               (i == 0 || std::string_view(" \t\n").find(text[i - 1]) != std::string_view::npos)) {
      while (i + 1 < text.size() && text[i + 1] != '\n') ++i;  // a comment, to the line's end
    } else if (c == '[' || c == '{') {
      if (block + ++flow > kMaxNesting) return NestingProblem(line);
    } else if ((c == ']' || c == '}') && flow > 0) {
      --flow;
    }
  }
  return "";
}

// The first reason FileStorage may not be given `text`, as "line N: …"; "" for none.
std::string StructureProblem(std::string_view text) {
  const size_t first = text.find_first_not_of(" \t\r\n");
  if (first != std::string_view::npos && text[first] == '<') return XmlStructureProblem(text);
  return YamlStructureProblem(text);
}

// A file read with cv::FileStorage, with what an error needs to say where: every error is
// "<file>: <node>: <what>".
class StorageFile {
 public:
  explicit StorageFile(const fs::path& path) : path_(path) {
    NoteInput(path);  // no output of the run may replace it (file_util.h)
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) Fail("cannot open the file: no such file");
    if (const std::string problem = StructureProblem(ReadTextFile(path)); !problem.empty()) {
      Fail(problem);
    }
    const QuietOpenCvLog quiet;
    try {
      storage_.open(path.string(), cv::FileStorage::READ);
    } catch (const cv::Exception& e) {
      Fail(ParseFailure(e));
    }
    if (!storage_.isOpened()) Fail("cannot open the file");
  }

  // FileStorage's parsers throw on malformed YAML, XML or JSON a cv::Exception whose description
  // is "<file>(<line>): <what>" (OpenCV 4.6 passes it as the function's name and the function's as
  // the description: either is looked at). Anything else (a binary file fails an assertion) is
  // said as OpenCV says it.
  std::string ParseFailure(const cv::Exception& e) const {
    const std::string what = "cannot parse the file as OpenCV's YAML, XML or JSON";
    const std::string prefix = path_.string() + "(";
    for (const std::string* text : {&e.err, &e.func}) {
      const size_t close = text->find("): ", prefix.size());
      if (text->compare(0, prefix.size(), prefix) == 0 && close != std::string::npos) {
        return "line " + text->substr(prefix.size(), close - prefix.size()) + ": " + what + ": " +
               text->substr(close + 3);
      }
    }
    return what + " (OpenCV: " + e.err + " in " + e.func + ")";
  }

  cv::FileNode Root(const std::string& name) const { return storage_[name]; }

  [[noreturn]] void Fail(const std::string& what) const {
    throw InputError(path_.string() + ": " + what);
  }
  [[noreturn]] void Fail(const std::string& node, const std::string& what) const {
    Fail(node + ": " + what);
  }

  // `node` (named `name`) as a CV_64F matrix with finite entries. OpenCV writes matrices as maps
  // (!!opencv-matrix: rows, cols, dt, data).
  cv::Mat Matrix(const cv::FileNode& node, const std::string& name) const {
    if (node.empty()) Fail(name, "missing");
    if (!node.isMap()) {
      Fail(name, "expected an OpenCV matrix (rows, cols, dt, data), got " + Describe(node));
    }
    cv::Mat m;
    try {
      node >> m;
    } catch (const cv::Exception& e) {
      Fail(name, "not a readable OpenCV matrix: " + e.err);
    }
    if (m.empty()) Fail(name, "expected an OpenCV matrix (rows, cols, dt, data), got an empty one");
    if (m.channels() != 1) {
      Fail(name, "expected a matrix of one channel, got " + std::to_string(m.channels()));
    }
    cv::Mat out;
    m.convertTo(out, CV_64F);
    for (int i = 0; i < out.rows; ++i) {
      for (int j = 0; j < out.cols; ++j) {
        const double x = out.at<double>(i, j);
        if (!std::isfinite(x)) {
          Fail(name, "entry (" + std::to_string(i) + ", " + std::to_string(j) +
                         "): expected a finite number, got " + Describe(x));
        }
      }
    }
    return out;
  }

  // Three numbers: a 3x1 or 1x3 matrix (what `fs << "rvec" << rvec` writes for a cv::Mat) or a
  // sequence of three numbers (what it writes for a cv::Vec3d or std::vector<double>).
  glm::dvec3 Vector3(const cv::FileNode& node, const std::string& name) const {
    if (node.isSeq()) {
      if (node.size() != 3) Fail(name, "expected 3 numbers, got " + Describe(node));
      glm::dvec3 v;
      for (int i = 0; i < 3; ++i) {
        const cv::FileNode x = node[i];
        if (!x.isInt() && !x.isReal()) {
          Fail(name + "[" + std::to_string(i) + "]", "expected a number, got " + Describe(x));
        }
        v[i] = static_cast<double>(x);
        if (!std::isfinite(v[i])) {
          Fail(name + "[" + std::to_string(i) + "]",
               "expected a finite number, got " + Describe(v[i]));
        }
      }
      return v;
    }
    const cv::Mat m = Matrix(node, name);
    if (m.total() != 3 || (m.rows != 1 && m.cols != 1)) {
      Fail(name, "expected a 3x1 or 1x3 matrix, got " + std::to_string(m.rows) + "x" +
                     std::to_string(m.cols));
    }
    return {m.at<double>(0), m.at<double>(1), m.at<double>(2)};
  }

  // A whole number of pixels, as scene.json's "size" bounds a view.
  int Pixels(const cv::FileNode& node, const std::string& name) const {
    if (node.empty()) Fail(name, "missing");
    if (!node.isInt() || static_cast<int>(node) < 1 || static_cast<int>(node) > 32768) {
      Fail(name, "expected a whole number of pixels in [1, 32768], got " + Describe(node));
    }
    return static_cast<int>(node);
  }

  std::string Name(const cv::FileNode& node, const std::string& name) const {
    if (!node.isString() || static_cast<std::string>(node).empty()) {
      // A name FileStorage read as a number (001 in XML, say) cannot be given back as written.
      Fail(name, "expected a file name (a string; quote one that reads as a number), got " +
                     Describe(node));
    }
    return static_cast<std::string>(node);
  }

  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
  cv::FileStorage storage_;
};

// OpenCV's distortion coefficients past k3, in its order (cv::calibrateCamera's distCoeffs).
const char* const kHigherTerms[] = {"k4", "k5", "k6", "s1", "s2", "s3", "s4", "taux", "tauy"};

Distortion DistortionFromMatrix(const StorageFile& file, const cv::Mat& m) {
  const std::string name = "distortion_coefficients";
  const size_t n = m.total();
  if (m.rows != 1 && m.cols != 1) {
    file.Fail(name, "expected a vector (1xN or Nx1), got " + std::to_string(m.rows) + "x" +
                        std::to_string(m.cols));
  }
  if (n != 4 && n != 5 && n != 8 && n != 12 && n != 14) {
    file.Fail(name, "expected 4 or 5 coefficients (k1 k2 p1 p2 [k3]), got " + std::to_string(n));
  }
  for (size_t i = 5; i < n; ++i) {
    // The rational (k4..k6), thin-prism (s1..s4) and tilted (taux, tauy) terms are not
    // phongfit's: accepted only when zero, where the vector is the five-coefficient model.
    if (m.at<double>(static_cast<int>(i)) != 0.0) {
      file.Fail(name, std::to_string(n) + " coefficients with " + kHigherTerms[i - 5] + " = " +
                          Describe(m.at<double>(static_cast<int>(i))) +
                          ": phongfit models only k1, k2, p1, p2, k3 (calibrate without "
                          "CALIB_RATIONAL_MODEL, CALIB_THIN_PRISM_MODEL, CALIB_TILTED_MODEL)");
    }
  }
  Distortion d;
  d.k1 = m.at<double>(0);
  d.k2 = m.at<double>(1);
  d.p1 = m.at<double>(2);
  d.p2 = m.at<double>(3);
  d.k3 = n >= 5 ? m.at<double>(4) : 0.0;
  return d;
}

Camera CameraFromMatrix(const StorageFile& file, const cv::Mat& k) {
  const std::string name = "camera_matrix";
  if (k.rows != 3 || k.cols != 3) {
    file.Fail(name, "expected a 3x3 matrix, got " + std::to_string(k.rows) + "x" +
                        std::to_string(k.cols));
  }
  if (k.at<double>(1, 0) != 0.0 || k.at<double>(2, 0) != 0.0 || k.at<double>(2, 1) != 0.0 ||
      k.at<double>(2, 2) != 1.0) {
    file.Fail(name, "expected [fx 0 cx; 0 fy cy; 0 0 1], got the rows (" +
                        Describe(k.at<double>(1, 0)) + " " + Describe(k.at<double>(1, 1)) + " " +
                        Describe(k.at<double>(1, 2)) + "), (" + Describe(k.at<double>(2, 0)) + " " +
                        Describe(k.at<double>(2, 1)) + " " + Describe(k.at<double>(2, 2)) + ")");
  }
  if (k.at<double>(0, 1) != 0.0) {
    file.Fail(name, "the skew K(0, 1) = " + Describe(k.at<double>(0, 1)) +
                        ": phongfit's cameras have none");
  }
  Camera camera;
  camera.type = Camera::Type::kPinhole;
  camera.fx = k.at<double>(0, 0);
  camera.fy = k.at<double>(1, 1);
  if (!(camera.fx > 0.0) || !(camera.fy > 0.0)) {
    file.Fail(name, "the focal lengths fx, fy must be positive, got " + Describe(camera.fx) + ", " +
                        Describe(camera.fy));
  }
  // OpenCV's pixel (0, 0) is the top-left pixel's centre, as phongfit's: no shift (colmap.cc's).
  camera.cx = k.at<double>(0, 2);
  camera.cy = k.at<double>(1, 2);
  return camera;
}

}  // namespace

OpenCvCalibration ReadOpenCvCalibration(const fs::path& path) {
  const StorageFile file(path);
  OpenCvCalibration calibration;
  calibration.width = file.Pixels(file.Root("image_width"), "image_width");
  calibration.height = file.Pixels(file.Root("image_height"), "image_height");
  calibration.camera =
      CameraFromMatrix(file, file.Matrix(file.Root("camera_matrix"), "camera_matrix"));
  calibration.camera.distortion = DistortionFromMatrix(
      file, file.Matrix(file.Root("distortion_coefficients"), "distortion_coefficients"));
  const cv::FileNode extrinsics = file.Root("extrinsic_parameters");
  if (!extrinsics.empty()) {
    const cv::Mat m = file.Matrix(extrinsics, "extrinsic_parameters");
    if (m.cols != 6) {
      file.Fail("extrinsic_parameters", "expected N x 6 (rvec, tvec per image), got " +
                                            std::to_string(m.rows) + "x" + std::to_string(m.cols));
    }
    for (int i = 0; i < m.rows; ++i) {
      OpenCvPose pose;
      pose.rvec = {m.at<double>(i, 0), m.at<double>(i, 1), m.at<double>(i, 2)};
      pose.tvec = {m.at<double>(i, 3), m.at<double>(i, 4), m.at<double>(i, 5)};
      pose.where = path.string() + ": extrinsic_parameters row " + std::to_string(i);
      calibration.extrinsics.push_back(pose);
    }
  }
  return calibration;
}

std::vector<std::string> ReadOpenCvImageList(const fs::path& path) {
  const StorageFile file(path);
  const cv::FileNode images = file.Root("images");
  if (images.empty()) file.Fail("images", "missing (imagelist_creator's sequence of file names)");
  if (!images.isSeq())
    file.Fail("images", "expected a sequence of file names, got " + Describe(images));
  std::vector<std::string> names;
  for (size_t i = 0; i < images.size(); ++i) {
    names.push_back(file.Name(images[static_cast<int>(i)], "images[" + std::to_string(i) + "]"));
  }
  if (names.empty()) file.Fail("images", "lists no image");
  return names;
}

std::vector<OpenCvPosedName> ReadOpenCvPoses(const fs::path& path) {
  const StorageFile file(path);
  const cv::FileNode views = file.Root("views");
  if (views.empty()) file.Fail("views", "missing (a sequence of {image, rvec, tvec})");
  if (!views.isSeq())
    file.Fail("views", "expected a sequence of {image, rvec, tvec}, got " + Describe(views));
  std::vector<OpenCvPosedName> posed;
  for (size_t i = 0; i < views.size(); ++i) {
    const std::string name = "views[" + std::to_string(i) + "]";
    const cv::FileNode view = views[static_cast<int>(i)];
    if (!view.isMap()) file.Fail(name, "expected a map {image, rvec, tvec}, got " + Describe(view));
    for (const char* key : {"image", "rvec", "tvec"}) {
      if (view[key].empty()) file.Fail(name + "." + key, "missing");
    }
    OpenCvPosedName entry;
    entry.image = file.Name(view["image"], name + ".image");
    entry.pose.rvec = file.Vector3(view["rvec"], name + ".rvec");
    entry.pose.tvec = file.Vector3(view["tvec"], name + ".tvec");
    entry.pose.where = path.string() + ": " + name;
    posed.push_back(entry);
  }
  if (posed.empty()) file.Fail("views", "lists no view");
  return posed;
}

glm::dmat3 RodriguesToMatrix(const glm::dvec3& rvec) {
  const double theta = glm::length(rvec);
  // cv::Rodrigues's threshold: below it the axis rvec/θ is not defined and R is I to within
  // rounding.
  if (theta < DBL_EPSILON) return glm::dmat3(1.0);
  // A rotation by θ about the unit axis (right-handed), as cv::Rodrigues gives it.
  return glm::mat3_cast(glm::angleAxis(theta, rvec / theta));
}

Camera WithOpenCvPose(const Camera& intrinsics, const OpenCvPose& pose) {
  const glm::dmat3 r = RodriguesToMatrix(pose.rvec);
  Camera camera = intrinsics;
  SetWorldToCamera({r[0][0], r[1][0], r[2][0]}, {r[0][1], r[1][1], r[2][1]},
                   {r[0][2], r[1][2], r[2][2]}, pose.tvec, &camera);
  return camera;
}

json ImportOpenCv(const fs::path& calibration_path, const OpenCvImportOptions& options,
                  const fs::path& scene_file) {
  if (options.image_list.empty() == options.poses.empty()) {
    throw InputError("import opencv: give the poses, exactly one of an image list (paired with " +
                     calibration_path.string() + "'s extrinsic_parameters) and a poses file");
  }
  const OpenCvCalibration calibration = ReadOpenCvCalibration(calibration_path);
  std::vector<PosedImage> images;
  fs::path source;
  if (!options.image_list.empty()) {
    source = options.image_list;
    const std::vector<std::string> names = ReadOpenCvImageList(options.image_list);
    if (calibration.extrinsics.empty()) {
      throw InputError(calibration_path.string() +
                       ": extrinsic_parameters: missing: an image list takes its poses from the "
                       "calibration's (the calibration sample's -oe), or give a poses file");
    }
    if (calibration.extrinsics.size() != names.size()) {
      // The calibration sample leaves out the images where it found no board.
      throw InputError(calibration_path.string() + ": extrinsic_parameters: " +
                       std::to_string(calibration.extrinsics.size()) + " rows, but " +
                       options.image_list.string() + " lists " + std::to_string(names.size()) +
                       " images: they are paired by order, one row per image");
    }
    for (size_t i = 0; i < names.size(); ++i) {
      images.push_back({names[i], WithOpenCvPose(calibration.camera, calibration.extrinsics[i]),
                        options.image_list.string() + ": images[" + std::to_string(i) + "]"});
    }
  } else {
    source = options.poses;
    for (const OpenCvPosedName& view : ReadOpenCvPoses(options.poses)) {
      images.push_back(
          {view.image, WithOpenCvPose(calibration.camera, view.pose), view.pose.where});
    }
  }
  return PosedImagesToScene(images, calibration.width, calibration.height, options, scene_file,
                            source.string());
}

}  // namespace phongfit

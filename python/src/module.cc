// phongfit._phongfit: the library for Python, behind phongfit/__init__.py (which checks and
// converts the arguments with NumPy and documents them). Samples come in as a dict of 1-D NumPy
// arrays, float64 (light: int32 or int64) of any stride, and are read in place through a
// SampleView: nothing is copied on the way to BuildFitData. The scene, the material and the
// result cross as JSON values, so their keys are the files' keys; the library's InputError is
// phongfit.InputError, a ValueError, with the library's message. The GIL is released while the
// library reads files, loads images, synthesises, renders or fits. A varying fit's maps come out
// as NumPy arrays, rows from the top as in their OpenEXR files.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "phongfit/core/error.h"
#include "phongfit/core/json_util.h"
#include "phongfit/core/material_io.h"
#include "phongfit/core/material_maps.h"
#include "phongfit/core/samples.h"
#include "phongfit/core/scene.h"
#include "phongfit/core/shading.h"
#include "phongfit/core/synth.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_data.h"
#include "phongfit/fit/fit_options.h"
#include "phongfit/fit/fit_scene.h"
#include "phongfit/image/image_io.h"
#include "phongfit/image/image_scene.h"

namespace py = pybind11;

namespace phongfit {
namespace {

// ---- JSON values, both ways ----

// `value` (dict, list, tuple, str, int, float, bool, None, NumPy scalars and arrays) as JSON;
// `file` and `path` name it, as JsonNode's messages do, in the InputError for anything else
// ("scene: lights[0].position[1]: expected a JSON value …"). `depth` containers hold it: past
// kMaxJsonDepth, as a file's parser does, it is refused (a dict that contains itself, or is
// nested 100,000 deep, overflowed the stack here).
nlohmann::json ToJson(const py::handle& value, const std::string& file, const std::string& path,
                      size_t depth = 0) {
  const std::string where = path.empty() ? file : file + ": " + path;
  if (value.is_none()) return nullptr;
  if (py::isinstance<py::bool_>(value)) return value.cast<bool>();
  if (py::isinstance<py::int_>(value)) return value.cast<int64_t>();
  if (py::isinstance<py::float_>(value)) return value.cast<double>();
  if (py::isinstance<py::str>(value)) return value.cast<std::string>();
  const bool container = py::isinstance<py::dict>(value) || py::isinstance<py::list>(value) ||
                         py::isinstance<py::tuple>(value) || py::isinstance<py::array>(value);
  if (container && depth >= kMaxJsonDepth) {
    throw InputError(file + ": " + JsonDepthProblem(path));
  }
  if (py::isinstance<py::dict>(value)) {
    nlohmann::json out = nlohmann::json::object();
    for (const auto& [key, item] : value.cast<py::dict>()) {
      if (!py::isinstance<py::str>(key)) {
        throw InputError(where + ": keys must be strings, got " +
                         Printable(py::repr(key).cast<std::string>()));
      }
      const std::string name = key.cast<std::string>();
      out[name] = ToJson(item, file, path.empty() ? name : path + "." + name, depth + 1);
    }
    return out;
  }
  if (py::isinstance<py::list>(value) || py::isinstance<py::tuple>(value) ||
      py::isinstance<py::array>(value)) {
    // An array goes by its list of Python numbers: scenes and materials are small.
    const py::object items = py::isinstance<py::array>(value)
                                 ? value.attr("tolist")()
                                 : py::reinterpret_borrow<py::object>(value);
    if (!py::isinstance<py::list>(items) && !py::isinstance<py::tuple>(items)) {
      return ToJson(items, file, path, depth);  // a 0-d array's tolist() is its scalar
    }
    nlohmann::json out = nlohmann::json::array();
    size_t i = 0;
    for (const py::handle& item : items) {
      out.push_back(ToJson(item, file, path + "[" + std::to_string(i++) + "]", depth + 1));
    }
    return out;
  }
  // NumPy's scalars (numpy.float32(1.5), numpy.int64(2)) by what they stand for.
  if (py::hasattr(value, "item") && py::hasattr(value, "dtype")) {
    return ToJson(value.attr("item")(), file, path, depth);
  }
  throw InputError(where + ": expected a JSON value (dict, list, str, number, bool or None), got " +
                   Printable(py::repr(value.get_type()).cast<std::string>()));
}

py::object FromJson(const nlohmann::json& value) {
  switch (value.type()) {
    case nlohmann::json::value_t::null:
      return py::none();
    case nlohmann::json::value_t::boolean:
      return py::bool_(value.get<bool>());
    case nlohmann::json::value_t::number_integer:
      return py::int_(value.get<int64_t>());
    case nlohmann::json::value_t::number_unsigned:
      return py::int_(value.get<uint64_t>());
    case nlohmann::json::value_t::number_float:
      return py::float_(value.get<double>());
    case nlohmann::json::value_t::string:
      return py::str(value.get_ref<const std::string&>());
    case nlohmann::json::value_t::array: {
      py::list out;
      for (const nlohmann::json& item : value) out.append(FromJson(item));
      return out;
    }
    case nlohmann::json::value_t::object: {
      py::dict out;
      for (const auto& [key, item] : value.items()) out[py::str(key)] = FromJson(item);
      return out;
    }
    default:
      throw std::runtime_error("unexpected JSON value: " + value.dump());
  }
}

// ---- scenes and materials ----

// A scene from a path (relative paths in it resolve against the file) or from a dict with
// scene.json's keys (they resolve against `base_dir`, else the working directory; messages name
// it "scene", or base_dir/scene).
Scene ReadSceneArgument(const py::object& scene, const std::optional<std::string>& base_dir,
                        const std::optional<std::string>& path) {
  if (path) {
    if (base_dir) {
      throw InputError(
          "base_dir: only for a scene given as a dict (the paths of a scene file "
          "resolve against the file), got " +
          *base_dir + " with the scene " + *path);
    }
    py::gil_scoped_release release;
    return ReadScene(*path);
  }
  const std::filesystem::path file =
      base_dir ? std::filesystem::path(*base_dir) / "scene" : std::filesystem::path("scene");
  return SceneFromJson(ToJson(scene, file.string(), ""), file);
}

Material ReadMaterialArgument(const py::object& material, const std::optional<std::string>& path) {
  if (path) return ReadMaterial(*path);
  return MaterialFromJson(ToJson(material, "material", ""), "material");
}

// A material with maps (fit_varying's result, or a material.json naming its map files) varies
// over the surface, and samples have no pixel or texel: refused, as `phongfit render` refuses it,
// rather than shaded with the shared parameters alone.
void RefuseMaps(const py::object& material, const std::optional<std::string>& path) {
  const bool maps =
      path ? ParseJsonFile(*path).contains("maps")
           : py::isinstance<py::dict>(material) && material.cast<py::dict>().contains("maps");
  if (maps) {
    throw InputError((path ? *path : std::string("material")) +
                     ": maps: the material varies per pixel of an image scene's views (or texel "
                     "of its surface), and samples have no pixel: render the image scene with "
                     "`phongfit render`, or drop \"maps\" to shade the shared material");
  }
}

// ---- samples ----

constexpr std::array<const char*, 14> kColumns = {"light", "px", "py", "pz", "nx", "ny", "nz",
                                                  "r",     "g",  "b",  "vx", "vy", "vz", "weight"};

// The columns of `samples` (a dict name → 1-D array, already checked and converted by
// __init__.py: float64, light int32 or int64, one length) as a view of their own buffers, kept
// alive by `keep` while the view is used.
SampleView ViewColumns(const py::dict& samples, std::vector<py::array>* keep) {
  SampleView view;
  bool sized = false;
  for (const auto& [key, value] : samples) {
    const std::string name = key.cast<std::string>();
    const py::array array = py::reinterpret_borrow<py::array>(value);
    if (array.ndim() != 1) throw InputError("samples['" + name + "']: expected a 1-D array");
    if (sized && static_cast<size_t>(array.shape(0)) != view.size) {
      throw InputError("samples['" + name + "']: " + std::to_string(array.shape(0)) +
                       " rows where the others have " + std::to_string(view.size));
    }
    view.size = static_cast<size_t>(array.shape(0));
    sized = true;
    keep->push_back(array);
    const void* data = array.data();
    const std::ptrdiff_t stride = array.strides(0);
    if (name == "light") {
      // isinstance of array_t<T>: NumPy's equivalence of dtypes (native byte order, 'l' or 'q').
      if (py::isinstance<py::array_t<int64_t>>(array)) {
        view.light = {data, stride};
      } else if (py::isinstance<py::array_t<int32_t>>(array)) {
        view.light32 = {data, stride};
      } else {
        throw InputError("samples['light']: expected int32 or int64, got " +
                         py::str(array.dtype()).cast<std::string>());
      }
      continue;
    }
    if (!py::isinstance<py::array_t<double>>(array)) {
      throw InputError("samples['" + name + "']: expected float64, got " +
                       py::str(array.dtype()).cast<std::string>());
    }
    StridedColumn<double>* columns[] = {&view.px, &view.py, &view.pz,    &view.nx, &view.ny,
                                        &view.nz, &view.r,  &view.g,     &view.b,  &view.vx,
                                        &view.vy, &view.vz, &view.weight};
    bool known = false;
    for (size_t c = 1; c < kColumns.size(); ++c) {
      if (name == kColumns[c]) {
        *columns[c - 1] = {data, stride};
        known = true;
      }
    }
    if (!known) throw InputError("samples: unknown column '" + Printable(name) + "'");
  }
  return view;
}

// `values` as a float64 array of shape `shape` + (3,) (the shape's product is values->size()):
// the vector's own memory, freed with the array, not a copy.
py::array_t<double> RgbArray(std::unique_ptr<std::vector<Rgb>> values,
                             std::vector<py::ssize_t> shape) {
  static_assert(sizeof(Rgb) == 3 * sizeof(double), "Rgb is three packed doubles");
  shape.push_back(3);
  std::vector<py::ssize_t> strides(shape.size(), py::ssize_t{sizeof(double)});  // C order
  for (size_t k = shape.size() - 1; k-- > 0;) strides[k] = strides[k + 1] * shape[k + 1];
  double* data = values->empty() ? nullptr : values->front().data();
  py::capsule owner(values.release(), [](void* p) { delete static_cast<std::vector<Rgb>*>(p); });
  return py::array_t<double>(shape, strides, data, owner);
}

template <typename T>
py::array_t<T> ToArray(const std::vector<T>& values) {
  py::array_t<T> out(static_cast<py::ssize_t>(values.size()));
  std::copy(values.begin(), values.end(), out.mutable_data());
  return out;
}

// A SampleSet as samples.csv's columns, one array each (vx, vy, vz and weight where present).
py::dict SampleSetToColumns(const SampleSet& samples) {
  py::dict out;
  const auto n = static_cast<py::ssize_t>(samples.size());
  out["light"] = ToArray(samples.light);
  auto vec3 = [&](const std::vector<glm::dvec3>& v, const char* x, const char* y, const char* z) {
    std::array<py::array_t<double>, 3> columns = {py::array_t<double>(n), py::array_t<double>(n),
                                                  py::array_t<double>(n)};
    for (int k = 0; k < 3; ++k) {
      double* column = columns[k].mutable_data();
      for (py::ssize_t i = 0; i < n; ++i) column[i] = v[i][k];
    }
    out[x] = columns[0], out[y] = columns[1], out[z] = columns[2];
  };
  vec3(samples.position, "px", "py", "pz");
  vec3(samples.normal, "nx", "ny", "nz");
  std::array<py::array_t<double>, 3> rgb = {py::array_t<double>(n), py::array_t<double>(n),
                                            py::array_t<double>(n)};
  for (int c = 0; c < 3; ++c) {
    double* column = rgb[c].mutable_data();
    for (py::ssize_t i = 0; i < n; ++i) column[i] = samples.value[i][c];
  }
  out["r"] = rgb[0], out["g"] = rgb[1], out["b"] = rgb[2];
  if (!samples.viewer.empty()) vec3(samples.viewer, "vx", "vy", "vz");
  if (!samples.weight.empty()) out["weight"] = ToArray(samples.weight);
  return out;
}

// ---- options ----

ShadingModel ParseModelArgument(const std::string& model) {
  const std::optional<ShadingModel> parsed = ParseShadingModel(model);
  if (!parsed) {
    std::string known;
    for (const std::string& name : ShadingModelNames()) known += (known.empty() ? "" : ", ") + name;
    throw InputError("model: unknown model '" + Printable(model) + "' (known: " + known + ")");
  }
  return *parsed;
}

std::string JoinLines(const std::vector<std::string>& errors) {
  std::string out;
  for (const std::string& e : errors) out += (out.empty() ? "" : "\n  ") + e;
  return out;
}

FitOptions MakeFitOptions(const std::map<std::string, std::vector<double>>& fix,
                          const std::string& loss, double loss_scale, int threads) {
  FitOptions options;
  const std::optional<LossType> parsed = ParseLossType(loss);
  if (!parsed) {
    throw InputError("loss: expected none, huber or cauchy, got '" + Printable(loss) + "'");
  }
  options.loss = *parsed;
  options.loss_scale = loss_scale;
  options.num_threads = threads;
  std::vector<std::string> errors;
  for (const auto& [name, values] : fix) {
    std::string why;
    if (!AddHold(name, values, &options, &why)) errors.push_back("fix['" + name + "']: " + why);
  }
  options.Check(&errors);
  if (!errors.empty()) throw InputError(JoinLines(errors));
  return options;
}

// ---- the functions ----

py::object Fit(const py::object& scene_argument, const std::optional<std::string>& scene_path,
               const std::optional<std::string>& base_dir, const std::optional<py::dict>& columns,
               const std::string& model_name, const std::map<std::string, std::vector<double>>& fix,
               const std::string& loss, double loss_scale, int threads) {
  const Scene scene = ReadSceneArgument(scene_argument, base_dir, scene_path);
  const ShadingModel model = ParseModelArgument(model_name);
  const FitOptions options = MakeFitOptions(fix, loss, loss_scale, threads);
  std::vector<py::array> keep;
  std::optional<SampleView> view;
  if (columns) view = ViewColumns(*columns, &keep);
  nlohmann::json json;
  {
    py::gil_scoped_release release;
    SceneFit fit;
    if (view) {
      fit = FitScene(scene, *view, model, options);
    } else {
      std::optional<SampleSet> csv;
      if (scene.samples) csv = ReadSamplesCsv(*scene.samples, scene.lights.size());
      fit = FitScene(scene, csv ? &*csv : nullptr, model, options);
    }
    json = SceneFitToJson(fit, scene);
  }
  return FromJson(json);
}

py::dict Synth(const py::object& scene_argument, const std::optional<std::string>& scene_path,
               const std::optional<std::string>& base_dir, const py::object& material_argument,
               const std::optional<std::string>& material_path, size_t n, double noise,
               const std::string& noise_mode, uint64_t seed) {
  SynthOptions options;
  options.num_samples = n;
  options.noise = noise;
  options.seed = seed;
  if (noise_mode == "relative") {
    options.noise_mode = NoiseMode::kRelative;
  } else if (noise_mode == "absolute") {
    options.noise_mode = NoiseMode::kAbsolute;
  } else {
    throw InputError("noise_mode: expected relative or absolute, got '" + Printable(noise_mode) +
                     "'");
  }
  std::vector<std::string> errors;
  if (!options.Check(&errors)) throw InputError(JoinLines(errors));
  const Scene scene = ReadSceneArgument(scene_argument, base_dir, scene_path);
  const Material material = ReadMaterialArgument(material_argument, material_path);
  SampleSet samples;
  {
    py::gil_scoped_release release;
    samples = Synthesize(scene, material, options);
  }
  CheckValuesFinite("synth", samples.value);  // as phongfit synth refuses to write them
  return SampleSetToColumns(samples);
}

py::array_t<double> Render(const py::object& scene_argument,
                           const std::optional<std::string>& scene_path,
                           const std::optional<std::string>& base_dir,
                           const py::object& material_argument,
                           const std::optional<std::string>& material_path,
                           const py::dict& columns) {
  const Scene scene = ReadSceneArgument(scene_argument, base_dir, scene_path);
  RefuseMaps(material_argument, material_path);  // before a varying fit's maps go to JSON
  const Material material = ReadMaterialArgument(material_argument, material_path);
  std::vector<py::array> keep;
  const SampleView view = ViewColumns(columns, &keep);
  auto values = std::make_unique<std::vector<Rgb>>();
  {
    py::gil_scoped_release release;
    *values = RenderSampleView(scene, material, view);
  }
  CheckValuesFinite("render", *values);  // as phongfit render refuses to write them
  const auto n = static_cast<py::ssize_t>(values->size());
  return RgbArray(std::move(values), {n});
}

py::dict LoadSamples(const py::object& scene_argument, const std::optional<std::string>& scene_path,
                     const std::optional<std::string>& base_dir, int threads) {
  const Scene scene = ReadSceneArgument(scene_argument, base_dir, scene_path);
  if (!scene.images) {
    throw InputError(scene.file.string() +
                     ": the scene has no images block (load_samples reads "
                     "an image scene's samples)");
  }
  if (threads < 0)
    throw InputError("threads: must be >= 0 (0 = all cores), got " + std::to_string(threads));
  ImageSamples images;
  {
    py::gil_scoped_release release;
    ImageLoadOptions options;
    options.num_threads = threads;
    images = LoadImageSamples(scene, options);
  }
  py::dict out = SampleSetToColumns(images.samples);
  out["view"] = ToArray(images.view);
  out["pixel"] = ToArray(images.pixel);
  return out;
}

// A varying fit's maps as NumPy arrays, under the keys material.json's "maps" gives their files:
// kd, kd_standard_error, ks, ks_standard_error (those the fit made) as (height, width, 3) float64,
// shininess and shininess_standard_error (--vary kd,ks,shininess) as (height, width) float64,
// fitted as (height, width) uint8 (the bits MaterialMaps::kFittedKd | kFittedKs |
// kFittedShininess), and "space".
// The Rgb maps are moved out of `maps`, not copied.
py::dict MapsToArrays(MaterialMaps* maps) {
  const std::vector<py::ssize_t> shape = {maps->height, maps->width};
  py::dict out;
  out["space"] = maps->space == MapSpace::kTexels ? "uv" : "pixels";
  auto add = [&](const char* name, std::vector<Rgb>* map) {
    if (!map->empty())
      out[name] = RgbArray(std::make_unique<std::vector<Rgb>>(std::move(*map)), shape);
  };
  add("kd", &maps->kd);
  add("kd_standard_error", &maps->kd_standard_error);
  add("ks", &maps->ks);
  add("ks_standard_error", &maps->ks_standard_error);
  auto add_scalar = [&](const char* name, const std::vector<double>& map) {
    if (map.empty()) return;
    py::array_t<double> array(shape);
    std::copy(map.begin(), map.end(), array.mutable_data());
    out[name] = array;
  };
  add_scalar("shininess", maps->shininess);
  add_scalar("shininess_standard_error", maps->shininess_standard_error);
  if (!maps->fitted.empty()) {
    py::array_t<uint8_t> fitted(shape);
    std::copy(maps->fitted.begin(), maps->fitted.end(), fitted.mutable_data());
    out["fitted"] = fitted;
  }
  return out;
}

// `phongfit fit SCENE --vary VARY [--map-size N]` without the files: material.json's dict
// (SceneVaryingFitToJson) with the maps themselves in "maps" (MapsToArrays).
py::dict FitVarying(const py::object& scene_argument, const std::optional<std::string>& scene_path,
                    const std::optional<std::string>& base_dir, const std::string& vary_list,
                    int map_size, double shrink, const std::string& model_name,
                    const std::map<std::string, std::vector<double>>& fix, int threads) {
  const ShadingModel model = ParseModelArgument(model_name);
  // A varying fit is plain least squares (FitVaryingMaterial refuses a robust loss).
  const FitOptions options = MakeFitOptions(fix, "none", 0.0, threads);
  // FitSceneVarying checks map_size's range.
  VaryingParameters vary = ParseVaryingParameters(vary_list, "vary");
  vary.shrink = shrink;  // NaN and infinities are numbers to Python too: the check refuses them
  std::vector<std::string> errors;
  if (!vary.Check(&errors)) throw InputError(errors.front());
  const Scene scene = ReadSceneArgument(scene_argument, base_dir, scene_path);
  SceneVaryingFit fit;
  nlohmann::json json;
  {
    py::gil_scoped_release release;
    fit = FitSceneVarying(scene, model, options, vary, map_size);
    json = SceneVaryingFitToJson(fit, scene, {});
  }
  py::dict out = FromJson(json);
  out["maps"] = MapsToArrays(&fit.result.maps);
  return out;
}

// An image file as ReadImage reads it, (height, width, 3) float32: for the tests, which compare
// the command line's OpenEXR maps with fit_varying's.
py::array_t<float> ReadImageArray(const std::string& path) {
  ImageRgb image;
  {
    py::gil_scoped_release release;
    image = ReadImage(path);
  }
  py::array_t<float> out({py::ssize_t{image.height}, py::ssize_t{image.width}, py::ssize_t{3}});
  std::copy(image.rgb.begin(), image.rgb.end(), out.mutable_data());
  return out;
}

// BuildFitData of the columns alone, timed (seconds, rows kept): for bench/python_fit_bench.py,
// which sets the library's own preparation beside what phongfit.fit() costs around the solve.
py::tuple TimeBuildFitData(const py::object& scene_argument, const py::dict& columns,
                           const std::string& model_name) {
  const Scene scene = ReadSceneArgument(scene_argument, std::nullopt, std::nullopt);
  const ShadingModel model = ParseModelArgument(model_name);
  std::vector<py::array> keep;
  const SampleView view = ViewColumns(columns, &keep);
  double seconds = 0.0;
  size_t rows = 0;
  {
    py::gil_scoped_release release;
    const auto began = std::chrono::steady_clock::now();
    rows = BuildFitData(scene, view, model).size();
    seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();
  }
  return py::make_tuple(seconds, rows);
}

// The library's own fit of the same columns, timed in C++ (the search, the solve, the
// uncertainty and the checks, and the result as JSON: what `phongfit fit` does once the samples
// are read), for the benchmark's cost of the way in: phongfit.fit()'s time less this one.
double TimeLibraryFit(const py::object& scene_argument, const py::dict& columns,
                      const std::string& model_name, int threads) {
  const Scene scene = ReadSceneArgument(scene_argument, std::nullopt, std::nullopt);
  const ShadingModel model = ParseModelArgument(model_name);
  const FitOptions options = MakeFitOptions({}, "none", 0.0, threads);
  std::vector<py::array> keep;
  const SampleView view = ViewColumns(columns, &keep);
  py::gil_scoped_release release;
  const auto began = std::chrono::steady_clock::now();
  const nlohmann::json json = SceneFitToJson(FitScene(scene, view, model, options), scene);
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();
}

// Where the library reads each column: (address, stride in bytes), for the tests' zero-copy check.
py::dict ViewAddresses(const py::dict& columns) {
  std::vector<py::array> keep;
  const SampleView view = ViewColumns(columns, &keep);
  py::dict out;
  auto add = [&](const char* name, const auto& column) {
    if (column.present()) {
      out[name] = py::make_tuple(reinterpret_cast<uintptr_t>(column.data), column.stride);
    }
  };
  add("light", view.light);
  add("light", view.light32);
  const StridedColumn<double>* columns_of_view[] = {
      &view.px, &view.py, &view.pz, &view.nx, &view.ny, &view.nz,    &view.r,
      &view.g,  &view.b,  &view.vx, &view.vy, &view.vz, &view.weight};
  for (size_t c = 1; c < kColumns.size(); ++c) add(kColumns[c], *columns_of_view[c - 1]);
  return out;
}

}  // namespace
}  // namespace phongfit

PYBIND11_MODULE(_phongfit, m) {
  using namespace phongfit;
  m.doc() = "phongfit's library; see the phongfit package for the documented functions";
  py::register_exception<InputError>(m, "InputError", PyExc_ValueError);
  m.def("fit", &Fit, py::arg("scene"), py::arg("scene_path"), py::arg("base_dir"),
        py::arg("samples"), py::arg("model"), py::arg("fix"), py::arg("loss"),
        py::arg("loss_scale"), py::arg("threads"));
  m.def("synth", &Synth, py::arg("scene"), py::arg("scene_path"), py::arg("base_dir"),
        py::arg("material"), py::arg("material_path"), py::arg("n"), py::arg("noise"),
        py::arg("noise_mode"), py::arg("seed"));
  m.def("render", &Render, py::arg("scene"), py::arg("scene_path"), py::arg("base_dir"),
        py::arg("material"), py::arg("material_path"), py::arg("samples"));
  m.def("load_samples", &LoadSamples, py::arg("scene"), py::arg("scene_path"), py::arg("base_dir"),
        py::arg("threads"));
  m.def("fit_varying", &FitVarying, py::arg("scene"), py::arg("scene_path"), py::arg("base_dir"),
        py::arg("vary"), py::arg("map_size"), py::arg("shrink"), py::arg("model"), py::arg("fix"),
        py::arg("threads"));
  m.def("read_image", &ReadImageArray, py::arg("path"));
  m.def("view_addresses", &ViewAddresses, py::arg("samples"));
  m.def("time_build_fit_data", &TimeBuildFitData, py::arg("scene"), py::arg("samples"),
        py::arg("model"));
  m.def("time_library_fit", &TimeLibraryFit, py::arg("scene"), py::arg("samples"), py::arg("model"),
        py::arg("threads"));
}

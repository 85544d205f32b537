// Reading JSON with errors that say where: every accessor carries the file and the JSON path
// ("scene.json: lights[1].position: expected 4 numbers, got [1,2]").
#ifndef PHONGFIT_CORE_JSON_UTIL_H_
#define PHONGFIT_CORE_JSON_UTIL_H_

#include <filesystem>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "phongfit/core/model.h"

namespace phongfit {

// A JSON value together with the file and path it came from.
class JsonNode {
 public:
  JsonNode(const nlohmann::json& value, std::string file, std::string path)
      : value_(&value), file_(std::move(file)), path_(std::move(path)) {}

  const nlohmann::json& value() const { return *value_; }
  const std::string& path() const { return path_; }
  bool Has(std::string_view key) const;
  JsonNode operator[](std::string_view key) const;  // throws if missing
  JsonNode operator[](size_t index) const;
  size_t size() const { return value_->size(); }

  // Throws unless this is an object with only keys from `allowed`.
  void CheckObject(std::initializer_list<std::string_view> allowed) const;
  void CheckArray() const;
  double Number() const;  // finite
  double PositiveNumber() const;
  double NonNegativeNumber() const;
  std::string String() const;
  bool Bool() const;
  Rgb NonNegativeRgb() const;
  glm::dvec3 Vec3() const;
  glm::dvec4 Vec4() const;

  // Throws InputError("<file>: <path>: <what> (got <value>)").
  [[noreturn]] void Fail(const std::string& what) const;

 private:
  std::vector<double> Numbers(size_t count) const;

  const nlohmann::json* value_;
  std::string file_;
  std::string path_;
};

// The deepest a JSON value may nest (far beyond any scene or material file, 4 at most): deeper
// values overflow the stack of every recursive walk over them, dump() included. The parsers below
// refuse them, and so must whatever builds a value another way (Python's dicts).
constexpr size_t kMaxJsonDepth = 64;

// Why a value is refused at `path` for nesting past kMaxJsonDepth: "PATH: nested deeper than 64
// levels", the path cut to 100 characters.
std::string JsonDepthProblem(const std::string& path);

// Parses a JSON file; syntax errors name the file, line and column; nesting deeper than
// kMaxJsonDepth is refused.
nlohmann::json ParseJsonFile(const std::filesystem::path& path);
nlohmann::json ParseJsonText(const std::string& text, const std::string& file);

// A short printable form of a JSON value for messages (long values are cut).
std::string Abbreviate(const nlohmann::json& value);

}  // namespace phongfit

#endif  // PHONGFIT_CORE_JSON_UTIL_H_

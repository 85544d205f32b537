#include "phongfit/core/json_util.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include "file_util.h"
#include "phongfit/core/error.h"

namespace phongfit {

using nlohmann::json;

namespace {

// Appends at most about `budget` characters of `value`'s JSON text to `out`, so that a message
// about a huge array costs no more than the message itself (dump() would print all of it).
void AppendAbbreviated(const json& value, size_t budget, std::string* out) {
  if (out->size() > budget) return;
  if (value.is_array() || value.is_object()) {
    const bool is_array = value.is_array();
    *out += is_array ? '[' : '{';
    bool first = true;
    for (auto it = value.begin(); it != value.end(); ++it) {
      if (out->size() > budget) return;
      if (!first) *out += ',';
      first = false;
      if (!is_array) *out += json(it.key()).dump(-1, ' ', /*ensure_ascii=*/true) + ':';
      AppendAbbreviated(*it, budget, out);
    }
    *out += is_array ? ']' : '}';
  } else {
    *out += value.dump(-1, ' ', /*ensure_ascii=*/true);
  }
}

}  // namespace

std::string Abbreviate(const json& value) {
  constexpr size_t kMaxLength = 60;
  std::string text;
  AppendAbbreviated(value, kMaxLength, &text);
  if (text.size() > kMaxLength) text = text.substr(0, kMaxLength) + "...";
  return text;
}

void JsonNode::Fail(const std::string& what) const {
  throw InputError(file_ + ": " + (path_.empty() ? "(top level)" : path_) + ": " + what + " (got " +
                   Abbreviate(*value_) + ")");
}

bool JsonNode::Has(std::string_view key) const {
  return value_->is_object() && value_->contains(key);
}

JsonNode JsonNode::operator[](std::string_view key) const {
  if (!value_->is_object()) Fail("expected an object");
  const auto it = value_->find(key);
  const std::string child = path_.empty() ? Printable(key) : path_ + "." + Printable(key);
  if (it == value_->end()) {
    throw InputError(file_ + ": " + child + ": required field is missing");
  }
  return JsonNode(*it, file_, child);
}

JsonNode JsonNode::operator[](size_t index) const {
  CheckArray();
  if (index >= value_->size()) Fail("index " + std::to_string(index) + " is out of range");
  return JsonNode((*value_)[index], file_, path_ + "[" + std::to_string(index) + "]");
}

void JsonNode::CheckObject(std::initializer_list<std::string_view> allowed) const {
  if (!value_->is_object()) Fail("expected an object");
  for (const auto& [key, unused] : value_->items()) {
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
      std::string known;
      for (const auto& name : allowed) known += (known.empty() ? "" : ", ") + std::string(name);
      const std::string child = path_.empty() ? Printable(key) : path_ + "." + Printable(key);
      throw InputError(file_ + ": " + child + ": unknown field (known fields: " + known + ")");
    }
  }
}

void JsonNode::CheckArray() const {
  if (!value_->is_array()) Fail("expected an array");
}

double JsonNode::Number() const {
  if (!value_->is_number()) Fail("expected a number");
  const double x = value_->get<double>();
  if (!std::isfinite(x)) Fail("expected a finite number");
  return x;
}

double JsonNode::PositiveNumber() const {
  const double x = Number();
  if (!(x > 0.0)) Fail("expected a positive number");
  return x;
}

double JsonNode::NonNegativeNumber() const {
  const double x = Number();
  if (x < 0.0) Fail("expected a non-negative number");
  return x;
}

std::string JsonNode::String() const {
  if (!value_->is_string()) Fail("expected a string");
  return value_->get<std::string>();
}

bool JsonNode::Bool() const {
  if (!value_->is_boolean()) Fail("expected true or false");
  return value_->get<bool>();
}

std::vector<double> JsonNode::Numbers(size_t count) const {
  if (!value_->is_array() || value_->size() != count) {
    Fail("expected an array of " + std::to_string(count) + " numbers");
  }
  std::vector<double> numbers(count);
  for (size_t i = 0; i < count; ++i) numbers[i] = (*this)[i].Number();
  return numbers;
}

Rgb JsonNode::NonNegativeRgb() const {
  const std::vector<double> v = Numbers(3);
  for (size_t i = 0; i < 3; ++i) (*this)[i].NonNegativeNumber();
  return {v[0], v[1], v[2]};
}

glm::dvec3 JsonNode::Vec3() const {
  const std::vector<double> v = Numbers(3);
  return {v[0], v[1], v[2]};
}

glm::dvec4 JsonNode::Vec4() const {
  const std::vector<double> v = Numbers(4);
  return {v[0], v[1], v[2], v[3]};
}

std::string JsonDepthProblem(const std::string& path) {
  return Printable(path, 100) + ": nested deeper than " + std::to_string(kMaxJsonDepth) + " levels";
}

namespace {

// Builds the DOM like json::parse, and also rejects what json::parse lets through: a key given
// twice in one object (json::parse keeps the last silently) and nesting deeper than kMaxJsonDepth.
class CheckedDomBuilder : public nlohmann::json_sax<json> {
 public:
  explicit CheckedDomBuilder(json* root) : root_(root) {}

  // Why parsing stopped, when it was this builder's check (empty for a syntax error).
  const std::string& error() const { return error_; }
  // The JSON path of the value being built ("lights[1].position").
  std::string Path() const {
    std::string path;
    for (const std::string& segment : path_) {
      if (!path.empty() && segment.front() != '[') path += '.';
      path += segment;
    }
    return path;
  }
  // The parse error, if the syntax was at fault.
  const std::optional<std::string>& syntax_error() const { return syntax_error_; }
  size_t syntax_error_byte() const { return syntax_error_byte_; }

  bool null() override { return Add(nullptr); }
  bool boolean(bool value) override { return Add(value); }
  bool number_integer(number_integer_t value) override { return Add(value); }
  bool number_unsigned(number_unsigned_t value) override { return Add(value); }
  bool number_float(number_float_t value, const string_t&) override { return Add(value); }
  bool string(string_t& value) override { return Add(std::move(value)); }
  bool binary(binary_t& value) override { return Add(json::binary(std::move(value))); }
  bool start_object(size_t) override { return Open(json::object()); }
  bool start_array(size_t) override { return Open(json::array()); }
  bool end_object() override { return Close(); }
  bool end_array() override { return Close(); }

  bool key(string_t& key) override {
    json& object = *stack_.back();
    if (object.contains(key)) {
      path_.push_back(Printable(key));
      error_ = Path() + ": duplicate key (each key may appear once in an object)";
      return false;
    }
    key_ = std::move(key);
    return true;
  }

  bool parse_error(size_t position, const std::string&, const json::exception& e) override {
    syntax_error_byte_ = position;
    syntax_error_ = e.what();
    return false;
  }

 private:
  // Places `value` in the open container (or at the root); returns where it went.
  json* Place(json&& value) {
    if (stack_.empty()) {
      *root_ = std::move(value);
      return root_;
    }
    json& parent = *stack_.back();
    if (parent.is_array()) {
      parent.push_back(std::move(value));
      return &parent.back();
    }
    return &(parent[key_] = std::move(value));
  }
  std::string Segment() const {
    if (stack_.empty()) return "";
    const json& parent = *stack_.back();
    return parent.is_array() ? "[" + std::to_string(parent.size()) + "]" : Printable(key_);
  }
  bool Add(json&& value) {
    Place(std::move(value));
    return true;
  }
  bool Open(json&& container) {
    if (stack_.size() >= kMaxJsonDepth) {
      path_.push_back(Segment());
      error_ = JsonDepthProblem(Path());
      return false;
    }
    const std::string segment = Segment();
    if (!stack_.empty()) path_.push_back(segment);
    stack_.push_back(Place(std::move(container)));
    return true;
  }
  bool Close() {
    stack_.pop_back();
    if (!path_.empty() && !stack_.empty()) path_.pop_back();
    return true;
  }

  json* root_;
  std::vector<json*> stack_;       // the open arrays and objects, innermost last
  std::vector<std::string> path_;  // their keys or [indices] below the root
  std::string key_;                // the key of the next value in an object
  std::string error_;
  std::optional<std::string> syntax_error_;
  size_t syntax_error_byte_ = 0;
};

}  // namespace

json ParseJsonText(const std::string& text, const std::string& file) {
  json root;
  CheckedDomBuilder builder(&root);
  if (json::sax_parse(text, &builder, json::input_format_t::json, /*strict=*/true)) return root;
  if (!builder.syntax_error()) throw InputError(file + ": " + builder.error());

  // Turn nlohmann's byte offset into a line and column.
  const size_t byte = builder.syntax_error_byte();
  const size_t offset = std::min<size_t>(byte == 0 ? 0 : byte - 1, text.size());
  size_t line = 1, column = 1;
  for (size_t i = 0; i < offset; ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  std::string what = *builder.syntax_error();
  // nlohmann's message starts with "[json.exception.parse_error.101] parse error at ...: " or
  // "[json.exception.out_of_range.406] ".
  const size_t colon = what.find(": ", what.find("parse error"));
  if (what.find("parse error") != std::string::npos && colon != std::string::npos) {
    what = what.substr(colon + 2);
  } else if (what.find("] ") != std::string::npos) {
    what = what.substr(what.find("] ") + 2);
  }
  throw InputError(file + ":" + std::to_string(line) + ":" + std::to_string(column) +
                   ": invalid JSON: " + Printable(what, 200));
}

json ParseJsonFile(const std::filesystem::path& path) {
  return ParseJsonText(ReadTextFile(path), path.string());
}

}  // namespace phongfit

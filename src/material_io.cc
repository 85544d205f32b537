#include "phongfit/core/material_io.h"

#include "phongfit/core/json_util.h"

namespace phongfit {

using nlohmann::json;

json MaterialToJson(const Material& m) {
  json out;
  out["model"] = std::string(ToString(m.model));
  out["ka"] = m.ka;
  out["kd"] = m.kd;
  out["ks"] = m.ks;
  out["shininess"] = m.shininess;
  out["attenuation"] = {{"constant", m.attenuation.constant},
                        {"linear", m.attenuation.linear},
                        {"quadratic", m.attenuation.quadratic}};
  return out;
}

Material MaterialFromJson(const json& value, const std::string& file) {
  const JsonNode root(value, file, "");
  root.CheckObject(
      {"model", "ka", "kd", "ks", "shininess", "attenuation", "maps", "fit", "description"});
  Material m;
  if (root.Has("model")) {
    const JsonNode node = root["model"];
    const auto model = ParseShadingModel(node.String());
    if (!model) {
      std::string names;
      for (const std::string& name : ShadingModelNames()) {
        names += (names.empty() ? "\"" : ", \"") + name + "\"";
      }
      node.Fail("expected one of " + names);
    }
    m.model = *model;
  }
  m.ka = root.Has("ka") ? root["ka"].NonNegativeRgb() : Rgb{0.0, 0.0, 0.0};
  m.kd = root["kd"].NonNegativeRgb();
  m.ks = root.Has("ks") ? root["ks"].NonNegativeRgb() : Rgb{0.0, 0.0, 0.0};
  m.shininess = root.Has("shininess") ? root["shininess"].PositiveNumber() : 1.0;
  if (root.Has("attenuation")) {
    const JsonNode att = root["attenuation"];
    att.CheckObject({"constant", "linear", "quadratic"});
    if (att.Has("constant")) m.attenuation.constant = att["constant"].NonNegativeNumber();
    if (att.Has("linear")) m.attenuation.linear = att["linear"].NonNegativeNumber();
    if (att.Has("quadratic")) m.attenuation.quadratic = att["quadratic"].NonNegativeNumber();
    if (m.attenuation.constant == 0.0 && m.attenuation.linear == 0.0 &&
        m.attenuation.quadratic == 0.0) {
      att.Fail("constant, linear and quadratic cannot all be 0 (f_att would be infinite)");
    }
  }
  return m;
}

Material ReadMaterial(const std::filesystem::path& path) {
  return MaterialFromJson(ParseJsonFile(path), path.string());
}

}  // namespace phongfit

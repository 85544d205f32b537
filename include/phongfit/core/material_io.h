// material.json: a material's parameters (and, in fit output, how it was fitted).
#ifndef PHONGFIT_CORE_MATERIAL_IO_H_
#define PHONGFIT_CORE_MATERIAL_IO_H_

#include <filesystem>
#include <nlohmann/json.hpp>

#include "phongfit/core/model.h"

namespace phongfit {

// {"model", "ka", "kd", "ks", "shininess", "attenuation": {"constant", "linear", "quadratic"}}.
nlohmann::json MaterialToJson(const Material& material);

// Reads the keys above ("fit", present in fit output, is accepted and ignored); throws InputError
// naming the file, JSON path and value.
Material MaterialFromJson(const nlohmann::json& json, const std::string& file);
Material ReadMaterial(const std::filesystem::path& path);

}  // namespace phongfit

#endif  // PHONGFIT_CORE_MATERIAL_IO_H_

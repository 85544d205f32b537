#include "phongfit/core/scene.h"

#include <gtest/gtest.h>

#include "phongfit/core/error.h"
#include "phongfit/core/json_util.h"
#include "phongfit/core/material_io.h"

namespace phongfit {
namespace {

std::string ErrorOf(const std::string& text) {
  try {
    SceneFromJson(ParseJsonText(text, "scene.json"), "dir/scene.json");
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no error for " << text;
  return "";
}

TEST(SceneTest, ReadsTheBundledExample) {
  const Scene scene = ReadScene(PHONGFIT_SOURCE_DIR "/data/example/scene.json");
  ASSERT_EQ(scene.lights.size(), 2u);
  EXPECT_FALSE(scene.lights[0].IsDirectional());
  EXPECT_EQ(scene.lights[1].diffuse, (Rgb{0.9, 0.7, 0.5}));
  EXPECT_EQ(scene.lights[1].specular, scene.lights[1].diffuse);  // Is defaults to Id
  EXPECT_EQ(scene.ambient, (Rgb{0.1, 0.1, 0.12}));
  ASSERT_TRUE(scene.sphere.has_value());
  EXPECT_EQ(scene.sphere->radius, 1.0);
  ASSERT_TRUE(scene.samples.has_value());
  EXPECT_EQ(scene.samples->filename(), "samples.csv");
  EXPECT_EQ(scene.samples->parent_path(), scene.file.parent_path());
}

TEST(SceneTest, RoundTripThroughJson) {
  const Scene scene = ReadScene(PHONGFIT_SOURCE_DIR "/data/example/scene.json");
  const Scene back = SceneFromJson(SceneToJson(scene), scene.file);
  EXPECT_EQ(back.lights.size(), scene.lights.size());
  EXPECT_EQ(back.lights[1].position, scene.lights[1].position);
  EXPECT_EQ(*back.samples, *scene.samples);
}

TEST(SceneTest, ErrorsNamePathAndValue) {
  const std::string light = R"({"position": [1, 2, 3, 1]})";
  std::string e = ErrorOf(R"({"lights": [{"position": [1, 2, 3, 2]}]})");
  EXPECT_NE(e.find("scene.json: lights[0].position: w"), std::string::npos) << e;
  EXPECT_NE(e.find("[1,2,3,2]"), std::string::npos) << e;

  e = ErrorOf(R"({"lights": [)" + light + R"(], "ambiant": [0, 0, 0]})");
  EXPECT_NE(e.find("ambiant: unknown field"), std::string::npos) << e;

  e = ErrorOf(R"({"lights": [)" + light + R"(], "ambient": [0, -1, 0]})");
  EXPECT_NE(e.find("ambient[1]: expected a non-negative number"), std::string::npos) << e;

  e = ErrorOf(R"({"lights": [{"position": [1, 2, 3]}]})");
  EXPECT_NE(e.find("lights[0].position: expected an array of 4 numbers"), std::string::npos) << e;

  e = ErrorOf(R"({"lights": []})");
  EXPECT_NE(e.find("at least one light"), std::string::npos) << e;

  e = ErrorOf(R"({})");
  EXPECT_NE(e.find("lights: required field is missing"), std::string::npos) << e;

  e = ErrorOf(R"({"lights": [)" + light + R"(], "geometry": {"sphere": {"radius": 0}}})");
  EXPECT_NE(e.find("geometry.sphere.radius: expected a positive number"), std::string::npos) << e;

  e = ErrorOf(R"({"lights": [{"position": [0, 0, 0, 0]}]})");
  EXPECT_NE(e.find("non-zero direction"), std::string::npos) << e;

  e = ErrorOf(R"({"lights": [{"position": [1, 2, "3", 1]}]})");
  EXPECT_NE(e.find("lights[0].position[2]: expected a number"), std::string::npos) << e;
}

TEST(SceneTest, SyntaxErrorsNameLineAndColumn) {
  try {
    ParseJsonText("{\n  \"lights\": [\n    {\"position\": [1, 2, 3, 1],}\n  ]\n}", "scene.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("scene.json:3:"), std::string::npos) << e.what();
  }
}

TEST(MaterialIoTest, RoundTripAndErrors) {
  const Material m = ReadMaterial(PHONGFIT_SOURCE_DIR "/data/example/material.json");
  EXPECT_EQ(m.shininess, 40.0);
  EXPECT_EQ(m.attenuation.quadratic, 0.05);
  const Material back = MaterialFromJson(MaterialToJson(m), "m.json");
  EXPECT_EQ(back.kd, m.kd);
  EXPECT_EQ(back.model, m.model);
  try {
    MaterialFromJson(ParseJsonText(R"({"kd": [1, 1, 1], "model": "lambert"})", "m.json"), "m.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("m.json: model: expected"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("lambert"), std::string::npos);
  }
  EXPECT_THROW(MaterialFromJson(ParseJsonText(R"({"kd": [1, 1, 1], "shininess": 0})", "m"), "m"),
               InputError);
  EXPECT_THROW(MaterialFromJson(
                   ParseJsonText(R"({"kd": [1, 1, 1], "attenuation": {"constant": 0}})", "m"), "m"),
               InputError);
}

}  // namespace
}  // namespace phongfit

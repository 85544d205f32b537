// Tests of src/image_render: rendered views agree with the model sample by sample, and a written
// view loads back as the prediction (OpenEXR to float precision, PNG to its quantisation),
// including the view's scale and the clipping of values beyond the code range.
#include "phongfit/image/image_render.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "phongfit/core/prediction_error.h"
#include "phongfit/core/shading.h"
#include "test_util.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

Scene SphereImageScene(const fs::path& dir, const std::string& encoding) {
  const json j = json::parse(R"({
    "ambient": [0.05, 0.05, 0.05],
    "lights": [{"position": [1, 2, 3, 1]}, {"position": [0, 0, 1, 0], "diffuse": [3, 3, 3]}],
    "images": {
      "size": [24, 20],
      "views": [{"file": "a.exr", "light": 0, "scale": [2, 1, 4]},
                {"file": "b.png", "light": 0, "scale": 2},
                {"file": "c.png", "light": 1}],
      "camera": {"pinhole": {"fx": 30, "fy": 30, "cx": 11.5, "cy": 9.5,
                             "position": [0, 0, 4], "look_at": [0, 0, 0]}},
      "geometry": {"sphere": {"center": [0, 0, 0], "radius": 1}},
      "encoding": ")" + encoding +
                             R"("
    }
  })");
  return SceneFromJson(j, dir / "scene.json");
}

TEST(ImageRenderTest, WrittenViewsLoadBackAsThePrediction) {
  for (const std::string encoding : {"srgb", "linear"}) {
    const fs::path dir = fs::temp_directory_path() / ("phongfit_image_render_test_" + encoding);
    fs::remove_all(dir);
    fs::create_directories(dir);
    const Scene scene = SphereImageScene(dir, encoding);
    const Material material = testing::MakeMaterial(25.0, {1.0, 0.2, 0.1});
    const PixelGeometry geometry = ComputePixelGeometry(*scene.images, 24, 20);
    const std::vector<ImageRgb> views = PredictViews(scene, geometry, material);
    for (size_t v = 0; v < views.size(); ++v) {
      WriteViewImage(scene.images->views[v].file, views[v], *scene.images, scene.images->views[v],
                     16);
    }
    const ImageSamples loaded = LoadImageSamples(scene);
    // The model, sample by sample, equals the rendered pixel.
    const std::vector<Rgb> predicted = PredictSamples(loaded.scene, loaded.samples, material);
    size_t per_view[3] = {0, 0, 0};
    for (size_t i = 0; i < loaded.samples.size(); ++i) {
      const int v = loaded.view[i];
      ++per_view[v];
      const float* rendered = views[v].Pixel(loaded.pixel[i]);
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(predicted[i][c], rendered[c], 1e-6 * (1.0 + rendered[c]));
        // OpenEXR stores float32 (2^-24 relative); 16-bit codes are within half a code, 1/131070,
        // of the encoded value: linear within that (slope 1), sRGB within 12.92 times that at
        // most (the curve's steepest slope, near black, is 1/12.92 in the decoding direction;
        // elsewhere ≤ 2.4·1.055^-1).
        const double scale = scene.images->views[v].scale[c];
        const double tolerance = v == 0 ? 1e-7 * rendered[c] : scale * 2.5 / 131070.0;
        EXPECT_NEAR(loaded.samples.value[i][c], rendered[c], tolerance) << v << " " << c;
      }
    }
    // The directional light of view 2 is bright (Id = 3): its brightest pixels exceed the code
    // range, are clipped to the maximum code and come back as saturated.
    EXPECT_GT(loaded.stats.per_view[2].saturated, 0u);
    EXPECT_EQ(loaded.stats.per_view[0].saturated, 0u);
    EXPECT_EQ(per_view[0] + loaded.stats.per_view[0].saturated, geometry.size());
  }
}

TEST(ImageRenderTest, PixelsWithoutGeometryAreBlack) {
  const fs::path dir = fs::temp_directory_path() / "phongfit_image_render_test_black";
  fs::create_directories(dir);
  const Scene scene = SphereImageScene(dir, "srgb");
  const PixelGeometry geometry = ComputePixelGeometry(*scene.images, 24, 20);
  const std::vector<ImageRgb> views =
      PredictViews(scene, geometry, testing::MakeMaterial(25.0, {1.0, 0.2, 0.1}));
  std::vector<uint8_t> covered(24 * 20, 0);
  for (int32_t p : geometry.pixel) covered[p] = 1;
  for (size_t i = 0; i < covered.size(); ++i) {
    if (covered[i]) {
      EXPECT_GT(views[0].Pixel(i)[0], 0.0f);  // ambient light reaches every covered pixel
    } else {
      EXPECT_EQ(views[0].Pixel(i)[0], 0.0f);
    }
  }
  EXPECT_EQ(covered[0], 0);  // a corner misses the sphere
}

}  // namespace
}  // namespace phongfit

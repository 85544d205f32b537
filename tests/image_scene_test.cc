// Tests of src/image_scene: per-pixel geometry against the analytic sphere, the exclusion of
// masked, NaN, saturated and dark pixels (and their counts), and the round trip render → files →
// load → fit that recovers a known material from OpenEXR and from 8-bit sRGB PNG views, with one
// camera and with a camera per view (distorted lenses among them).
#include "phongfit/image/image_scene.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfOutputFile.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <glm/geometric.hpp>
#include <limits>
#include <string>
#include <vector>

#include "phongfit/core/error.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_data.h"
#include "phongfit/image/image_render.h"
#include "test_util.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("phongfit_image_scene_test_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(PixelGeometryTest, OrthographicSphereMatchesTheAnalyticNormals) {
  ImageSetSpec spec;
  spec.views.push_back({});
  spec.camera.type = Camera::Type::kOrthographic;
  spec.geometry.type = ImageGeometry::Type::kSphere;
  const double cu = 20.3, cv = 18.7, r = 15.2;  // pixels; pixel_size 1, origin 0: x = u, y = −v
  spec.geometry.center = {cu, -cv, 0.0};
  spec.geometry.radius = r;
  const PixelGeometry g = ComputePixelGeometry(spec, 40, 40);
  size_t inside = 0;
  for (int v = 0; v < 40; ++v) {
    for (int u = 0; u < 40; ++u) inside += std::hypot(u - cu, v - cv) <= r;
  }
  EXPECT_EQ(g.size(), inside);
  EXPECT_EQ(g.no_geometry, 40u * 40u - inside);
  for (size_t k = 0; k < g.size(); ++k) {
    const int u = g.pixel[k] % 40, v = g.pixel[k] / 40;
    const double nx = (u - cu) / r, ny = (cv - v) / r;
    const glm::dvec3 n(nx, ny, std::sqrt(std::max(0.0, 1.0 - nx * nx - ny * ny)));
    EXPECT_NEAR(g.normal[k].x, n.x, 1e-12);
    EXPECT_NEAR(g.normal[k].y, n.y, 1e-12);
    // z = √(1 − x² − y²) loses digits at the rim, where 1 − x² − y² is small.
    EXPECT_NEAR(g.normal[k].z, n.z, 1e-6);
    EXPECT_NEAR(glm::length(g.position[k] - spec.geometry.center), r, 1e-9);
  }
}

TEST(PixelGeometryTest, PinholeSphereIsTheVisibleIntersection) {
  ImageSetSpec spec;
  spec.views.push_back({});
  spec.camera.type = Camera::Type::kPinhole;
  spec.camera.fx = spec.camera.fy = 100.0;
  spec.camera.cx = spec.camera.cy = 15.5;
  spec.camera.center = {0.0, 0.0, 5.0};  // axes: right +x, down −y, forward −z (the defaults)
  spec.geometry.type = ImageGeometry::Type::kSphere;
  spec.geometry.radius = 1.0;
  const PixelGeometry g = ComputePixelGeometry(spec, 32, 32);
  ASSERT_GT(g.size(), 300u);
  for (size_t k = 0; k < g.size(); ++k) {
    const glm::dvec3& p = g.position[k];
    EXPECT_NEAR(glm::length(p), 1.0, 1e-12);
    EXPECT_NEAR(glm::length(g.normal[k] - p), 0.0, 1e-12);  // unit sphere at the origin: n = p
    // The near side: the normal faces the camera.
    EXPECT_GT(glm::dot(g.normal[k], spec.camera.center - p), 0.0);
    // p projects to its pixel.
    const glm::dvec3 x = p - spec.camera.center;
    const double u = 100.0 * x.x / -x.z + 15.5, v = 100.0 * -x.y / -x.z + 15.5;
    EXPECT_NEAR(u, g.pixel[k] % 32, 1e-9);
    EXPECT_NEAR(v, g.pixel[k] / 32, 1e-9);
  }
}

TEST(PixelGeometryTest, NormalMapsDecodeEightBitCodes) {
  const fs::path dir = TempDir("maps");
  ImageRgb map;
  map.Resize(3, 1);
  const glm::dvec3 n0 = glm::normalize(glm::dvec3(0.3, -0.4, 0.8));
  for (int c = 0; c < 3; ++c) map.Pixel(0)[c] = static_cast<float>(0.5 * n0[c] + 0.5);
  map.Pixel(1)[2] = 1.0f;  // (0, 0, 1) encoded as (0.5, 0.5, 1)
  map.Pixel(1)[0] = map.Pixel(1)[1] = 0.5f;
  // Pixel 2 stays code 0: (−1, −1, −1), background.
  WriteIntegerImage(dir / "n.png", map, 8);
  ImageSetSpec spec;
  spec.views.push_back({});
  spec.geometry.type = ImageGeometry::Type::kMaps;
  spec.geometry.normal_map = dir / "n.png";
  const PixelGeometry g = ComputePixelGeometry(spec, 3, 1);
  ASSERT_EQ(g.size(), 2u);
  EXPECT_EQ(g.no_geometry, 1u);
  // 8-bit codes: each channel within half a code, 1/255, of n·0.5 + 0.5, so n within 1/255 + the
  // renormalisation's share, ~0.006.
  EXPECT_LT(glm::length(g.normal[0] - n0), 0.006);
  EXPECT_LT(glm::length(g.normal[1] - glm::dvec3(0, 0, 1)), 0.006);
  EXPECT_THROW(ComputePixelGeometry(spec, 4, 1), InputError);  // size mismatch
}

// An OpenEXR file written as given, NaN and Inf included (WriteExr replaces them: the tool never
// writes one, but a camera pipeline may).
void WriteRawExr(const fs::path& path, ImageRgb image) {
  Imf::Header header(image.width, image.height);
  const char* names[] = {"R", "G", "B"};
  for (const char* name : names) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
  Imf::OutputFile file(path.c_str(), header);
  Imf::FrameBuffer frame_buffer;
  for (int c = 0; c < 3; ++c) {
    frame_buffer.insert(names[c],
                        Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(image.rgb.data() + c),
                                   3 * sizeof(float), 3 * sizeof(float) * image.width));
  }
  file.setFrameBuffer(frame_buffer);
  file.writePixels(image.height);
}

// A 4×3 orthographic view of a plane facing the camera: every pixel has geometry.
Scene PlaneScene(const fs::path& dir) {
  json j = json::parse(R"({
    "lights": [{"position": [0, 0, 1, 0]}],
    "images": {
      "views": [{"file": "a.exr", "light": 0, "scale": [2, 1, 0.5]}, {"file": "b.png", "light": 0}],
      "camera": {"orthographic": {"direction": [0, 0, 1]}},
      "geometry": {"plane": {"point": [0, 0, 0], "normal": [0, 0, 1]}},
      "mask": "mask.png",
      "encoding": "linear",
      "dark": 0.05
    }
  })");
  return SceneFromJson(j, dir / "scene.json");
}

// A one-channel (grey) normal map is refused, naming the file (issue 31, item 20: it was read as
// x = y = z, so a grey of 1/√3 gave every pixel the normal (1, 1, 1)/√3).
TEST(PixelGeometryTest, OneChannelNormalMapIsRefused) {
  const fs::path dir = TempDir("grey_normals");
  std::vector<float> grey(3, static_cast<float>(1.0 / std::sqrt(3.0)));
  {
    Imf::Header header(3, 1);
    header.channels().insert("Y", Imf::Channel(Imf::FLOAT));
    Imf::OutputFile file((dir / "n.exr").c_str(), header);
    Imf::FrameBuffer frame_buffer;
    frame_buffer.insert("Y", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(grey.data()),
                                        sizeof(float), 3 * sizeof(float)));
    file.setFrameBuffer(frame_buffer);
    file.writePixels(1);
  }
  ImageSetSpec spec;
  spec.views.push_back({});
  spec.geometry.type = ImageGeometry::Type::kMaps;
  spec.geometry.normal_map = dir / "n.exr";
  try {
    ComputePixelGeometry(spec, 3, 1);
    ADD_FAILURE() << "a one-channel normal map was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find((dir / "n.exr").string() + ": a normal map needs"),
              std::string::npos)
        << e.what();
  }
}

TEST(ImageSamplesTest, ExcludesAndCountsMaskedNanSaturatedAndDarkPixels) {
  const fs::path dir = TempDir("exclude");
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  ImageRgb mask;
  mask.Resize(4, 3);
  for (float& m : mask.rgb) m = 1.0f;
  for (int c = 0; c < 3; ++c) mask.Pixel(0)[c] = mask.Pixel(5)[c] = 0.0f;  // 2 masked
  WriteIntegerImage(dir / "mask.png", mask, 8);

  ImageRgb a;
  a.Resize(4, 3);
  for (size_t i = 0; i < a.NumPixels(); ++i) {
    for (int c = 0; c < 3; ++c) a.Pixel(i)[c] = 0.1f * (i + 1);
  }
  a.Pixel(1)[1] = nan;                                // NaN
  a.Pixel(2)[2] = inf;                                // NaN (non-finite)
  a.Pixel(5)[0] = nan;                                // masked: counted as masked only
  a.Pixel(3)[0] = 0.01f;                              // one dark channel is not dark
  for (int c = 0; c < 3; ++c) a.Pixel(4)[c] = 0.04f;  // dark: every channel < 0.05
  WriteRawExr(dir / "a.exr", a);  // OpenEXR: no saturation level by default (0.1·12 = 1.2 is kept)

  ImageRgb b;
  b.Resize(4, 3);
  for (float& v : b.rgb) v = 0.5f;
  b.Pixel(6)[2] = 1.0f;  // code 255: saturated by default
  b.Pixel(7)[0] = 1.0f;
  WriteIntegerImage(dir / "b.png", b, 8);

  const Scene scene = PlaneScene(dir);
  const ImageSamples s = LoadImageSamples(scene);
  EXPECT_EQ(s.stats.masked, 2u);
  EXPECT_EQ(s.stats.no_geometry, 0u);
  EXPECT_EQ(s.stats.geometry_pixels, 10u);
  ASSERT_EQ(s.stats.per_view.size(), 2u);
  EXPECT_EQ(s.stats.per_view[0].nan, 2u);
  EXPECT_EQ(s.stats.per_view[0].dark, 1u);
  EXPECT_EQ(s.stats.per_view[0].saturated, 0u);
  EXPECT_EQ(s.stats.per_view[0].samples, 7u);
  EXPECT_EQ(s.stats.per_view[1].saturated, 2u);
  EXPECT_EQ(s.stats.per_view[1].samples, 8u);
  EXPECT_EQ(s.stats.total.samples, 15u);
  EXPECT_EQ(s.stats.total.nan, 2u);
  ASSERT_EQ(s.samples.size(), 15u);
  EXPECT_TRUE(s.scene.viewer.IsDirectional());
  // Kept rows carry their pixel's value times the view's scale, in view then pixel order.
  const std::vector<int32_t> kept_a = {3, 6, 7, 8, 9, 10, 11};
  for (size_t j = 0; j < kept_a.size(); ++j) {
    EXPECT_EQ(s.view[j], 0);
    EXPECT_EQ(s.pixel[j], kept_a[j]);
    const float* stored = a.Pixel(kept_a[j]);
    EXPECT_DOUBLE_EQ(s.samples.value[j][0], 2.0 * stored[0]);
    EXPECT_DOUBLE_EQ(s.samples.value[j][2], 0.5 * stored[2]);
    EXPECT_EQ(s.samples.normal[j], glm::dvec3(0, 0, 1));
    EXPECT_EQ(s.samples.position[j], glm::dvec3(kept_a[j] % 4, -(kept_a[j] / 4), 0));
  }
  for (size_t j = kept_a.size(); j < s.samples.size(); ++j) {
    EXPECT_EQ(s.view[j], 1);
    EXPECT_NE(s.pixel[j], 6);
    EXPECT_NE(s.pixel[j], 7);
    EXPECT_NEAR(s.samples.value[j][1], 128.0 / 255.0, 1e-7);  // linear encoding: code / 255
  }
  const json stats = ImageLoadStatsToJson(s.stats, *scene.images);
  EXPECT_EQ(stats["saturated"], 2);
  EXPECT_EQ(stats["per_view"][0]["nan"], 2);
}

TEST(ImageSamplesTest, SameRowsWhateverTheThreads) {
  const fs::path dir = TempDir("threads");
  ImageRgb mask, a, b;
  mask.Resize(4, 3);
  for (float& m : mask.rgb) m = 1.0f;
  WriteIntegerImage(dir / "mask.png", mask, 8);
  a.Resize(4, 3);
  b.Resize(4, 3);
  for (size_t i = 0; i < a.rgb.size(); ++i) a.rgb[i] = b.rgb[i] = 0.01f * i + 0.06f;
  WriteExr(dir / "a.exr", a);
  WriteIntegerImage(dir / "b.png", b, 8);
  const Scene scene = PlaneScene(dir);
  ImageLoadOptions one, many;
  one.num_threads = 1;
  many.num_threads = 4;
  const ImageSamples s1 = LoadImageSamples(scene, one), s4 = LoadImageSamples(scene, many);
  ASSERT_EQ(s1.samples.size(), s4.samples.size());
  for (size_t i = 0; i < s1.samples.size(); ++i) {
    EXPECT_EQ(s1.samples.value[i], s4.samples.value[i]);
    EXPECT_EQ(s1.pixel[i], s4.pixel[i]);
  }
}

TEST(ImageSamplesTest, SrgbCodesAreDecoded) {
  ImageSetSpec spec;
  EXPECT_DOUBLE_EQ(DecodeStoredValue(0.5, 8, spec), SrgbToLinear(0.5));
  EXPECT_DOUBLE_EQ(DecodeStoredValue(0.5, 0, spec), 0.5);  // OpenEXR is linear
  spec.encoding = ImageEncoding::kGamma;
  spec.gamma = 2.0;
  EXPECT_DOUBLE_EQ(DecodeStoredValue(0.5, 16, spec), 0.25);
  EXPECT_DOUBLE_EQ(EncodeLinearValue(0.25, 16, spec), 0.5);
  spec.encoding = ImageEncoding::kLinear;
  EXPECT_DOUBLE_EQ(DecodeStoredValue(0.3, 8, spec), 0.3);
}

// The round trip: a pinhole camera looks at a unit sphere lit by point lights at distances 3.4 to
// 8.9 (so f_att is observable); the views are rendered with a known material, written, loaded
// and fitted.
Scene RoundTripScene(const fs::path& dir, const std::string& ext) {
  json j = json::parse(R"({
    "ambient": [0.1, 0.1, 0.12],
    "lights": [
      {"position": [2, 3, 4, 1]}, {"position": [-4, 1, 6, 1], "diffuse": [0.9, 0.7, 0.5]},
      {"position": [1, -2, 2.5, 1]}, {"position": [-1.5, -1, 3, 1]},
      {"position": [3, 0, 2, 1]}, {"position": [0, 4, 8, 1]}
    ],
    "images": {
      "size": [64, 64],
      "views": [],
      "camera": {"pinhole": {"fx": 150, "fy": 150, "cx": 31.5, "cy": 31.5,
                             "position": [0, 0, 5], "look_at": [0, 0, 0]}},
      "geometry": {"sphere": {"center": [0, 0, 0], "radius": 1}}
    }
  })");
  for (int i = 0; i < 6; ++i) {
    // The second half of the views is recorded at half the exposure: scale 2 undoes it.
    j["images"]["views"].push_back(
        {{"file", "view_" + std::to_string(i) + ext}, {"light", i}, {"scale", i < 3 ? 1.0 : 2.0}});
  }
  return SceneFromJson(j, dir / "scene.json");
}

FitResult RoundTrip(const std::string& ext, const Material& truth) {
  const fs::path dir = TempDir("round_trip" + ext);
  const Scene scene = RoundTripScene(dir, ext);
  const PixelGeometry geometry = ComputePixelGeometry(*scene.images, 64, 64);
  const std::vector<ImageRgb> views = PredictViews(scene, geometry, truth);
  for (size_t v = 0; v < views.size(); ++v) {
    WriteViewImage(scene.images->views[v].file, views[v], *scene.images, scene.images->views[v], 8);
  }
  const ImageSamples images = LoadImageSamples(scene);
  EXPECT_EQ(images.stats.total.saturated, 0u);  // the material stays below 1 everywhere
  EXPECT_EQ(images.stats.total.samples, 6 * geometry.size());
  FitOptions options;
  return FitMaterial(BuildFitData(images.scene, images.samples, truth.model), options);
}

using testing::ExpectMaterialNear;

TEST(ImageRoundTripTest, RecoversTheMaterialFromOpenExr) {
  for (ShadingModel model : {ShadingModel::kBlinnPhong, ShadingModel::kPhong}) {
    const Material truth = testing::MakeMaterial(40.0, {1.0, 0.1, 0.05}, model);
    const FitResult fit = RoundTrip(".exr", truth);
    ASSERT_TRUE(fit.IsUsable()) << fit.termination;
    // 32-bit float pixels round each value to 2^-24 relative (6e-8); the fit of ~10,000
    // samples averages that rounding: measured, no parameter is off by more than 3e-8 relative.
    ExpectMaterialNear(truth, fit.material, 1e-6);
  }
}

TEST(ImageRoundTripTest, RecoversTheMaterialFromEightBitSrgbPng) {
  const Material truth = testing::MakeMaterial(40.0, {1.0, 0.1, 0.05});
  const FitResult fit = RoundTrip(".png", truth);
  ASSERT_TRUE(fit.IsUsable()) << fit.termination;
  // 8-bit sRGB codes are within half a code (1/510) of the encoded value, i.e. within 0.2% (mid
  // grey) to 1.5% (near black, value 0.02: where ka·La alone lights the shadows) of the linear
  // value. Rounding is systematic, not noise, so it does not average away: measured, the worst
  // parameter (ka) is off by 0.3% to 0.5%. 1% is twice that, and below the 1.5% rounding of the
  // darkest values that ka is seen through.
  ExpectMaterialNear(truth, fit.material, 1e-2);
  EXPECT_LT(fit.rmse, 1.0 / 510.0);  // below the half-code step of mid-grey codes
}

// Views of the unit sphere from cameras around it, each view lit by a point light near its camera
// (distances 3.5 to 6: f_att observable). Views 0 and 1 share a camera (and so their geometry);
// `distortion` gives every camera a lens (k1 < 0: barrel, with tangential terms).
Scene ViewCameraScene(const fs::path& dir, bool distortion) {
  json j = json::parse(R"({
    "ambient": [0.1, 0.1, 0.12],
    "lights": [
      {"position": [1, 2, 5, 1]}, {"position": [-2, 0, 4, 1], "diffuse": [0.9, 0.7, 0.5]},
      {"position": [4, 1, -1, 1]}, {"position": [-1, 4.5, 2, 1]}
    ],
    "images": {"size": [48, 40], "views": [], "geometry": {"sphere": {"center": [0, 0, 0], "radius": 1}}}
  })");
  const double positions[3][3] = {{0, 0, 5}, {4, 0.5, 3}, {-1, 4, 3}};
  for (int i = 0; i < 4; ++i) {
    const int k = std::max(0, i - 1);  // the camera's index
    json pinhole = {{"fx", 90},
                    {"fy", 95},
                    {"cx", 23.5 + k},
                    {"cy", 19.5 - k},
                    {"position", {positions[k][0], positions[k][1], positions[k][2]}},
                    {"look_at", {0.1 * k, 0, 0}}};
    if (distortion) {
      pinhole["distortion"] = {
          {"k1", -0.2 + 0.02 * k}, {"k2", 0.05}, {"p1", 0.002}, {"p2", -0.001}, {"k3", -0.01}};
    }
    j["images"]["views"].push_back({{"file", "view_" + std::to_string(i) + ".exr"},
                                    {"light", i},
                                    {"camera", {{"pinhole", pinhole}}}});
  }
  return SceneFromJson(j, dir / "scene.json");
}

// Renders the views with `truth`, writes them as OpenEXR, loads them and checks what loading
// should give: a geometry per distinct camera, each row seen from its view's camera centre.
ImageSamples RenderAndLoad(const Scene& scene, const Material& truth) {
  const ViewGeometry geometry = ComputeViewGeometry(scene, 48, 40);
  EXPECT_EQ(geometry.cameras.size(), 3u);  // views 0 and 1 share theirs
  EXPECT_EQ(geometry.view_camera, (std::vector<int32_t>{0, 0, 1, 2}));
  const std::vector<ImageRgb> views = PredictViews(scene, geometry, truth);
  for (size_t v = 0; v < views.size(); ++v) {
    WriteViewImage(scene.images->views[v].file, views[v], *scene.images, scene.images->views[v], 8);
  }
  ImageSamples images = LoadImageSamples(scene);
  EXPECT_EQ(images.stats.cameras, 3u);
  EXPECT_EQ(images.stats.total.saturated, 0u);
  size_t candidates = 0;
  for (size_t v = 0; v < 4; ++v) {
    EXPECT_EQ(images.stats.per_view[v].geometry_pixels, geometry.ForView(v).size());
    EXPECT_EQ(images.stats.per_view[v].samples, geometry.ForView(v).size());
    candidates += geometry.ForView(v).size();
  }
  EXPECT_EQ(images.stats.geometry_pixels, candidates);
  EXPECT_EQ(images.samples.size(), candidates);
  EXPECT_EQ(images.samples.viewer.size(), images.samples.size());
  size_t wrong_viewer = 0;
  for (size_t i = 0; i < images.samples.size(); ++i) {
    wrong_viewer += images.samples.viewer[i] != scene.images->ViewCamera(images.view[i]).center;
  }
  EXPECT_EQ(wrong_viewer, 0u);
  const json stats = ImageLoadStatsToJson(images.stats, *scene.images);
  EXPECT_EQ(stats["cameras"], 3);
  EXPECT_EQ(stats["per_view"][2]["geometry_pixels"], geometry.ForView(2).size());
  return images;
}

// The round trip: rendered, loaded, fitted; the uniform fit recovers the material.
void RenderLoadAndFit(const Scene& scene) {
  const Material truth = testing::MakeMaterial(30.0, {1.0, 0.1, 0.05});
  const ImageSamples images = RenderAndLoad(scene, truth);
  const FitResult fit =
      FitMaterial(BuildFitData(images.scene, images.samples, truth.model), FitOptions());
  ASSERT_TRUE(fit.IsUsable()) << fit.termination;
  // As RecoversTheMaterialFromOpenExr: float pixels' rounding (6e-8 relative) averaged by the fit.
  ExpectMaterialNear(truth, fit.material, 1e-6);
}

TEST(ViewCameraRoundTripTest, RecoversTheMaterialFromViewsOfMovingCameras) {
  const fs::path dir = TempDir("view_cameras");
  const Scene scene = ViewCameraScene(dir, /*distortion=*/false);
  RenderLoadAndFit(scene);
}

TEST(ViewCameraRoundTripTest, RecoversTheMaterialThroughDistortedLenses) {
  const fs::path dir = TempDir("distorted_cameras");
  const Scene scene = ViewCameraScene(dir, /*distortion=*/true);
  // Every pixel's point lies on its pixel's ray through the lens: it projects back to the pixel.
  const ViewGeometry geometry = ComputeViewGeometry(scene, 48, 40);
  for (size_t v = 0; v < 4; ++v) {
    const PixelGeometry& g = geometry.ForView(v);
    EXPECT_EQ(g.no_ray, 0u);  // a mild lens: no pixel beyond a fold
    for (size_t k = 0; k < g.size(); ++k) {
      double u = 0.0, w = 0.0;
      ASSERT_TRUE(scene.images->ViewCamera(v).Project(g.position[k], &u, &w));
      EXPECT_NEAR(u, g.pixel[k] % 48, 1e-9);
      EXPECT_NEAR(w, g.pixel[k] / 48, 1e-9);
    }
  }
  // The lens moves what the pixels see: the undistorted set's geometry differs.
  const ViewGeometry straight = ComputeViewGeometry(ViewCameraScene(dir, false), 48, 40);
  EXPECT_NE(straight.ForView(2).size(), geometry.ForView(2).size());
  RenderLoadAndFit(scene);
}

TEST(ViewCameraRoundTripTest, ACameraThatSeesNothingIsAnError) {
  const fs::path dir = TempDir("blind_camera");
  Scene scene = ViewCameraScene(dir, false);
  // View 3's camera turned round: it looks away from the sphere.
  Camera& camera = *scene.images->views[3].camera;
  camera.axis_forward = -camera.axis_forward;
  camera.axis_right = -camera.axis_right;
  try {
    ComputeViewGeometry(scene, 48, 40);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find((dir / "scene.json").string() +
                                         ": images.views[3].camera (the camera of "),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("view_3.exr): sees none of the geometry (the rays of "
                                         "all 1920 pixels in the mask miss it)"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace phongfit

// Uses the installed library as docs/api.md shows: measurements in a SampleSet built in code
// (here rendered from a known material, standing in for a camera), a fit, an export. Exits 0 if
// the fit recovers the material.
#include <phongfit/core/export.h>
#include <phongfit/core/shading.h>
#include <phongfit/fit/fit.h>
#include <phongfit/fit/fit_data.h>

#include <cmath>
#include <cstdio>

int main() {
  using namespace phongfit;

  // Where the lights and the camera were: one point light, a dim ambient light.
  Scene scene;
  scene.ambient = {0.1, 0.1, 0.1};
  Light light;
  light.position = {2.0, 3.0, 4.0, 1.0};
  scene.lights.push_back(light);
  scene.viewer.position = {0.0, 0.0, 5.0, 1.0};

  // Each measurement: a surface point, its normal, the light that lit it and the RGB seen there.
  // Points on a unit sphere, at several distances from the light through a second, farther copy.
  SampleSet samples;
  for (int i = 0; i < 40; ++i) {
    for (int j = 0; j < 40; ++j) {
      const double theta = 0.05 + 1.4 * i / 39.0, phi = 6.2832 * j / 40.0;
      const glm::dvec3 n{std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                         std::cos(theta)};
      for (double shift : {0.0, -3.0}) {
        samples.light.push_back(0);
        samples.position.push_back(n + glm::dvec3(0.0, 0.0, shift));
        samples.normal.push_back(n);
        samples.value.push_back({0.0, 0.0, 0.0});
      }
    }
  }
  Material truth;
  truth.kd = {0.6, 0.4, 0.3};
  truth.ks = {0.5, 0.5, 0.45};
  truth.ka = {0.2, 0.15, 0.1};
  truth.shininess = 40.0;
  truth.attenuation = {1.0, 0.1, 0.05};
  RenderSamples(scene, truth, &samples);  // the "measurements"

  // The fit.
  const FitData data = BuildFitData(scene, samples, ShadingModel::kBlinnPhong);
  const FitResult result = FitMaterial(data, FitOptions{});
  std::printf("%s\n", result.brief_report.c_str());
  std::printf("shininess %.9g, kd %.9g %.9g %.9g, rmse %.3g\n", result.material.shininess,
              result.material.kd[0], result.material.kd[1], result.material.kd[2], result.rmse);
  std::printf("%s", ExportMtl(result.material, ExportOptions{}).text.c_str());

  const bool recovered = result.IsUsable() &&
                         std::abs(result.material.shininess - truth.shininess) < 1e-6 &&
                         std::abs(result.material.kd[0] - truth.kd[0]) < 1e-8;
  std::printf("%s\n", recovered ? "recovered" : "NOT recovered");
  return recovered ? 0 : 1;
}

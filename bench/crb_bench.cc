// Accuracy is not traded away: over R noisy replicates of one scene the spread of every fitted
// parameter is compared with the Cramér-Rao bound σ²(JᵀJ)⁻¹ at the truth (absolute Gaussian
// noise σ, so least squares is the maximum-likelihood estimate and the bound is attained to
// first order). Prints, per free parameter, the bound's standard deviation, the replicates'
// standard deviation and their ratio; the target is a ratio within 10% of 1 (with R = 200 the
// ratio's own sampling error is about 1/√(2R) = 5%).
//
//   crb_bench [--replicates 200] [--n 20000] [--noise 0.002]
#include <CLI/CLI.hpp>
#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "bench_data.h"
#include "parameter_plan.h"
#include "phongfit/core/synth.h"
#include "phongfit/fit/fit.h"
#include "phongfit/fit/fit_data.h"
#include "sample_cost.h"

namespace phongfit::bench {
namespace {

int Main(int argc, char** argv) {
  CLI::App app{"phongfit: replicate spread against the Cramér-Rao bound"};
  int replicates = 200;
  size_t n = 20000;
  double noise = 0.002;
  app.add_option("--replicates", replicates);
  app.add_option("--n", n);
  app.add_option("--noise", noise, "absolute noise σ");
  CLI11_PARSE(app, argc, argv);

  // Three point lights at different distances, so that every parameter is well determined.
  Scene scene;
  scene.ambient = {0.1, 0.1, 0.1};
  for (const glm::dvec4& p :
       {glm::dvec4(2, 3, 4, 1), glm::dvec4(-1.5, 0.5, 1.8, 1), glm::dvec4(0, -6, 9, 1)}) {
    Light light;
    light.position = p;
    scene.lights.push_back(light);
  }
  scene.viewer.position = {0, 0, 5, 1};
  scene.sphere = SphereGeometry{};
  const Material truth = BenchMaterial();

  SynthOptions synth;
  synth.num_samples = n;
  synth.noise = noise;
  synth.noise_mode = NoiseMode::kAbsolute;
  FitOptions options;
  options.num_threads = 1;

  std::vector<std::vector<double>> fitted;
  std::vector<int> free;
  Eigen::MatrixXd bound;
  for (int r = 0; r < replicates; ++r) {
    synth.seed = 1000 + r;
    const FitData data = BuildFitData(scene, Synthesize(scene, truth, synth), truth.model);
    const FitResult result = FitMaterial(data, options);
    if (r == 0) {
      // The bound at the truth over the parameters the fit frees (the same in every replicate).
      free = PlanParameters(data, options).FreeIndices();
      NormalEquations sums;
      const auto theta = MaterialToTheta(truth);
      Accumulate(data, theta.data(), nullptr, true, 1, &sums);
      Eigen::MatrixXd jtj(free.size(), free.size());
      for (size_t a = 0; a < free.size(); ++a) {
        for (size_t b = 0; b < free.size(); ++b) jtj(a, b) = sums.jtj[free[a]][free[b]];
      }
      bound = noise * noise * jtj.inverse();
    }
    const auto theta = MaterialToTheta(result.material);
    std::vector<double> row;
    for (int index : free) row.push_back(theta[index]);
    fitted.push_back(row);
  }
  std::printf("parameter,crb_sd,replicate_sd,ratio,replicate_mean_minus_truth\n");
  const auto truth_theta = MaterialToTheta(truth);
  double worst = 0.0;
  for (size_t k = 0; k < free.size(); ++k) {
    double mean = 0.0;
    for (const auto& row : fitted) mean += row[k] / fitted.size();
    double var = 0.0;
    for (const auto& row : fitted) var += (row[k] - mean) * (row[k] - mean) / (fitted.size() - 1);
    const double crb = std::sqrt(bound(k, k)), sd = std::sqrt(var);
    worst = std::max(worst, std::abs(sd / crb - 1.0));
    const std::string name = free[k] == kLogShininess ? "log_shininess" : ParameterName(free[k]);
    std::printf("%s,%.6g,%.6g,%.4f,%.3g\n", name.c_str(), crb, sd, sd / crb,
                mean - truth_theta[free[k]]);
  }
  std::printf("# %d replicates of %zu samples; largest |ratio - 1| = %.3f\n", replicates, n, worst);
  return 0;
}

}  // namespace
}  // namespace phongfit::bench

int main(int argc, char** argv) { return phongfit::bench::Main(argc, argv); }

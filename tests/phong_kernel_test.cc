#include "phong_kernel.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>

namespace phongfit {
namespace {

// The skipped exp returns what std::exp returns: exactly +0 below the threshold (checked on the
// 10^6 doubles just below it and at spaced points further down), the same bits around it, and
// the threshold lies below the last argument whose exp is not 0 (ln 2^-1075, where the result
// rounds to the smallest subnormal).
TEST(PhongKernelTest, ExpOrUnderflowSkipsOnlyExactZeros) {
  EXPECT_EQ(std::exp(kExpUnderflowArgument), 0.0);
  EXPECT_GT(std::exp(-745.13), 0.0);  // the smallest subnormal: not skipped
  double x = kExpUnderflowArgument;
  for (int k = 0; k < 1000000; ++k) {
    x = std::nextafter(x, -INFINITY);
    ASSERT_EQ(std::exp(x), 0.0) << x;
  }
  for (double y = -746.0; y > -1e6; y *= 1.001) ASSERT_EQ(std::exp(y), 0.0) << y;
  EXPECT_EQ(std::exp(-INFINITY), 0.0);
  // ExpOrUnderflow against std::exp over arguments from far below to above the threshold, bit for
  // bit (also the sign of the derivative's zero, spec_pow·log_spec·s = −0 in both).
  for (double log_spec : {-1e-3, -0.5, -2.0, -HUGE_VAL}) {
    for (double s = 1e-2; s < 1e7; s *= 1.01) {
      const double skipped = ExpOrUnderflow(s * log_spec), reference = std::exp(s * log_spec);
      ASSERT_EQ(std::signbit(skipped), std::signbit(reference));
      ASSERT_EQ(skipped, reference) << s << " " << log_spec;
    }
  }
  EXPECT_TRUE(std::isnan(ExpOrUnderflow(NAN)));
}

// The analytic partials used by the fit agree with autodiff of the templated equation.
TEST(PhongKernelTest, AnalyticPartialsMatchAutodiff) {
  using Jet = ceres::Jet<double, kNumParameters>;
  const SampleLighting lighting{{0.1, 0.2, 0.3}, {0.9, 0.8, 0.7}, {1.0, 0.6, 0.5}};
  const double thetas[][kNumParameters] = {
      {0.2, 0.1, 0.3, 0.5, 0.6, 0.4, 0.3, 0.2, 0.1, std::log(40.0), 1.0, 0.1, 0.05},
      {0.0, 0.0, 0.0, 1.5, 0.6, 0.0, 3.0, 0.2, 0.0, std::log(1e4), 0.5, 0.0, 0.3},
      {0.2, 0.1, 0.3, 0.5, 0.6, 0.4, 0.3, 0.2, 0.1, std::log(1.0), 2.0, 1.0, 0.0},
  };
  const double spec_bases[] = {0.0, 0.3, 0.999, 1.0};
  for (const auto& theta : thetas) {
    for (double spec_base : spec_bases) {
      for (bool directional : {false, true}) {
        SampleGeometry g;
        g.n_dot_l = 0.7;
        g.spec_base = spec_base;
        g.distance = 2.5;
        g.directional = directional;
        Jet jet_theta[kNumParameters];
        for (int k = 0; k < kNumParameters; ++k) jet_theta[k] = Jet(theta[k], k);
        Jet jet_rgb[3];
        ShadeRgb(jet_theta, g, lighting, jet_rgb);

        double rgb[3];
        ChannelPartials partials[3];
        ShadeRgbWithPartials(theta, std::exp(theta[kLogShininess]), g.n_dot_l, g.spec_base,
                             spec_base > 0 ? std::log(spec_base) : 0.0, g.distance, directional,
                             lighting, rgb, partials);
        for (int c = 0; c < 3; ++c) {
          EXPECT_NEAR(rgb[c], jet_rgb[c].a, 1e-14);
          const int index[7] = {kKa + c,      kKd + c,    kKs + c,      kLogShininess,
                                kAttConstant, kAttLinear, kAttQuadratic};
          double sum_abs = 0.0;
          for (int k = 0; k < 7; ++k) {
            EXPECT_NEAR(partials[c].d[k], jet_rgb[c].v[index[k]], 1e-12)
                << "channel " << c << " parameter " << index[k] << " spec " << spec_base;
            sum_abs += std::abs(jet_rgb[c].v[index[k]]);
          }
          // Every other partial is zero: a channel depends on 7 parameters only.
          double total_abs = 0.0;
          for (int k = 0; k < kNumParameters; ++k) total_abs += std::abs(jet_rgb[c].v[k]);
          EXPECT_NEAR(sum_abs, total_abs, 1e-15);
        }
      }
    }
  }
}

// The colour-free factorisation the fit sums with: value and partials of every channel are the
// coefficients times φ, for point and directional lights.
TEST(PhongKernelTest, BasisFactorisationMatchesPartials) {
  const SampleLighting lighting{{0.1, 0.2, 0.3}, {0.9, 0.8, 0.7}, {1.0, 0.6, 0.5}};
  const double theta[kNumParameters] = {0.2, 0.1, 0.3, 0.5, 0.6, 0.4, 0.3, 0.2, 0.1, std::log(40.0),
                                        1.0, 0.1, 0.05};
  for (bool directional : {false, true}) {
    for (double spec_base : {0.0, 0.4, 0.99}) {
      const double n_dot_l = 0.7, distance = 2.5;
      const double log_spec = spec_base > 0 ? std::log(spec_base) : 0.0;
      double rgb[3];
      ChannelPartials partials[3];
      ShadeRgbWithPartials(theta, 40.0, n_dot_l, spec_base, log_spec, distance, directional,
                           lighting, rgb, partials);
      const double f =
          directional ? 1.0 : 1.0 / (1.0 + 0.1 * distance + 0.05 * distance * distance);
      double phi[kNumBasis];
      ColourFreeBasis(40.0, n_dot_l, spec_base, log_spec, distance, f, phi);
      BasisCoefficients coefficients;
      ComputeBasisCoefficients(theta, lighting, directional, &coefficients);
      for (int c = 0; c < 3; ++c) {
        double value = 0.0;
        for (int j = 0; j < 3; ++j) value += coefficients.value[c][j] * phi[j];
        EXPECT_NEAR(value, rgb[c], 1e-15);
        for (int k = 0; k < 7; ++k) {
          double partial = 0.0;
          for (int j = 0; j < kNumBasis; ++j) partial += coefficients.partial[c][k][j] * phi[j];
          EXPECT_NEAR(partial, partials[c].d[k], 1e-15) << "channel " << c << " partial " << k;
        }
      }
    }
  }
}

}  // namespace
}  // namespace phongfit

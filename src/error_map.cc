#include "phongfit/image/error_map.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

namespace phongfit {

namespace {

// The q-quantile of `values` (0 for none).
double Quantile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  auto it = values.begin() + static_cast<ptrdiff_t>(q * (values.size() - 1));
  std::nth_element(values.begin(), it, values.end());
  return *it;
}

cv::Vec3b ToByte(double r, double g, double b) {
  auto byte = [](double v) {
    return static_cast<uint8_t>(
        std::lround(255.0 * std::clamp(std::isfinite(v) ? v : 0.0, 0.0, 1.0)));
  };
  return cv::Vec3b(byte(r), byte(g), byte(b));
}

// Blue (−1) → white (0) → red (+1), ColorBrewer's RdBu ends, in display space.
cv::Vec3b Diverging(double t) {
  t = std::clamp(t, -1.0, 1.0);
  const double blue[3] = {0.13, 0.40, 0.67}, red[3] = {0.70, 0.09, 0.17};
  const double* end = t < 0.0 ? blue : red;
  const double a = std::abs(t);
  return ToByte(1.0 + a * (end[0] - 1.0), 1.0 + a * (end[1] - 1.0), 1.0 + a * (end[2] - 1.0));
}

std::string Label(double v) {
  char text[32];
  std::snprintf(text, sizeof(text), "%+.3g", v);
  return text;
}

// The per-pixel error (the mean over channels of fit − input, relative where asked) of the used
// pixels, and the scales the picture shows it at (out->error_range, out->exposure).
std::vector<double> PixelErrors(const ImageRgb& observed, const ImageRgb& predicted,
                                const std::vector<uint8_t>& status,
                                const ComparisonOptions& options, Comparison* out) {
  const size_t n = observed.NumPixels();
  std::vector<double> error(n, 0.0), abs_error, brightest;
  for (size_t i = 0; i < n; ++i) {
    if (status[i] != kPixelUsed) continue;
    const float* o = observed.Pixel(i);
    const float* p = predicted.Pixel(i);
    double e = ((p[0] - o[0]) + (p[1] - o[1]) + (p[2] - o[2])) / 3.0;
    if (options.relative) {
      const double mean = (o[0] + o[1] + o[2]) / 3.0;
      // A black input has no relative error to show: its pixel reads 0 (white).
      e = mean > 0.0 ? e / mean : 0.0;
    }
    error[i] = e;
    abs_error.push_back(std::abs(e));
    brightest.push_back(std::max({o[0], o[1], o[2]}));
  }
  out->error_range = options.error_range > 0.0 ? options.error_range : Quantile(abs_error, 0.99);
  // A perfect fit has range 0; any positive range then shows it as white.
  if (!(out->error_range > 0.0)) out->error_range = 1e-12;
  out->exposure = options.exposure > 0.0 ? options.exposure : Quantile(brightest, 0.995);
  if (!(out->exposure > 0.0)) out->exposure = 1.0;  // nothing lit: show values as they are
  return error;
}

// Where the picture's parts are. Small images are magnified (nearest neighbour) so the labels
// stay legible.
struct Layout {
  explicit Layout(int w, int h)
      : zoom(std::max(1, 256 / std::max(1, h))), pw(w * zoom), ph(h * zoom) {}
  int zoom, pw, ph;
  static constexpr int kGap = 4, kHeader = 18, kBar = 14, kLabels = 64;
  int x_input() const { return 0; }
  int x_fit() const { return pw + kGap; }
  int x_error() const { return 2 * (pw + kGap); }
  int x_bar() const { return 3 * (pw + kGap); }
  int width() const { return 3 * pw + 3 * kGap + kBar + kLabels; }
  int height() const { return kHeader + ph; }
};

// The three panels: the input, the fit, the error on the diverging scale (grey: excluded).
void DrawPanels(const ImageRgb& observed, const ImageRgb& predicted,
                const std::vector<uint8_t>& status, const std::vector<double>& error,
                const Comparison& scales, const Layout& layout, cv::Mat* canvas) {
  auto display = [&](const float* v) {
    return ToByte(LinearToSrgb(std::clamp(v[0] / scales.exposure, 0.0, 1.0)),
                  LinearToSrgb(std::clamp(v[1] / scales.exposure, 0.0, 1.0)),
                  LinearToSrgb(std::clamp(v[2] / scales.exposure, 0.0, 1.0)));
  };
  for (int row = 0; row < layout.ph; ++row) {
    for (int col = 0; col < layout.pw; ++col) {
      const size_t i = static_cast<size_t>(row / layout.zoom) * observed.width + col / layout.zoom;
      cv::Vec3b* line = canvas->ptr<cv::Vec3b>(Layout::kHeader + row);
      line[layout.x_input() + col] = display(observed.Pixel(i));
      if (status[i] != kPixelUnused) line[layout.x_fit() + col] = display(predicted.Pixel(i));
      if (status[i] == kPixelUsed) {
        line[layout.x_error() + col] = Diverging(error[i] / scales.error_range);
      } else if (status[i] == kPixelExcluded) {
        line[layout.x_error() + col] = cv::Vec3b(128, 128, 128);
      }
    }
  }
}

// The colour scale (+range at the top, −range at the bottom) and the labels.
void DrawScaleAndLabels(const ComparisonOptions& options, double error_range, const Layout& layout,
                        cv::Mat* canvas) {
  const int header = Layout::kHeader, ph = layout.ph, x_bar = layout.x_bar();
  for (int row = 0; row < ph; ++row) {
    const double t = 1.0 - 2.0 * row / std::max(1, ph - 1);
    for (int col = 0; col < Layout::kBar; ++col) {
      canvas->at<cv::Vec3b>(header + row, x_bar + col) = Diverging(t);
    }
  }
  const cv::Scalar white(255, 255, 255);
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  const double font_scale = 0.4;
  auto text = [&](const std::string& label, int x, int y) {
    cv::putText(*canvas, label, {x, y}, font, font_scale, white, 1, cv::LINE_AA);
  };
  text("input", layout.x_input() + 2, 13);
  text("fit", layout.x_fit() + 2, 13);
  text(options.relative ? "(fit-input)/input" : "fit-input", layout.x_error() + 2, 13);
  const int x_label = x_bar + Layout::kBar + 3;
  text(Label(error_range), x_label, header + 10);
  text("0", x_label, header + ph / 2 + 4);
  text(Label(-error_range), x_label, header + ph - 2);
}

}  // namespace

Comparison ComposeComparison(const ImageRgb& observed, const ImageRgb& predicted,
                             const std::vector<uint8_t>& status, const ComparisonOptions& options) {
  Comparison out;
  const std::vector<double> error = PixelErrors(observed, predicted, status, options, &out);
  const Layout layout(observed.width, observed.height);
  const int width = layout.width(), height = layout.height();
  cv::Mat canvas(height, width, CV_8UC3, cv::Scalar(0, 0, 0));
  DrawPanels(observed, predicted, status, error, out, layout, &canvas);
  DrawScaleAndLabels(options, out.error_range, layout, &canvas);

  out.image.Resize(width, height);
  out.image.bits = 8;
  for (int row = 0; row < height; ++row) {
    for (int col = 0; col < width; ++col) {
      const cv::Vec3b v = canvas.at<cv::Vec3b>(row, col);
      float* p = out.image.Pixel(static_cast<size_t>(row) * width + col);
      for (int c = 0; c < 3; ++c) p[c] = v[c] / 255.0f;
    }
  }
  return out;
}

}  // namespace phongfit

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

// The labels' font: OpenCV's Hershey simplex (ASCII only: "-" for the minus sign).
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kFontScale = 0.4;

int TextWidth(const std::string& text) {
  int baseline = 0;
  return cv::getTextSize(text, kFont, kFontScale, 1, &baseline).width;
}

// What the picture says: the view it shows (the title), the panels' names, the scale's ends and
// what the error is, in which units (the caption).
struct Labels {
  std::string title, input = "input", fit = "fit", error, top, zero = "0", bottom, caption;
};

Labels MakeLabels(const ComparisonOptions& options, double error_range) {
  Labels labels;
  labels.title = options.title;
  labels.error = options.relative ? "(fit - input) / input" : "fit - input";
  labels.top = Label(error_range);
  labels.bottom = Label(-error_range);
  labels.caption = options.relative
                       ? "error: mean of R, G, B over the input's mean (relative, no unit)"
                       : "error: mean of R, G, B, in the observed values' units";
  labels.caption += "; grey: excluded, black: no geometry";
  return labels;
}

// Where the picture's parts are. Small images are magnified (nearest neighbour) so the labels
// stay legible; the scale's labels get the width of the widest, and the picture is widened
// where the title or the caption would not fit, so that no text is cut off.
struct Layout {
  Layout(int w, int h, const Labels& labels)
      : zoom(std::max(1, 256 / std::max(1, h))), pw(w * zoom), ph(h * zoom) {
    labels_width =
        std::max({TextWidth(labels.top), TextWidth(labels.zero), TextWidth(labels.bottom)}) + 6;
    total_width = std::max({3 * pw + 3 * kGap + kBar + labels_width, TextWidth(labels.title) + 4,
                            TextWidth(labels.caption) + 4});
  }
  int zoom, pw, ph, labels_width = 0, total_width = 0;
  // Rows: the title, the panels' names, the panels, the caption.
  static constexpr int kGap = 4, kTitle = 16, kNames = 16, kCaption = 18, kBar = 14;
  static constexpr int kHeader = kTitle + kNames;
  int x_input() const { return 0; }
  int x_fit() const { return pw + kGap; }
  int x_error() const { return 2 * (pw + kGap); }
  int x_bar() const { return 3 * (pw + kGap); }
  int width() const { return total_width; }
  int height() const { return kHeader + ph + kCaption; }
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

// The colour scale (+range at the top, −range at the bottom) and the labels, each inside the
// picture: a label's baseline sits at least a descender's height above the row below it.
void DrawScaleAndLabels(const Labels& labels, const Layout& layout, cv::Mat* canvas) {
  const int header = Layout::kHeader, ph = layout.ph, x_bar = layout.x_bar();
  for (int row = 0; row < ph; ++row) {
    const double t = 1.0 - 2.0 * row / std::max(1, ph - 1);
    for (int col = 0; col < Layout::kBar; ++col) {
      canvas->at<cv::Vec3b>(header + row, x_bar + col) = Diverging(t);
    }
  }
  const cv::Scalar white(255, 255, 255);
  auto text = [&](const std::string& label, int x, int y) {
    cv::putText(*canvas, label, {x, y}, kFont, kFontScale, white, 1, cv::LINE_AA);
  };
  text(labels.title, 2, Layout::kTitle - 4);
  text(labels.input, layout.x_input() + 2, header - 4);
  text(labels.fit, layout.x_fit() + 2, header - 4);
  text(labels.error, layout.x_error() + 2, header - 4);
  const int x_label = x_bar + Layout::kBar + 3;
  text(labels.top, x_label, header + 10);
  text(labels.zero, x_label, header + ph / 2 + 4);
  text(labels.bottom, x_label, header + ph - 4);
  text(labels.caption, 2, header + ph + Layout::kCaption - 7);  // room for descenders
}

}  // namespace

Comparison ComposeComparison(const ImageRgb& observed, const ImageRgb& predicted,
                             const std::vector<uint8_t>& status, const ComparisonOptions& options) {
  Comparison out;
  const std::vector<double> error = PixelErrors(observed, predicted, status, options, &out);
  const Labels labels = MakeLabels(options, out.error_range);
  const Layout layout(observed.width, observed.height, labels);
  const int width = layout.width(), height = layout.height();
  cv::Mat canvas(height, width, CV_8UC3, cv::Scalar(0, 0, 0));
  DrawPanels(observed, predicted, status, error, out, layout, &canvas);
  DrawScaleAndLabels(labels, layout, &canvas);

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

void DrawLabel(const std::string& text, int x, int baseline, ImageRgb* image) {
  // The float pixels in place: putText draws into any depth.
  cv::Mat mat(image->height, image->width, CV_32FC3, image->rgb.data());
  cv::putText(mat, text, {x, baseline}, kFont, kFontScale, cv::Scalar(1.0, 1.0, 1.0), 1,
              cv::LINE_AA);
}

int LabelWidth(const std::string& text) { return TextWidth(text); }

}  // namespace phongfit

// Raster line plots (learning curves with seed bands) drawn with a built-in bitmap font, so a
// PNG needs nothing beyond the standard library.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <utility>
#include <vector>

#include "hyperx/core/error.hpp"
#include "hyperx/viz/png.hpp"

namespace hyperx::viz {

/// Series colours, cycled; the first six match the SVG scenes' episode colours.
inline Rgb palette(std::size_t i) {
  static constexpr std::array<Rgb, 8> colours{{{0x1f, 0x5f, 0xd6},
                                               {0xe0, 0x66, 0x1b},
                                               {0x2a, 0x9d, 0x3a},
                                               {0xb8, 0x32, 0x9a},
                                               {0x7a, 0x52, 0x30},
                                               {0x55, 0x55, 0x55},
                                               {0xd6, 0x27, 0x28},
                                               {0x17, 0xa2, 0xb8}}};
  return colours[i % colours.size()];
}

// ---- text ---------------------------------------------------------------------------------

namespace plot_detail {

/// Printable ASCII (32..126) in 5x8 cells: 8 rows of 5 bits, top row in the highest bits.
/// Capitals and digits use rows 0-6; row 7 holds descenders.
inline constexpr std::array<std::uint64_t, 95> font5x8{
    0x0000000000, 0x2108420080, 0x5294000000, 0x52BEAFA940, 0x23E8E2F880, 0xC644444C60,
    0x64A88AC9A0, 0x2110000000, 0x1110841040, 0x4104211100, 0x012AEA9000, 0x0109F21000,
    0x00000018C4, 0x0001F00000, 0x0000003180, 0x0884442200, 0x74675CC5C0, 0x23084211C0,
    0x74422223E0, 0xF88820C5C0, 0x11952F8840, 0xFC3C10C5C0, 0x3221E8C5C0, 0xF844442100,
    0x7462E8C5C0, 0x7462F08980, 0x0318063000, 0x0318063080, 0x1111041040, 0x003E0F8000,
    0x4104111100, 0x7442220080, 0x7442DAD5C0, 0x7463F8C620, 0xF463E8C7C0, 0x74610845C0,
    0xE4A318CB80, 0xFC21E843E0, 0xFC21E84200, 0x746178C5E0, 0x8C63F8C620, 0x71084211C0,
    0x3884214980, 0x8CA98A4A20, 0x84210843E0, 0x8EEB58C620, 0x8C7359C620, 0x746318C5C0,
    0xF463E84200, 0x74631AC9A0, 0xF463EA4A20, 0x7C20E087C0, 0xF908421080, 0x8C6318C5C0,
    0x8C6318A880, 0x8C635AD540, 0x8C54454620, 0x8C54421080, 0xF8444443E0, 0x72108421C0,
    0x8210410820, 0x70842109C0, 0x22A2000000, 0x000000001F, 0x4100000000, 0x001C17C5E0,
    0x843D18C7C0, 0x001D0845C0, 0x085F18C5E0, 0x001D1FC1C0, 0x3251C42100, 0x001F18BC2E,
    0x842D98C620, 0x20184211C0, 0x100C210A4C, 0x84254C5240, 0x61084211C0, 0x00355AD6A0,
    0x002D98C620, 0x001D18C5C0, 0x003D18FA10, 0x001F18BC21, 0x002D984200, 0x001F0707C0,
    0x42388424C0, 0x002318CDA0, 0x002318A880, 0x00231AD540, 0x0022A22A20, 0x002318BC2E,
    0x003E2223E0, 0x1108821040, 0x2108421080, 0x4108221100, 0x0011510000};

}  // namespace plot_detail

/// Width in pixels of `text` drawn at `scale` (6 px advance per glyph at scale 1).
inline int text_width(std::string_view text, int scale = 1) {
  return text.empty() ? 0 : static_cast<int>(text.size()) * 6 * scale - scale;
}

/// Draws `text` with its top-left corner at (x, y); the cell is 8 * scale pixels tall. With
/// `vertical` it is turned 90 degrees anticlockwise (reads bottom to top, for a y-axis label)
/// and (x, y) is the top-left of the turned box. Characters outside printable ASCII show as '?'.
inline void draw_text(Image& image, int x, int y, std::string_view text, Rgb colour, int scale = 1,
                      bool vertical = false) {
  const int w = text_width(text, scale);
  for (std::size_t i = 0; i < text.size(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    const std::uint64_t glyph = plot_detail::font5x8[(c >= 32 && c < 127 ? c : '?') - 32];
    for (int row = 0; row < 8; ++row)
      for (int col = 0; col < 5; ++col) {
        if (!((glyph >> ((7 - row) * 5 + 4 - col)) & 1)) continue;
        const int u = static_cast<int>(i) * 6 * scale + col * scale, v = row * scale;
        for (int dy = 0; dy < scale; ++dy)
          for (int dx = 0; dx < scale; ++dx)
            if (vertical)
              image.set(x + v + dy, y + w - 1 - (u + dx), colour);
            else
              image.set(x + u + dx, y + v + dy, colour);
      }
  }
}

// ---- axes ---------------------------------------------------------------------------------

namespace plot_detail {

struct Ticks {
  double step = 1;
  std::vector<double> values;
};

/// About `target` round ticks (1, 2 or 5 times a power of ten apart) inside [lo, hi].
inline Ticks nice_ticks(double lo, double hi, int target = 5) {
  Ticks t;
  const double raw = (hi - lo) / std::max(target - 1, 1);
  if (!(raw > 0) || !std::isfinite(raw)) return t;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / p;
  t.step = (f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10) * p;
  const double first = std::ceil(lo / t.step - 1e-9);
  for (int k = 0; k < 50; ++k) {
    double v = (first + k) * t.step;
    if (v > hi + t.step * 1e-9) break;
    if (std::abs(v) < t.step * 1e-9) v = 0;  // no "-0" or 1e-17 from rounding
    t.values.push_back(v);
  }
  return t;
}

/// "1e-05" / "2e+15" -> "1e-5" / "2e15".
inline std::string tidy_exponent(std::string s) {
  const auto e = s.find('e');
  if (e == std::string::npos) return s;
  std::string mantissa = s.substr(0, e), exponent = s.substr(e + 1);
  const bool negative = !exponent.empty() && exponent[0] == '-';
  exponent.erase(0, exponent.find_first_not_of("+-0"));
  return mantissa + "e" + (negative ? "-" : "") + (exponent.empty() ? "0" : exponent);
}

/// A compact label for tick `v` on an axis with tick spacing `step`: 0.25, -1.5, 200k, 1.5M.
inline std::string tick_label(double v, double step) {
  if (!std::isfinite(v)) return "?";
  if (std::abs(v) < step * 1e-6) return "0";
  char buf[64];
  const double a = std::abs(v);
  if (a >= 1e15 || a < 1e-4) {  // beyond the suffixes: scientific, as many digits as the step
    const int digits = std::clamp(
        static_cast<int>(std::floor(std::log10(a)) - std::floor(std::log10(step))) + 1, 1, 6);
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
    return tidy_exponent(buf);
  }
  double unit = 1;
  const char* suffix = "";
  if (step >= 1000) {  // every tick is a multiple of 1000: frame counts read 200k, 1.5M, 2B
    unit = a >= 1e9 ? 1e9 : a >= 1e6 ? 1e6 : 1e3;
    suffix = a >= 1e9 ? "B" : a >= 1e6 ? "M" : "k";
  }
  int decimals = 0;  // as many as the step needs: 0.2 -> 1, 0.25 -> 2
  for (double q = step / unit; decimals < 6 && std::abs(q - std::round(q)) > 1e-6 * q; q *= 10)
    ++decimals;
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v / unit);
  std::string s = buf;
  if (s.find('.') != std::string::npos) {  // 1.0M -> 1M
    s.erase(s.find_last_not_of('0') + 1);
    if (s.back() == '.') s.pop_back();
  }
  return s + suffix;
}

/// Range of the finite values in `[lo, hi]` widened to a non-empty interval.
inline std::pair<double, double> padded_range(double lo, double hi, double margin) {
  if (!(lo <= hi)) return {0, 1};  // no finite data
  lo = std::max(lo, -1e300);       // keep hi - lo finite
  hi = std::min(hi, 1e300);
  if (hi == lo) {
    const double pad = lo == 0 ? 1 : std::abs(lo) * 0.1;
    return {lo - pad, hi + pad};
  }
  const double pad = (hi - lo) * margin;
  return {lo - pad, hi + pad};
}

/// A line `width` px wide from (xa, ya) to (xb, yb) in pixel coordinates (centres at +0.5),
/// clipped to [x0, x1) x [y0, y1).
inline void draw_segment(Image& image, double xa, double ya, double xb, double yb, Rgb colour,
                         int width, int x0, int y0, int x1, int y1) {
  if (!std::isfinite(xa) || !std::isfinite(ya) || !std::isfinite(xb) || !std::isfinite(yb)) return;
  const double len = std::max(std::abs(xb - xa), std::abs(yb - ya));
  const int n = static_cast<int>(std::min(std::ceil(len * 2), 100000.0)) + 1;
  for (int i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    const int px = static_cast<int>(std::floor(xa + t * (xb - xa) - width / 2.0 + 0.5));
    const int py = static_cast<int>(std::floor(ya + t * (yb - ya) - width / 2.0 + 0.5));
    for (int dy = 0; dy < width; ++dy)
      for (int dx = 0; dx < width; ++dx) {
        const int x = px + dx, y = py + dy;
        if (x >= x0 && x < x1 && y >= y0 && y < y1) image.set(x, y, colour);
      }
  }
}

}  // namespace plot_detail

// ---- the plot -----------------------------------------------------------------------------

/// One curve. Non-finite x or y values are skipped and break the line; `lower`/`upper` are
/// either both empty (no band) or as long as `x`, and fill a translucent band between them.
struct Series {
  std::string name;
  std::optional<Rgb> colour;  // unset: palette(index of the series)
  std::vector<double> x, y;
  std::vector<double> lower, upper;
};

enum class Band { none, min_max, mean_std };

/// The mean over seeds at each x, ignoring non-finite entries, with a band of min..max or
/// mean +- one (population) standard deviation; `runs` holds one y vector per seed, each as
/// long as `x`.
inline Series over_seeds(std::string name, std::vector<double> x,
                         const std::vector<std::vector<double>>& runs, Band band = Band::mean_std) {
  Series s{std::move(name), std::nullopt, std::move(x), {}, {}, {}};
  const std::size_t n = s.x.size();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t r = 0; r < runs.size(); ++r)
    detail::require(runs[r].size() == n, "over_seeds(\"", s.name, "\"): run ", r, " has ",
                    runs[r].size(), " values, expected ", n, " (one per x)");
  s.y.assign(n, nan);
  if (band != Band::none) s.lower.assign(n, nan), s.upper.assign(n, nan);
  for (std::size_t i = 0; i < n; ++i) {
    double sum = 0, lo = std::numeric_limits<double>::infinity(), hi = -lo;
    int count = 0;
    for (const auto& run : runs)
      if (std::isfinite(run[i])) {
        sum += run[i];
        lo = std::min(lo, run[i]);
        hi = std::max(hi, run[i]);
        ++count;
      }
    if (count == 0) continue;
    const double mean = sum / count;
    double sq = 0;  // second pass: no cancellation for returns far from zero
    for (const auto& run : runs)
      if (std::isfinite(run[i])) sq += (run[i] - mean) * (run[i] - mean);
    const double sd = std::sqrt(sq / count);
    s.y[i] = mean;
    if (band == Band::min_max) s.lower[i] = lo, s.upper[i] = hi;
    if (band == Band::mean_std) s.lower[i] = mean - sd, s.upper[i] = mean + sd;
  }
  return s;
}

/// Pixel rectangle [x0, x1) x [y0, y1).
struct Rect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

/// A line plot with axes, round ticks, grid, legend and optional bands, rendered to an Image.
struct LinePlot {
  std::string title, x_label, y_label;
  std::vector<Series> series;

  /// Adds a series coloured from the palette.
  LinePlot& add(std::string name, std::vector<double> x, std::vector<double> y) {
    series.push_back({std::move(name), std::nullopt, std::move(x), std::move(y), {}, {}});
    return *this;
  }
  LinePlot& add(Series s) {
    series.push_back(std::move(s));
    return *this;
  }

  /// Where the data is drawn for a picture of this size.
  [[nodiscard]] Rect plot_area(int width = 800, int height = 500) const {
    return frame(width, height).area;
  }

  [[nodiscard]] Image render(int width = 800, int height = 500) const {
    const Frame f = frame(width, height);
    const Rect& a = f.area;
    const Rgb ink{40, 40, 40}, grid{232, 232, 232}, white{255, 255, 255};
    Image img(width, height, white);
    auto px = [&](double v) { return a.x0 + 0.5 + (v - f.x0) / (f.x1 - f.x0) * (a.x1 - a.x0 - 1); };
    auto py = [&](double v) { return a.y1 - 0.5 - (v - f.y0) / (f.y1 - f.y0) * (a.y1 - a.y0 - 1); };

    for (double t : f.xt.values) img.fill_rect(pixel(px(t)), a.y0, pixel(px(t)) + 1, a.y1, grid);
    for (double t : f.yt.values) img.fill_rect(a.x0, pixel(py(t)), a.x1, pixel(py(t)) + 1, grid);
    const Image background = img;

    for (std::size_t k = 0; k < series.size(); ++k) draw_band(img, series[k], colour(k), a, px, py);
    for (std::size_t k = 0; k < series.size(); ++k) draw_line(img, series[k], colour(k), a, px, py);
    draw_legend(img, background, f);

    // Frame, ticks and labels go on top so curves at the edges do not hide them.
    img.fill_rect(a.x0 - 1, a.y0 - 1, a.x1 + 1, a.y0, ink);
    img.fill_rect(a.x0 - 1, a.y1, a.x1 + 1, a.y1 + 1, ink);
    img.fill_rect(a.x0 - 1, a.y0 - 1, a.x0, a.y1 + 1, ink);
    img.fill_rect(a.x1, a.y0 - 1, a.x1 + 1, a.y1 + 1, ink);
    const int s = f.scale;
    for (double t : f.xt.values) {
      const int x = pixel(px(t));
      img.fill_rect(x, a.y1 + 1, x + 1, a.y1 + 5, ink);
      const std::string label = plot_detail::tick_label(t, f.xt.step);
      draw_text(img, x - text_width(label, s) / 2, a.y1 + 8, label, ink, s);
    }
    for (double t : f.yt.values) {
      const int y = pixel(py(t));
      img.fill_rect(a.x0 - 5, y, a.x0 - 1, y + 1, ink);
      const std::string label = plot_detail::tick_label(t, f.yt.step);
      draw_text(img, a.x0 - 8 - text_width(label, s), y - 7 * s / 2, label, ink, s);
    }
    if (!x_label.empty())
      draw_text(img, (a.x0 + a.x1 - text_width(x_label, s)) / 2, a.y1 + 16 + 8 * s, x_label, ink,
                s);
    if (!y_label.empty())
      draw_text(img, 8, (a.y0 + a.y1 - text_width(y_label, s)) / 2, y_label, ink, s, true);
    if (!title.empty())
      draw_text(img, (a.x0 + a.x1 - text_width(title, 2 * s)) / 2, 10, title, {0, 0, 0}, 2 * s);
    return img;
  }

  void save(const std::string& path, int width = 800, int height = 500) const {
    write_png(render(width, height), path);
  }

 private:
  struct Frame {
    Rect area;
    double x0, x1, y0, y1;  // data range shown
    plot_detail::Ticks xt, yt;
    int scale;  // text scale
  };

  static int pixel(double p) { return static_cast<int>(std::floor(p)); }

  [[nodiscard]] Rgb colour(std::size_t k) const { return series[k].colour.value_or(palette(k)); }

  [[nodiscard]] Frame frame(int width, int height) const {
    detail::require(width >= 160 && height >= 120,
                    "LinePlot: expected at least 160x120 pixels, got ", width, "x", height);
    const double inf = std::numeric_limits<double>::infinity();
    double xlo = inf, xhi = -inf, ylo = inf, yhi = -inf;
    for (std::size_t k = 0; k < series.size(); ++k) {
      const Series& s = series[k];
      detail::require(s.y.size() == s.x.size(), "LinePlot: series ", k, " \"", s.name, "\" has ",
                      s.x.size(), " x values but ", s.y.size(), " y values");
      detail::require((s.lower.empty() && s.upper.empty()) ||
                          (s.lower.size() == s.x.size() && s.upper.size() == s.x.size()),
                      "LinePlot: series ", k, " \"", s.name, "\": lower/upper must be empty or ",
                      s.x.size(), " long, got ", s.lower.size(), " and ", s.upper.size());
      for (std::size_t i = 0; i < s.x.size(); ++i) {
        if (!std::isfinite(s.x[i])) continue;
        bool any = false;
        for (const auto* v : {&s.y, &s.lower, &s.upper})
          if (i < v->size() && std::isfinite((*v)[i])) {
            ylo = std::min(ylo, (*v)[i]);
            yhi = std::max(yhi, (*v)[i]);
            any = true;
          }
        if (any) xlo = std::min(xlo, s.x[i]), xhi = std::max(xhi, s.x[i]);
      }
    }
    Frame f{};
    std::tie(f.x0, f.x1) = plot_detail::padded_range(xlo, xhi, 0.0);
    std::tie(f.y0, f.y1) = plot_detail::padded_range(ylo, yhi, 0.05);
    f.xt = plot_detail::nice_ticks(f.x0, f.x1);
    f.yt = plot_detail::nice_ticks(f.y0, f.y1);
    f.scale = std::max(1, std::min(width / 800, height / 500));
    const int s = f.scale;

    int ytick_w = 0;
    for (double t : f.yt.values)
      ytick_w = std::max(ytick_w, text_width(plot_detail::tick_label(t, f.yt.step), s));
    const int last_x = f.xt.values.empty()
                           ? 0
                           : text_width(plot_detail::tick_label(f.xt.values.back(), f.xt.step), s);
    f.area.x0 = 10 + (y_label.empty() ? 0 : 8 * s + 8) + ytick_w + 10;
    f.area.x1 = width - std::max(16, last_x / 2 + 6);
    f.area.y0 = title.empty() ? 14 : 10 + 16 * s + 12;
    f.area.y1 = height - (8 + 8 * s + 8 + (x_label.empty() ? 0 : 8 * s + 8));
    // Absurdly long labels must not turn the area inside out.
    f.area.x0 = std::min(f.area.x0, width / 2);
    f.area.x1 = std::max(f.area.x1, f.area.x0 + 16);
    return f;
  }

  template <class Px, class Py>
  static void draw_band(Image& img, const Series& s, Rgb c, const Rect& a, Px px, Py py) {
    if (s.lower.empty()) return;
    auto ok = [&](std::size_t i) {
      return std::isfinite(s.x[i]) && std::isfinite(s.lower[i]) && std::isfinite(s.upper[i]);
    };
    for (std::size_t i = 0; i + 1 < s.x.size(); ++i) {
      if (!ok(i) || !ok(i + 1)) continue;
      double xa = px(s.x[i]), xb = px(s.x[i + 1]);
      double la = py(s.lower[i]), ua = py(s.upper[i]), lb = py(s.lower[i + 1]),
             ub = py(s.upper[i + 1]);
      if (xb < xa) std::swap(xa, xb), std::swap(la, lb), std::swap(ua, ub);
      // Columns whose centre lies in [xa, xb): neighbouring segments do not blend twice.
      const int c0 = std::max(a.x0, pixel(std::ceil(xa - 0.5)));
      const int c1 = std::min(a.x1, pixel(std::ceil(xb - 0.5)));
      for (int col = c0; col < c1; ++col) {
        const double t = xb > xa ? (col + 0.5 - xa) / (xb - xa) : 0;
        const double y_low = la + t * (lb - la), y_up = ua + t * (ub - ua);
        const int r0 = std::max(a.y0, pixel(std::min(y_low, y_up)));
        const int r1 = std::min(a.y1 - 1, pixel(std::max(y_low, y_up)));
        for (int row = r0; row <= r1; ++row) img.blend(col, row, c, 0.22);
      }
    }
  }

  template <class Px, class Py>
  static void draw_line(Image& img, const Series& s, Rgb c, const Rect& a, Px px, Py py) {
    auto ok = [&](std::size_t i) { return std::isfinite(s.x[i]) && std::isfinite(s.y[i]); };
    const std::size_t n = s.x.size();
    for (std::size_t i = 0; i < n; ++i) {
      if (!ok(i)) continue;
      const bool prev = i > 0 && ok(i - 1), next = i + 1 < n && ok(i + 1);
      if (next)
        plot_detail::draw_segment(img, px(s.x[i]), py(s.y[i]), px(s.x[i + 1]), py(s.y[i + 1]), c, 2,
                                  a.x0, a.y0, a.x1, a.y1);
      else if (!prev)  // an isolated point would otherwise be invisible
        plot_detail::draw_segment(img, px(s.x[i]), py(s.y[i]), px(s.x[i]), py(s.y[i]), c, 5, a.x0,
                                  a.y0, a.x1, a.y1);
    }
  }

  /// Puts the legend in the inside corner that covers the fewest drawn data pixels.
  void draw_legend(Image& img, const Image& background, const Frame& f) const {
    const int s = f.scale, line_h = 8 * s + 6;
    int entries = 0, text_w = 0;
    for (const Series& ser : series)
      if (!ser.name.empty()) ++entries, text_w = std::max(text_w, text_width(ser.name, s));
    if (entries == 0) return;
    const int w = 8 + 22 + 6 + text_w + 8, h = entries * line_h + 8;
    const Rect& a = f.area;
    const std::array<std::pair<int, int>, 4> corners{{{a.x0 + 8, a.y0 + 8},
                                                      {a.x1 - 8 - w, a.y0 + 8},
                                                      {a.x1 - 8 - w, a.y1 - 8 - h},
                                                      {a.x0 + 8, a.y1 - 8 - h}}};
    long best = -1;
    std::pair<int, int> at = corners[0];
    for (const auto& [cx, cy] : corners) {
      long covered = 0;
      for (int y = cy; y < cy + h; ++y)
        for (int x = cx; x < cx + w; ++x)
          if (img.contains(x, y) && !(img.get(x, y) == background.get(x, y))) ++covered;
      if (best < 0 || covered < best) best = covered, at = {cx, cy};
    }
    const auto [x, y] = at;
    img.fill_rect(x, y, x + w, y + h, {255, 255, 255}, 0.88);
    const Rgb border{190, 190, 190};
    img.fill_rect(x, y, x + w, y + 1, border);
    img.fill_rect(x, y + h - 1, x + w, y + h, border);
    img.fill_rect(x, y, x + 1, y + h, border);
    img.fill_rect(x + w - 1, y, x + w, y + h, border);
    int row = y + 6;
    for (std::size_t k = 0; k < series.size(); ++k) {
      if (series[k].name.empty()) continue;
      const int mid = row + 7 * s / 2;
      if (!series[k].lower.empty())
        img.fill_rect(x + 8, mid - 3 * s, x + 30, mid + 3 * s + 1, colour(k), 0.22);
      img.fill_rect(x + 8, mid - 1, x + 30, mid + 1, colour(k));
      draw_text(img, x + 36, row, series[k].name, {40, 40, 40}, s);
      row += line_h;
    }
  }
};

/// Renders a learning curve (x: frames, y: return by default) straight to a PNG file.
inline void write_learning_curve(const std::string& path, const std::string& title,
                                 std::vector<Series> series, const std::string& x_label = "frames",
                                 const std::string& y_label = "return", int width = 800,
                                 int height = 500) {
  LinePlot plot{title, x_label, y_label, std::move(series)};
  plot.save(path, width, height);
}

}  // namespace hyperx::viz

// A minimal SVG canvas in world coordinates, for pictures of environments and rollouts.
#pragma once

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "hyperx/core/error.hpp"
#include "hyperx/core/files.hpp"
#include "hyperx/core/types.hpp"

namespace hyperx::viz {

/// Draws in world coordinates [x0, x1] x [y0, y1] (y up) onto a picture `width` pixels wide.
class Svg {
 public:
  Svg(double x0, double x1, double y0, double y1, double width = 600)
      : x0_(x0),
        y1_(y1),
        scale_(width / (x1 - x0)),
        width_(width),
        height_((y1 - y0) * width / (x1 - x0)) {
    detail::require(x1 > x0 && y1 > y0, "Svg: expected x0 < x1 and y0 < y1");
    detail::require(width > 0, "Svg: width must be positive, got ", width);
  }

  /// A circle of world radius r; `fill` "none" for an outline.
  Svg& circle(double x, double y, double r, const std::string& fill,
              const std::string& stroke = "none", double stroke_width = 1, double opacity = 1) {
    out_ << "<circle cx='" << px(x) << "' cy='" << py(y) << "' r='" << r * scale_ << "' fill='"
         << fill << "' stroke='" << stroke << "' stroke-width='" << stroke_width << "' opacity='"
         << opacity << "'/>\n";
    return *this;
  }

  /// An axis-aligned rectangle with corners (x, y) and (x + w, y + h).
  Svg& rect(double x, double y, double w, double h, const std::string& fill,
            const std::string& stroke = "none", double opacity = 1) {
    out_ << "<rect x='" << px(x) << "' y='" << py(y + h) << "' width='" << w * scale_
         << "' height='" << h * scale_ << "' fill='" << fill << "' stroke='" << stroke
         << "' opacity='" << opacity << "'/>\n";
    return *this;
  }

  /// A path through the columns of `points` (2 x n).
  Svg& polyline(const Matrix<double>& points, const std::string& stroke, double stroke_width = 2,
                double opacity = 1, const std::string& dash = "") {
    detail::require(points.rows() == 2, "Svg::polyline: expected 2 x n points, got ", points.rows(),
                    " rows");
    out_ << "<polyline fill='none' stroke='" << stroke << "' stroke-width='" << stroke_width
         << "' opacity='" << opacity << "'"
         << (dash.empty() ? "" : " stroke-dasharray='" + dash + "'")
         << " stroke-linejoin='round' points='";
    for (Index i = 0; i < points.cols(); ++i)
      out_ << px(points(0, i)) << "," << py(points(1, i)) << " ";
    out_ << "'/>\n";
    return *this;
  }

  /// A cross marker of world half-size s.
  Svg& cross(double x, double y, double s, const std::string& stroke, double stroke_width = 3) {
    line(x - s, y - s, x + s, y + s, stroke, stroke_width);
    return line(x - s, y + s, x + s, y - s, stroke, stroke_width);
  }

  Svg& line(double xa, double ya, double xb, double yb, const std::string& stroke,
            double stroke_width = 1) {
    out_ << "<line x1='" << px(xa) << "' y1='" << py(ya) << "' x2='" << px(xb) << "' y2='" << py(yb)
         << "' stroke='" << stroke << "' stroke-width='" << stroke_width << "'/>\n";
    return *this;
  }

  /// Text anchored at world (x, y); size in pixels.
  Svg& text(double x, double y, const std::string& s, double size = 14,
            const std::string& fill = "black") {
    out_ << "<text x='" << px(x) << "' y='" << py(y) << "' font-family='sans-serif' font-size='"
         << size << "' fill='" << fill << "'>" << escape(s) << "</text>\n";
    return *this;
  }

  [[nodiscard]] std::string str() const {
    std::ostringstream doc;
    doc << "<svg xmlns='http://www.w3.org/2000/svg' width='" << width_ << "' height='" << height_
        << "' viewBox='0 0 " << width_ << " " << height_ << "'>\n"
        << "<rect width='100%' height='100%' fill='white'/>\n"
        << out_.str() << "</svg>\n";
    return doc.str();
  }

  /// Writes the picture atomically; throws IoError naming the file when it cannot be written.
  void save(const std::string& path) const { files::write_atomically(path, str()); }

 private:
  [[nodiscard]] double px(double x) const { return (x - x0_) * scale_; }
  [[nodiscard]] double py(double y) const { return (y1_ - y) * scale_; }
  static std::string escape(const std::string& s) {
    std::string out;
    for (char c : s) {
      if (c == '<')
        out += "&lt;";
      else if (c == '>')
        out += "&gt;";
      else if (c == '&')
        out += "&amp;";
      else
        out += c;
    }
    return out;
  }

  double x0_, y1_, scale_, width_, height_;
  std::ostringstream out_;
};

}  // namespace hyperx::viz

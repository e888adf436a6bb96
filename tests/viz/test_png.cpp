// The PNG writer (read back by a minimal decoder here) and the raster line plot.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include <hyperx/viz.hpp>

namespace hyperx::viz {
namespace {

using Bytes = std::vector<unsigned char>;

std::uint32_t crc_of(const std::string& s) {
  return crc32(reinterpret_cast<const unsigned char*>(s.data()), s.size());
}

std::uint32_t be32(const Bytes& b, std::size_t at) {
  return std::uint32_t{b.at(at)} << 24 | std::uint32_t{b.at(at + 1)} << 16 |
         std::uint32_t{b.at(at + 2)} << 8 | b.at(at + 3);
}

/// Decodes what encode_png writes (8-bit RGB, stored deflate blocks, filter 0), checking every
/// chunk CRC, the zlib header and the Adler-32 trailer on the way.
Image decode(const Bytes& png) {
  const Bytes signature{0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  EXPECT_TRUE(std::equal(signature.begin(), signature.end(), png.begin()));
  std::size_t at = 8;
  std::uint32_t w = 0, h = 0;
  Bytes idat;
  std::vector<std::string> types;
  while (at < png.size()) {
    const std::uint32_t len = be32(png, at);
    const std::string type(png.begin() + at + 4, png.begin() + at + 8);
    EXPECT_EQ(be32(png, at + 8 + len), crc32(png.data() + at + 4, len + 4)) << type;
    const Bytes data(png.begin() + at + 8, png.begin() + at + 8 + len);
    if (type == "IHDR") {
      w = be32(data, 0);
      h = be32(data, 4);
      EXPECT_EQ(Bytes(data.begin() + 8, data.end()), (Bytes{8, 2, 0, 0, 0}));  // 8-bit RGB
    }
    if (type == "IDAT") idat.insert(idat.end(), data.begin(), data.end());
    types.push_back(type);
    at += 12 + len;
  }
  EXPECT_EQ(at, png.size());
  EXPECT_EQ(types.front(), "IHDR");
  EXPECT_EQ(types.back(), "IEND");

  // zlib: header, stored blocks (BTYPE 00: LEN, NLEN, bytes), Adler-32 of the inflated data.
  EXPECT_EQ((idat.at(0) * 256 + idat.at(1)) % 31, 0);
  EXPECT_EQ(idat.at(0) & 0x0F, 8);  // deflate
  Bytes raw;
  std::size_t p = 2;
  for (bool last = false; !last;) {
    last = idat.at(p) & 1;
    EXPECT_EQ((idat.at(p) >> 1) & 3, 0) << "not a stored block";
    const unsigned len = idat.at(p + 1) | idat.at(p + 2) << 8;
    const unsigned nlen = idat.at(p + 3) | idat.at(p + 4) << 8;
    EXPECT_EQ(len ^ 0xFFFF, nlen);
    raw.insert(raw.end(), idat.begin() + p + 5, idat.begin() + p + 5 + len);
    p += 5 + len;
  }
  EXPECT_EQ(be32(idat, p), adler32(raw.data(), raw.size()));
  EXPECT_EQ(p + 4, idat.size());

  EXPECT_EQ(raw.size(), h * (1 + 3 * w));
  Image img(static_cast<int>(w), static_cast<int>(h));
  for (std::uint32_t y = 0; y < h; ++y) {
    const std::size_t row = y * (1 + 3 * w);
    EXPECT_EQ(raw.at(row), 0) << "filter byte of row " << y;
    for (std::uint32_t x = 0; x < w; ++x) {
      const std::size_t q = row + 1 + 3 * x;
      img.set(static_cast<int>(x), static_cast<int>(y), {raw.at(q), raw.at(q + 1), raw.at(q + 2)});
    }
  }
  return img;
}

void expect_same_pixels(const Image& a, const Image& b) {
  ASSERT_EQ(a.width(), b.width());
  ASSERT_EQ(a.height(), b.height());
  EXPECT_EQ(a.pixels(), b.pixels());
}

Image pattern(int w, int h) {
  Image img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      img.set(x, y,
              {static_cast<std::uint8_t>(x * 7 + y), static_cast<std::uint8_t>(y * 13),
               static_cast<std::uint8_t>((x ^ y) * 3)});
  return img;
}

// ---- checksums and encoding --------------------------------------------------------------

TEST(Png, ChecksumsMatchTheirCheckValues) {
  EXPECT_EQ(crc_of("123456789"), 0xCBF43926u);
  EXPECT_EQ(crc_of(""), 0u);
  const std::string wiki = "Wikipedia";
  EXPECT_EQ(adler32(reinterpret_cast<const unsigned char*>(wiki.data()), wiki.size()), 0x11E60398u);
  // Continuing a checksum equals computing it in one go.
  const auto* d = reinterpret_cast<const unsigned char*>("123456789");
  EXPECT_EQ(crc32(d + 4, 5, crc32(d, 4)), 0xCBF43926u);
  EXPECT_EQ(adler32(d + 4, 5, adler32(d, 4)), adler32(d, 9));
}

TEST(Png, SmallImageRoundTrips) {
  const Image img = pattern(7, 5);
  expect_same_pixels(decode(encode_png(img)), img);
}

TEST(Png, LargeImageSpansSeveralStoredBlocks) {
  const Image img = pattern(301, 157);  // 141 614 raw bytes: three blocks, the last partial
  const Bytes png = encode_png(img);
  expect_same_pixels(decode(png), img);
}

TEST(Png, BlockBoundaryOnARowEdge) {
  const Image img = pattern(21845, 1);  // 1 + 3 * 21845 == 65536: one full block and one byte
  expect_same_pixels(decode(encode_png(img)), img);
}

TEST(Png, ImageBlendAndBounds) {
  Image img(4, 3, {10, 20, 30});
  EXPECT_EQ(img.get(3, 2), (Rgb{10, 20, 30}));
  img.set(-1, 0, {1, 1, 1});  // outside: ignored
  img.set(4, 0, {1, 1, 1});
  img.blend(1, 1, {210, 20, 130}, 0.5);
  EXPECT_EQ(img.get(1, 1), (Rgb{110, 20, 80}));
  img.blend(2, 1, {0, 0, 0}, 0);
  EXPECT_EQ(img.get(2, 1), (Rgb{10, 20, 30}));
  img.fill({0, 0, 0});
  EXPECT_EQ(img.get(0, 0), (Rgb{0, 0, 0}));
  EXPECT_THROW((void)img.get(4, 0), Error);
  EXPECT_THROW(Image(0, 3), Error);
  EXPECT_EQ(Rgb::hex("#1f5fD6"), (Rgb{0x1f, 0x5f, 0xd6}));
  EXPECT_THROW(Rgb::hex("1f5fd6"), Error);
  EXPECT_THROW(Rgb::hex("#1f5fdz"), Error);
}

TEST(Png, WritesTheFileAndNamesThePathOnFailure) {
  const auto dir = std::filesystem::temp_directory_path() / "hyperx_test_png";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "pattern.png").string();
  const Image img = pattern(9, 4);
  write_png(img, path);
  std::ifstream in(path, std::ios::binary);
  const Bytes bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  EXPECT_EQ(bytes, encode_png(img));
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));

  const std::string bad = (dir / "missing_dir" / "x.png").string();
  try {
    write_png(img, bad);
    ADD_FAILURE() << "expected hyperx::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

// ---- the line plot -----------------------------------------------------------------------

TEST(Plot, TickLabelsAreCompact) {
  using plot_detail::tick_label;
  EXPECT_EQ(tick_label(0, 2e5), "0");
  EXPECT_EQ(tick_label(2e5, 2e5), "200k");
  EXPECT_EQ(tick_label(1e6, 2e5), "1M");
  EXPECT_EQ(tick_label(1.2e6, 2e5), "1.2M");
  EXPECT_EQ(tick_label(1.5e6, 5e5), "1.5M");
  EXPECT_EQ(tick_label(5e3, 5e3), "5k");
  EXPECT_EQ(tick_label(3e9, 1e9), "3B");
  EXPECT_EQ(tick_label(-0.5, 0.25), "-0.5");
  EXPECT_EQ(tick_label(0.75, 0.25), "0.75");
  EXPECT_EQ(tick_label(1500, 500), "1500");
  EXPECT_EQ(tick_label(-40, 20), "-40");
  EXPECT_EQ(tick_label(4e-5, 2e-5), "4e-5");
  EXPECT_EQ(tick_label(0.30000000000000004, 0.1), "0.3");

  const auto t = plot_detail::nice_ticks(0, 1e6);
  EXPECT_DOUBLE_EQ(t.step, 2e5);
  EXPECT_EQ(t.values.size(), 6u);
  const auto neg = plot_detail::nice_ticks(-63, 17);
  EXPECT_DOUBLE_EQ(neg.step, 20);
  EXPECT_EQ(neg.values.front(), -60);
  EXPECT_EQ(neg.values.back(), 0);
}

LinePlot two_curves() {
  LinePlot plot{"PPO on Treasure Mountain", "frames", "return", {}};
  Series a{"hyperx", Rgb{214, 39, 40}, {}, {}, {}, {}};
  Series b{"varibad", Rgb{31, 95, 214}, {}, {}, {}, {}};
  for (int i = 0; i <= 50; ++i) {
    const double x = i * 3e4, r = 1 - std::exp(-i / 12.0);
    a.x.push_back(x);
    a.y.push_back(-40 + 60 * r);
    a.lower.push_back(-45 + 55 * r);
    a.upper.push_back(-35 + 65 * r);
    b.x.push_back(x);
    b.y.push_back(-40 + 25 * r);
  }
  return plot.add(a).add(b);
}

int count(const Image& img, const Rect& r, Rgb c) {
  int n = 0;
  for (int y = r.y0; y < r.y1; ++y)
    for (int x = r.x0; x < r.x1; ++x) n += img.get(x, y) == c;
  return n;
}

TEST(Plot, TwoSeriesAreDrawnInTheirColours) {
  const LinePlot plot = two_curves();
  const Image img = plot.render(800, 500);
  EXPECT_EQ(img.width(), 800);
  EXPECT_EQ(img.height(), 500);
  const Rect area = plot.plot_area(800, 500);
  ASSERT_LT(area.x0, area.x1);
  ASSERT_LT(area.y0, area.y1);
  EXPECT_GT(area.x1 - area.x0, 600);
  // A 2 px line across the whole x range covers at least as many pixels as the area is wide.
  const int width = area.x1 - area.x0;
  EXPECT_GT(count(img, area, *plot.series[0].colour), width);
  EXPECT_GT(count(img, area, *plot.series[1].colour), width);

  // The band: translucent red over white, i.e. neither white nor the line colour.
  const Rgb tint{static_cast<std::uint8_t>(std::lround(255 + 0.22 * (214 - 255))),
                 static_cast<std::uint8_t>(std::lround(255 + 0.22 * (39 - 255))),
                 static_cast<std::uint8_t>(std::lround(255 + 0.22 * (40 - 255)))};
  EXPECT_GT(count(img, area, tint), 1000);

  // Labels and ticks outside the area: some dark pixels left of and below it.
  EXPECT_GT(count(img, {0, area.y0, area.x0 - 1, area.y1}, Rgb{40, 40, 40}), 50);
  EXPECT_GT(count(img, {area.x0, area.y1 + 1, area.x1, 500}, Rgb{40, 40, 40}), 50);
  EXPECT_GT(count(img, {0, 0, 800, area.y0 - 1}, Rgb{0, 0, 0}), 100);  // the title
}

TEST(Plot, EdgeCasesRenderWithoutThrowing) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<LinePlot> plots;
  plots.push_back({});                                                   // nothing at all
  plots.push_back(LinePlot{"empty", "x", "y", {}}.add("none", {}, {}));  // empty series
  plots.push_back(LinePlot{"one", "", "", {}}.add("p", {3}, {7}));       // a single point
  plots.push_back(LinePlot{}.add("flat", {0, 1, 2, 3}, {5, 5, 5, 5}));   // constant y
  plots.push_back(LinePlot{}.add("zeros", {0, 0}, {0, 0}));              // constant x and y
  plots.push_back(LinePlot{}.add("gap", {0, 1, 2, 3, 4}, {1, nan, 3, 4, nan}));
  plots.push_back(LinePlot{}.add("nan", {nan, nan}, {nan, nan}));
  plots.push_back(LinePlot{}.add("inf", {0, inf, 2}, {-inf, 1, 2}));
  plots.push_back(LinePlot{}.add("negative", {0, 1e9, 2e9}, {-300, -250, -310}));
  plots.push_back(LinePlot{}.add("huge", {-1e308, 1e308}, {1e308, -1e308}));
  plots.push_back(LinePlot{}.add("tiny", {0, 1e-9}, {1e-12, 3e-12}));
  plots.push_back(LinePlot{}.add(Series{"band only", {}, {0, 1}, {nan, nan}, {0, 1}, {1, 2}}));
  plots.push_back(
      LinePlot{std::string(300, 'T'), std::string(300, 'x'), std::string(300, 'y'), {}}.add(
          std::string(300, 'n'), {0, 1}, {0, 1}));
  for (const LinePlot& plot : plots) {
    Image img(1, 1);
    EXPECT_NO_THROW(img = plot.render());
    EXPECT_EQ(img.width(), 800);
    EXPECT_NO_THROW((void)plot.render(160, 120));
  }
  // Single point: drawn as a dot in the palette's first colour.
  const LinePlot one = LinePlot{}.add("p", {3}, {7});
  EXPECT_GT(count(one.render(), one.plot_area(), palette(0)), 9);
}

TEST(Plot, RejectsMismatchedSeriesAndTinyPictures) {
  EXPECT_THROW((void)LinePlot{}.add("bad", {0, 1}, {0}).render(), Error);
  EXPECT_THROW((void)LinePlot{}.add(Series{"b", {}, {0, 1}, {0, 1}, {0}, {1}}).render(), Error);
  EXPECT_THROW((void)LinePlot{}.render(100, 100), Error);
}

TEST(Plot, OverSeedsAveragesAndBands) {
  const Series s = over_seeds("s", {0, 1, 2}, {{1, 2, NAN}, {3, 6, NAN}}, Band::min_max);
  EXPECT_EQ(s.y[0], 2);
  EXPECT_EQ(s.y[1], 4);
  EXPECT_TRUE(std::isnan(s.y[2]));
  EXPECT_EQ(s.lower[1], 2);
  EXPECT_EQ(s.upper[1], 6);
  const Series m = over_seeds("m", {0}, {{1}, {3}});
  EXPECT_DOUBLE_EQ(m.lower[0], 1);
  EXPECT_DOUBLE_EQ(m.upper[0], 3);
  EXPECT_TRUE(over_seeds("n", {0}, {{1}}, Band::none).lower.empty());
  EXPECT_THROW((void)over_seeds("x", {0, 1}, {{1}}), Error);
}

TEST(Plot, WriteLearningCurveProducesAReadablePng) {
  const auto path = (std::filesystem::temp_directory_path() / "hyperx_curve.png").string();
  write_learning_curve(path, "curve", two_curves().series);
  std::ifstream in(path, std::ios::binary);
  const Bytes bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  const Image img = decode(bytes);
  EXPECT_EQ(img.width(), 800);
  EXPECT_EQ(img.height(), 500);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace hyperx::viz

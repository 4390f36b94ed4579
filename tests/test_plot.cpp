// The plotting module: files of the right format and size, clear errors, robustness to
// non-finite data, round axis ticks.
#include <pcl_wgicp/io/plot_axes.h>
#include <pcl_wgicp/io/plot_canvas.h>
#include <pcl_wgicp/io/plot_scatter.h>
#include <pcl_wgicp/io/plot_ticks.h>
#include <pcl_wgicp/io/plot_xy.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

// This file's own namespace: the unity build compiles several test files together.
namespace test_plot
{

namespace fs = std::filesystem;
using namespace pcl_wgicp::io;

namespace
{

struct TempDir {
  fs::path path;
  TempDir()
  {
    path = fs::temp_directory_path()
           / ("pcl_wgicp_plot_"
              + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_"
              + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir()
  {
    fs::remove_all(path);
  }
};

std::string
readFile(const fs::path& p)
{
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)),
                     std::istreambuf_iterator<char>());
}

std::uint32_t
bigEndian(const std::string& s, std::size_t at)
{
  return (std::uint32_t(std::uint8_t(s[at])) << 24)
         | (std::uint32_t(std::uint8_t(s[at + 1])) << 16)
         | (std::uint32_t(std::uint8_t(s[at + 2])) << 8)
         | std::uint32_t(std::uint8_t(s[at + 3]));
}

XyPlot
samplePlot()
{
  XyPlot plot;
  plot.setLabels("title", "x (m)", "y (m)");
  PlotSeries s{
    "line", { 0.0, 1.0, 2.0, 3.0 }, { 0.0, 1.0, 4.0, 9.0 }, paletteColour(0), 2.0
  };
  plot.addSeries(s);
  plot.addMarker(0.0, 0.0, "start");
  return plot;
}

/** The PNG's file size: a nearly white picture compresses to far less than a drawn one.
 */
std::size_t
pngSize(const XyPlot& plot, const fs::path& p, int w, int h)
{
  plot.save(p.string(), w, h);
  return fs::file_size(p);
}

} // namespace

TEST(Plot, PngHasTheRequestedSize)
{
  TempDir dir;
  const fs::path file = dir.path / "xy.png";
  samplePlot().save(file.string(), 640, 480);
  const std::string png = readFile(file);
  ASSERT_GE(png.size(), 33u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(png.substr(12, 4), "IHDR");
  EXPECT_EQ(bigEndian(png, 16), 640u);
  EXPECT_EQ(bigEndian(png, 20), 480u);
  EXPECT_EQ(png.substr(png.size() - 8, 4), "IEND");
}

TEST(Plot, SvgAndPdfHaveTheRequestedSize)
{
  TempDir dir;
  samplePlot().save((dir.path / "xy.svg").string(), 500, 300);
  const std::string svg = readFile(dir.path / "xy.svg");
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
  EXPECT_NE(svg.find("width=\"500pt\" height=\"300pt\""), std::string::npos);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);

  samplePlot().save(
      (dir.path / "xy.PDF").string(), 500, 300); // the extension is case-insensitive
  const std::string pdf = readFile(dir.path / "xy.PDF");
  EXPECT_EQ(pdf.rfind("%PDF-", 0), 0u);
  EXPECT_NE(pdf.find("/MediaBox [ 0 0 500 300 ]"), std::string::npos);
  EXPECT_NE(pdf.find("%%EOF"), std::string::npos);
}

TEST(Plot, TwoPanelsSideBySide)
{
  TempDir dir;
  const XyPlot a = samplePlot(), b = samplePlot();
  saveFigure((dir.path / "two.png").string(), { &a, &b }, { 300, 420 }, 250);
  const std::string png = readFile(dir.path / "two.png");
  ASSERT_GE(png.size(), 24u);
  EXPECT_EQ(bigEndian(png, 16), 720u);
  EXPECT_EQ(bigEndian(png, 20), 250u);
  EXPECT_THROW(saveFigure((dir.path / "bad.png").string(), { &a, &b }, { 300 }, 250),
               PlotError);
}

// Errors per frame of three methods (as wgicp_odometry draws them): every corner of the
// panel holds data.
XyPlot
crowdedPlot(double& highest)
{
  XyPlot plot;
  plot.setLabels(
      "Translational error per frame", "distance travelled (m)", "error (cm)");
  plot.setIncludeZeroY(true);
  highest = 0.0;
  for (int m = 0; m < 3; ++m) {
    PlotSeries s{ "method " + std::to_string(m), {}, {}, paletteColour(m), 1.5 };
    s.marker_radius = 2.5;
    for (int i = 0; i < 40; ++i) {
      s.x.push_back(0.9 * i);
      // Low values everywhere, and the highest ones near both ends.
      const bool peak
          = (m == 0 && (i == 1 || i == 38)) || (m == 1 && (i == 3 || i == 36));
      s.y.push_back(peak ? 3.0 : 0.1 + 0.5 * ((i + m) % 3) + 0.6 * ((i * 7 + m) % 2));
      highest = std::max(highest, s.y.back());
    }
    plot.addSeries(s);
  }
  return plot;
}

TEST(Plot, LegendKeepsOffTheData)
{
  TempDir dir;
  const double x0 = 20.0, y0 = 10.0, w = 700.0, h = 640.0;
  // The canvas only measures the legend's text; it is never finished, so no file.
  Canvas canvas((dir.path / "layout.svg").string(), 740, 660);
  double highest = 0.0;
  const XyLayout layout = crowdedPlot(highest).layout(canvas, x0, y0, w, h);
  ASSERT_NE(layout.legend, LegendPlace::NONE);
  EXPECT_TRUE(layout.legend == LegendPlace::TOP_LEFT
              || layout.legend == LegendPlace::TOP_RIGHT);
  EXPECT_EQ(layout.legend_covered, 0u);
  EXPECT_GT(layout.legend_w, 50.0);
  EXPECT_GT(layout.legend_h, 3 * 12.0);
  // Independently of the plot's own count: the highest point is drawn below the box.
  const PlotAxes axes(x0, y0, w, h);
  const double py_highest
      = axes.top()
        + (1.0 - (highest - layout.y_lo) / (layout.y_hi - layout.y_lo)) * axes.height();
  EXPECT_GT(py_highest, layout.legend_y + layout.legend_h + 3.0);
  EXPECT_EQ(layout.y_lo, 0.0);
  // The room made is what the box needs, not more: the data keep most of the height.
  EXPECT_LT(layout.y_hi, highest * 1.6);

  // A free corner is used as it is, without touching the range.
  XyPlot sparse;
  sparse.addSeries(
      PlotSeries{ "rising", { 0.0, 1.0, 2.0, 3.0 }, { 0.0, 0.2, 0.4, 3.0 } });
  const XyLayout free_corner = sparse.layout(canvas, x0, y0, w, h);
  EXPECT_EQ(free_corner.legend, LegendPlace::TOP_LEFT);
  EXPECT_EQ(free_corner.legend_covered, 0u);
  EXPECT_NEAR(free_corner.y_hi, 3.0 + 0.04 * 3.0, 1e-9);

  // An explicit place is kept even when it hides data; NONE draws no legend.
  XyPlot fixed = crowdedPlot(highest);
  fixed.setLegendPlace(LegendPlace::BOTTOM_LEFT);
  const XyLayout kept = fixed.layout(canvas, x0, y0, w, h);
  EXPECT_EQ(kept.legend, LegendPlace::BOTTOM_LEFT);
  EXPECT_GT(kept.legend_covered, 0u);
  fixed.setLegendPlace(LegendPlace::NONE);
  EXPECT_EQ(fixed.layout(canvas, x0, y0, w, h).legend, LegendPlace::NONE);
}

TEST(Plot, BadPathOrFormatIsAClearError)
{
  TempDir dir;
  const std::string missing = (dir.path / "no_such_folder" / "x.png").string();
  try {
    samplePlot().save(missing, 200, 200);
    FAIL() << "no error for " << missing;
  } catch (const PlotError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(missing), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
  EXPECT_THROW(samplePlot().save((dir.path / "x.jpg").string(), 200, 200), PlotError);
  EXPECT_THROW(samplePlot().save((dir.path / "x.png").string(), 4, 200), PlotError);
  EXPECT_FALSE(fs::exists(dir.path / "x.jpg"));
}

TEST(Plot, MismatchedSeriesIsRejected)
{
  XyPlot plot;
  EXPECT_THROW(plot.addSeries(PlotSeries{ "bad", { 0.0, 1.0 }, { 0.0 } }), PlotError);
  PlotSeries bars{ "bars", { 0.0, 1.0 }, { 1.0, 2.0 } };
  bars.y_low = { 0.5 };
  EXPECT_THROW(plot.addSeries(bars), PlotError);
  ScatterPlot scatter;
  EXPECT_THROW(scatter.setPoints({ 0.0 }, { 0.0, 1.0 }, { 0.0 }), PlotError);
  EXPECT_THROW(scatter.setValueRange(1.0, 1.0), PlotError);
}

TEST(Plot, NonFiniteDataIsSkipped)
{
  TempDir dir;
  const double nan = std::numeric_limits<double>::quiet_NaN(),
               inf = std::numeric_limits<double>::infinity();
  XyPlot plot;
  plot.setEqualAspect(true, "m");
  PlotSeries s{ "gappy",
                { 0.0, nan, 2.0, inf, 4.0 },
                { 1.0, 2.0, nan, 3.0, -inf },
                paletteColour(1),
                2.0 };
  s.marker_radius = 3.0;
  s.y_low = { 0.5, nan, 1.0, 2.0, 3.0 };
  s.y_high = { 1.5, 2.0, inf, 4.0, 5.0 };
  plot.addSeries(s);
  plot.addReferenceLine(nan, "nan line", paletteColour(2));
  const fs::path gappy = dir.path / "gappy.png";
  EXPECT_NO_THROW(plot.save(gappy.string(), 400, 300));
  EXPECT_EQ(bigEndian(readFile(gappy), 16), 400u);

  // Only non-finite values, and no data at all: still a valid, empty plot.
  XyPlot all_nan;
  all_nan.addSeries(PlotSeries{ "nan", { nan, nan }, { nan, inf } });
  EXPECT_NO_THROW(all_nan.save((dir.path / "nan.svg").string(), 300, 200));
  EXPECT_NO_THROW(XyPlot().save((dir.path / "empty.pdf").string(), 300, 200));

  ScatterPlot scatter;
  scatter.setLabels("weights", "x (m)", "y (m)", "weight");
  scatter.setPoints(
      { 0.0, 1.0, nan, 3.0 }, { 0.0, 2.0, 1.0, inf }, { 0.2, nan, 0.5, 0.9 });
  const fs::path sp = dir.path / "scatter.png";
  EXPECT_NO_THROW(scatter.save(sp.string(), 500, 400));
  EXPECT_EQ(bigEndian(readFile(sp), 20), 400u);
}

TEST(Plot, DrawingChangesThePicture)
{
  // A plot with data has more (compressible but non-white) content than one without.
  TempDir dir;
  const std::size_t empty = pngSize(XyPlot(), dir.path / "empty.png", 400, 300);
  const std::size_t drawn = pngSize(samplePlot(), dir.path / "drawn.png", 400, 300);
  EXPECT_GT(drawn, empty + 500);
}

TEST(PlotTicks, RoundNumbers)
{
  const AxisTicks a = computeTicks(0.0, 97.0, 5);
  EXPECT_DOUBLE_EQ(a.step, 20.0);
  ASSERT_EQ(a.values.size(), 5u);
  for (std::size_t i = 0; i < a.values.size(); ++i)
    EXPECT_DOUBLE_EQ(a.values[i], 20.0 * i);
  EXPECT_EQ(a.decimals, 0);

  const AxisTicks b = computeTicks(-0.33, 0.41, 4); // step 0.2: -0.2, 0, 0.2, 0.4
  EXPECT_DOUBLE_EQ(b.step, 0.2);
  ASSERT_EQ(b.values.size(), 4u);
  EXPECT_NEAR(b.values[0], -0.2, 1e-12);
  EXPECT_EQ(b.values[1], 0.0); // exactly zero, not -1e-17
  EXPECT_NEAR(b.values[3], 0.4, 1e-12);
  EXPECT_EQ(b.decimals, 1);
  EXPECT_EQ(formatTick(b.values[3], b.decimals), "0.4");

  const AxisTicks c = computeTicks(1230.0, 1270.0, 4); // step 10, ends included
  EXPECT_DOUBLE_EQ(c.step, 10.0);
  EXPECT_EQ(c.values.front(), 1230.0);
  EXPECT_EQ(c.values.back(), 1270.0);
  EXPECT_EQ(c.values.size(), 5u);

  const AxisTicks d = computeTicks(0.0, 0.012, 6); // step 0.002, three decimals
  EXPECT_DOUBLE_EQ(d.step, 0.002);
  EXPECT_EQ(d.decimals, 3);
  EXPECT_EQ(formatTick(d.values[2], d.decimals), "0.004");

  EXPECT_EQ(computeTicks(5.0, 1.0).values.size(),
            computeTicks(1.0, 5.0).values.size()); // swapped
  EXPECT_TRUE(computeTicks(2.0, 2.0).values.empty());
  EXPECT_TRUE(
      computeTicks(0.0, std::numeric_limits<double>::infinity()).values.empty());
  EXPECT_EQ(formatTick(-0.0001, 2), "0.00");
}

TEST(PlotTicks, ScaleBarLengths)
{
  EXPECT_DOUBLE_EQ(roundScaleLength(37.0), 20.0);
  EXPECT_DOUBLE_EQ(roundScaleLength(5.0), 5.0);
  EXPECT_DOUBLE_EQ(roundScaleLength(0.9), 0.5);
  EXPECT_DOUBLE_EQ(roundScaleLength(199.0), 100.0);
  EXPECT_EQ(roundScaleLength(0.0), 0.0);
  EXPECT_EQ(roundScaleLength(-3.0), 0.0);
}

TEST(PlotColour, RampEndsAndPalette)
{
  const Colour lo = viridis(0.0), hi = viridis(1.0), mid = viridis(0.5);
  EXPECT_NEAR(lo.r, 68 / 255.0, 1e-9);
  EXPECT_NEAR(hi.g, 231 / 255.0, 1e-9);
  EXPECT_NEAR(mid.g, 145 / 255.0, 1e-9);
  EXPECT_NEAR(viridis(-1.0).r, lo.r, 1e-12); // clamped
  EXPECT_NEAR(viridis(std::nan("")).b, lo.b, 1e-12);
  // Brightness grows along the ramp.
  double previous = -1.0;
  for (int i = 0; i <= 10; ++i) {
    const Colour c = viridis(i / 10.0);
    const double luma = 0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b;
    EXPECT_GT(luma, previous);
    previous = luma;
  }
  EXPECT_NE(paletteColour(0).b, paletteColour(1).b);
  EXPECT_EQ(paletteColour(8).r, paletteColour(0).r); // cycles
}

} // namespace test_plot

#include <pcl_wgicp/io/plot_axes.h>
#include <pcl_wgicp/io/plot_xy.h>

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <vector>

namespace pcl_wgicp
{
namespace io
{

namespace
{

const Colour kWhite{ 1.0, 1.0, 1.0 };

struct LegendEntry {
  std::string name;
  Colour colour;
  double line_width;
  double marker_radius;
  bool dashed;
};

// The legend box: gap between rows (on top of the font size), the line sample's length,
// the distance from the frame, and the free space kept between it and the data.
constexpr double kLegendRowGap = 7.0, kLegendSwatch = 30.0, kLegendInset = 8.0,
                 kLegendClearance = 6.0;

/** The legend's entries: the named series, then the named reference lines. */
template <class References>
std::vector<LegendEntry>
legendEntries(const std::vector<PlotSeries>& series, const References& references)
{
  std::vector<LegendEntry> entries;
  for (const PlotSeries& s : series)
    if (!s.name.empty())
      entries.push_back({ s.name, s.colour, s.line_width, s.marker_radius, s.dashed });
  for (const auto& r : references)
    if (!r.name.empty())
      entries.push_back({ r.name, r.colour, 1.5, 0.0, r.dashed });
  return entries;
}

} // namespace

void
XyPlot::setLabels(const std::string& title,
                  const std::string& x_label,
                  const std::string& y_label)
{
  title_ = title;
  x_label_ = x_label;
  y_label_ = y_label;
}

void
XyPlot::setEqualAspect(bool equal, const std::string& scale_unit)
{
  equal_aspect_ = equal;
  scale_unit_ = scale_unit;
}

void
XyPlot::setXRange(double lo, double hi)
{
  if (!(std::isfinite(lo) && std::isfinite(hi) && lo < hi))
    throw PlotError("XyPlot::setXRange: need finite lo < hi");
  fixed_x_ = true;
  x_lo_ = lo;
  x_hi_ = hi;
}

void
XyPlot::addSeries(const PlotSeries& series)
{
  if (series.x.size() != series.y.size())
    throw PlotError("XyPlot::addSeries: '" + series.name + "' has "
                    + std::to_string(series.x.size()) + " x but "
                    + std::to_string(series.y.size()) + " y values");
  if ((!series.y_low.empty() && series.y_low.size() != series.y.size())
      || (!series.y_high.empty() && series.y_high.size() != series.y.size()))
    throw PlotError("XyPlot::addSeries: '" + series.name
                    + "' error bars do not match its values");
  series_.push_back(series);
}

void
XyPlot::addReferenceLine(double y,
                         const std::string& name,
                         const Colour& colour,
                         bool dashed)
{
  references_.push_back({ y, name, colour, dashed });
}

void
XyPlot::addMarker(double x, double y, const std::string& label, const Colour& colour)
{
  markers_.push_back({ x, y, label, colour });
}

XyLayout
XyPlot::layout(Canvas& canvas, double x, double y, double width, double height) const
{
  PlotAxes axes(x, y, width, height);
  return arrange(canvas, axes);
}

XyLayout
XyPlot::arrange(Canvas& canvas, PlotAxes& axes) const
{
  Interval xr, yr;
  for (const PlotSeries& s : series_)
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]))
        continue;
      if (fixed_x_ && (s.x[i] < x_lo_ || s.x[i] > x_hi_))
        continue;
      xr.add(s.x[i]);
      yr.add(s.y[i]);
      if (!s.y_low.empty())
        yr.add(s.y_low[i]);
      if (!s.y_high.empty())
        yr.add(s.y_high[i]);
    }
  for (const Reference& r : references_)
    yr.add(r.y);
  for (const Marker& m : markers_)
    xr.add(m.x), yr.add(m.y);
  if (include_zero_y_)
    yr.add(0.0);
  if (fixed_x_)
    xr.lo = x_lo_, xr.hi = x_hi_;
  axes.setRanges(xr, yr, equal_aspect_, fixed_x_ ? 0.0 : 0.04);
  if (include_zero_y_ && !equal_aspect_ && yr.lo >= 0.0) {
    Interval shown = axes.yRange();
    shown.lo = 0.0;
    Interval xs = axes.xRange();
    axes.setRanges(xs, shown, false, 0.0);
  }

  XyLayout layout;
  const std::vector<LegendEntry> entries = legendEntries(series_, references_);
  if (!entries.empty() && legend_place_ != LegendPlace::NONE) {
    const double font = axes.fonts.tick, row = font + kLegendRowGap;
    double text_w = 0.0;
    for (const LegendEntry& e : entries)
      text_w = std::max(text_w, canvas.textWidth(e.name, font));
    layout.legend_w = kLegendSwatch + 18.0 + text_w;
    layout.legend_h = row * entries.size() + 8.0;
    const double box_w = layout.legend_w, box_h = layout.legend_h;
    const auto origin = [&](LegendPlace p) {
      const bool right = p == LegendPlace::TOP_RIGHT || p == LegendPlace::BOTTOM_RIGHT;
      const bool bottom
          = p == LegendPlace::BOTTOM_LEFT || p == LegendPlace::BOTTOM_RIGHT;
      return std::make_pair(right ? axes.left() + axes.width() - kLegendInset - box_w
                                  : axes.left() + kLegendInset,
                            bottom ? axes.top() + axes.height() - kLegendInset - box_h
                                   : axes.top() + kLegendInset);
    };
    // How much of the data a box at this corner would hide.
    const auto covered = [&](LegendPlace p) {
      const auto o = origin(p);
      const auto inside = [&](double px, double py) {
        return px >= o.first && px <= o.first + box_w && py >= o.second
               && py <= o.second + box_h;
      };
      std::size_t n = 0;
      for (const PlotSeries& s : series_)
        for (std::size_t i = 0; i < s.x.size(); ++i) {
          const double px = axes.px(s.x[i]), py = axes.py(s.y[i]);
          n += inside(px, py) ? 4 : 0;
          // Lines count too: sample each segment every few pixels.
          if (i == 0 || s.line_width <= 0.0)
            continue;
          const double qx = axes.px(s.x[i - 1]), qy = axes.py(s.y[i - 1]);
          const double length = std::hypot(px - qx, py - qy);
          if (!std::isfinite(length))
            continue;
          const int samples = std::min(2000, static_cast<int>(length / 4.0));
          for (int k = 1; k < samples; ++k) {
            const double f = static_cast<double>(k) / samples;
            n += inside(qx + f * (px - qx), qy + f * (py - qy)) ? 1 : 0;
          }
        }
      for (const Reference& r : references_)
        n += (axes.py(r.y) >= o.second && axes.py(r.y) <= o.second + box_h) ? 50 : 0;
      return n;
    };
    // The corner with the fewest data points under the box; the scale bar owns bottom
    // right.
    const auto placeBest = [&](bool top_only) {
      layout.legend_covered = std::numeric_limits<std::size_t>::max();
      for (const LegendPlace p : { LegendPlace::TOP_LEFT,
                                   LegendPlace::TOP_RIGHT,
                                   LegendPlace::BOTTOM_LEFT,
                                   LegendPlace::BOTTOM_RIGHT }) {
        if (p == LegendPlace::BOTTOM_RIGHT && !scale_unit_.empty() && equal_aspect_)
          continue;
        if (top_only && p != LegendPlace::TOP_LEFT && p != LegendPlace::TOP_RIGHT)
          continue;
        const std::size_t n = covered(p);
        if (n < layout.legend_covered)
          layout.legend_covered = n, layout.legend = p;
      }
    };
    if (legend_place_ == LegendPlace::BEST) {
      placeBest(false);
    } else {
      layout.legend = legend_place_;
      layout.legend_covered = covered(legend_place_);
    }
    // Every corner hides data: make room above it by raising the top of the y range so
    // that the highest value sits a few pixels below the box (only where that leaves
    // the data most of the panel's height).
    const double room = (kLegendInset + box_h + kLegendClearance) / axes.height();
    if (legend_place_ == LegendPlace::BEST && layout.legend_covered > 0
        && !equal_aspect_ && !yr.empty() && room < 0.4) {
      Interval shown = axes.yRange();
      const double high = std::max(yr.hi, shown.lo);
      shown.hi = (high - room * shown.lo) / (1.0 - room);
      Interval xs = axes.xRange();
      axes.setRanges(xs, shown, false, 0.0);
      placeBest(true);
    }
    const auto o = origin(layout.legend);
    layout.legend_x = o.first;
    layout.legend_y = o.second;
  }
  layout.x_lo = axes.xRange().lo, layout.x_hi = axes.xRange().hi;
  layout.y_lo = axes.yRange().lo, layout.y_hi = axes.yRange().hi;
  return layout;
}

void
XyPlot::draw(Canvas& canvas, double x, double y, double width, double height) const
{
  PlotAxes axes(x, y, width, height);
  const XyLayout layout = arrange(canvas, axes);

  axes.drawGrid(canvas);
  canvas.clip(axes.left(), axes.top(), axes.width(), axes.height());
  for (const Reference& r : references_)
    canvas.line(axes.left(),
                axes.py(r.y),
                axes.left() + axes.width(),
                axes.py(r.y),
                r.colour,
                1.5,
                r.dashed);
  for (const PlotSeries& s : series_) {
    if (!s.y_low.empty() && !s.y_high.empty())
      for (std::size_t i = 0; i < s.x.size(); ++i) {
        const double px = axes.px(s.x[i]);
        const double low = axes.py(s.y_low[i]), high = axes.py(s.y_high[i]);
        canvas.line(px, low, px, high, s.colour, 1.3);
        for (const double py : { low, high }) // the caps
          canvas.line(px - 4.0, py, px + 4.0, py, s.colour, 1.3);
      }
    if (s.line_width > 0.0) {
      std::vector<std::pair<double, double>> points(s.x.size());
      for (std::size_t i = 0; i < s.x.size(); ++i)
        points[i] = { axes.px(s.x[i]), axes.py(s.y[i]) };
      canvas.polyline(points, s.colour, s.line_width, s.dashed);
    }
    if (s.marker_radius > 0.0)
      for (std::size_t i = 0; i < s.x.size(); ++i)
        canvas.circle(
            axes.px(s.x[i]), axes.py(s.y[i]), s.marker_radius, s.colour, kWhite, 0.8);
  }
  for (const Marker& m : markers_) {
    canvas.circle(axes.px(m.x), axes.py(m.y), 7.0, m.colour, kBlack, 2.5);
    canvas.text(axes.px(m.x) + 10.0,
                axes.py(m.y) - 10.0,
                m.label,
                axes.fonts.tick,
                TextAlign::LEFT,
                true,
                kBlack);
  }
  if (!scale_unit_.empty() && equal_aspect_)
    axes.drawScaleBar(canvas, scale_unit_);
  canvas.resetClip();

  if (layout.legend != LegendPlace::NONE) {
    const double font = axes.fonts.tick, row = font + kLegendRowGap;
    canvas.fillRectangle(layout.legend_x,
                         layout.legend_y,
                         layout.legend_w,
                         layout.legend_h,
                         kWhite,
                         0.88);
    canvas.strokeRectangle(layout.legend_x,
                           layout.legend_y,
                           layout.legend_w,
                           layout.legend_h,
                           Colour{ 0.6, 0.6, 0.6 },
                           1.0);
    const std::vector<LegendEntry> entries = legendEntries(series_, references_);
    for (std::size_t i = 0; i < entries.size(); ++i) {
      const LegendEntry& e = entries[i];
      const double cy = layout.legend_y + 4.0 + row * (i + 0.5),
                   x0 = layout.legend_x + 8.0;
      if (e.line_width > 0.0)
        canvas.line(x0,
                    cy,
                    x0 + kLegendSwatch,
                    cy,
                    e.colour,
                    std::max(2.0, e.line_width),
                    e.dashed);
      if (e.marker_radius > 0.0)
        canvas.circle(x0 + 0.5 * kLegendSwatch,
                      cy,
                      std::max(3.0, e.marker_radius),
                      e.colour,
                      kWhite,
                      0.8);
      canvas.text(
          x0 + kLegendSwatch + 8.0, cy, e.name, font, TextAlign::LEFT, false, kBlack);
    }
  }
  axes.drawFrame(canvas, title_, x_label_, y_label_);
}

} // namespace io
} // namespace pcl_wgicp

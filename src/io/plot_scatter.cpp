#include <pcl_wgicp/io/plot_axes.h>
#include <pcl_wgicp/io/plot_scatter.h>
#include <pcl_wgicp/io/plot_ticks.h>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace pcl_wgicp
{
namespace io
{

namespace
{

// Room on the right of the axes for the colour bar, its numbers and its label.
constexpr double kBarMargin = 96.0, kBarGap = 16.0, kBarWidth = 18.0;

} // namespace

void
ScatterPlot::setLabels(const std::string& title,
                       const std::string& x_label,
                       const std::string& y_label,
                       const std::string& value_label)
{
  title_ = title;
  x_label_ = x_label;
  y_label_ = y_label;
  value_label_ = value_label;
}

void
ScatterPlot::setPoints(const std::vector<double>& x,
                       const std::vector<double>& y,
                       const std::vector<double>& value)
{
  if (x.size() != y.size() || x.size() != value.size())
    throw PlotError("ScatterPlot::setPoints: " + std::to_string(x.size()) + " x, "
                    + std::to_string(y.size()) + " y and "
                    + std::to_string(value.size()) + " values");
  x_ = x;
  y_ = y;
  value_ = value;
}

void
ScatterPlot::setValueRange(double lo, double hi)
{
  if (!(std::isfinite(lo) && std::isfinite(hi) && lo < hi))
    throw PlotError("ScatterPlot::setValueRange: need finite lo < hi");
  fixed_range_ = true;
  lo_ = lo;
  hi_ = hi;
}

void
ScatterPlot::draw(Canvas& canvas, double x, double y, double width, double height) const
{
  PlotAxes axes(x, y, width, height, kBarMargin);
  std::vector<std::size_t> order;
  Interval xr, yr, vr;
  for (std::size_t i = 0; i < x_.size(); ++i) {
    if (!std::isfinite(x_[i]) || !std::isfinite(y_[i]) || !std::isfinite(value_[i]))
      continue;
    order.push_back(i);
    xr.add(x_[i]);
    yr.add(y_[i]);
    vr.add(value_[i]);
  }
  double lo = lo_, hi = hi_;
  if (!fixed_range_ && !vr.empty()) {
    lo = vr.lo;
    hi = vr.hi > vr.lo ? vr.hi : vr.lo + 1.0;
  }
  axes.setRanges(xr, yr, true, 0.02);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return value_[a] < value_[b];
  });

  axes.drawGrid(canvas);
  canvas.clip(axes.left(), axes.top(), axes.width(), axes.height());
  const double r = radius_ > 0.0          ? radius_
                   : order.size() < 5000  ? 2.2
                   : order.size() < 40000 ? 1.4
                                          : 0.9;
  for (const std::size_t i : order) {
    const Colour c = viridis((value_[i] - lo) / (hi - lo));
    canvas.fillRectangle(axes.px(x_[i]) - r, axes.py(y_[i]) - r, 2.0 * r, 2.0 * r, c);
  }
  if (!scale_unit_.empty())
    axes.drawScaleBar(canvas, scale_unit_);
  canvas.resetClip();
  axes.drawFrame(canvas, title_, x_label_, y_label_);

  // Colour bar: lo at the bottom, hi at the top, ticks with numbers, label on the
  // right.
  const double bx = axes.left() + axes.width() + kBarGap, top = axes.top(),
               bottom = axes.top() + axes.height();
  const int steps = 128;
  for (int k = 0; k < steps; ++k) {
    const double y0 = bottom - (k + 1) * (bottom - top) / steps;
    canvas.fillRectangle(
        bx, y0, kBarWidth, (bottom - top) / steps + 0.6, viridis((k + 0.5) / steps));
  }
  canvas.strokeRectangle(bx, top, kBarWidth, bottom - top, kBlack, 1.0);
  const AxisTicks ticks = computeTicks(lo, hi, 5);
  double widest = 0.0;
  for (const double v : ticks.values) {
    const double py = bottom - (v - lo) / (hi - lo) * (bottom - top);
    const std::string s = formatTick(v, ticks.decimals);
    canvas.line(bx + kBarWidth, py, bx + kBarWidth + 5.0, py, kBlack, 1.2);
    canvas.text(
        bx + kBarWidth + 8.0, py, s, axes.fonts.tick, TextAlign::LEFT, false, kBlack);
    widest = std::max(widest, canvas.textWidth(s, axes.fonts.tick));
  }
  canvas.text(bx + kBarWidth + 22.0 + widest,
              0.5 * (top + bottom),
              value_label_,
              axes.fonts.label,
              TextAlign::CENTRE,
              false,
              kBlack,
              90.0);
}

} // namespace io
} // namespace pcl_wgicp

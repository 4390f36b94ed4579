#include <pcl_wgicp/io/plot_axes.h>
#include <pcl_wgicp/io/plot_ticks.h>

#include <algorithm>
#include <cmath>

namespace pcl_wgicp
{
namespace io
{

namespace
{

const Colour kGrid{ 0.88, 0.88, 0.88 };
const Colour kText{ 0.1, 0.1, 0.1 };

// Room for the title (top), tick numbers and labels (left, bottom).
constexpr double kTopMargin = 34.0, kLeftMargin = 70.0, kBottomMargin = 50.0;

/** Widen an interval to a non-zero span and pad it. */
Interval
padded(Interval r, double pad)
{
  if (r.empty())
    r.lo = 0.0, r.hi = 1.0;
  if (!(r.hi - r.lo > 1e-12 * std::max(1.0, std::abs(r.lo)))) {
    const double half = std::max(0.5, 0.05 * std::abs(r.lo));
    r.lo -= half, r.hi += half;
  }
  const double span = r.hi - r.lo;
  r.lo -= pad * span;
  r.hi += pad * span;
  return r;
}

} // namespace

void
Interval::add(double v)
{
  if (!std::isfinite(v))
    return;
  lo = std::min(lo, v);
  hi = std::max(hi, v);
}

PlotAxes::PlotAxes(double x, double y, double w, double h, double right_margin)
    : left_(x + kLeftMargin), top_(y + kTopMargin),
      width_(std::max(10.0, w - kLeftMargin - right_margin)),
      height_(std::max(10.0, h - kTopMargin - kBottomMargin))
{
  x_.lo = y_.lo = 0.0;
  x_.hi = y_.hi = 1.0;
}

void
PlotAxes::setRanges(Interval x, Interval y, bool equal_aspect, double pad)
{
  x_ = padded(x, pad);
  y_ = padded(y, pad);
  if (!equal_aspect)
    return;
  // Same metres per pixel on both axes: grow the range that is too short, about its
  // centre.
  const double sx = (x_.hi - x_.lo) / width_, sy = (y_.hi - y_.lo) / height_;
  const double s = std::max(sx, sy);
  const double cx = 0.5 * (x_.lo + x_.hi), cy = 0.5 * (y_.lo + y_.hi);
  x_.lo = cx - 0.5 * s * width_, x_.hi = cx + 0.5 * s * width_;
  y_.lo = cy - 0.5 * s * height_, y_.hi = cy + 0.5 * s * height_;
}

double
PlotAxes::px(double x) const
{
  return left_ + (x - x_.lo) / (x_.hi - x_.lo) * width_;
}

double
PlotAxes::py(double y) const
{
  return top_ + (1.0 - (y - y_.lo) / (y_.hi - y_.lo)) * height_;
}

void
PlotAxes::drawGrid(Canvas& canvas) const
{
  const int x_target = std::max(2, static_cast<int>(width_ / 90.0));
  const int y_target = std::max(2, static_cast<int>(height_ / 70.0));
  for (const double v : computeTicks(x_.lo, x_.hi, x_target).values)
    canvas.line(px(v), top_, px(v), top_ + height_, kGrid, 1.0);
  for (const double v : computeTicks(y_.lo, y_.hi, y_target).values)
    canvas.line(left_, py(v), left_ + width_, py(v), kGrid, 1.0);
}

void
PlotAxes::drawFrame(Canvas& canvas,
                    const std::string& title,
                    const std::string& x_label,
                    const std::string& y_label) const
{
  canvas.strokeRectangle(left_, top_, width_, height_, kBlack, 1.2);
  const int x_target = std::max(2, static_cast<int>(width_ / 90.0));
  const int y_target = std::max(2, static_cast<int>(height_ / 70.0));
  const AxisTicks xt = computeTicks(x_.lo, x_.hi, x_target);
  const AxisTicks yt = computeTicks(y_.lo, y_.hi, y_target);
  const double bottom = top_ + height_;
  for (const double v : xt.values) {
    canvas.line(px(v), bottom, px(v), bottom + 5.0, kBlack, 1.2);
    canvas.text(px(v),
                bottom + 15.0,
                formatTick(v, xt.decimals),
                fonts.tick,
                TextAlign::CENTRE,
                false,
                kText);
  }
  double widest = 0.0;
  for (const double v : yt.values) {
    const std::string s = formatTick(v, yt.decimals);
    canvas.line(left_ - 5.0, py(v), left_, py(v), kBlack, 1.2);
    canvas.text(left_ - 8.0, py(v), s, fonts.tick, TextAlign::RIGHT, false, kText);
    widest = std::max(widest, canvas.textWidth(s, fonts.tick));
  }
  canvas.text(left_ + 0.5 * width_,
              bottom + 36.0,
              x_label,
              fonts.label,
              TextAlign::CENTRE,
              false,
              kText);
  canvas.text(left_ - 18.0 - widest,
              top_ + 0.5 * height_,
              y_label,
              fonts.label,
              TextAlign::CENTRE,
              false,
              kText,
              90.0);
  canvas.text(left_ + 0.5 * width_,
              top_ - 17.0,
              title,
              fonts.title,
              TextAlign::CENTRE,
              true,
              kText);
}

void
PlotAxes::drawScaleBar(Canvas& canvas, const std::string& unit) const
{
  const double per_pixel = (x_.hi - x_.lo) / width_;
  const double length = roundScaleLength(0.2 * (x_.hi - x_.lo));
  if (!(length > 0.0))
    return;
  const double bar = length / per_pixel;
  const double x1 = left_ + width_ - 16.0, x0 = x1 - bar, y = top_ + height_ - 16.0;
  const std::string label
      = formatTick(length, length < 1.0 ? computeTicks(0.0, length, 1).decimals : 0)
        + " " + unit;
  const double box_w = std::max(bar, canvas.textWidth(label, fonts.tick)) + 14.0;
  canvas.fillRectangle(x1 - 0.5 * bar - 0.5 * box_w,
                       y - 28.0,
                       box_w,
                       36.0,
                       Colour{ 1.0, 1.0, 1.0 },
                       0.85);
  canvas.line(x0, y, x1, y, kBlack, 3.0);
  canvas.line(x0, y - 5.0, x0, y + 4.0, kBlack, 1.5);
  canvas.line(x1, y - 5.0, x1, y + 4.0, kBlack, 1.5);
  canvas.text(
      0.5 * (x0 + x1), y - 14.0, label, fonts.tick, TextAlign::CENTRE, false, kBlack);
}

} // namespace io
} // namespace pcl_wgicp

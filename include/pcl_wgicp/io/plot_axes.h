/*
 * pcl_wgicp — the axes of a plot: data-to-picture mapping, frame, grid, ticks with
 * numbers, axis labels, title and a scale bar. XyPlot and ScatterPlot draw their data
 * inside it.
 */
#pragma once

#include <pcl_wgicp/io/plot_canvas.h>

#include <string>

namespace pcl_wgicp
{
namespace io
{

/** \brief A closed data interval; empty (lo > hi) until something is added. */
struct Interval {
  double lo = 1e300;  ///< lower end
  double hi = -1e300; ///< upper end

  /** \brief Grow to hold v (non-finite values are ignored). */
  void add(double v);
  /** \brief True when nothing was added. */
  bool empty() const
  {
    return lo > hi;
  }
};

/** \brief Text sizes of the plots (pixels / points), chosen to be readable at 100 %
 * zoom. */
struct PlotFonts {
  double title = 15.0; ///< panel title, bold
  double label = 14.0; ///< axis labels
  double tick = 12.5;  ///< tick numbers, legend, annotations
};

/** \brief The axes of one panel. */
class PlotAxes
{
public:
  /** \brief Axes inside the panel rectangle (x, y, w, h); right_margin leaves room on
   * the right (e.g. for a colour bar). */
  PlotAxes(double x, double y, double w, double h, double right_margin = 18.0);

  /** \brief Set the data ranges (padded by `pad` of the span; a zero span is widened);
   * with equal_aspect one metre is as long on x as on y and the shorter range grows. */
  void setRanges(Interval x, Interval y, bool equal_aspect, double pad = 0.04);

  /** \brief Picture x of data x. */
  double px(double x) const;
  /** \brief Picture y of data y (y grows upwards). */
  double py(double y) const;

  /** \brief Left edge of the data area. */
  double left() const
  {
    return left_;
  }
  /** \brief Top edge of the data area. */
  double top() const
  {
    return top_;
  }
  /** \brief Width of the data area. */
  double width() const
  {
    return width_;
  }
  /** \brief Height of the data area. */
  double height() const
  {
    return height_;
  }
  /** \brief The data range shown on x. */
  const Interval& xRange() const
  {
    return x_;
  }
  /** \brief The data range shown on y. */
  const Interval& yRange() const
  {
    return y_;
  }

  /** \brief Grid lines and the frame with ticks and their numbers. */
  void drawGrid(Canvas& canvas) const;
  /** \brief Frame, tick numbers, axis labels and the title (draw after the data). */
  void drawFrame(Canvas& canvas,
                 const std::string& title,
                 const std::string& x_label,
                 const std::string& y_label) const;
  /** \brief A scale bar at the bottom right, about a fifth of the width, labelled with
   * unit. */
  void drawScaleBar(Canvas& canvas, const std::string& unit) const;

  /** \brief Fonts used. */
  PlotFonts fonts;

private:
  double left_, top_, width_, height_;
  Interval x_, y_;
};

} // namespace io
} // namespace pcl_wgicp

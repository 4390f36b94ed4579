/*
 * pcl_wgicp — a top-view scatter plot: points coloured by a value (viridis-like ramp),
 * axes in metres with one scale for x and y, a labelled colour bar with numbers and a
 * scale bar.
 *
 *   pcl_wgicp::io::ScatterPlot plot;
 *   plot.setLabels("Weights", "x (m)", "y (m)", "weight");
 *   plot.setPoints(xs, ys, weights);
 *   plot.setValueRange(0.0, 1.0);
 *   plot.save("weights.png", 900, 800);   // or .svg / .pdf
 *
 * Points are drawn in increasing value, so high values lie on top; points with a
 * non-finite coordinate or value are skipped.
 */
#pragma once

#include <pcl_wgicp/io/plot_figure.h>

#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace io
{

/** \brief A top-view scatter panel with a colour bar. */
class ScatterPlot : public Panel
{
public:
  /** \brief Title, axis labels (with units) and the colour bar's label. */
  void setLabels(const std::string& title,
                 const std::string& x_label,
                 const std::string& y_label,
                 const std::string& value_label);

  /** \brief The points; all three of the same length (else PlotError). */
  void setPoints(const std::vector<double>& x,
                 const std::vector<double>& y,
                 const std::vector<double>& value);

  /** \brief Value range of the colour ramp (lo < hi); default: the finite values'
   * range. */
  void setValueRange(double lo, double hi);

  /** \brief Dot radius in pixels / points (default 0: chosen from the number of
   * points). */
  void setPointRadius(double radius)
  {
    radius_ = radius;
  }

  /** \brief Unit written on the scale bar (default "m"; empty: no scale bar). */
  void setScaleUnit(const std::string& unit)
  {
    scale_unit_ = unit;
  }

  /** \brief Draw into a rectangle of a canvas (see saveFigure). */
  void
  draw(Canvas& canvas, double x, double y, double width, double height) const override;

private:
  std::string title_, x_label_, y_label_, value_label_, scale_unit_ = "m";
  std::vector<double> x_, y_, value_;
  bool fixed_range_ = false;
  double lo_ = 0.0, hi_ = 1.0, radius_ = 0.0;
};

} // namespace io
} // namespace pcl_wgicp

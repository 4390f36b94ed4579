/*
 * pcl_wgicp — an XY plot: lines, markers and error bars with axes labelled in units,
 * round ticks, a grid and a legend; an equal-aspect mode with a scale bar for
 * trajectories seen from above.
 *
 *   pcl_wgicp::io::XyPlot plot;
 *   plot.setLabels("Trajectories", "x (m)", "y (m)");
 *   plot.setEqualAspect(true, "m");
 *   plot.addSeries({"reference", xs, ys});
 *   plot.addMarker(0.0, 0.0, "start");
 *   plot.save("trajectory.png", 700, 640);   // or .svg / .pdf
 *
 * Non-finite values are skipped (a line is broken there).
 */
#pragma once

#include <pcl_wgicp/io/plot_figure.h>

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace pcl_wgicp
{
namespace io
{

class PlotAxes;

/** \brief One data series of an XyPlot. */
struct PlotSeries {
  /** \brief A series with its name, data, colour and line width. */
  PlotSeries(std::string name = "",
             std::vector<double> x = {},
             std::vector<double> y = {},
             const Colour& colour = Colour{},
             double line_width = 2.0)
      : name(std::move(name)), x(std::move(x)), y(std::move(y)), colour(colour),
        line_width(line_width)
  {
  }

  std::string name;           ///< legend entry (empty: not in the legend)
  std::vector<double> x;      ///< abscissae
  std::vector<double> y;      ///< ordinates, as many as x
  Colour colour;              ///< line and marker colour
  double line_width;          ///< 0 = no line
  double marker_radius = 0.0; ///< 0 = no markers
  bool dashed = false;        ///< dashed line
  std::vector<double>
      y_low; ///< optional error bars: lower ends (empty or as many as y)
  std::vector<double>
      y_high; ///< optional error bars: upper ends (empty or as many as y)
};

/** \brief Where the legend goes; BEST picks the corner covering the fewest data points,
 * and when every corner covers some (and the plot is not equal-aspect) raises the top
 * of the y range until the legend sits above the data. */
enum class LegendPlace { BEST, TOP_LEFT, TOP_RIGHT, BOTTOM_LEFT, BOTTOM_RIGHT, NONE };

/** \brief Where XyPlot::draw puts things: the ranges shown and the legend's box, in the
 * canvas's pixels / points. */
struct XyLayout {
  double x_lo = 0.0, x_hi = 1.0;          ///< x range shown
  double y_lo = 0.0, y_hi = 1.0;          ///< y range shown
  LegendPlace legend = LegendPlace::NONE; ///< the corner taken (NONE: no legend)
  double legend_x = 0.0, legend_y = 0.0;  ///< the legend box's top-left corner
  double legend_w = 0.0, legend_h = 0.0;  ///< and its size
  std::size_t legend_covered = 0; ///< data points (4 each) and line samples under it
};

/** \brief An XY plot panel. */
class XyPlot : public Panel
{
public:
  /** \brief Title above the panel and the axis labels (with units, e.g. "x (m)"). */
  void setLabels(const std::string& title,
                 const std::string& x_label,
                 const std::string& y_label);

  /** \brief One unit on x is as long as on y (top views); with a non-empty unit a scale
   * bar labelled with it is drawn at the bottom right. Default off. */
  void setEqualAspect(bool equal, const std::string& scale_unit = "");

  /** \brief Always show y = 0 (error plots). Default off. */
  void setIncludeZeroY(bool include)
  {
    include_zero_y_ = include;
  }

  /** \brief Fix the x range instead of fitting the data (lo < hi). */
  void setXRange(double lo, double hi);

  /** \brief Legend placement (default BEST). */
  void setLegendPlace(LegendPlace place)
  {
    legend_place_ = place;
  }

  /** \brief Add a series; x and y must have the same length (else PlotError). */
  void addSeries(const PlotSeries& series);

  /** \brief A horizontal line across the plot at y, with a legend entry when name is
   * set. */
  void addReferenceLine(double y,
                        const std::string& name,
                        const Colour& colour,
                        bool dashed = true);

  /** \brief A ringed marker with a label next to it (e.g. the start of a trajectory).
   */
  void addMarker(double x,
                 double y,
                 const std::string& label,
                 const Colour& colour = Colour{ 1.0, 1.0, 1.0 });

  /** \brief Draw into a rectangle of a canvas (see saveFigure). */
  void
  draw(Canvas& canvas, double x, double y, double width, double height) const override;

  /** \brief Where draw() would put the ranges and the legend in that rectangle (the
   * canvas measures the legend's text; nothing is drawn). */
  XyLayout
  layout(Canvas& canvas, double x, double y, double width, double height) const;

private:
  XyLayout arrange(Canvas& canvas, PlotAxes& axes) const;

  struct Reference {
    double y;
    std::string name;
    Colour colour;
    bool dashed;
  };
  struct Marker {
    double x, y;
    std::string label;
    Colour colour;
  };

  std::string title_, x_label_, y_label_, scale_unit_;
  bool equal_aspect_ = false, include_zero_y_ = false, fixed_x_ = false;
  double x_lo_ = 0.0, x_hi_ = 1.0;
  LegendPlace legend_place_ = LegendPlace::BEST;
  std::vector<PlotSeries> series_;
  std::vector<Reference> references_;
  std::vector<Marker> markers_;
};

} // namespace io
} // namespace pcl_wgicp

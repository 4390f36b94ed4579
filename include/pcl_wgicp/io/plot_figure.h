/*
 * pcl_wgicp — a figure of the plotting module: one or more panels side by side in one
 * file.
 */
#pragma once

#include <pcl_wgicp/io/plot_canvas.h>

#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace io
{

/** \brief Something that draws itself into a rectangle of a canvas (a plot). */
class Panel
{
public:
  virtual ~Panel() = default;

  /** \brief Draw into the rectangle (x, y, width, height) of the canvas. */
  virtual void
  draw(Canvas& canvas, double x, double y, double width, double height) const = 0;

  /** \brief This panel alone as a picture; the format follows the extension (.png,
   * .svg, .pdf). \throws PlotError */
  void save(const std::string& path, int width, int height) const;
};

/** \brief Panels side by side, left to right, in one picture.
 * \param[in] path   output file (.png, .svg or .pdf)
 * \param[in] panels the panels (null entries are left blank)
 * \param[in] widths the width of each panel (pixels / points, as many as panels)
 * \param[in] height the picture's height
 * \throws PlotError on a bad file, size or a widths/panels mismatch
 */
void saveFigure(const std::string& path,
                const std::vector<const Panel*>& panels,
                const std::vector<int>& widths,
                int height);

} // namespace io
} // namespace pcl_wgicp

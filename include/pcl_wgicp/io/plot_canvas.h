/*
 * pcl_wgicp — the drawing surface of the plotting module (Cairo underneath, hidden
 * here).
 *
 * The file format follows the extension: .png (raster, 1 unit = 1 pixel), .svg or .pdf
 * (vector, 1 unit = 1 point). Coordinates run from the top-left corner, x to the right,
 * y down.
 */
#pragma once

#include <pcl_wgicp/io/plot_colour.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace pcl_wgicp
{
namespace io
{

/** \brief Thrown when a picture cannot be made or written; what() is one line naming
 * the file. */
class PlotError : public std::runtime_error
{
public:
  using std::runtime_error::runtime_error;
};

/** \brief Horizontal placement of a text relative to its anchor point. */
enum class TextAlign { LEFT, CENTRE, RIGHT };

/** \brief A picture being drawn; finish() writes it. It is drawn into a temporary
 * sibling of its file (common/atomic_file.h) and appears under its name only when
 * finish() succeeds; a canvas destroyed without finish() leaves no file. */
class Canvas
{
public:
  /** \brief Start a white picture.
   * \param[in] path   output file; .png, .svg or .pdf (case-insensitive)
   * \param[in] width  width in pixels / points, 16 .. 16384
   * \param[in] height height in pixels / points, 16 .. 16384
   * \throws PlotError on an unknown extension, a bad size or a file that cannot be
   * created
   */
  Canvas(const std::string& path, int width, int height);
  ~Canvas();
  Canvas(const Canvas&) = delete;
  Canvas& operator=(const Canvas&) = delete;

  /** \brief Width in pixels / points. */
  int width() const;
  /** \brief Height in pixels / points. */
  int height() const;

  /** \brief A straight line segment. */
  void line(double x0,
            double y0,
            double x1,
            double y1,
            const Colour& colour,
            double width,
            bool dashed = false);

  /** \brief Connected segments; a non-finite point breaks the line there. */
  void polyline(const std::vector<std::pair<double, double>>& points,
                const Colour& colour,
                double width,
                bool dashed = false);

  /** \brief A filled circle, with an outline when outline_width > 0. */
  void circle(double x,
              double y,
              double radius,
              const Colour& fill,
              const Colour& outline = Colour{},
              double outline_width = 0.0);

  /** \brief A filled axis-aligned rectangle (alpha in [0, 1]). */
  void fillRectangle(
      double x, double y, double w, double h, const Colour& fill, double alpha = 1.0);

  /** \brief The outline of an axis-aligned rectangle. */
  void strokeRectangle(
      double x, double y, double w, double h, const Colour& colour, double width);

  /** \brief Text in DejaVu Sans (or the system's sans-serif font).
   * \param[in] x, y   the anchor: y is the vertical middle of the text
   * \param[in] size   font size in pixels / points
   * \param[in] angle  rotation in degrees, counter-clockwise (90 = reads bottom to top)
   */
  void text(double x,
            double y,
            const std::string& text,
            double size,
            TextAlign align = TextAlign::LEFT,
            bool bold = false,
            const Colour& colour = Colour{},
            double angle = 0.0);

  /** \brief The width the text takes at this size. */
  double textWidth(const std::string& text, double size, bool bold = false);

  /** \brief Restrict drawing to a rectangle until resetClip(). */
  void clip(double x, double y, double w, double h);
  /** \brief Draw everywhere again. */
  void resetClip();

  /** \brief Write the file; nothing can be drawn afterwards.
   * \throws PlotError when writing fails */
  void finish();

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

} // namespace io
} // namespace pcl_wgicp

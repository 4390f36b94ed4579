#include <pcl_wgicp/io/plot_canvas.h>

#include <pcl_wgicp/common/atomic_file.h>

#include <cairo-pdf.h>
#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>

namespace pcl_wgicp
{
namespace io
{

namespace
{

enum class Format { PNG, SVG, PDF };

Format
formatOf(const std::string& path)
{
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) {
    return std::tolower(c);
  });
  if (ext == ".png")
    return Format::PNG;
  if (ext == ".svg")
    return Format::SVG;
  if (ext == ".pdf")
    return Format::PDF;
  throw PlotError(path + ": unknown picture format '" + ext
                  + "' (use .png, .svg or .pdf)");
}

} // namespace

struct Canvas::Impl {
  std::string path;
  std::string tmp; // the picture is drawn here and renamed onto path by finish()
  Format format = Format::PNG;
  int width = 0, height = 0;
  cairo_surface_t* surface = nullptr;
  cairo_t* cr = nullptr;
  bool finished = false;

  void removeTemporary() const
  {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
  }

  void release()
  {
    if (cr)
      cairo_destroy(cr);
    if (surface)
      cairo_surface_destroy(surface);
    cr = nullptr;
    surface = nullptr;
  }

  void setSource(const Colour& c, double alpha = 1.0)
  {
    cairo_set_source_rgba(cr, c.r, c.g, c.b, alpha);
  }

  void setFont(double size, bool bold)
  {
    cairo_select_font_face(cr,
                           "DejaVu Sans",
                           CAIRO_FONT_SLANT_NORMAL,
                           bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, size);
  }

  void stroke(const Colour& colour, double width, bool dashed)
  {
    setSource(colour);
    cairo_set_line_width(cr, width);
    cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
    cairo_set_line_cap(cr, dashed ? CAIRO_LINE_CAP_BUTT : CAIRO_LINE_CAP_ROUND);
    const double dash[2]
        = { 6.0 * std::max(1.0, width / 1.5), 4.0 * std::max(1.0, width / 1.5) };
    cairo_set_dash(cr, dash, dashed ? 2 : 0, 0.0);
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0.0);
  }
};

Canvas::Canvas(const std::string& path, int width, int height) : impl_(new Impl)
{
  impl_->path = path;
  impl_->format = formatOf(path);
  if (width < 16 || height < 16 || width > 16384 || height > 16384)
    throw PlotError(path + ": picture size " + std::to_string(width) + " x "
                    + std::to_string(height) + " outside 16 .. 16384");
  impl_->width = width;
  impl_->height = height;
  // Fail now, not after all the drawing, when the file cannot be created; the
  // picture goes to a temporary sibling until finish() renames it into place.
  impl_->tmp = common::temporarySibling(path);
  if (std::FILE* f = std::fopen(impl_->tmp.c_str(), "wb"))
    std::fclose(f);
  else
    throw PlotError(path + ": cannot create the file");
  switch (impl_->format) {
  case Format::PNG:
    impl_->surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height);
    break;
  case Format::SVG:
    impl_->surface = cairo_svg_surface_create(impl_->tmp.c_str(), width, height);
    break;
  case Format::PDF:
    impl_->surface = cairo_pdf_surface_create(impl_->tmp.c_str(), width, height);
    break;
  }
  if (cairo_surface_status(impl_->surface) != CAIRO_STATUS_SUCCESS) {
    const std::string reason
        = cairo_status_to_string(cairo_surface_status(impl_->surface));
    impl_->release();
    impl_->removeTemporary();
    throw PlotError(path + ": cannot start the picture (" + reason + ")");
  }
  impl_->cr = cairo_create(impl_->surface);
  cairo_set_source_rgb(impl_->cr, 1.0, 1.0, 1.0);
  cairo_paint(impl_->cr);
}

Canvas::~Canvas()
{
  impl_->release();
  if (!impl_->finished) // never finished: no picture under the final name
    impl_->removeTemporary();
}

int
Canvas::width() const
{
  return impl_->width;
}

int
Canvas::height() const
{
  return impl_->height;
}

void
Canvas::line(double x0,
             double y0,
             double x1,
             double y1,
             const Colour& colour,
             double width,
             bool dashed)
{
  if (!std::isfinite(x0) || !std::isfinite(y0) || !std::isfinite(x1)
      || !std::isfinite(y1))
    return;
  cairo_move_to(impl_->cr, x0, y0);
  cairo_line_to(impl_->cr, x1, y1);
  impl_->stroke(colour, width, dashed);
}

void
Canvas::polyline(const std::vector<std::pair<double, double>>& points,
                 const Colour& colour,
                 double width,
                 bool dashed)
{
  bool open = false;
  for (const auto& p : points) {
    if (!std::isfinite(p.first) || !std::isfinite(p.second)) {
      open = false;
      continue;
    }
    if (open)
      cairo_line_to(impl_->cr, p.first, p.second);
    else
      cairo_move_to(impl_->cr, p.first, p.second);
    open = true;
  }
  impl_->stroke(colour, width, dashed);
}

void
Canvas::circle(double x,
               double y,
               double radius,
               const Colour& fill,
               const Colour& outline,
               double outline_width)
{
  if (!std::isfinite(x) || !std::isfinite(y) || !(radius > 0.0))
    return;
  cairo_new_path(impl_->cr);
  cairo_arc(impl_->cr, x, y, radius, 0.0, 2.0 * M_PI);
  impl_->setSource(fill);
  if (outline_width > 0.0) {
    cairo_fill_preserve(impl_->cr);
    impl_->stroke(outline, outline_width, false);
  } else
    cairo_fill(impl_->cr);
}

void
Canvas::fillRectangle(
    double x, double y, double w, double h, const Colour& fill, double alpha)
{
  cairo_rectangle(impl_->cr, x, y, w, h);
  impl_->setSource(fill, alpha);
  cairo_fill(impl_->cr);
}

void
Canvas::strokeRectangle(
    double x, double y, double w, double h, const Colour& colour, double width)
{
  cairo_rectangle(impl_->cr, x, y, w, h);
  cairo_set_line_join(impl_->cr, CAIRO_LINE_JOIN_MITER);
  impl_->setSource(colour);
  cairo_set_line_width(impl_->cr, width);
  cairo_stroke(impl_->cr);
}

void
Canvas::text(double x,
             double y,
             const std::string& text,
             double size,
             TextAlign align,
             bool bold,
             const Colour& colour,
             double angle)
{
  if (text.empty() || !std::isfinite(x) || !std::isfinite(y))
    return;
  cairo_t* cr = impl_->cr;
  impl_->setFont(size, bold);
  cairo_text_extents_t extents;
  cairo_text_extents(cr, text.c_str(), &extents);
  const double dx = align == TextAlign::LEFT     ? 0.0
                    : align == TextAlign::CENTRE ? -0.5 * extents.x_advance
                                                 : -extents.x_advance;
  cairo_save(cr);
  cairo_translate(cr, x, y);
  cairo_rotate(cr, -angle * M_PI / 180.0);
  // Cap height of DejaVu Sans is 0.73 em: shifting the baseline by half of it centres
  // the text.
  cairo_move_to(cr, dx, 0.365 * size);
  impl_->setSource(colour);
  cairo_show_text(cr, text.c_str());
  cairo_new_path(cr);
  cairo_restore(cr);
}

double
Canvas::textWidth(const std::string& text, double size, bool bold)
{
  impl_->setFont(size, bold);
  cairo_text_extents_t extents;
  cairo_text_extents(impl_->cr, text.c_str(), &extents);
  return extents.x_advance;
}

void
Canvas::clip(double x, double y, double w, double h)
{
  cairo_reset_clip(impl_->cr);
  cairo_rectangle(impl_->cr, x, y, w, h);
  cairo_clip(impl_->cr);
}

void
Canvas::resetClip()
{
  cairo_reset_clip(impl_->cr);
}

void
Canvas::finish()
{
  if (impl_->finished)
    return;
  impl_->finished = true;
  cairo_status_t status = cairo_status(impl_->cr);
  if (status == CAIRO_STATUS_SUCCESS) {
    if (impl_->format == Format::PNG)
      status = cairo_surface_write_to_png(impl_->surface, impl_->tmp.c_str());
    else {
      cairo_surface_finish(impl_->surface);
      status = cairo_surface_status(impl_->surface);
    }
  }
  impl_->release();
  if (status != CAIRO_STATUS_SUCCESS) {
    impl_->removeTemporary();
    throw PlotError(impl_->path + ": cannot write the picture ("
                    + cairo_status_to_string(status) + ")");
  }
  try {
    common::moveIntoPlace(impl_->tmp, impl_->path);
  } catch (const common::FileWriteError& e) {
    throw PlotError(e.what());
  }
}

} // namespace io
} // namespace pcl_wgicp

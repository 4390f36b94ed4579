#include <pcl_wgicp/io/plot_figure.h>

#include <numeric>

namespace pcl_wgicp
{
namespace io
{

void
Panel::save(const std::string& path, int width, int height) const
{
  saveFigure(path, { this }, { width }, height);
}

void
saveFigure(const std::string& path,
           const std::vector<const Panel*>& panels,
           const std::vector<int>& widths,
           int height)
{
  if (panels.empty() || panels.size() != widths.size())
    throw PlotError(path + ": " + std::to_string(panels.size()) + " panels but "
                    + std::to_string(widths.size()) + " widths");
  for (const int w : widths)
    if (w < 16)
      throw PlotError(path + ": panel width " + std::to_string(w) + " below 16");
  Canvas canvas(path, std::accumulate(widths.begin(), widths.end(), 0), height);
  double x = 0.0;
  for (std::size_t i = 0; i < panels.size(); ++i) {
    if (panels[i])
      panels[i]->draw(canvas, x, 0.0, widths[i], height);
    x += widths[i];
  }
  canvas.finish();
}

} // namespace io
} // namespace pcl_wgicp

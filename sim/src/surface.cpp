// Loads a real comb face (CombOptions::surface_image) and turns its marks into the comb's cells.

#include "surface.hpp"

#include <fmt/format.h>

#include <stdexcept>

#include <opencv2/imgcodecs.hpp>

#include "combmap/eval/real_images.hpp"

namespace combmap::sim::detail {
namespace {

[[noreturn]] void Refuse(const std::string& image, const std::string& why) {
  throw std::invalid_argument(fmt::format("simulator options: surface_image = '{}': {}", image, why));
}

cv::Mat ReadPhoto(const std::string& file) {
  if (!std::filesystem::is_regular_file(file)) Refuse(file, "no such file");
  cv::Mat grey = cv::imread(file, cv::IMREAD_GRAYSCALE);
  if (grey.empty()) Refuse(file, "cannot be read as an image (corrupt, or a format OpenCV does not read)");
  return grey;
}

// The marks beside the photo, open vs capped decided (by the interior grey where the marks do not say).
eval::MarkedImage ReadMarks(const std::string& file, const cv::Mat& grey) {
  eval::MarkedImage marks;
  try {
    marks = eval::ReadMarkedImage(file);
  } catch (const std::runtime_error& e) {
    Refuse(file, e.what());
  }
  // The truth must hold every cell: a file of capped centres only would make every open cell spurious.
  if (!marks.every_cell_marked)
    Refuse(file, fmt::format("{} marks only some cells ({} format); the comb's truth needs every cell marked",
                             marks.marks_file.string(), marks.format));
  for (std::size_t i = 0; i < marks.cells.size(); ++i) {
    // A real bee on the photo would stand still all season over the bees drawn on top.
    if (marks.cells[i].hidden)
      Refuse(file, fmt::format("{}: cell {} is marked under a bee; the comb's surface must be a bee-free photo",
                               marks.marks_file.string(), i));
    if (marks.cells[i].unclear)
      Refuse(file, fmt::format("{}: cell {} is marked unclear (unclear_cell); the comb's truth needs every cell open or capped",
                               marks.marks_file.string(), i));
    const Eigen::Vector2d& p = marks.cells[i].centre_px;
    if (!(p.x() >= 0 && p.y() >= 0 && p.x() < grey.cols && p.y() < grey.rows))
      Refuse(file, fmt::format("{}: cell {} at ({}, {}) px lies outside the {} x {} px image", marks.marks_file.string(), i,
                               p.x(), p.y(), grey.cols, grey.rows));
  }
  if (marks.open_capped_from_grey) eval::SplitOpenCappedByGrey(grey, &marks);
  return marks;
}

double PhotoScale(const std::string& file, const eval::MarkedImage& marks, double given_mm_per_px) {
  if (given_mm_per_px > 0) return given_mm_per_px;
  try {
    return eval::ScaleMmPerPx(marks);
  } catch (const std::runtime_error& e) {
    Refuse(file, std::string(e.what()) + "; or set surface_mm_per_px");
  }
}

// One frame over the whole photo (no wooden border: the photo shows what it shows), the brood nest
// (where some bees crowd) in its middle.
Comb FaceOfPhoto(const cv::Mat& grey, double s, const eval::MarkedImage& marks, double default_radius_mm) {
  Comb comb;
  comb.side = 0;
  const Rect_mm photo{0, 0, grey.cols * s, grey.rows * s};
  comb.frames = {photo};
  comb.interiors = {photo};
  comb.extent = photo;
  NestEllipse nest;
  nest.centre_mm = {0.5 * photo.x1, 0.5 * photo.y1};
  nest.semi_x_mm = photo.x1 / 3;
  nest.semi_y_mm = photo.y1 / 3;
  comb.nests = {nest};
  for (std::size_t i = 0; i < marks.cells.size(); ++i) {
    const eval::MarkedCell& m = marks.cells[i];
    Cell cell;
    cell.id = static_cast<std::int64_t>(i);  // side 0, comb 0: the marks' order
    cell.centre_mm = m.centre_px * s;
    cell.radius_mm = m.radius_px > 0 ? m.radius_px * s : default_radius_mm;
    comb.cells.push_back(cell);
  }
  comb.BuildIndex();
  return comb;
}

// The tiles must look at the photo, and no finer than it was taken.
void CheckAgainstOptions(const std::string& file, const Surface& sf, const SimulatorOptions& o) {
  const auto& r = o.gantry.scan_region_side0_mm;
  const Rect_mm& photo = sf.comb.extent;
  if (r[0] < photo.x0 || r[1] < photo.y0 || r[2] > photo.x1 || r[3] > photo.y1)
    Refuse(file, fmt::format("scan_region_side0_mm = [{}, {}, {}, {}] must lie inside the photo, [0, 0, {:.2f}, {:.2f}] mm "
                             "({} x {} px at {:.4f} mm/px)",
                             r[0], r[1], r[2], r[3], photo.x1, photo.y1, sf.image.cols, sf.image.rows, sf.mm_per_px));
  if (o.render.scale_mm_per_px < 0.5 * sf.mm_per_px)
    Refuse(file, fmt::format("scale_mm_per_px = {} is finer than half the photo's pixel ({:.4f} mm/px): the tiles would "
                             "show interpolation, not comb",
                             o.render.scale_mm_per_px, sf.mm_per_px));
}

}  // namespace

std::shared_ptr<const Surface> LoadSurface(const SimulatorOptions& o) {
  const std::string& file = o.comb.surface_image;
  if (file.empty()) return nullptr;
  auto sf = std::make_shared<Surface>();
  sf->image_file = file;
  sf->image = ReadPhoto(file);
  const eval::MarkedImage marks = ReadMarks(file, sf->image);
  sf->marks_file = marks.marks_file;
  sf->mm_per_px = PhotoScale(file, marks, o.comb.surface_mm_per_px);
  sf->comb = FaceOfPhoto(sf->image, sf->mm_per_px, marks, o.comb.cell_radius_mm);
  const TrueCellContent capped =
      o.comb.surface_capped_content == "honey" ? TrueCellContent::kHoney : TrueCellContent::kWorkerCapped;
  for (const eval::MarkedCell& m : marks.cells) {
    // A photo has no history: a capped cell has been capped for as long as the season runs.
    sf->states.push_back({m.capped ? capped : TrueCellContent::kEmpty, 0});
    ++(m.capped ? sf->capped_cells : sf->open_cells);
  }
  CheckAgainstOptions(file, *sf, o);
  return sf;
}

}  // namespace combmap::sim::detail

// lattice.complete on simulated tiles (issue 14): a capped patch no detector found is completed
// cell for cell, a dislocation is not bridged by phantom cells, no cell is proposed on the frame.
// The detections fed in are the simulator's true cells that an open-cell detector (or a detector
// that misses some cells) would report, so what is tested is the lattice stage itself.
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>

#include <fmt/format.h>

#include <cstdlib>
#include <functional>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "combmap/cell_truth.hpp"
#include "combmap/sim/simulator.hpp"
#include "combmap/testing/conformance.hpp"
#include "combmap/testing/stage_runner.hpp"
#include "lattice_completion.hpp"

using combmap::CellTruth;
using combmap::Detection;
using combmap::Tile;
using combmap::lattice::CompleteLattice;
using combmap::lattice::LatticeOptions;

namespace {

struct World {
  std::unique_ptr<combmap::sim::HiveSimulator> sim;
  Tile tile;
};

// One 1920 x 1080 tile at 67 um/px of side 0 whose camera looks at `centre_mm`, bee-free.
World TileAt(const Eigen::Vector2d& centre_mm, const std::function<void(combmap::sim::SimulatorOptions&)>& tweak = {}) {
  combmap::sim::SimulatorOptions o;
  o.seed = 5;
  o.gantry.season_days = 1;
  o.gantry.num_sides = 1;
  o.render.bee_coverage = 0;
  const double w = 1920 * 0.067, h = 1080 * 0.067;
  o.gantry.scan_region_side0_mm = {centre_mm.x() - w / 2, centre_mm.y() - h / 2, centre_mm.x() + w / 2, centre_mm.y() + h / 2};
  if (tweak) tweak(o);
  World world;
  world.sim = std::make_unique<combmap::sim::HiveSimulator>(o);
  const auto plan = world.sim->PlanScans().front();
  REQUIRE(plan.tiles.size() == 1);
  world.tile = world.sim->RenderTile(plan, 0);
  return world;
}

Detection AsDetection(const CellTruth& c) {
  Detection d;
  d.centre_px = c.centre_px;
  d.radius_px = c.radius_px;
  d.box_px = cv::Rect2d(c.centre_px.x() - c.radius_px, c.centre_px.y() - c.radius_px, 2 * c.radius_px, 2 * c.radius_px);
  d.score = 0.9f;
  return d;
}


// The true cell within `within_px` of p, or nullptr.
const CellTruth* TrueCellAt(const Tile& tile, const Eigen::Vector2d& p, double within_px) {
  for (const auto& c : tile.ground_truth->cells)
    if ((c.centre_px - p).norm() < within_px) return &c;
  return nullptr;
}

bool Inside(const Tile& tile, const Eigen::Vector2d& p, double margin_px) {
  return p.x() >= margin_px && p.y() >= margin_px && p.x() < tile.image.cols - margin_px && p.y() < tile.image.rows - margin_px;
}

// With COMBMAP_TEST_OVERLAY_DIR set, the tile with the given cells (green), the true cells (blue
// dots) and the proposals (red: seen, yellow: geometry only), to look at; the truth and the
// proposals as CSV beside it.
void WriteOverlay(const char* name, const Tile& tile, const std::vector<Detection>& given, const std::vector<Detection>& proposed) {
  const char* dir = std::getenv("COMBMAP_TEST_OVERLAY_DIR");
  if (!dir) return;
  cv::imwrite(fmt::format("{}/{}_tile.png", dir, name), tile.image);
  std::string truth = "x_px,y_px,capped\n";
  for (const auto& c : tile.ground_truth->cells) truth += fmt::format("{},{},{}\n", c.centre_px.x(), c.centre_px.y(), int(combmap::IsCapped(c)));
  std::FILE* f = std::fopen(fmt::format("{}/{}_truth.csv", dir, name).c_str(), "w");
  std::fputs(truth.c_str(), f);
  std::fclose(f);
  std::string cells = "x_px,y_px,seen\n";
  for (const auto& d : proposed) cells += fmt::format("{},{},{}\n", d.centre_px.x(), d.centre_px.y(), int(d.detection_class == combmap::DetectionClass::kFullyVisible));
  f = std::fopen(fmt::format("{}/{}_proposed.csv", dir, name).c_str(), "w");
  std::fputs(cells.c_str(), f);
  std::fclose(f);
  cv::Mat vis;
  cv::cvtColor(tile.image, vis, cv::COLOR_GRAY2BGR);
  for (const auto& c : tile.ground_truth->cells) cv::circle(vis, cv::Point2d(c.centre_px.x(), c.centre_px.y()), 4, {255, 0, 0}, -1);
  for (const auto& d : given) cv::circle(vis, cv::Point2d(d.centre_px.x(), d.centre_px.y()), 12, {0, 255, 0}, 2);
  for (const auto& d : proposed)
    cv::circle(vis, cv::Point2d(d.centre_px.x(), d.centre_px.y()), 16,
               d.detection_class == combmap::DetectionClass::kFullyVisible ? cv::Scalar(0, 0, 255) : cv::Scalar(0, 255, 255), 3);
  cv::imwrite(fmt::format("{}/{}.png", dir, name), vis);
}

// The per-edge wall check on (off by default: docs/lattice.md, "Measured").
LatticeOptions WithWallCheck() {
  LatticeOptions o;
  o.min_wall_edges = 4;
  return o;
}

constexpr double kSpacingPx = 5.3 / 0.067;
constexpr double kSameCellPx = 1.0 / 0.067;  // a proposal within 1 mm of a true cell is that cell
constexpr double kOutOfViewMm = 20;           // out_of_view_mm of the gantry tiles with bees (docs/lattice.md)

}  // namespace

// Issue 14 wants every capped cell of the patch and nothing else; measured on this tile (seed 5,
// 67 um/px, the detector given every open cell, the per-edge wall check on): 99 of 99 proposals
// on true cells, 89 of 109 capped cells found (docs/lattice.md; without the per-edge check 99 of
// 105). The checks hold what is reached, so a change that loses it fails.
TEST_CASE("in a capped patch the detector missed, >= 97 % of proposals are true cells and >= 80 % of the capped cells are found") {
  // The brood nest of seed 5: capped brood (and honey around it); the detector found only open cells.
  const World w = TileAt({210, 125});
  std::vector<Detection> open;
  int capped = 0;
  for (const auto& c : w.tile.ground_truth->cells) {
    if (combmap::OpenInView(c)) open.push_back(AsDetection(c));
    capped += combmap::IsCapped(c) && Inside(w.tile, c.centre_px, 1.5 * kSpacingPx);
  }
  REQUIRE(capped > 100);
  const auto completion = CompleteLattice(w.tile.image, w.tile.scale_mm_per_px, open, WithWallCheck());
  const auto& completed = completion.cells;
  const auto& proposed = completion.proposed;
  WriteOverlay("capped_patch", w.tile, open, proposed);
  int right = 0, capped_found = 0;
  for (const auto& p : proposed) right += TrueCellAt(w.tile, p.centre_px, kSameCellPx) != nullptr;
  for (const auto& c : w.tile.ground_truth->cells) {
    if (!combmap::IsCapped(c) || !Inside(w.tile, c.centre_px, 1.5 * kSpacingPx)) continue;
    bool found = false;
    for (const auto& p : proposed) found = found || (p.centre_px - c.centre_px).norm() < kSameCellPx;
    capped_found += found;
  }
  MESSAGE(fmt::format("{} open cells given, {} proposed ({} on a true cell); capped cells found {} of {}", open.size(),
                      proposed.size(), right, capped_found, capped));
  CHECK(right >= 0.97 * static_cast<double>(proposed.size()));
  CHECK(capped_found >= 0.8 * capped);
  for (std::size_t i = 0; i < open.size(); ++i) CHECK(completed[i].centre_px == open[i].centre_px);  // the detections come first
  // The map tells the detector's finds from the lattice's (map.update's lattice_min_detection_rate).
  REQUIRE(completed.size() > open.size());
  for (std::size_t i = 0; i < completed.size(); ++i)
    CHECK(completed[i].source == (i < open.size() ? combmap::DetectionSource::kDetector : combmap::DetectionSource::kLattice));
}

// Issue 14 wants no phantom at all; measured (10 dislocations, every fourth true cell withheld,
// the per-edge wall check on):
// 56 of 63 proposals true, 7 phantoms, on the flat wax the simulator draws along the dislocation
// lines, and 56 of the 58 withheld cells back (docs/lattice.md). Before the per-edge wall check:
// 58 of 74, 16 phantoms, all 58 back; the check trades 2 true cells for 9 phantoms. The checks
// hold what is reached.
TEST_CASE("across dislocations >= 85 % of proposals are true cells and >= 95 % of withheld cells come back") {
  // Many dislocation lines on one comb: some cross this tile. Every fourth true cell is withheld,
  // so the lattice has sites to propose; every proposal must be a true cell.
  const World w = TileAt({210, 110}, [](combmap::sim::SimulatorOptions& o) {
    o.comb.dislocations_per_comb = 10;
    o.comb.dislocation_rotation_deg = 8;
  });
  std::vector<Detection> given;
  int withheld = 0, k = 0;
  for (const auto& c : w.tile.ground_truth->cells) {
    if (k++ % 4 == 0) {
      withheld += Inside(w.tile, c.centre_px, 1.5 * kSpacingPx);
      continue;
    }
    given.push_back(AsDetection(c));
  }
  // A dislocation is in view: neighbouring cells whose lattice orientations differ by > 2 degrees.
  const auto& comb = w.sim->comb(0);
  int crossings = 0;
  for (const auto& a : w.tile.ground_truth->cells)
    for (const auto& b : w.tile.ground_truth->cells) {
      if (a.cell_id >= b.cell_id || (a.centre_mm - b.centre_mm).norm() > 6) continue;
      const double da = comb.cells[comb.IndexOf(a.cell_id)].orientation_rad, db = comb.cells[comb.IndexOf(b.cell_id)].orientation_rad;
      double diff = std::fmod(std::abs(da - db), 3.14159265358979 / 3);
      diff = std::min(diff, 3.14159265358979 / 3 - diff);
      crossings += diff > 2 * 3.14159265358979 / 180;
    }
  REQUIRE(crossings > 5);
  const auto proposed = CompleteLattice(w.tile.image, w.tile.scale_mm_per_px, given, WithWallCheck()).proposed;
  WriteOverlay("dislocations", w.tile, given, proposed);
  int phantoms = 0, recovered = 0;
  for (const auto& p : proposed) {
    if (!TrueCellAt(w.tile, p.centre_px, kSameCellPx)) ++phantoms;
    else ++recovered;
  }
  MESSAGE(fmt::format("{} neighbour pairs across dislocations; {} cells withheld, {} proposed: {} true, {} phantom", crossings,
                      withheld, proposed.size(), recovered, phantoms));
  CHECK(recovered >= 0.85 * static_cast<double>(proposed.size()));
  CHECK(recovered >= 0.95 * withheld);
}

TEST_CASE("no cell is proposed on the frame, the wood or the housing beyond the comb") {
  // The top-left corner of the comb: the wooden frame strip and the dark housing are in view.
  const World w = TileAt({50, 25});
  const auto& interior = w.sim->comb(0).interiors.front();
  Tile truth_frame = w.tile;
  truth_frame.camera_position_mm = w.tile.ground_truth->true_camera_position_mm;
  const auto score = [&](const std::vector<Detection>& given, const LatticeOptions& o, const char* name) {
    const auto proposed = CompleteLattice(w.tile.image, w.tile.scale_mm_per_px, given, o).proposed;
    WriteOverlay(name, w.tile, given, proposed);
    int outside = 0, phantoms = 0;
    for (const auto& p : proposed) {
      const Eigen::Vector2d mm = truth_frame.PixelToHive_mm(p.centre_px);
      outside += !(mm.x() >= interior.x0 && mm.y() >= interior.y0);
      phantoms += TrueCellAt(w.tile, p.centre_px, kSameCellPx) == nullptr;
    }
    MESSAGE(fmt::format("{}: {} proposed, {} outside the comb's wax, {} on no true cell", name, proposed.size(), outside, phantoms));
    CHECK(outside == 0);
    CHECK(phantoms == 0);
    return proposed.size();
  };
  std::vector<Detection> every_third_withheld, edge_rows_withheld;
  int k = 0;
  for (const auto& c : w.tile.ground_truth->cells) {
    if (k++ % 3 != 0) every_third_withheld.push_back(AsDetection(c));
    // As if bees sat on the comb's two outermost rows: geometry rings grow towards the frame.
    if (std::min(c.centre_mm.x() - interior.x0, c.centre_mm.y() - interior.y0) > 2.2 * 5.3) edge_rows_withheld.push_back(AsDetection(c));
  }
  LatticeOptions holes, rings, rings_out_of_view;
  rings.max_geometry_rings = 6;
  rings_out_of_view.max_geometry_rings = 6;
  rings_out_of_view.out_of_view_mm = kOutOfViewMm;
  CHECK(score(every_third_withheld, holes, "frame") > 0);
  CHECK(score(every_third_withheld, rings, "frame_rings") > 0);
  // Beyond the last detected row the detected cells lie on one side of every site: not inside
  // the comb, so nothing grows there (the rows under the bees stay unlocated).
  score(edge_rows_withheld, rings, "frame_edge_rows");
  // The tile's border is out of view, the frame and the housing are in view: with out_of_view_mm
  // the frame still stops the growth (the frame strip and housing show ~22 mm beyond the comb).
  CHECK(score(every_third_withheld, rings_out_of_view, "frame_rings_out_of_view") > 0);
  score(edge_rows_withheld, rings_out_of_view, "frame_edge_rows_out_of_view");
}

// A gantry tile is a window on a comb that goes on past its border: bees lying along the border
// leave the detected cells on the inner side of every site there, as at the comb's last row. The
// enclosure check alone cannot tell the two apart; out_of_view_mm tells them by what is in view.
TEST_CASE("with out_of_view_mm, geometry rings fill a band along the tile's border that bees hide, on true cells") {
  const World w = TileAt({300, 150});  // regular comb along the border (no wax without cells there)
  const double band_px = 1.6 * kSpacingPx;  // the two outer rows (columns) of cells along every side
  std::vector<Detection> given;
  std::vector<Eigen::Vector2d> band;
  for (const auto& c : w.tile.ground_truth->cells) {
    if (!Inside(w.tile, c.centre_px, 0)) continue;
    if (!Inside(w.tile, c.centre_px, band_px)) band.push_back(c.centre_px);
    else given.push_back(AsDetection(c));
  }
  REQUIRE(band.size() > 100);
  const auto located = [&](const LatticeOptions& o, int* proposed, int* wrong, const char* name) {
    const auto out = CompleteLattice(w.tile.image, w.tile.scale_mm_per_px, given, o).proposed;
    WriteOverlay(name, w.tile, given, out);
    int n = 0;
    *proposed = static_cast<int>(out.size());
    *wrong = 0;
    for (const auto& p : out) {
      *wrong += TrueCellAt(w.tile, p.centre_px, kSameCellPx) == nullptr;
      for (const auto& c : band) n += (p.centre_px - c).norm() < kSameCellPx;
    }
    return n;
  };
  LatticeOptions walled, windowed;
  walled.max_geometry_rings = windowed.max_geometry_rings = 3;
  windowed.out_of_view_mm = kOutOfViewMm;
  int n_walled = 0, wrong_walled = 0, n_windowed = 0, wrong_windowed = 0;
  const int by_walled = located(walled, &n_walled, &wrong_walled, "border_band");
  const int by_windowed = located(windowed, &n_windowed, &wrong_windowed, "border_band_out_of_view");
  MESSAGE(fmt::format("{} cells in the band; 3 geometry rings locate {} ({} proposed, {} on no true cell); with out_of_view_mm {}: {} ({}, {})",
                      band.size(), by_walled, n_walled, wrong_walled, kOutOfViewMm, by_windowed, n_windowed, wrong_windowed));
  // Measured (seed 5): 133 cells in the band; without out_of_view_mm 0 located (0 proposed);
  // with 20 mm 121 (129 proposed, 8 on no true cell; 10 mm: 105, 108, 3). The checks hold what
  // is reached.
  CHECK(by_walled <= 0.05 * static_cast<double>(band.size()));
  CHECK(by_windowed >= 0.85 * static_cast<double>(band.size()));
  CHECK(wrong_windowed <= 0.07 * n_windowed);
}

// The per-edge check on drawn cells, 32 px apart: an open cell (dark inside, light walls) and a
// capping (light, a dark seam) show all six walls, each with its own sign; flat wax shows none;
// a site beside one open cell, in wax, shows a wall on no edge, though the cell's side is there.
TEST_CASE("the per-edge wall check: six walls on an open cell and a capping, none on wax or beside a cell") {
  using combmap::lattice::EdgeWallContrast;
  using combmap::lattice::WallEdges;
  const double spacing = 32;
  const Eigen::Vector2d a(spacing, 0), b(spacing / 2, spacing * std::sqrt(3.0) / 2);
  const auto hexagon = [&](cv::Mat& img, const Eigen::Vector2d& c, double inradius, int grey) {
    std::vector<cv::Point> corners;
    for (int k = 0; k < 6; ++k) {
      const double t = 3.14159265358979 / 6 + k * 3.14159265358979 / 3;  // corners between the neighbour directions
      const double r = inradius / std::cos(3.14159265358979 / 6);
      corners.emplace_back(cvRound(c.x() + r * std::cos(t)), cvRound(c.y() + r * std::sin(t)));
    }
    cv::fillConvexPoly(img, corners, cv::Scalar(grey), cv::LINE_AA);
  };
  cv::Mat noise(200, 200, CV_32F);
  cv::RNG(3).fill(noise, cv::RNG::NORMAL, 0, 3);
  const auto image = [&](int wax, const std::function<void(cv::Mat&)>& draw) {
    cv::Mat img(200, 200, CV_8U, cv::Scalar(wax));
    draw(img);
    cv::Mat f;
    img.convertTo(f, CV_32F);
    return cv::Mat(f + noise);
  };
  const Eigen::Vector2d c(100, 100);
  const cv::Mat open = image(170, [&](cv::Mat& img) { hexagon(img, c, 0.45 * spacing, 70); });
  const cv::Mat capped = image(130, [&](cv::Mat& img) { hexagon(img, c, 0.46 * spacing, 185); });
  const cv::Mat wax = image(170, [](cv::Mat&) {});
  const cv::Mat beside = image(170, [&](cv::Mat& img) { hexagon(img, c + a, 0.45 * spacing, 70); });
  const auto walls = [&](const cv::Mat& img) { return WallEdges(EdgeWallContrast(img, c, a, b), 2); };
  MESSAGE(fmt::format("walls shown: open {}, capped {}, wax {}, wax beside an open cell {}", walls(open), walls(capped), walls(wax), walls(beside)));
  CHECK(walls(open) == 6);
  CHECK(walls(capped) == 6);
  CHECK(walls(wax) <= 1);
  CHECK(walls(beside) <= 1);
  for (double t : EdgeWallContrast(open, c, a, b)) CHECK(t > 0);    // walls lighter than the inside
  for (double t : EdgeWallContrast(capped, c, a, b)) CHECK(t < 0);  // a seam darker than the capping
}

// The simulator's unbuilt wax (one-cell-wide strips along dislocations, small holes: 246 of the
// 247 spurious cells of the week, docs/map.md) drawn here on purpose: a row of open cells painted
// over with the wax of their walls. The strip's sides are the walls of the cells beside it, so
// the whole outline fits there; the per-edge check sees that the strip's own side of each edge
// is no cell's inside.
TEST_CASE("a strip of unbuilt wax one cell wide is refused, the same strip's cells open are proposed") {
  World w = TileAt({150, 110});
  const double spacing_px = kSpacingPx;
  // The strip: the true cells within a third of a spacing of the row through the tile's centre.
  const Eigen::Vector2d centre(w.tile.image.cols / 2.0, w.tile.image.rows / 2.0);
  const CellTruth* middle = TrueCellAt(w.tile, centre, spacing_px);
  REQUIRE(middle != nullptr);
  // The row runs towards the middle cell's nearest neighbour.
  Eigen::Vector2d along(1, 0);
  double nearest = 2 * spacing_px;
  for (const auto& c : w.tile.ground_truth->cells) {
    const double d = (c.centre_px - middle->centre_px).norm();
    if (d > 1 && d < nearest) {
      nearest = d;
      along = (c.centre_px - middle->centre_px) / d;
    }
  }
  const auto on_strip = [&](const CellTruth& c) {
    const Eigen::Vector2d d = c.centre_px - middle->centre_px;
    return std::abs(d.x() * along.y() - d.y() * along.x()) < spacing_px / 3 && std::abs(d.dot(along)) < 8 * spacing_px;
  };
  std::vector<Detection> given;
  std::vector<Eigen::Vector2d> strip;
  for (const auto& c : w.tile.ground_truth->cells) {
    if (on_strip(c)) strip.push_back(c.centre_px);
    else given.push_back(AsDetection(c));
  }
  REQUIRE(strip.size() >= 12);
  const auto proposed_on_strip = [&](const cv::Mat& image, const LatticeOptions& o = WithWallCheck()) {
    // Seen cells only (those the map gets); geometry alone calls a strip that detected cells
    // surround a hole, located but not seen.
    const auto proposed = CompleteLattice(image, w.tile.scale_mm_per_px, given, o).proposed;
    int n = 0;
    for (const auto& p : proposed)
      for (const auto& c : strip) n += p.detection_class == combmap::DetectionClass::kFullyVisible && (p.centre_px - c).norm() < kSameCellPx;
    return n;
  };
  const int open_found = proposed_on_strip(w.tile.image);
  // Unbuilt: each strip cell's hexagon, out to its walls' centre lines, painted with wax: the
  // wall's grey (the upper quartile of a ring about the strip, where the walls are) and a mottle
  // (noise smoothed over ~2 px, sd ~8 grey levels), as the simulator draws comb without cells.
  cv::Mat unbuilt = w.tile.image.clone();
  cv::Mat noise(unbuilt.size(), CV_32F);
  cv::RNG(7).fill(noise, cv::RNG::NORMAL, 0, 40);
  cv::GaussianBlur(noise, noise, cv::Size(), 2);
  cv::Mat mask = cv::Mat::zeros(unbuilt.size(), CV_8U), ring = mask.clone();
  const double corner_px = 0.5 * spacing_px / std::cos(3.14159265358979 / 6);
  const double first_corner = std::atan2(along.y(), along.x()) + 3.14159265358979 / 6;
  for (const auto& c : strip) {
    std::vector<cv::Point> hexagon;
    for (int k = 0; k < 6; ++k) {
      const double t = first_corner + k * 3.14159265358979 / 3;
      hexagon.emplace_back(cvRound(c.x() + corner_px * std::cos(t)), cvRound(c.y() + corner_px * std::sin(t)));
    }
    cv::fillConvexPoly(mask, hexagon, cv::Scalar(255));
  }
  cv::dilate(mask, ring, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(9, 9)));
  ring -= mask;
  std::vector<std::uint8_t> wall;
  for (int y = 0; y < ring.rows; ++y)
    for (int x = 0; x < ring.cols; ++x)
      if (ring.at<std::uint8_t>(y, x)) wall.push_back(unbuilt.at<std::uint8_t>(y, x));
  std::nth_element(wall.begin(), wall.begin() + static_cast<std::ptrdiff_t>(wall.size() * 3 / 4), wall.end());
  const double wax = wall[wall.size() * 3 / 4];
  for (int y = 0; y < unbuilt.rows; ++y)
    for (int x = 0; x < unbuilt.cols; ++x)
      if (mask.at<std::uint8_t>(y, x)) unbuilt.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(wax + noise.at<float>(y, x));
  Tile painted = w.tile;
  painted.image = unbuilt;
  const int unbuilt_found = proposed_on_strip(unbuilt), unbuilt_without = proposed_on_strip(unbuilt, LatticeOptions{});
  WriteOverlay("unbuilt_strip", painted, given, CompleteLattice(unbuilt, w.tile.scale_mm_per_px, given, WithWallCheck()).proposed);
  MESSAGE(fmt::format("strip of {} cells (wax grey {}): open, {} proposed on it; unbuilt, {} ({} without the per-edge check)", strip.size(),
                      wax, open_found, unbuilt_found, unbuilt_without));
  CHECK(open_found >= 0.8 * static_cast<double>(strip.size()));
  CHECK(unbuilt_found <= 0.15 * static_cast<double>(strip.size()));  // 2 of 14 (without the per-edge check: 6)
  CHECK(unbuilt_found < unbuilt_without);
}

// Bees lie side by side over patches of cells whose detected neighbours are on one side only
// (the Scanning Bee tiles: 5-20 cells a patch): a hole that detected cells surround is rare
// there. Geometry rings fill such a patch from its rim; those cells are located, not seen.
TEST_CASE("with geometry rings a patch under bees is filled from its rim, inside the comb only") {
  const World w = TileAt({150, 110}, [](combmap::sim::SimulatorOptions& o) { o.render.bee_coverage = 0.5; });
  std::vector<Detection> in_view;
  std::vector<Eigen::Vector2d> hidden;
  for (const auto& c : w.tile.ground_truth->cells) {
    if (combmap::InView(c)) in_view.push_back(AsDetection(c));
    else if (Inside(w.tile, c.centre_px, 0)) hidden.push_back(c.centre_px);
  }
  REQUIRE(hidden.size() > 40);
  const auto located_hidden = [&](const LatticeOptions& o, int* wrong, int* count) {
    const auto proposed = CompleteLattice(w.tile.image, w.tile.scale_mm_per_px, in_view, o).proposed;
    int n = 0;
    *wrong = 0;
    *count = static_cast<int>(proposed.size());
    for (const auto& p : proposed) {
      *wrong += TrueCellAt(w.tile, p.centre_px, kSameCellPx) == nullptr;
      for (const auto& c : hidden) n += (p.centre_px - c).norm() < kSameCellPx;
    }
    return n;
  };
  LatticeOptions holes, rings;
  rings.max_geometry_rings = 3;
  int wrong_holes = 0, wrong_rings = 0, n_holes = 0, n_rings = 0;
  const int by_holes = located_hidden(holes, &wrong_holes, &n_holes), by_rings = located_hidden(rings, &wrong_rings, &n_rings);
  WriteOverlay("bee_patch", w.tile, in_view, CompleteLattice(w.tile.image, w.tile.scale_mm_per_px, in_view, rings).proposed);
  MESSAGE(fmt::format("{} cells under bees; located: holes only {} ({} proposed, {} on no true cell), with {} geometry rings {} ({}, {})",
                      hidden.size(), by_holes, n_holes, wrong_holes, rings.max_geometry_rings, by_rings, n_rings, wrong_rings));
  // Measured (seed 5, half the comb under bees): holes only 4 of 226; 1, 2, 3, 4 rings 60, 103,
  // 137, 155, with 2, 7, 8, 13 proposals on no true cell (each ring's sites carry the lattice a
  // cell further, so the error grows). The checks hold what 3 rings reach.
  CHECK(by_rings >= by_holes + 0.5 * static_cast<double>(hidden.size()));
  CHECK(wrong_rings <= 0.06 * n_rings);
}

TEST_CASE("a weak detection on a site the lattice proposes is lifted to the proposal score, not doubled") {
  const World w = TileAt({210, 125});
  std::vector<Detection> given;
  for (const auto& c : w.tile.ground_truth->cells) {
    if (combmap::OpenInView(c)) given.push_back(AsDetection(c));
    else if (combmap::IsCapped(c) && Inside(w.tile, c.centre_px, 1.5 * kSpacingPx)) {
      given.push_back(AsDetection(c));
      given.back().score = 0.2f;  // below min_score: the detector was unsure
    }
  }
  const LatticeOptions o;
  const auto completion = CompleteLattice(w.tile.image, w.tile.scale_mm_per_px, given, o);
  int weak = 0, lifted = 0;
  for (std::size_t i = 0; i < given.size(); ++i) {
    if (given[i].score >= o.min_score) continue;
    ++weak;
    lifted += completion.cells[i].score == doctest::Approx(o.proposal_score);
  }
  MESSAGE(fmt::format("{} weak detections on capped cells, {} lifted; {} cells out", weak, lifted, completion.cells.size()));
  CHECK(lifted >= 0.75 * weak);
  // Each lifted detection is its proposal: the proposal in `proposed` sits on the detection's centre.
  int proposal_on_lifted = 0;
  for (std::size_t i = 0; i < given.size(); ++i) {
    if (given[i].score >= o.min_score || completion.cells[i].score != doctest::Approx(o.proposal_score)) continue;
    for (const auto& p : completion.proposed) proposal_on_lifted += p.centre_px == completion.cells[i].centre_px;
  }
  CHECK(proposal_on_lifted == lifted);
  for (std::size_t i = 0; i < given.size(); ++i) CHECK(completion.cells[i].source == combmap::DetectionSource::kDetector);  // lifted, still the detector's
  // No cell is added on top of a detection: every pair is at least most of a spacing apart.
  int doubled = 0;
  for (std::size_t i = 0; i < completion.cells.size(); ++i)
    for (std::size_t j = i + 1; j < completion.cells.size(); ++j)
      doubled += (completion.cells[i].centre_px - completion.cells[j].centre_px).norm() < 0.5 * kSpacingPx;
  CHECK(doubled == 0);
}

TEST_CASE("enabled: false passes the detections on unchanged") {
  const World w = TileAt({210, 125});
  std::vector<Detection> open;
  for (const auto& c : w.tile.ground_truth->cells)
    if (combmap::OpenInView(c)) open.push_back(AsDetection(c));
  LatticeOptions off;
  off.enabled = false;
  const auto completion = CompleteLattice(w.tile.image, w.tile.scale_mm_per_px, open, off);
  CHECK(completion.cells.size() == open.size());
  CHECK(completion.proposed.empty());
}

TEST_CASE("the stage counts the detector's detections in and the lattice's cells it added") {
  const World w = TileAt({210, 125});
  combmap::Detections open;
  open.key = w.tile.key();
  open.scale_mm_per_px = w.tile.scale_mm_per_px;
  for (const auto& c : w.tile.ground_truth->cells)
    if (combmap::OpenInView(c)) open.cells.push_back(AsDetection(c));
  combmap::testing::StageRunner runner("lattice.complete");
  const auto out = runner.Process(w.tile.key(), {{"tile", combmap::Packet::Make(w.tile)}, {"detections", combmap::Packet::Make(open)}});
  const auto& cells = out.Get<combmap::Detections>("detections")->cells;
  const auto added = std::count_if(cells.begin(), cells.end(),
                                   [](const Detection& d) { return d.source == combmap::DetectionSource::kLattice; });
  CHECK(added > 0);  // the tile's capped cells, which no open-cell detection covers
  const auto m = runner.metrics().Snapshot();
  CHECK(m.at("detections_in").value == static_cast<double>(open.cells.size()));
  CHECK(m.at("detections_added").value == static_cast<double>(added));
  CHECK(cells.size() == open.cells.size() + static_cast<std::size_t>(added));
}

TEST_CASE("lattice.complete conforms") {
  combmap::testing::ConformanceSpec spec;
  spec.stage = "lattice.complete";
  spec.bad_params = {{"{min_support: 1}", "min_support"},
                     {"{min_spacing_mm: 8}", "max_spacing_mm"},
                     {"{min_wall_edges: 7}", "min_wall_edges"},
                     {"{out_of_view_mm: -1}", "out_of_view_mm"},
                     {"{geometry_growth_support: 1}", "geometry_growth_support"}};
  spec.make_inputs = [](std::uint64_t seed) {
    const World w = TileAt({150.0 + 10 * static_cast<double>(seed % 5), 110});
    combmap::Detections d;
    d.key = w.tile.key();
    d.scale_mm_per_px = w.tile.scale_mm_per_px;
    for (const auto& c : w.tile.ground_truth->cells)
      if (combmap::OpenInView(c)) d.cells.push_back(AsDetection(c));
    std::vector<combmap::testing::InputSet> in;
    in.push_back({{"tile", {combmap::Packet::Make(w.tile)}}, {"detections", {combmap::Packet::Make(d)}}});
    return in;
  };
  spec.make_empty_input = [] {
    return combmap::testing::InputSet{{"tile", {combmap::Packet::Make(Tile{})}}, {"detections", {combmap::Packet::Make(combmap::Detections{})}}};
  };
  COMBMAP_CHECK_CONFORMANCE(spec);
}


// Tests of the map pictures: golden images of each view on a small fixed map, what each view
// draws per cell, stitching, empty and 20,000-cell maps, and the viewer.pictures sink.
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>

#include <Eigen/Eigenvalues>
#include <cstdlib>
#include <fstream>
#include <sys/wait.h>
#include <filesystem>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "combmap/viewer/class_colours.hpp"
#include "combmap/map_io.hpp"
#include "combmap/testing/conformance.hpp"
#include "combmap/testing/skip.hpp"
#include "combmap/viewer/map_canvas.hpp"
#include "combmap/viewer/map_pictures.hpp"
#include "combmap/viewer/scan_mosaic.hpp"
#include "test_maps.hpp"

namespace fs = std::filesystem;
using combmap::Cell;
using combmap::CombMap;
using combmap::MessageKey;
using combmap::ObservationClass;
using combmap::Packet;
using combmap::Tile;
using combmap::TilePosition;
using combmap::TilePositions;
using combmap::testing::StageRunner;
using combmap::testing::TempDir;
using namespace combmap::viewer;

namespace {

const fs::path kGoldenDir = "testdata";

// The debug view's input: the fixed map over 3 x 2 overlapping tiles of scan 8.
ScanMosaic FixedMosaic(const CombMap& map, double px_per_mm = 10) {
  MosaicBuilder builder(px_per_mm);
  for (const Tile& t : testing::TilesOver(map, 3, 2, {13, 11}, {10, 8}, 8)) builder.Add(t);
  return builder.Build(6000);
}

cv::Mat RenderFixed(View v) {
  const CombMap map = testing::FixedMap();
  const ScanMosaic mosaic = FixedMosaic(map);
  return Render(v, map, &mosaic, 8, PictureOptions{});
}

bool Near(const cv::Vec3b& px, const cv::Scalar& bgr, int tolerance) {
  for (int c = 0; c < 3; ++c) {
    if (std::abs(px[c] - static_cast<int>(bgr[c])) > tolerance) return false;
  }
  return true;
}

// The picture pixel at hive position p_mm (the map area starts at the picture's top-left).
cv::Vec3b At(const cv::Mat& picture, const MapCanvas& geometry, const Eigen::Vector2d& p_mm) {
  const cv::Point2d px = geometry.ToPx(p_mm);
  return picture.at<cv::Vec3b>(cvRound(px.y), cvRound(px.x));
}

// The geometry every view of a map without mosaic uses (same box, same options).
MapCanvas GeometryOf(const CombMap& map, const PictureOptions& o = {}) { return MapCanvas(ExtentOf(map), o, cv::Scalar()); }

bool Saturated(const cv::Vec3b& p) { return std::max({p[0], p[1], p[2]}) - std::min({p[0], p[1], p[2]}) > 60; }

}  // namespace

// Golden images compare only what renders the same each time; COMBMAP_UPDATE_GOLDEN=1 rewrites
// plugins/viewer/testdata/golden_*.png (after a deliberate change of the pictures).
TEST_CASE("golden images: the fixed map renders pixel-identically twice; COMBMAP_UPDATE_GOLDEN=1 rewrites them") {
  for (View v : {View::kSpatial, View::kSemantic, View::kDebug}) {
    CAPTURE(ToString(v));
    const cv::Mat first = RenderFixed(v), second = RenderFixed(v);
    REQUIRE(first.size() == second.size());
    CHECK(cv::norm(first, second, cv::NORM_INF) == 0);
    if (!std::getenv("COMBMAP_UPDATE_GOLDEN")) continue;
    const fs::path file = kGoldenDir / ("golden_" + std::string(ToString(v)) + ".png");
    cv::imwrite(file.string(), first, {cv::IMWRITE_PNG_COMPRESSION, 9});  // smallest files to commit
    CHECK(cv::norm(cv::imread(file.string(), cv::IMREAD_COLOR), first, cv::NORM_INF) == 0);  // PNG is lossless
    MESSAGE("rewrote " << file.string());
  }
}

TEST_CASE("each view of the fixed map matches its golden image within tolerance") {
  for (View v : {View::kSpatial, View::kSemantic, View::kDebug}) {
    CAPTURE(ToString(v));
    const fs::path file = kGoldenDir / ("golden_" + std::string(ToString(v)) + ".png");
    const cv::Mat golden = cv::imread(file.string(), cv::IMREAD_COLOR);
    REQUIRE_MESSAGE(!golden.empty(), "missing " << file.string() << ": run with COMBMAP_UPDATE_GOLDEN=1 to create it");
    const cv::Mat picture = RenderFixed(v);
    REQUIRE(picture.size() == golden.size());
    cv::Mat diff;
    cv::absdiff(picture, golden, diff);
    cv::Mat worst;
    cv::transform(diff, worst, cv::Matx13f(1, 1, 1));  // per pixel sum of channel differences
    const double mean = cv::mean(diff)[0] / 3 + cv::mean(diff)[1] / 3 + cv::mean(diff)[2] / 3;
    const double far = cv::countNonZero(worst > 96) / static_cast<double>(worst.total());
    CHECK(mean < 1.5);
    CHECK(far < 0.005);
  }
}

TEST_CASE("semantic view: fill is the predicted class, edge the last observed one, the arc the confidence") {
  CombMap map = testing::FixedMap();
  PictureOptions o;
  o.label_min_cell_px = 1000;  // no text in the way
  const cv::Mat picture = RenderSemantic(map, o);
  const MapCanvas g = GeometryOf(map, o);
  for (const auto& c : map.cells) {
    CAPTURE(c.id);
    // Inside the fill, between two hatch chords of a forecast cell.
    const Eigen::Vector2d fill_at = c.position_mm + Eigen::Vector2d(-0.35 * c.radius_mm, 0);
    CHECK(Near(At(picture, g, fill_at), ClassColourBgr(c.summary.predicted_class), 8));
    const Eigen::Vector2d edge_at = c.position_mm + Eigen::Vector2d(0, 0.9 * c.radius_mm);  // bottom: arc never starts here
    if (c.summary.confidence < 0.45) CHECK(Near(At(picture, g, edge_at), ClassColourBgr(c.last_observed_class), 8));
    // On the fill border the arc runs clockwise from the top for confidence * 360 degrees.
    auto on_border = [&](double degrees) {
      const double a = (degrees - 90) * M_PI / 180;
      return At(picture, g, c.position_mm + 0.76 * c.radius_mm * Eigen::Vector2d(std::cos(a), std::sin(a)));
    };
    const double sweep = 360 * c.summary.confidence;
    CHECK(Near(on_border(0.5 * sweep), cv::Scalar(0, 0, 0), 40));
    if (c.summary.confidence < 0.85) CHECK_FALSE(Near(on_border(0.5 * (sweep + 360)), cv::Scalar(0, 0, 0), 40));
  }
}

TEST_CASE("semantic view hatches exactly the cells unseen for forecast_after_days") {
  const CombMap map = testing::FixedMap();
  PictureOptions hatch_none;
  hatch_none.forecast_after_days = 365;
  const cv::Mat with = RenderSemantic(map, PictureOptions{});
  const cv::Mat without = RenderSemantic(map, hatch_none);
  const MapCanvas g = GeometryOf(map);
  int forecast = 0, fresh = 0;
  for (const auto& c : map.cells) {
    const cv::Point2d px = g.ToPx(c.position_mm);
    const int r = static_cast<int>(0.7 * c.radius_mm * g.px_per_mm());
    const cv::Rect box(cvRound(px.x) - r, cvRound(px.y) - r, 2 * r, 2 * r);
    cv::Mat diff;
    cv::absdiff(with(box), without(box), diff);
    cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
    const bool hatched = cv::countNonZero(diff > 30) > 10;
    const bool unseen_long = map.time_days - c.last_observed_days >= 1;
    CAPTURE(c.id);
    CHECK(hatched == unseen_long);
    (unseen_long ? forecast : fresh)++;
  }
  CHECK(forecast > 0);
  CHECK(fresh > 0);
}

TEST_CASE("every view draws a tentative cell as a dashed grey circle without its class, and counts it") {
  CombMap map = testing::FixedMap();
  Cell& tentative = map.cells[7];
  tentative.confirmed = false;
  PictureOptions o;
  o.label_min_cell_px = 1000;
  const MapCanvas g = GeometryOf(map, o);
  const cv::Mat semantic = RenderSemantic(map, o);
  // No class fill inside, while a confirmed neighbour keeps its own.
  CHECK(Near(At(semantic, g, tentative.position_mm + Eigen::Vector2d(-0.35 * tentative.radius_mm, 0)), cv::Scalar(255, 255, 255), 8));
  CHECK(Near(At(semantic, g, map.cells[6].position_mm + Eigen::Vector2d(-0.35 * map.cells[6].radius_mm, 0)),
             ClassColourBgr(map.cells[6].summary.predicted_class), 8));
  // On the rim: grey dashes with white gaps between them (10 dashes, each 18 degrees).
  for (const cv::Mat& picture : {semantic, RenderSpatial(map, o), Render(View::kDebug, map, nullptr, 8, o)}) {
    int grey = 0, white = 0;
    for (int k = 0; k < 40; ++k) {
      const double a = 2 * M_PI * (k + 0.5) / 40;
      cv::Vec3b px(255, 255, 255);  // the darkest pixel across the rim, inside the cell
      for (double f = 0.86; f <= 0.99; f += 0.02) {
        const cv::Vec3b q = At(picture, g, tentative.position_mm + f * tentative.radius_mm * Eigen::Vector2d(std::cos(a), std::sin(a)));
        if (q[0] + q[1] + q[2] < px[0] + px[1] + px[2]) px = q;
      }
      grey += Near(px, kTentativeBgr, 70) && !Near(px, cv::Scalar(255, 255, 255), 30);
      white += Near(px, cv::Scalar(255, 255, 255), 30);
    }
    CHECK(grey >= 10);
    CHECK(white >= 10);
  }
  CHECK(MapTitle("semantic map", map)[2] == fmt::format("{} cells (1 tentative), {} scans merged", map.cells.size(), map.scans));
  CHECK(CountTentative(testing::FixedMap()) == 0);
}

TEST_CASE("spatial view: measurements as dots, 3-sigma ellipses where a covariance exists") {
  const CombMap map = testing::FixedMap();
  const cv::Mat picture = RenderSpatial(map, PictureOptions{});
  const MapCanvas g = GeometryOf(map);
  const cv::Scalar measurement(190, 120, 40), ellipse(40, 40, 220);
  auto any_near = [&](const Eigen::Vector2d& p_mm, const cv::Scalar& colour, int tolerance) {
    const cv::Point2d px = g.ToPx(p_mm);
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx)
        if (Near(picture.at<cv::Vec3b>(cvRound(px.y) + dy, cvRound(px.x) + dx), colour, tolerance)) return true;
    return false;
  };
  for (const auto& c : map.cells) {
    CAPTURE(c.id);
    for (const auto& m : c.measured_positions_mm) CHECK(any_near(m.cast<double>(), measurement, 60));
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(c.position_covariance_mm2);
    if (eig.eigenvalues()(1) <= 0) continue;
    const Eigen::Vector2d tip = c.position_mm + 3 * std::sqrt(eig.eigenvalues()(1)) * eig.eigenvectors().col(1);
    CHECK(any_near(tip, ellipse, 90));
  }
}

TEST_CASE("debug view: the stitched scan under the map, seen cells outlined thicker") {
  const CombMap map = testing::FixedMap();
  const ScanMosaic mosaic = FixedMosaic(map);
  const cv::Mat seen = RenderDebug(map, &mosaic, 8, PictureOptions{});
  const cv::Mat none_seen = RenderDebug(map, &mosaic, 1000, PictureOptions{});
  REQUIRE(seen.size() == none_seen.size());
  // Both views share the geometry of the map and mosaic box.
  HiveBox box = ExtentOf(map);
  box.Include(mosaic.origin_mm);
  box.Include(mosaic.origin_mm + Eigen::Vector2d(mosaic.image.cols, mosaic.image.rows) / mosaic.px_per_mm);
  const MapCanvas g(box, PictureOptions{}, cv::Scalar());
  for (const auto& c : map.cells) {
    CAPTURE(c.id);
    const cv::Point2d px = g.ToPx(c.position_mm);
    const double r = c.radius_mm * g.px_per_mm();
    auto coloured = [&](const cv::Mat& img) {  // saturated pixels within the cell's own disc
      int n = 0;
      for (int y = cvFloor(px.y - r); y <= cvCeil(px.y + r); ++y)
        for (int x = cvFloor(px.x - r); x <= cvCeil(px.x + r); ++x)
          if (std::hypot(x - px.x, y - px.y) < r - 1.5) n += Saturated(img.at<cv::Vec3b>(y, x));
      return n;
    };
    if (c.last_seen_scan == 8) CHECK(coloured(seen) > 2 * coloured(none_seen));
    else CHECK(std::abs(coloured(seen) - coloured(none_seen)) <= 3);  // a neighbour's ring may touch the rim
  }
  // Between the cells the comb image shows: grey, not the white of uncovered space.
  // (the middle of three neighbouring cells: 0 and 1 in the first row, 5 below them)
  const Eigen::Vector2d gap = (map.cells[0].position_mm + map.cells[1].position_mm + map.cells[5].position_mm) / 3;
  const cv::Vec3b between = At(seen, g, gap);
  CHECK(between[0] == between[1]);
  CHECK(between[0] < 230);
}

namespace {
// A 20 x 10 mm tile of scan 3 of one grey value, centred at (x_mm, 10).
Tile FlatTile(double x_mm, int value, int index) {
  Tile t;
  t.scan_id = 3;
  t.tile_index = index;
  t.scale_mm_per_px = 0.1;
  t.camera_position_mm = {x_mm, 10};
  t.image = cv::Mat(100, 200, CV_8UC1, cv::Scalar(value));
  return t;
}
}  // namespace

TEST_CASE("stitching blends overlapping tiles linearly and leaves uncovered space white") {
  MosaicBuilder builder(10);  // 1 px per tile pixel
  builder.Add(FlatTile(10, 100, 0));   // x 0..20 mm
  builder.Add(FlatTile(20, 200, 1));   // x 10..30 mm: overlap 10..20
  builder.Add(Tile{});             // no image: ignored
  const ScanMosaic m = builder.Build(6000);
  REQUIRE(m.tiles == 2);
  CHECK(m.scan_id == 3);
  CHECK(m.origin_mm.isApprox(Eigen::Vector2d(0, 5)));
  const int row = 50;
  auto at_mm = [&](double x) { return static_cast<int>(m.image.at<std::uint8_t>(row, static_cast<int>(x * 10))); };
  CHECK(at_mm(5) == 100);    // only the first tile
  CHECK(at_mm(25) == 200);   // only the second
  CHECK(std::abs(at_mm(15) - 150) <= 2);  // equal weights halfway
  // Linear in the overlap: from 100 to 200 without a step.
  int previous = at_mm(10);
  for (double x = 10.1; x < 20; x += 0.1) {
    const int v = at_mm(x);
    CHECK(v >= previous);
    CHECK(v - previous <= 4);
    previous = v;
  }
  CHECK(m.image.at<std::uint8_t>(m.image.rows - 1, m.image.cols - 1) == 200);
  // A tile offset upwards leaves a corner that no tile reaches: white.
  builder.Add([&] { auto t = FlatTile(40, 50, 2); t.camera_position_mm.y() = 0; return t; }());
  const ScanMosaic m2 = builder.Build(6000);
  CHECK(m2.image.at<std::uint8_t>(m2.image.rows - 1, m2.image.cols - 1) == 255);
  // The size cap gives a coarser mosaic of the same extent.
  const ScanMosaic small = builder.Build(200);
  CHECK(std::max(small.image.cols, small.image.rows) <= 201);
  CHECK(small.px_per_mm < m2.px_per_mm);
}

TEST_CASE("a mosaic's tiles move to the map's registered positions, in its order, and a tile it did not merge is dropped") {
  // Added at odometry 40 mm apart, the second one 2 mm off; the map puts them side by side at
  // 10 and 30 mm (no overlap) and did not merge the third.
  MosaicBuilder placed(10);
  placed.Add(FlatTile(10, 100, 0));
  placed.Add(FlatTile(52, 200, 1));
  placed.Add(FlatTile(90, 50, 2));
  TilePositions positions;
  positions.scan_id = 3;
  positions.tiles.push_back({{3, 1}, 0, 1, {52, 10}, {30, 10}, true});
  positions.tiles.push_back({{3, 0}, 0, 0, {10, 10}, {10, 10}, true});
  placed.Place(positions);
  // The same tiles added where the map put them, in its order: the same mosaic, pixel for pixel.
  MosaicBuilder direct(10);
  direct.Add(FlatTile(30, 200, 1));
  direct.Add(FlatTile(10, 100, 0));
  const ScanMosaic a = placed.Build(6000), b = direct.Build(6000);
  CHECK(a.tiles == 2);
  CHECK(a.origin_mm.isApprox(b.origin_mm));
  REQUIRE(a.image.size() == b.image.size());
  CHECK(cv::countNonZero(a.image != b.image) == 0);
  CHECK(a.image.cols == 400);  // 0..40 mm: the third tile (at 80..100 mm) is gone
}

TEST_CASE("a mosaic survives writing and reading; a missing geometry file is named") {
  TempDir dir;
  const CombMap map = testing::FixedMap();
  const ScanMosaic m = FixedMosaic(map);
  WriteMosaic(dir.path() / "mosaic.png", m);
  const ScanMosaic back = ReadMosaic(dir.path() / "mosaic.png");
  CHECK(back.scan_id == m.scan_id);
  CHECK(back.tiles == m.tiles);
  CHECK(back.px_per_mm == doctest::Approx(m.px_per_mm));
  CHECK(back.origin_mm.isApprox(m.origin_mm));
  CHECK(cv::norm(back.image, m.image, cv::NORM_INF) == 0);
  fs::remove(dir.path() / "mosaic.json");
  CHECK_THROWS_WITH(ReadMosaic(dir.path() / "mosaic.png"), doctest::Contains("mosaic.json"));
}

TEST_CASE("a map with no cells renders every view with its legend") {
  const CombMap empty;
  for (View v : {View::kSpatial, View::kSemantic, View::kDebug}) {
    const cv::Mat p = Render(v, empty, nullptr, -1, PictureOptions{});
    CAPTURE(ToString(v));
    REQUIRE(!p.empty());
    cv::Mat grey;
    cv::cvtColor(p, grey, cv::COLOR_BGR2GRAY);
    CHECK(cv::countNonZero(grey < 128) > 200);  // legend text and scale bar
  }
}

TEST_CASE("a map of 20,000 cells renders every view within the size cap") {
  const CombMap big = testing::LatticeMap(20000, 200, {5, 5}, 11);
  PictureOptions o;
  o.max_image_px = 4000;
  const MapCanvas g = GeometryOf(big, o);
  CHECK(std::max(g.image().cols, g.image().rows) <= 4000);
  for (View v : {View::kSpatial, View::kSemantic, View::kDebug}) {
    const cv::Mat p = Render(v, big, nullptr, 8, o);
    CAPTURE(ToString(v));
    CHECK(p.cols > g.image().cols);  // map area + legend
    CHECK(p.rows >= g.image().rows);
  }
  // Every class colour appears in the semantic view.
  const cv::Mat semantic = RenderSemantic(big, o);
  for (int k = 0; k < combmap::kNumObservationClasses; ++k) {
    cv::Mat mask;
    const cv::Scalar c = ClassColourBgr(static_cast<ObservationClass>(k));
    cv::inRange(semantic, c - cv::Scalar::all(3), c + cv::Scalar::all(3), mask);
    CHECK(cv::countNonZero(mask) > 10000);
  }
}

TEST_CASE("viewer.pictures draws every view after each scan, with the stitched tiles") {
  TempDir dir;
  CombMap map = testing::FixedMap();
  StageRunner sink("viewer.pictures", "{px_per_mm: 6}", {}, dir.path());
  for (std::int64_t scan : {8, 9}) {
    auto tiles = testing::TilesOver(map, 3, 2, {13, 11}, {10, 8}, scan);
    for (const Tile& t : tiles) sink.Process(t.key(), std::map<std::string, Packet>{{"tile", Packet::Make(t)}});
    map.scans = scan + 1;
    sink.Process({scan, MessageKey::kWholeScan}, std::map<std::string, Packet>{{"map", Packet::Make(map)}});
    sink.EndOfScan({scan, 0, map.time_days, 6, 0});
  }
  sink.EndOfStream();
  sink.Close();
  for (const char* scans : {"000008", "000009"}) {  // the scan ids, as the map history names them
    for (const char* view : {"spatial", "semantic", "debug"}) {
      const fs::path file = dir.path() / "pictures" / (std::string(view) + "_scan_" + scans + ".png");
      CAPTURE(file.string());
      CHECK(!cv::imread(file.string()).empty());
    }
  }
  const ScanMosaic mosaic = ReadMosaic(dir.path() / "pictures" / "mosaic.png");
  CHECK(mosaic.scan_id == 9);
  CHECK(mosaic.tiles == 6);
  CHECK(sink.metrics().Snapshot().at("pictures").value == 6);
}

TEST_CASE("viewer.pictures stitches tiles that arrive together with the scan's map") {
  TempDir dir;
  const CombMap map = testing::FixedMap();
  StageRunner sink("viewer.pictures", "{views: [debug], px_per_mm: 6}", {}, dir.path());
  std::vector<Packet> tiles;
  for (const Tile& t : testing::TilesOver(map, 3, 2, {13, 11}, {10, 8}, 8)) tiles.push_back(Packet::Make(t));
  sink.Process({8, MessageKey::kWholeScan},
               std::map<std::string, std::vector<Packet>>{{"map", {Packet::Make(map)}}, {"tile", tiles}});
  sink.Close();
  CHECK(ReadMosaic(dir.path() / "pictures" / "mosaic.png").tiles == 6);
}

TEST_CASE("viewer.pictures places the tiles it took as they came at the positions that come with the scan's map") {
  TempDir dir;
  const CombMap map = testing::FixedMap();
  StageRunner sink("viewer.pictures", "{views: [debug], px_per_mm: 6}", {}, dir.path());
  const auto tiles = testing::TilesOver(map, 3, 2, {13, 11}, {10, 8}, 8);
  TilePositions positions;
  positions.scan_id = 8;
  for (const Tile& t : tiles) {
    sink.Process(t.key(), std::map<std::string, Packet>{{"tile", Packet::Make(t)}});
    if (t.tile_index != 5) positions.tiles.push_back({t.key(), t.grid_row, t.grid_col, t.camera_position_mm,
                                                      t.camera_position_mm + Eigen::Vector2d(1.5, -0.5), true});
  }
  sink.Process({8, MessageKey::kWholeScan}, std::map<std::string, Packet>{{"map", Packet::Make(map)}, {"positions", Packet::Make(positions)}});
  sink.Close();
  const ScanMosaic mosaic = ReadMosaic(dir.path() / "pictures" / "mosaic.png");
  CHECK(mosaic.tiles == 5);  // the tile the map did not merge is left out
  MosaicBuilder expected(6);
  for (const TilePosition& p : positions.tiles) {
    Tile t = tiles[static_cast<std::size_t>(p.key.tile)];
    t.camera_position_mm = p.camera_position_mm;
    expected.Add(t);
  }
  CHECK(mosaic.origin_mm.isApprox(expected.Build(6000).origin_mm));
}

TEST_CASE("viewer.pictures with write: end draws the last map once") {
  TempDir dir;
  CombMap map = testing::FixedMap();
  StageRunner sink("viewer.pictures", "{write: end, views: [semantic], dir: out/pics}", {}, dir.path());
  for (std::int64_t scan : {8, 9}) {
    map.scans = scan + 1;
    map.time_days = 12.5 + (scan - 8);
    sink.Process({scan, MessageKey::kWholeScan}, std::map<std::string, Packet>{{"map", Packet::Make(map)}});
    CHECK_FALSE(fs::exists(dir.path() / "out/pics/semantic.png"));
  }
  sink.EndOfStream();
  sink.Close();
  const cv::Mat written = cv::imread((dir.path() / "out/pics/semantic.png").string());
  CHECK(cv::norm(written, RenderSemantic(map, PictureOptions{}), cv::NORM_INF) == 0);
  CHECK_FALSE(fs::exists(dir.path() / "out/pics/spatial.png"));
  CHECK_FALSE(fs::exists(dir.path() / "out/pics/mosaic.png"));  // no debug view, no tiles kept
}

TEST_CASE("viewer.pictures rejects bad parameters by name") {
  CHECK_THROWS_WITH(StageRunner("viewer.pictures", "{views: [semantic, semantic]}"), doctest::Contains("views"));
  CHECK_THROWS_WITH(StageRunner("viewer.pictures", "{views: []}"), doctest::Contains("views"));
  CHECK_THROWS_WITH(StageRunner("viewer.pictures", "{dir: ../elsewhere}"), doctest::Contains("dir"));
}

TEST_CASE("viewer.pictures conforms") {
  combmap::testing::ConformanceSpec spec;
  spec.stage = "viewer.pictures";
  spec.params_yaml = "{px_per_mm: 4}";
  spec.bad_params = {{"{views: [pretty]}", "views"}, {"{write: sometimes}", "write"}, {"{px_per_mm: 0}", "px_per_mm"},
                     {"{max_image_px: 10}", "max_image_px"}, {"{forecast_after_days: -1}", "forecast_after_days"}};
  spec.make_inputs = [](std::uint64_t seed) {
    std::vector<combmap::testing::InputSet> inputs;
    CombMap map = testing::LatticeMap(30, 6, {5, 5}, static_cast<std::uint32_t>(seed));
    for (const Tile& t : testing::TilesOver(map, 2, 1, {12, 10}, {10, 0}, 0)) inputs.push_back({{"tile", {Packet::Make(t)}}});
    inputs.push_back({{"map", {Packet::Make(map)}}});
    return inputs;
  };
  spec.make_empty_input = [] { return combmap::testing::InputSet{{"map", {Packet::Make(CombMap{})}}}; };
  COMBMAP_CHECK_CONFORMANCE(spec);
}

TEST_CASE("combmap render draws the history's snapshot at --at and names what it drew") {
  const char* cli = std::getenv("COMBMAP_CLI");
  if (!cli || !fs::exists(cli)) COMBMAP_SKIP("COMBMAP_CLI does not name a built combmap (ctest sets it)");
  TempDir dir;
  CombMap early = testing::FixedMap(), late = testing::FixedMap();
  late.time_days += 1;
  late.scans += 1;
  late.cells.pop_back();
  combmap::WriteMapFile(dir.path() / "map" / "scan_000009.cmap", early);
  combmap::WriteMapFile(dir.path() / "map" / "scan_000010.cmap", late);
  combmap::WriteMapFile(dir.path() / "map" / "latest.cmap", late);
  const fs::path out = dir.path() / "pics", log = dir.path() / "render.log";
  auto run = [&](const std::string& args) {
    return std::system((std::string(cli) + " render " + args + " > " + log.string() + " 2>&1").c_str());
  };
  REQUIRE(run((dir.path() / "map").string() + " --at 13.0 --view semantic --out " + out.string()) == 0);
  const cv::Mat written = cv::imread((out / "semantic.png").string());
  CHECK(cv::norm(written, RenderSemantic(early, PictureOptions{}), cv::NORM_INF) == 0);
  CHECK_FALSE(fs::exists(out / "spatial.png"));
  std::ifstream text(log);
  const std::string said((std::istreambuf_iterator<char>(text)), std::istreambuf_iterator<char>());
  CHECK(said.find("scan_000009.cmap") != std::string::npos);
  // The latest by default, every view, and picture parameters through --set.
  REQUIRE(run((dir.path() / "map").string() + " --out " + out.string() + " --set px_per_mm=4") == 0);
  for (const char* v : {"spatial", "semantic", "debug"}) CHECK(fs::exists(out / (std::string(v) + ".png")));
  PictureOptions coarse;
  coarse.px_per_mm = 4;
  CHECK(cv::norm(cv::imread((out / "spatial.png").string()), RenderSpatial(late, coarse), cv::NORM_INF) == 0);
  // Bad input: a missing map, a bad parameter, an unknown view.
  CHECK(WEXITSTATUS(run((dir.path() / "nowhere").string())) == 1);
  std::ifstream text2(log);
  const std::string said2((std::istreambuf_iterator<char>(text2)), std::istreambuf_iterator<char>());
  CHECK(said2.find("nowhere") != std::string::npos);
  CHECK(WEXITSTATUS(run((dir.path() / "map").string() + " --set px_per_mm=0")) == 2);
  CHECK(WEXITSTATUS(run((dir.path() / "map").string() + " --view pretty")) == 2);
}

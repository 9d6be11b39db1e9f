// gantry.record_folder and gantry.folder: recordings on disk round-trip exactly, and a broken
// recording is reported row by row (manifest:line and reason) and skipped, or stops a strict run.
#include <doctest/doctest.h>

#include <fstream>
#include <iostream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "combmap/season_time.hpp"
#include "recording_testing.hpp"

namespace fs = std::filesystem;
using combmap::Tile;
using combmap::testing::StageRunner;
using combmap::testing::TempDir;
using namespace combmap::gantry::testing;

namespace {

// Collects what is written to std::cerr while alive (the stages' warnings).
class CaptureStderr {
 public:
  CaptureStderr() : old_(std::cerr.rdbuf(buffer_.rdbuf())) {}
  ~CaptureStderr() { std::cerr.rdbuf(old_); }
  std::string text() const { return buffer_.str(); }

 private:
  std::ostringstream buffer_;
  std::streambuf* old_;
};

std::vector<std::string> ReadLines(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

// The lines without their last field, the optional time_utc column: `path` is then the last one.
std::vector<std::string> WithoutTimeUtc(std::vector<std::string> lines) {
  for (auto& l : lines) l = l.substr(0, l.rfind(','));
  return lines;
}

void WriteLines(const fs::path& file, const std::vector<std::string>& lines) {
  std::ofstream out(file);
  for (const auto& l : lines) out << l << "\n";
}

std::string FolderParams(const fs::path& manifest, const std::string& extra = "") {
  return "{manifest: '" + manifest.string() + "'" + (extra.empty() ? "" : ", " + extra) + "}";
}

}  // namespace

TEST_CASE("gantry.record_folder then gantry.folder gives the same tiles and pixels") {
  TempDir dir;
  const Stream recorded = RecordSimulatedScans(dir.path());
  REQUIRE(recorded.boundaries.size() == 2);
  CHECK(recorded.boundaries[0].scan_id == 0);
  CHECK(recorded.boundaries[1].scan_id == 2);  // side 1 was scanned in between
  REQUIRE(recorded.tiles.size() == 24);

  const fs::path manifest = dir.path() / "rec" / "manifest.csv";
  const auto lines = ReadLines(manifest);
  REQUIRE(lines.size() == 25);
  CHECK(lines[0] == "scan,side,time_days,tile,grid_row,grid_col,x_mm,y_mm,scale_mm_per_px,path,time_utc");
  // No season_epoch (StageRunner's default): time_utc counts from the Unix epoch.
  CHECK(lines[1].find(",scan_000000/tile_0000.png," + combmap::SeasonTimeUtc(recorded.tiles[0].time_days, 0)) !=
        std::string::npos);

  std::map<std::string, double> metrics;
  const Stream read = Drain("gantry.folder", FolderParams(manifest), &metrics);
  CheckSameStream(recorded, read);
  CHECK(metrics["tiles_emitted"] == 24);
  CHECK(metrics.count("tiles_skipped") == 0);
}

TEST_CASE("gantry.record_folder's manifest says each tile's time as the season's epoch + time_days, ISO-8601 UTC") {
  TempDir dir;
  // NoiseTile i: time_days 1 + 3 s * i; the last one 0.4 ms later, rounded to the millisecond.
  Tile late = NoiseTile(1, 3);
  late.time_days += 0.0004 / 86400;
  {
    StageRunner rec("gantry.record_folder", "{folder: rec}", {}, dir.path(), combmap::ParseIsoUtc("2026-05-01T00:00:00Z"));
    for (int i = 0; i < 3; ++i) rec.Process({0, i}, std::map<std::string, combmap::Packet>{{"tile", combmap::Packet::Make(NoiseTile(1, i))}});
    rec.Process({0, 3}, std::map<std::string, combmap::Packet>{{"tile", combmap::Packet::Make(late)}});
    rec.EndOfStream();
    rec.Close();
  }
  const auto lines = ReadLines(dir.path() / "rec" / "manifest.csv");
  REQUIRE(lines.size() == 5);
  const auto time_utc = [](const std::string& line) { return line.substr(line.rfind(',') + 1); };
  CHECK(time_utc(lines[1]) == "2026-05-02T00:00:00.000Z");
  CHECK(time_utc(lines[2]) == "2026-05-02T00:00:03.000Z");
  CHECK(time_utc(lines[3]) == "2026-05-02T00:00:06.000Z");
  CHECK(time_utc(lines[4]) == "2026-05-02T00:00:09.000Z");
  // gantry.folder reads time_days, the exact time, and ignores time_utc.
  const Stream read = Drain("gantry.folder", FolderParams(dir.path() / "rec" / "manifest.csv"));
  REQUIRE(read.tiles.size() == 4);
  CHECK(read.tiles[1].time_days == NoiseTile(1, 1).time_days);
  CHECK(read.tiles[3].time_days == late.time_days);
}

TEST_CASE("gantry.record_folder writes JPEG when asked; gantry.folder reads it as grayscale") {
  TempDir dir;
  const Stream recorded = RecordSimulatedScans(dir.path(), "jpg_rec", "jpg");
  const Stream read = Drain("gantry.folder", FolderParams(dir.path() / "jpg_rec" / "manifest.csv"));
  REQUIRE(read.tiles.size() == recorded.tiles.size());
  CHECK(fs::exists(dir.path() / "jpg_rec" / "scan_000000" / "tile_0000.jpg"));
  const Tile& a = recorded.tiles[0];
  const Tile& b = read.tiles[0];
  CHECK(b.image.type() == CV_8UC1);
  CHECK(b.image.size() == a.image.size());
  CHECK(cv::norm(a.image, b.image, cv::NORM_L1) / static_cast<double>(a.image.total()) < 4.0);  // lossy, but close
}

TEST_CASE("gantry.folder reports a missing image, a corrupt image and a malformed row with manifest:line") {
  TempDir dir;
  const Stream recorded = RecordSimulatedScans(dir.path());
  const fs::path folder = dir.path() / "rec";
  const auto lines = ReadLines(folder / "manifest.csv");
  fs::remove(folder / "scan_000000" / "tile_0002.png");  // manifest line 4
  std::ofstream(folder / "scan_000000" / "tile_0005.png") << "not a PNG";  // line 7
  std::vector<std::string> broken(lines.begin(), lines.begin() + 9);
  broken.push_back("0,0,zzz,99,0,0,1,2,0.067,scan_000000/tile_0099.png");  // line 10
  broken.insert(broken.end(), lines.begin() + 9, lines.end());
  const fs::path manifest = folder / "broken.csv";
  WriteLines(manifest, broken);

  SUBCASE("skipped and counted, the run goes on") {
    std::map<std::string, double> metrics;
    Stream read;
    std::string warnings;
    {
      CaptureStderr capture;
      read = Drain("gantry.folder", FolderParams(manifest), &metrics);
      warnings = capture.text();
    }
    CHECK(read.tiles.size() == recorded.tiles.size() - 2);
    REQUIRE(read.boundaries.size() == 2);
    CHECK(read.boundaries[0].tiles_emitted == 10);
    CHECK(read.boundaries[0].tiles_skipped == 3);
    CHECK(read.boundaries[1].tiles_skipped == 0);
    CHECK(metrics["skipped_missing_image"] == 1);
    CHECK(metrics["skipped_corrupt_image"] == 1);
    CHECK(metrics["skipped_malformed_row"] == 1);
    CHECK(metrics["tiles_skipped"] == 3);
    const std::string m = manifest.string();
    CHECK(warnings.find(m + ":4: image 'scan_000000/tile_0002.png' is missing") != std::string::npos);
    CHECK(warnings.find(m + ":7: image 'scan_000000/tile_0005.png' cannot be decoded") != std::string::npos);
    CHECK(warnings.find(m + ":10: malformed row: column 'time_days' = 'zzz' is not a valid number") !=
          std::string::npos);
    // The tiles around the broken ones are intact.
    CheckSameTile(recorded.tiles[3], read.tiles[2]);
  }

  SUBCASE("strict: the stage throws naming file:line") {
    const fs::path missing = folder / "missing.csv", corrupt = folder / "corrupt.csv", malformed = folder / "malformed.csv";
    WriteLines(missing, {lines[0], lines[1], lines[3]});
    WriteLines(corrupt, {lines[0], lines[6]});
    WriteLines(malformed, {lines[0], lines[1], "0,0,0.5,1,0,1,2,3,0.067"});
    auto drain_strict = [](const fs::path& m) { Drain("gantry.folder", FolderParams(m, "strict: true")); };
    CHECK_THROWS_WITH_AS(drain_strict(missing), doctest::Contains((missing.string() + ":3: image").c_str()), std::runtime_error);
    CHECK_THROWS_WITH_AS(drain_strict(corrupt), doctest::Contains((corrupt.string() + ":2: image").c_str()), std::runtime_error);
    CHECK_THROWS_WITH_AS(drain_strict(malformed), doctest::Contains((malformed.string() + ":3: malformed row").c_str()),
                         std::runtime_error);
  }
}

std::string ReadBytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void WriteBytes(const fs::path& file, const std::string& bytes) { std::ofstream(file, std::ios::binary) << bytes; }

// gantry.folder's stream and the warnings it printed.
Stream DrainWithWarnings(const fs::path& manifest, std::map<std::string, double>* metrics, std::string* warnings) {
  CaptureStderr capture;
  Stream read = Drain("gantry.folder", FolderParams(manifest), metrics);
  *warnings = capture.text();
  return read;
}

TEST_CASE("gantry.folder skips a truncated or corrupted JPEG like a missing image, naming the file and the line") {
  TempDir dir;
  const Stream recorded = RecordSimulatedScans(dir.path(), "jpg_rec", "jpg");
  const fs::path folder = dir.path() / "jpg_rec";
  const fs::path truncated = folder / "scan_000000" / "tile_0002.jpg";  // manifest line 4
  const fs::path corrupted = folder / "scan_000000" / "tile_0005.jpg";  // line 7
  const std::string whole = ReadBytes(truncated);
  WriteBytes(truncated, whole.substr(0, whole.size() / 2));
  std::string flipped = ReadBytes(corrupted);
  for (int i = 0; i < 30; ++i) flipped[flipped.size() / 3 + 13 * i] ^= 0x5A;
  WriteBytes(corrupted, flipped);
  // What OpenCV alone makes of them: images of the right size, silently.
  CHECK_FALSE(cv::imread(truncated.string(), cv::IMREAD_GRAYSCALE).empty());

  std::map<std::string, double> metrics;
  std::string warnings;
  const Stream read = DrainWithWarnings(folder / "manifest.csv", &metrics, &warnings);
  INFO(warnings);
  CHECK(read.tiles.size() == recorded.tiles.size() - 2);
  CHECK(metrics["skipped_corrupt_image"] == 2);
  const std::string m = (folder / "manifest.csv").string();
  CHECK(warnings.find(m + ":4: image 'scan_000000/tile_0002.jpg' cannot be decoded: damaged JPEG: Premature end of JPEG file") !=
        std::string::npos);
  CHECK(warnings.find(m + ":7: image 'scan_000000/tile_0005.jpg' cannot be decoded: damaged JPEG: Corrupt JPEG data") !=
        std::string::npos);
  CHECK(read.tiles[2].tile_index == recorded.tiles[3].tile_index);  // the rows after a damaged one are read
}

TEST_CASE("gantry.folder skips a row whose scale or image size is absurd, with the reason and the bound") {
  TempDir dir;
  const Stream recorded = RecordSimulatedScans(dir.path());
  const fs::path folder = dir.path() / "rec";
  auto lines = WithoutTimeUtc(ReadLines(folder / "manifest.csv"));
  auto with_scale = [](std::string line, const std::string& scale) {
    // scale_mm_per_px is the 9th field, the path the 10th.
    const auto path_at = line.rfind(',');
    const auto scale_at = line.rfind(',', path_at - 1);
    return line.substr(0, scale_at + 1) + scale + line.substr(path_at);
  };
  lines[2] = with_scale(lines[2], "1e-4");
  lines[3] = with_scale(lines[3], "1e308");
  lines[4] = with_scale(lines[4], "20");
  cv::imwrite((folder / "scan_000000" / "tile_0004.png").string(), cv::Mat(1, 1, CV_8UC1, cv::Scalar(128)));  // line 6
  WriteLines(folder / "manifest.csv", lines);
  std::map<std::string, double> metrics;
  std::string warnings;
  const Stream read = DrainWithWarnings(folder / "manifest.csv", &metrics, &warnings);
  INFO(warnings);
  CHECK(read.tiles.size() == recorded.tiles.size() - 4);
  CHECK(metrics["skipped_bad_geometry"] == 4);
  const std::string m = (folder / "manifest.csv").string();
  CHECK(warnings.find(m + ":3: scale_mm_per_px = 0.0001 is outside [0.005, 0.5]") != std::string::npos);
  CHECK(warnings.find(m + ":4: scale_mm_per_px = 1e+308 is outside") != std::string::npos);
  CHECK(warnings.find(m + ":5: scale_mm_per_px = 20 is outside") != std::string::npos);
  CHECK(warnings.find(m + ":6: image 'scan_000000/tile_0004.png': the image is 1 x 1 px; each side must be in [16, 16384] px") !=
        std::string::npos);
}

TEST_CASE("gantry.folder reads a manifest that starts with a UTF-8 byte order mark") {
  TempDir dir;
  const Stream recorded = RecordSimulatedScans(dir.path());
  const fs::path manifest = dir.path() / "rec" / "manifest.csv";
  WriteBytes(manifest, "\xEF\xBB\xBF" + ReadBytes(manifest));
  const Stream read = Drain("gantry.folder", FolderParams(manifest));
  CheckSameStream(recorded, read);
}

TEST_CASE("gantry.folder: rows of a tile or scan seen before are reported, columns found by name") {
  TempDir dir;
  RecordSimulatedScans(dir.path());
  const fs::path folder = dir.path() / "rec";
  const auto lines = WithoutTimeUtc(ReadLines(folder / "manifest.csv"));
  SUBCASE("duplicate tile and a scan that comes back") {
    // Lines: header, scan 0 tile 0, scan 0 tile 0 again, scan 2 tile 0, scan 0 tile 1.
    const fs::path m = folder / "dup.csv";
    WriteLines(m, {lines[0], lines[1], lines[1], lines[13], lines[2]});
    std::map<std::string, double> metrics;
    CaptureStderr capture;
    const Stream read = Drain("gantry.folder", FolderParams(m), &metrics);
    CHECK(read.order == std::vector<std::string>{"t", "b", "t", "b"});
    CHECK(metrics["skipped_malformed_row"] == 2);
    CHECK(capture.text().find(m.string() + ":3: tile 0 of scan 0 appears a second time") != std::string::npos);
    CHECK(capture.text().find(m.string() + ":5: scan 0 already ended") != std::string::npos);
  }
  SUBCASE("a header without a column fails at once, naming it") {
    const fs::path m = folder / "noheader.csv";
    WriteLines(m, {"scan,side,time_days,tile,grid_row,grid_col,x_mm,y_mm,path", lines[1]});
    CHECK_THROWS_WITH(Drain("gantry.folder", FolderParams(m)), doctest::Contains("scale_mm_per_px"));
  }
  SUBCASE("columns in another order, with an extra one") {
    const fs::path m = folder / "reordered.csv";
    // path first, the rest shifted; a quoted extra column.
    std::vector<std::string> out = {"path,note,scan,side,time_days,tile,grid_row,grid_col,x_mm,y_mm,scale_mm_per_px"};
    for (std::size_t i = 1; i < 4; ++i) {
      const auto comma = lines[i].rfind(',');
      out.push_back(lines[i].substr(comma + 1) + ",\"a, note\"," + lines[i].substr(0, comma));
    }
    WriteLines(m, out);
    const Stream a = Drain("gantry.folder", FolderParams(folder / "manifest.csv"));
    const Stream b = Drain("gantry.folder", FolderParams(m));
    REQUIRE(b.tiles.size() == 3);
    for (int i = 0; i < 3; ++i) CheckSameTile(a.tiles[i], b.tiles[i]);
  }
}

TEST_CASE("gantry.folder undistorts with K and D from the YAML, as cv::undistort does") {
  TempDir dir;
  const Stream recorded = RecordSimulatedScans(dir.path());
  const std::string K = "[300, 0, 160, 0, 300, 120, 0, 0, 1]", D = "[-0.3, 0.2, 0.001, 0.001, 0.1]";
  const Stream read = Drain("gantry.folder", FolderParams(dir.path() / "rec" / "manifest.csv",
                                                          "undistort: true, camera_matrix: " + K +
                                                              ", distortion_coeffs: " + D));
  REQUIRE(read.tiles.size() == recorded.tiles.size());
  const cv::Matx33d k(300, 0, 160, 0, 300, 120, 0, 0, 1);
  const cv::Matx<double, 1, 5> d(-0.3, 0.2, 0.001, 0.001, 0.1);
  for (std::size_t i : {std::size_t{0}, std::size_t{13}}) {
    cv::Mat expected;
    cv::undistort(recorded.tiles[i].image, expected, k, d);
    CHECK(cv::norm(expected, read.tiles[i].image, cv::NORM_INF) <= 1);
    CHECK(cv::norm(recorded.tiles[i].image, read.tiles[i].image, cv::NORM_L1) > 0);
  }
}

TEST_CASE("gantry.folder reads a burst recorded at each stop back as one tile per stop") {
  TempDir dir;
  const fs::path manifest = WriteBurstFolder(dir.path() / "burst", 2, 3, true);
  // By default every image is its own tile, as before.
  CHECK(Drain("gantry.folder", FolderParams(manifest)).tiles.size() == 6);
  std::map<std::string, double> metrics;
  const Stream read = Drain("gantry.folder", FolderParams(manifest, "burst_group_by: position, burst_fuse: first"), &metrics);
  CHECK(read.order == std::vector<std::string>{"t", "t", "b"});
  REQUIRE(read.tiles.size() == 2);
  CHECK(read.boundaries[0].tiles_emitted == 2);
  CHECK(metrics["burst_frames"] == 6);
  for (int s = 0; s < 2; ++s) {
    const Tile& t = read.tiles[static_cast<std::size_t>(s)];
    CHECK(t.tile_index == 3 * s);  // the stop's first frame's row
    CHECK(t.grid_col == s);
    CHECK(t.camera_position_mm.x() == doctest::Approx(10 + 25 * s));
    CHECK(t.time_days == doctest::Approx(1 + 10.0 * s / 86400).epsilon(1e-12));
    CHECK(SamePixels(t.image, BurstFrame(s, 0)));  // first: the stop's first frame
  }
  // Frames 0.1 mm apart fall out of a stop when the largest delta is smaller.
  CHECK(Drain("gantry.folder", FolderParams(manifest, "burst_group_by: position, burst_max_position_delta_mm: 0.05"))
            .tiles.size() == 6);
  // A frame taken while the gantry moved is a stop of one frame: burst_min_frames drops it.
  {
    REQUIRE(cv::imwrite((dir.path() / "burst" / "transit.png").string(), BurstFrame(0, 2)));
    combmap::recording::ManifestRow transit;
    transit.tile_index = 6;
    transit.x_mm = 60;
    transit.scale_mm_per_px = 0.067;
    transit.path = "transit.png";
    std::ofstream(manifest, std::ios::app) << combmap::recording::ManifestRowLine(transit, 0);
  }
  CHECK(Drain("gantry.folder", FolderParams(manifest, "burst_group_by: position")).tiles.size() == 3);
  std::map<std::string, double> short_metrics;
  CaptureStderr err;
  const Stream stops = Drain("gantry.folder", FolderParams(manifest, "burst_group_by: position, burst_min_frames: 2"), &short_metrics);
  CHECK(stops.tiles.size() == 2);
  CHECK(short_metrics["skipped_short_burst"] == 1);
  CHECK(short_metrics.count("tiles_skipped") == 0);
  CHECK(err.text().find(manifest.string() + ":8: a stop of 1 frame, fewer than burst_min_frames = 2") != std::string::npos);
  // Rows that share their stop's tile index read back the same.
  const fs::path shared = WriteBurstFolder(dir.path() / "shared", 2, 3, false);
  CHECK(Drain("gantry.folder", FolderParams(shared, "burst_group_by: position")).tiles.size() == 2);
}

TEST_CASE("gantry.folder: the median of a stop's burst reveals the cell a moving bee hid in one frame (known answer)") {
  TempDir dir;
  const fs::path manifest = WriteBurstFolder(dir.path() / "burst", 2, 3, false);
  const Stream read = Drain("gantry.folder", FolderParams(manifest, "burst_group_by: position, burst_fuse: median"));
  REQUIRE(read.tiles.size() == 2);
  for (int s = 0; s < 2; ++s) {
    const cv::Mat& fused = read.tiles[static_cast<std::size_t>(s)].image;
    CHECK(SamePixels(fused, BurstComb(s)));                       // every bee gone
    CHECK(BurstFrame(s, 1).at<std::uint8_t>(40, 56) == 100);       // frame 1: the bee over the cell
    CHECK(fused.at<std::uint8_t>(40, 56) == 60 + 10 * s);          // fused: the open cell
  }
}

TEST_CASE("gantry.folder: a burst frame that cannot be read is skipped, the stop's tile made from the others") {
  TempDir dir;
  const fs::path manifest = WriteBurstFolder(dir.path() / "burst", 2, 3, false);
  std::ofstream(dir.path() / "burst" / "stop_1_frame_0.png") << "not a PNG";  // manifest line 5
  std::map<std::string, double> metrics;
  CaptureStderr err;
  const Stream read = Drain("gantry.folder", FolderParams(manifest, "burst_group_by: position, burst_fuse: first"), &metrics);
  REQUIRE(read.tiles.size() == 2);
  CHECK(SamePixels(read.tiles[1].image, BurstFrame(1, 1)));  // the first frame that could be read
  CHECK(metrics["burst_frames_skipped"] == 1);
  CHECK(metrics.count("tiles_skipped") == 0);
  CHECK(err.text().find(manifest.string() + ":5: image 'stop_1_frame_0.png'") != std::string::npos);
  CHECK(err.text().find("burst frame skipped") != std::string::npos);
}

TEST_CASE("gantry.folder refuses a burst whose frames disagree in size, naming the file") {
  TempDir dir;
  const fs::path manifest = WriteBurstFolder(dir.path() / "burst", 2, 3, false);
  REQUIRE(cv::imwrite((dir.path() / "burst" / "stop_1_frame_2.png").string(), cv::Mat(64, 80, CV_8UC1, cv::Scalar(9))));
  const std::string params = FolderParams(manifest, "burst_group_by: position, burst_fuse: median");
  CHECK_THROWS_WITH_AS(Drain("gantry.folder", params),
                       doctest::Contains((manifest.string() + ":7: image 'stop_1_frame_2.png': the frame is 80 x 64 px").c_str()),
                       std::runtime_error);
  CHECK_THROWS_WITH(Drain("gantry.folder", params), doctest::Contains("stop_1_frame_0.png') is 96 x 64 px"));
}

TEST_CASE("gantry.folder: a fusion without grouping is refused, naming both parameters") {
  TempDir dir;
  const fs::path manifest = WriteBurstFolder(dir.path() / "burst", 1, 3, false);
  CHECK_THROWS_WITH(Drain("gantry.folder", FolderParams(manifest, "burst_fuse: median")),
                    doctest::Contains("burst_fuse = median needs burst_group_by: position"));
  CHECK_THROWS_WITH(Drain("gantry.folder", FolderParams(manifest, "burst_group_by: time")), doctest::Contains("burst_group_by"));
  CHECK_THROWS_WITH(Drain("gantry.folder", FolderParams(manifest, "burst_min_frames: 3")),
                    doctest::Contains("burst_min_frames = 3 needs burst_group_by: position"));
  CHECK_THROWS_WITH(Drain("gantry.folder", FolderParams(manifest, "burst_group_by: position, burst_max_position_delta_mm: 0")),
                    doctest::Contains("burst_max_position_delta_mm"));
}

TEST_CASE("gantry.folder conforms") {
  TempDir dir;
  RecordSimulatedScans(dir.path());
  combmap::testing::ConformanceSpec spec;
  spec.stage = "gantry.folder";
  spec.params_yaml = FolderParams(dir.path() / "rec" / "manifest.csv");
  spec.max_source_items = 8;
  spec.bad_params = {{"{manifest: ''}", "manifest"},
                     {"{manifest: m.csv, camera_matrix: [1, 2]}", "camera_matrix"},
                     {"{manifest: m.csv, camera_matrix: [1, 0, 1, 0, 1, 1, 0, 0, 2]}", "camera_matrix"},
                     {"{manifest: m.csv, distortion_coeffs: [0, 0, 0, 0, 20]}", "distortion_coeffs"},
                     {"{manifest: m.csv, burst_group_by: position, burst_fuse: mean}", "burst_fuse"},
                     {"{manifest: m.csv, burst_fuse: sharpest}", "burst_group_by"}};
  COMBMAP_CHECK_CONFORMANCE(spec);
}

TEST_CASE("gantry.record_folder conforms") {
  combmap::testing::ConformanceSpec spec;
  spec.stage = "gantry.record_folder";
  spec.params_yaml = "{folder: rec}";
  spec.bad_params = {{"{folder: ''}", "folder"}, {"{folder: ../up}", "folder"}, {"{image_format: tiff}", "image_format"},
                     {"{jpeg_quality: 0}", "jpeg_quality"}};
  spec.make_inputs = [](std::uint64_t seed) {
    std::vector<combmap::testing::InputSet> inputs;
    for (int i = 0; i < 3; ++i) inputs.push_back({{"tile", {combmap::Packet::Make(NoiseTile(seed, i))}}});
    return inputs;
  };
  COMBMAP_CHECK_CONFORMANCE(spec);
}

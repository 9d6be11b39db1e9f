#include "live_source.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <thread>

#include "combmap/recording/manifest.hpp"

namespace combmap::gantry {
namespace {

namespace fs = std::filesystem;

double UnixSeconds(std::chrono::system_clock::time_point t) {
  return std::chrono::duration<double>(t.time_since_epoch()).count();
}

bool IsDeviceIndex(const std::string& s) {
  return !s.empty() && s.size() < 6 && std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); });
}

// A video file or an image sequence ("frame_%04d.png") is read by the file backends only: with
// every backend, a path that does not open also sets off camera autodetection (gPhoto2 scans
// the USB bus, slowly, and leaks what it lists).
void OpenFile(cv::VideoCapture& capture, const std::string& path) {
  for (const int backend : {cv::CAP_FFMPEG, cv::CAP_IMAGES, cv::CAP_GSTREAMER})
    if (capture.open(path, backend)) return;
}

// Time a move of d mm takes at top speed v with acceleration a (trapezoid, or triangle when
// the move is too short to reach v).
double TravelTime_s(double d, double v, double a) {
  if (d <= 0) return 0;
  return d >= v * v / a ? d / v + v / a : 2 * std::sqrt(d / a);
}

cv::Mat ToGray8(const cv::Mat& frame) {
  cv::Mat gray;
  if (frame.channels() == 3) cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
  else if (frame.channels() == 4) cv::cvtColor(frame, gray, cv::COLOR_BGRA2GRAY);
  else gray = frame;
  if (gray.depth() == CV_16U) gray.convertTo(gray, CV_8U, 1.0 / 256);
  else if (gray.depth() != CV_8U) gray.convertTo(gray, CV_8U);
  // The capture reuses its buffer for the next frame: the tile must own its pixels.
  return gray.data == frame.data ? gray.clone() : gray;
}

}  // namespace

bool LiveGantry::Options::IsValid(std::string* error) const {
  if (device.empty()) {
    *error = "device is empty: give the XY table's serial device (e.g. /dev/ttyUSB0)";
    return false;
  }
  if (capture.empty()) {
    *error = "capture is empty: give a camera index (\"0\") or a path OpenCV opens";
    return false;
  }
  const auto& r = scan_region_mm;
  if (!(r[0] < r[2] && r[1] < r[3])) {
    *error = fmt::format("scan_region_mm = [{}, {}, {}, {}] must have x_min < x_max and y_min < y_max", r[0], r[1],
                         r[2], r[3]);
    return false;
  }
  if (r[2] > travel_mm[0] || r[3] > travel_mm[1]) {
    *error = fmt::format("scan_region_mm = [{}, {}, {}, {}] leaves the travel: x_max must be <= travel_mm[0] = {}, "
                         "y_max <= travel_mm[1] = {}",
                         r[0], r[1], r[2], r[3], travel_mm[0], travel_mm[1]);
    return false;
  }
  if (!fov_mm.empty() && fov_mm.size() != 2) {
    *error = fmt::format("fov_mm has {} elements: must have 2 (width height) or none", fov_mm.size());
    return false;
  }
  return true;
}

StageInfo LiveGantry::Info() {
  return {.name = "gantry.live",
          .summary = "drives the XY table along the snake path and grabs a camera frame at every stop",
          .yaml_example = "id: gantry\n"
                          "stage: gantry.live\n"
                          "params: {device: /dev/ttyUSB0, capture: \"0\", side: 0, scan_region_mm: [0, 0, 420, 220],\n"
                          "         scale_mm_per_px: 0.067, overlap: 0.73, scans: 4, scan_interval_s: 3600,\n"
                          "         record_folder: recordings/side0}",
          .outputs = {kTile}};
}

LiveGantry::LiveGantry(const Options& options, const StageContext& context)
    : options_(options), context_(context), season_days_(context.season_epoch_unix_s) {
  link_ = std::make_unique<xy_table::Link>(options_.device,
                                           xy_table::LinkOptions{.timeout_s = options_.timeout_s, .retries = options_.retries});
  if (IsDeviceIndex(options_.capture)) {
    capture_name_ = "camera " + options_.capture;
    capture_.open(std::stoi(options_.capture));
  } else if (options_.capture.find("://") != std::string::npos) {
    capture_name_ = options_.capture;  // a URL passes as it is
    capture_.open(capture_name_);
  } else {
    capture_name_ = context_.Resolve(options_.capture).string();  // paths are the pipeline's
    OpenFile(capture_, capture_name_);
  }
  if (!capture_.isOpened()) {
    throw std::runtime_error(fmt::format("gantry.live: cannot open capture '{}' (param capture = \"{}\")", capture_name_,
                                         options_.capture));
  }
  double fov_w = 0, fov_h = 0;
  if (options_.fov_mm.size() == 2) {
    fov_w = options_.fov_mm[0];
    fov_h = options_.fov_mm[1];
  } else {
    const double w = capture_.get(cv::CAP_PROP_FRAME_WIDTH), h = capture_.get(cv::CAP_PROP_FRAME_HEIGHT);
    if (!(w > 0 && h > 0)) {
      throw std::runtime_error(fmt::format("gantry.live: capture '{}' does not tell its image size: set fov_mm",
                                           capture_name_));
    }
    fov_w = w * options_.scale_mm_per_px;
    fov_h = h * options_.scale_mm_per_px;
  }
  grid_ = SnakePath(options_.scan_region_mm, fov_w, fov_h, options_.overlap);
  if (!options_.record_folder.empty()) record_dir_ = context_.Resolve(options_.record_folder);
  // Scan ids continue a series: a recording appended to never gets a scan id twice.
  first_scan_id_ = std::max<std::int64_t>(options_.first_scan_id, ScanAfterRecording());
}

std::int64_t LiveGantry::ScanAfterRecording() const {
  if (record_dir_.empty() || !fs::exists(record_dir_ / recording::kManifestFileName)) return 0;
  std::int64_t next = 0;
  for (const recording::ManifestLine& line : recording::ReadManifest(record_dir_ / recording::kManifestFileName))
    if (line.row) next = std::max(next, line.row->scan_id + 1);
  return next;
}

void LiveGantry::SkipThroughScan(std::int64_t scan_id) {
  first_scan_id_ = std::max(first_scan_id_, scan_id + 1);
}

LiveGantry::~LiveGantry() { Close(); }

void LiveGantry::Close() {
  if (capture_.isOpened()) capture_.release();
  link_.reset();
  if (manifest_.is_open()) manifest_.close();
}

std::optional<std::int64_t> LiveGantry::ExpectedMessages() const {
  if (options_.scans == 0) return std::nullopt;
  return static_cast<std::int64_t>(options_.scans) * static_cast<std::int64_t>(grid_.tiles.size());
}

bool LiveGantry::SleepFor(double seconds) const {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point end = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  while (true) {
    if (context_.stop_requested()) return false;
    const auto now = Clock::now();
    if (now >= end) return true;
    std::this_thread::sleep_for(std::min<Clock::duration>(end - now, std::chrono::milliseconds(100)));
  }
}

xy_table::Position LiveGantry::Send(const xy_table::Command& command) {
  if (link_) {
    try {
      return link_->Send(command);
    } catch (const std::runtime_error& e) {
      return Reconnect(command, e.what());
    }
  }
  return Reconnect(command, "the link is closed");
}

// A USB-serial adapter that is unplugged (or resets) leaves a dead file descriptor: the device
// is reopened by its path, waiting reconnect_wait_s, then twice as long after each failure (at
// most 5 s), until it answers the command or reconnect_s have passed. Warnings and the metrics
// link_reconnects / link_down_s say what happened.
xy_table::Position LiveGantry::Reconnect(const xy_table::Command& command, const std::string& failure) {
  using Clock = std::chrono::steady_clock;
  const std::string where = fmt::format("scan {} tile {}", scan_id(), tile_);
  if (options_.reconnect_s <= 0)
    throw std::runtime_error(fmt::format("gantry.live: {} ({}; reconnect_s = 0: no reconnection)", failure, where));
  context_.Warn(fmt::format("{} ({}); reopening '{}' for up to reconnect_s = {} s", failure, where, options_.device, options_.reconnect_s));
  link_.reset();
  const auto start = Clock::now();
  auto elapsed_s = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  double wait_s = options_.reconnect_wait_s;
  std::string last = failure;
  for (int attempt = 1;; ++attempt) {
    if (!SleepFor(std::min(wait_s, std::max(0.0, options_.reconnect_s - elapsed_s())))) return position_;  // stopped
    try {
      link_ = std::make_unique<xy_table::Link>(options_.device, xy_table::LinkOptions{.timeout_s = options_.timeout_s,
                                                                                       .retries = options_.retries});
      const xy_table::Position p = link_->Send(command);
      const double down_s = elapsed_s();
      context_.metrics->Add("link_reconnects", 1);
      context_.metrics->Add("link_down_s", down_s, "s");
      context_.Warn(fmt::format("'{}' reopened after {:.2f} s ({} attempt{}); {} continues", options_.device, down_s, attempt, attempt == 1 ? "" : "s", where));
      return p;
    } catch (const std::runtime_error& e) {
      last = e.what();
      link_.reset();
    }
    if (elapsed_s() >= options_.reconnect_s) {
      throw std::runtime_error(fmt::format(
          "gantry.live: the XY table link '{}' stayed dead for {:.1f} s ({} reopen attempt{}, reconnect_s = {}) at {}: {} "
          "(first: {})",
          options_.device, elapsed_s(), attempt, attempt == 1 ? "" : "s", options_.reconnect_s, where, last, failure));
    }
    wait_s = std::min(2 * wait_s, 5.0);
  }
}

xy_table::Position LiveGantry::MoveTo(double x_mm, double y_mm) {
  const float speed = static_cast<float>(options_.speed_mm_s);
  const xy_table::Command move = xy_table::Move{static_cast<float>(x_mm), speed, static_cast<float>(y_mm), speed};
  auto reached = [&](const xy_table::Position& p) {
    return std::abs(p.x_mm - x_mm) <= options_.tolerance_mm && std::abs(p.y_mm - y_mm) <= options_.tolerance_mm;
  };
  // The reply to the move is where the table starts from: it gives the distance to go.
  const xy_table::Position start = Send(move);
  if (reached(start)) return start;
  const double d = std::max(std::abs(start.x_mm - x_mm), std::abs(start.y_mm - y_mm));
  const double planned = TravelTime_s(d, options_.speed_mm_s, options_.accel_mm_s2);
  // Polling re-sends the same move (the table answers every command with its position); waiting
  // out the planned travel first keeps the polls to the last moments of the move.
  SleepFor(planned);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(options_.move_slack_s);
  xy_table::Position p = Send(move);
  while (!reached(p)) {
    if (context_.stop_requested()) return p;
    if (std::chrono::steady_clock::now() > deadline) {
      throw std::runtime_error(fmt::format(
          "gantry.live: the XY table on '{}' did not reach ({:.3f}, {:.3f}) mm within {:.1f} s of travel + "
          "move_slack_s = {} s: it reports ({:.3f}, {:.3f}) mm (tolerance_mm = {})",
          options_.device, x_mm, y_mm, planned, options_.move_slack_s, p.x_mm, p.y_mm, options_.tolerance_mm));
    }
    SleepFor(options_.poll_s);
    p = Send(move);
  }
  return p;
}

cv::Mat LiveGantry::Grab(int tile_index) {
  cv::Mat frame;
  for (int i = 0; i <= options_.discard_frames; ++i) {
    if (!capture_.read(frame) || frame.empty()) {
      throw std::runtime_error(fmt::format("gantry.live: capture '{}' returned no frame for tile {} of scan {}{}",
                                           capture_name_, tile_index, scan_id(),
                                           i > 0 ? fmt::format(" (after {} discarded)", i) : std::string()));
    }
  }
  return ToGray8(frame);
}

void LiveGantry::Record(const Tile& tile) {
  if (!manifest_.is_open()) {
    fs::create_directories(record_dir_);
    const fs::path path = record_dir_ / recording::kManifestFileName;
    // Appending keeps one manifest for a series of runs (first_scan_id continues the ids).
    const bool fresh = !fs::exists(path) || fs::file_size(path) == 0;
    manifest_.open(path, std::ios::app);
    if (!manifest_) throw std::runtime_error(fmt::format("gantry.live: cannot write '{}'", path.string()));
    if (fresh) manifest_ << recording::ManifestHeaderLine();
  }
  // The layout of gantry.record_folder, so that gantry.folder replays either recording.
  const std::string dir = fmt::format("scan_{:06d}", tile.scan_id);
  const std::string name = fmt::format("tile_{:04d}.png", tile.tile_index);
  fs::create_directories(record_dir_ / dir);
  const fs::path png = record_dir_ / dir / name;
  if (!cv::imwrite(png.string(), tile.image)) {
    throw std::runtime_error(fmt::format("gantry.live: cannot write frame '{}'", png.string()));
  }
  manifest_ << recording::ManifestRowLine(recording::ManifestRow::Of(tile, dir + "/" + name), context_.season_epoch_unix_s);
  // Per tile: a run that dies mid-scan leaves a manifest row for every frame on disk.
  manifest_.flush();
  if (!manifest_) throw std::runtime_error(fmt::format("gantry.live: cannot append to '{}'", (record_dir_ / recording::kManifestFileName).string()));
}

bool LiveGantry::Next(SourceOutputs& out) {
  if (context_.stop_requested()) return false;
  if (options_.scans > 0 && scan_ >= options_.scans) return false;
  const int n = static_cast<int>(grid_.tiles.size());
  if (tile_ == n) {
    out.EndScan({scan_id(), options_.side, scan_time_days_, n, 0});
    ++scan_;
    tile_ = 0;
    return true;
  }
  if (tile_ == 0) {
    if (scan_ > 0) {
      const auto next = scan_start_ + std::chrono::duration_cast<std::chrono::system_clock::duration>(
                                          std::chrono::duration<double>(options_.scan_interval_s));
      const double wait = std::chrono::duration<double>(next - std::chrono::system_clock::now()).count();
      if (wait > 0 && !SleepFor(wait)) return false;
    }
    scan_start_ = std::chrono::system_clock::now();
  }
  const auto& stop = grid_.tiles[tile_];
  position_ = MoveTo(stop.true_position_mm.x(), stop.true_position_mm.y());
  if (!SleepFor(options_.settle_s)) return false;
  Tile tile;
  tile.image = Grab(stop.tile_index);
  const auto now = std::chrono::system_clock::now();
  tile.scan_id = scan_id();
  tile.side = options_.side;
  tile.time_days = season_days_.Of(UnixSeconds(now), context_);
  tile.tile_index = stop.tile_index;
  tile.grid_row = stop.grid_row;
  tile.grid_col = stop.grid_col;
  tile.camera_position_mm = {position_.x_mm, position_.y_mm};
  tile.scale_mm_per_px = options_.scale_mm_per_px;
  if (tile_ == 0) scan_time_days_ = tile.time_days;
  if (!record_dir_.empty()) Record(tile);
  ++tile_;
  out.SetKey(tile.key());
  out.Emit(kTile, std::move(tile));
  return true;
}

}  // namespace combmap::gantry

// `combmap eval registration --dataset DIR`: the thesis's registration tables on the simulator's
// pair datasets (`combmap dataset export --kind tile-pairs,map-pairs`, docs/datasets.md):
//   (a) Tab. 6/7 — tile-pair translation error, mean +- std in x and y (px), IS1 and IS2: odometry,
//       NCC, NCC+LSQ, SIFT, SIFT+LSQ;
//   (b) Tab. 8/9 — correct / incorrect correspondences and rejected pairs, IP1 and IP2: CC+NN,
//       SIFT+NN, spatial, visual (G_threshold = the set's O_dev);
//   (c) Tab. 10 — image to map: spatial, visual, weighted_visual.
// Cells come from the dataset's ground truth (the default) or a detector stage; descriptors from
// describe_cells.xresnet. A correspondence is correct when both ends are the same simulated cell.

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "cli_common.hpp"
#include "combmap/csv.hpp"
#include "detector_stages.hpp"
#include "combmap/registration/cell_registration.hpp"
#include "combmap/registration/image_registration.hpp"
#include "combmap/registration/least_squares.hpp"

namespace combmap::cli {

namespace fs = std::filesystem;
using nlohmann::json;
using registration::CellIndex;
using registration::CellPoint;

namespace {

struct EvalArgs {
  std::string dataset;
  std::string split = "test";
  std::vector<std::string> parts = {"tiles", "pairs", "map"};
  std::string detections = "truth";
  std::string model = "cell_descriptor.onnx";
  int max_pairs = 0;
  double map_g_mm = 4.1;
  int map_scans = 2;
  double nn_gate_mm = 2.2;
  double lsq_window_mm = 1.3;
  std::string json_out;
  std::vector<std::string> plugin_path;
  registration::CellRegistrationOptions cells;  // l_threshold, rejection, seed, ...
};

std::vector<std::string> Splits(const std::string& split) {
  if (split == "all") return {"train", "val", "test"};
  return {split};
}

cv::Mat ReadImage(const fs::path& file) {
  cv::Mat m = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
  if (m.empty()) throw std::runtime_error(fmt::format("{}: cannot read the image (missing or not an image)", file.string()));
  return m;
}

json ReadJson(const fs::path& file) {
  std::ifstream in(file);
  if (!in) {
    throw std::runtime_error(fmt::format("{}: no such file (export with: combmap dataset export --kind tile-pairs,map-pairs)",
                                         file.string()));
  }
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    throw std::runtime_error(fmt::format("{}: not valid JSON: {}", file.string(), e.what()));
  }
}

// Rows of a CSV file with a header, as name -> text.
std::vector<std::map<std::string, std::string>> ReadCsv(const fs::path& file) {
  std::ifstream in(file);
  if (!in) {
    throw std::runtime_error(fmt::format("{}: no such file (export with: combmap dataset export --kind tile-pairs,map-pairs)",
                                         file.string()));
  }
  const auto record = [&](const std::string& line, int n) {
    std::vector<std::string> fields;
    if (!csv::SplitRecord(line, &fields))
      throw std::runtime_error(fmt::format("{}:{}: a quoted field is not closed", file.string(), n));
    return fields;
  };
  std::string line;
  std::getline(in, line);
  csv::DropByteOrderMark(&line);
  const std::vector<std::string> names = record(line, 1);
  std::vector<std::map<std::string, std::string>> rows;
  int n = 1;
  while (std::getline(in, line)) {
    ++n;
    if (csv::Trim(line).empty()) continue;
    const auto fields = record(line, n);
    if (fields.size() != names.size())
      throw std::runtime_error(fmt::format("{}:{}: {} fields, {} expected", file.string(), n, fields.size(), names.size()));
    std::map<std::string, std::string> row;
    for (std::size_t i = 0; i < names.size(); ++i) row[names[i]] = fields[i];
    rows.push_back(std::move(row));
  }
  return rows;
}

double Number(const std::map<std::string, std::string>& row, const std::string& key) {
  return std::stod(row.at(key));
}

Eigen::Vector2d Vec(const json& j) { return {j.at(0).get<double>(), j.at(1).get<double>()}; }

// The cells of one tile: centres (px), their simulated ids (-1: a detection matching no cell),
// descriptors; made once per image and shared by every pair that uses it.
struct TileCells {
  cv::Mat image;
  std::vector<Eigen::Vector2d> centres_px;
  std::vector<std::int64_t> ids;
  std::vector<Descriptor> descriptors;
};

// Runs the detector (optional) and the descriptor stage through the plugin registry.
class CellSource {
 public:
  explicit CellSource(const EvalArgs& args) : args_(args), registry_(SearchPath(args.plugin_path)) {
    describe_ = MakeSingleStage(registry_, "describe_cells.xresnet", "cell descriptor net", {"model=" + args.model},
                                "name=value", fs::temp_directory_path());
    if (args.detections != "truth") {
      std::string stage;
      try {
        stage = DetectorStage(args.detections);
      } catch (const std::invalid_argument&) {
        throw std::invalid_argument("--detections '" + args.detections + "': use truth, " + DetectorNamesText());
      }
      detect_ = MakeSingleStage(registry_, stage, "detector " + args.detections, {}, "name=value",
                                fs::temp_directory_path());
    }
  }

  // `truth`: the dataset's open cells ({cell_id, centre_px}); otherwise the detector's cells,
  // each given the id of the true cell whose centre lies within its radius.
  std::shared_ptr<TileCells> Get(const fs::path& file, const json& truth, double scale_mm_per_px) {
    auto& slot = cache_[file.string()];
    if (slot) return slot;
    auto cells = std::make_shared<TileCells>();
    cells->image = ReadImage(file);
    Tile tile;
    tile.image = cells->image;
    tile.scale_mm_per_px = scale_mm_per_px;
    Detections dets;
    dets.scale_mm_per_px = scale_mm_per_px;
    if (!detect_) {
      for (const auto& c : truth) {
        Detection d;
        d.centre_px = Vec(c.at("centre_px"));
        d.radius_px = c.at("radius_px").get<double>();
        dets.cells.push_back(d);
        cells->ids.push_back(c.at("cell_id").get<std::int64_t>());
      }
    } else {
      dets = detect_->Process({}, {{"tile", Packet::Make(tile)}}).Require<Detections>("detections");
      for (const auto& d : dets.cells) {
        std::int64_t id = -1;
        double best = d.radius_px;
        for (const auto& c : truth) {
          const double dist = (Vec(c.at("centre_px")) - d.centre_px).norm();
          if (dist < best) best = dist, id = c.at("cell_id").get<std::int64_t>();
        }
        cells->ids.push_back(id);
      }
    }
    for (const auto& d : dets.cells) cells->centres_px.push_back(d.centre_px);
    cells->descriptors = describe_->Process({}, {{"tile", Packet::Make(tile)}, {"detections", Packet::Make(dets)}})
                             .Require<CellDescriptors>("descriptors")
                             .descriptors;
    slot = cells;
    return cells;
  }
  void Forget() { cache_.clear(); }

 private:
  const EvalArgs& args_;
  PluginRegistry registry_;
  std::unique_ptr<SingleStage> describe_, detect_;
  std::map<std::string, std::shared_ptr<TileCells>> cache_;
};

// Cell centres in the hive frame as the odometry places them.
std::vector<CellPoint> Place(const TileCells& t, const Eigen::Vector2d& odometry_mm, double scale, bool with_ids) {
  std::vector<CellPoint> out;
  const Eigen::Vector2d half(t.image.cols * 0.5, t.image.rows * 0.5);
  for (std::size_t i = 0; i < t.centres_px.size(); ++i) {
    CellPoint p;
    p.position_mm = odometry_mm + (t.centres_px[i] - half) * scale;
    p.descriptor = &t.descriptors[i];
    p.id = with_ids ? t.ids[i] : static_cast<std::int64_t>(i);
    out.push_back(p);
  }
  return out;
}

// Tab. 8/9/10 counts of one method.
struct CorrespondenceCounts {
  std::string method;
  long correct = 0, incorrect = 0, rejected = 0, pairs = 0;
  double seconds = 0;
  void Add(const Correspondences& c, const std::function<bool(const Correspondence&)>& is_correct) {
    ++pairs;
    if (c.rejected) {
      ++rejected;
      return;
    }
    for (const auto& p : c.pairs) (is_correct(p) ? correct : incorrect)++;
  }
  json ToJson() const {
    const long est = correct + incorrect;
    return {{"method", method}, {"pairs", pairs}, {"correct", correct}, {"incorrect", incorrect}, {"rejected_pairs", rejected},
            {"incorrect_share", est ? static_cast<double>(incorrect) / est : 0.0},
            {"rejected_share", pairs ? static_cast<double>(rejected) / pairs : 0.0}, {"seconds", seconds}};
  }
};

std::string FormatCounts(const std::vector<CorrespondenceCounts>& rows, const std::string& title) {
  std::string s = title + "\n";
  s += fmt::format("  {:<16} {:>9} {:>9} {:>10} {:>10} {:>10} {:>8}\n", "method", "correct", "incorrect", "incorrect%",
                   "rejected", "rejected%", "s/pair");
  for (const auto& r : rows) {
    const long est = r.correct + r.incorrect;
    s += fmt::format("  {:<16} {:>9} {:>9} {:>9.1f}% {:>10} {:>9.1f}% {:>8.3f}\n", r.method, r.correct, r.incorrect,
                     est ? 100.0 * r.incorrect / est : 0.0, r.rejected, r.pairs ? 100.0 * r.rejected / r.pairs : 0.0,
                     r.pairs ? r.seconds / r.pairs : 0.0);
  }
  return s;
}

template <class F>
double Timed(F&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// At most n items, evenly spaced over the list (so that every pair direction is represented).
template <class T>
std::vector<T> Subsample(const std::vector<T>& all, int n) {
  if (n <= 0 || static_cast<int>(all.size()) <= n) return all;
  std::vector<T> out;
  for (int i = 0; i < n; ++i) out.push_back(all[static_cast<std::size_t>(i) * all.size() / n]);
  return out;
}

// (a) Tab. 6/7 over IS1 / IS2.
json EvaluateTiles(const EvalArgs& args, const std::string& set) {
  std::vector<std::map<std::string, std::string>> rows;
  for (const auto& s : Splits(args.split)) {
    auto r = ReadCsv(fs::path(args.dataset) / "tile-pairs" / set / (s + ".csv"));
    rows.insert(rows.end(), r.begin(), r.end());
  }
  // Neighbours within a scan only (temporal pairs are not in the thesis's tables), by scan.
  std::vector<std::map<std::string, std::string>> neighbours;
  for (auto& r : rows)
    if (r.at("direction") != "temporal") neighbours.push_back(r);
  neighbours = Subsample(neighbours, args.max_pairs);
  std::map<long, std::vector<std::map<std::string, std::string>>> by_scan;
  const int used = static_cast<int>(neighbours.size());
  for (auto& r : neighbours) by_scan[std::stol(r.at("scan_a"))].push_back(r);
  registration::NccOptions ncc;
  ncc.search_window_mm = args.lsq_window_mm;
  registration::SiftOptions sift;
  sift.search_window_mm = args.lsq_window_mm;
  registration::TranslationErrorAccumulator odo, ncc_pair, ncc_lsq, sift_pair, sift_lsq;
  double scale = 0;
  std::map<std::string, cv::Mat> images;
  for (const auto& [scan, pairs] : by_scan) {
    images.clear();
    std::map<int, int> index;  // tile index -> position in the scan's prior
    std::vector<Eigen::Vector2d> prior;
    auto tile_of = [&](const std::map<std::string, std::string>& r, char ab) {
      const std::string t = std::string(1, ab);
      Tile tile;
      tile.tile_index = std::stoi(r.at("tile_" + t));
      tile.scale_mm_per_px = Number(r, "scale_mm_per_px");
      tile.camera_position_mm = {Number(r, "odometry_" + t + "_x_mm"), Number(r, "odometry_" + t + "_y_mm")};
      auto& img = images[r.at("image_" + t)];
      if (img.empty()) img = ReadImage(fs::path(args.dataset) / "tile-pairs" / r.at("image_" + t));
      tile.image = img;
      if (!index.count(tile.tile_index)) {
        index[tile.tile_index] = static_cast<int>(prior.size());
        prior.push_back(tile.camera_position_mm);
      }
      return tile;
    };
    std::vector<registration::TileOffset> ncc_offsets, sift_offsets;
    std::vector<std::pair<std::pair<int, int>, Eigen::Vector2d>> truths;  // (a, b), true translation
    for (const auto& r : pairs) {
      const Tile a = tile_of(r, 'a'), b = tile_of(r, 'b');
      scale = a.scale_mm_per_px;
      const Eigen::Vector2d true_t(Number(r, "true_translation_x_mm"), Number(r, "true_translation_y_mm"));
      const Eigen::Vector2d odo_t = b.camera_position_mm - a.camera_position_mm;
      odo.Add((odo_t - true_t) / scale);
      truths.push_back({{index[a.tile_index], index[b.tile_index]}, true_t});
      for (int m = 0; m < 2; ++m) {
        const auto res = m == 0 ? registration::RegisterTilesNcc(a, b, ncc) : registration::RegisterTilesSift(a, b, sift);
        auto& acc = m == 0 ? ncc_pair : sift_pair;
        if (!res.valid) {
          acc.AddInvalid();
          acc.Add((odo_t - true_t) / scale);  // an invalid pair keeps the odometry
          continue;
        }
        const Eigen::Vector2d measured = odo_t + res.translation_mm;
        acc.Add((measured - true_t) / scale);
        (m == 0 ? ncc_offsets : sift_offsets).push_back({index[a.tile_index], index[b.tile_index], measured, 1});
      }
    }
    // Eq. 2 over the scan's valid pairs, the first tile of the scan anchored at its odometry.
    const int anchor = index.begin()->second;
    for (int m = 0; m < 2; ++m) {
      const auto positions = registration::SolveTilePositions(prior, m == 0 ? ncc_offsets : sift_offsets, anchor);
      for (const auto& [ab, true_t] : truths) {
        (m == 0 ? ncc_lsq : sift_lsq).Add((positions[ab.second] - positions[ab.first] - true_t) / scale);
      }
    }
  }
  registration::TileRegistrationEvaluation e;
  e.scans = static_cast<int>(by_scan.size());
  e.scale_mm_per_px = scale;
  e.rows = {odo.Row("odometry", false), ncc_pair.Row("NCC", false), ncc_lsq.Row("NCC", true), sift_pair.Row("SIFT", false),
            sift_lsq.Row("SIFT", true)};
  std::cout << registration::FormatTileRegistrationTable(
                   e, fmt::format("{} ({} neighbour pairs of {} scans, split {}; px at {} mm/px, O_dev {} mm)", set, used,
                                  by_scan.size(), args.split, scale, args.lsq_window_mm))
            << "\n";
  json rows_json = json::array();
  for (const auto& r : e.rows) {
    rows_json.push_back({{"method", r.method}, {"least_squares", r.least_squares}, {"x_mean_px", r.x.mean_px},
                         {"x_std_px", r.x.std_px}, {"y_mean_px", r.y.mean_px}, {"y_std_px", r.y.std_px}, {"pairs", r.pairs},
                         {"invalid", r.invalid}});
  }
  return {{"set", set}, {"scans", e.scans}, {"scale_mm_per_px", scale}, {"rows", rows_json}};
}

// (b) Tab. 8/9 over IP1 / IP2.
json EvaluatePairs(const EvalArgs& args, const std::string& set, CellSource& cells) {
  std::vector<json> pairs;
  double o_dev = 0;
  int outside = 0;
  for (const auto& s : Splits(args.split)) {
    const json j = ReadJson(fs::path(args.dataset) / "tile-pairs" / set / (s + ".json"));
    o_dev = j.at("o_dev_mm").get<double>();
    for (const auto& p : j.at("pairs")) {
      if (!p.at("within_o_dev").get<bool>()) {
        ++outside;
        continue;
      }
      pairs.push_back(p);
    }
  }
  pairs = Subsample(pairs, args.max_pairs);
  std::vector<CorrespondenceCounts> rows = {{"CC+NN"}, {"SIFT+NN"}, {"spatial"}, {"visual"}};
  registration::NccOptions ncc;
  ncc.search_window_mm = o_dev;
  registration::SiftOptions sift;
  sift.search_window_mm = o_dev;
  registration::CellRegistrationOptions spatial = args.cells, visual = args.cells;
  spatial.g_threshold_mm = visual.g_threshold_mm = o_dev;
  spatial.criterion = RegistrationCriterion::kSpatial;
  visual.criterion = RegistrationCriterion::kVisual;
  const fs::path dir = fs::path(args.dataset) / "tile-pairs";
  for (const auto& p : pairs) {
    const double scale = p.at("scale_mm_per_px").get<double>();
    const auto a = cells.Get(dir / p.at("image_a").get<std::string>(), p.at("cells_a"), scale);
    const auto b = cells.Get(dir / p.at("image_b").get<std::string>(), p.at("cells_b"), scale);
    const Eigen::Vector2d odo_a = Vec(p.at("odometry_a_mm")), odo_b = Vec(p.at("odometry_b_mm"));
    const auto fixed_points = Place(*a, odo_a, scale, false);
    const auto moving = Place(*b, odo_b, scale, false);
    const CellIndex fixed(fixed_points);
    const auto same = [&](const Correspondence& c) {
      const std::int64_t id = b->ids[c.moving_index];
      return id >= 0 && id == a->ids[c.fixed_id];
    };
    Tile ta, tb;
    ta.image = a->image, tb.image = b->image;
    ta.scale_mm_per_px = tb.scale_mm_per_px = scale;
    ta.camera_position_mm = odo_a, tb.camera_position_mm = odo_b;
    for (int m = 0; m < 2; ++m) {
      Correspondences c;
      rows[m].seconds += Timed([&] {
        const auto res = m == 0 ? registration::RegisterTilesNcc(ta, tb, ncc) : registration::RegisterTilesSift(ta, tb, sift);
        if (res.valid) {
          c = registration::MatchNearestCells(fixed, moving, res.translation_mm, args.nn_gate_mm);
        } else {
          c.rejected = true;
        }
      });
      rows[m].Add(c, same);
    }
    Correspondences c;
    rows[2].seconds += Timed([&] { c = registration::RegisterCells(fixed, moving, spatial); });
    rows[2].Add(c, same);
    rows[3].seconds += Timed([&] { c = registration::RegisterCells(fixed, moving, visual); });
    rows[3].Add(c, same);
  }
  cells.Forget();
  std::cout << FormatCounts(rows, fmt::format("{} (O_dev = G_threshold = {} mm; {} pairs within O_dev, {} outside left out; "
                                              "split {}; cells: {})",
                                              set, o_dev, pairs.size(), outside, args.split, args.detections))
            << "\n";
  json out = {{"set", set}, {"o_dev_mm", o_dev}, {"pairs", pairs.size()}, {"outside_o_dev", outside}, {"rows", json::array()}};
  for (const auto& r : rows) out["rows"].push_back(r.ToJson());
  return out;
}

// (c) Tab. 10: the tiles of map-pairs against a map M_0 of the true cell positions whose
// descriptors (mean of the member observations, L2-normalised) and match histories come from
// the last `map_scans` initial scans' tiles in tile-pairs (the images M_0 would be built from).
json EvaluateMap(const EvalArgs& args, CellSource& cells) {
  const fs::path dir = fs::path(args.dataset) / "map-pairs";
  std::vector<json> map_pairs;
  for (const auto& s : Splits(args.split)) {
    const json j = ReadJson(dir / (s + ".json"));
    for (const auto& p : j.at("pairs")) map_pairs.push_back(p);
  }
  if (map_pairs.empty()) throw std::runtime_error(fmt::format("{}: no map pairs in split {}", dir.string(), args.split));
  long first_map_scan = std::numeric_limits<long>::max();
  for (const auto& p : map_pairs) first_map_scan = std::min(first_map_scan, p.at("scan").get<long>());
  // Images of the initial scans, with their true cells, from the IP1 sets (every split).
  std::map<long, std::map<std::string, std::pair<json, double>>> initial;  // scan -> image -> (cells, scale)
  for (const char* s : {"train", "val", "test"}) {
    const json j = ReadJson(fs::path(args.dataset) / "tile-pairs" / "IP1" / (std::string(s) + ".json"));
    for (const auto& p : j.at("pairs")) {
      for (const char* ab : {"a", "b"}) {
        const std::string image = p.at(std::string("image_") + ab).get<std::string>();
        const long scan = std::stol(image.substr(image.find("/s") + 2, image.find("_t") - image.find("/s") - 2));
        if (scan < first_map_scan) initial[scan][image] = {p.at(std::string("cells_") + ab), p.at("scale_mm_per_px").get<double>()};
      }
    }
  }
  if (initial.empty()) throw std::runtime_error("tile-pairs holds no scan before the first map-pairs scan: M_0 cannot be built");
  while (static_cast<int>(initial.size()) > args.map_scans) initial.erase(initial.begin());
  std::map<std::int64_t, std::vector<Descriptor>> observed;
  int map_tiles = 0;
  for (const auto& [scan, images] : initial) {
    for (const auto& [image, cs] : images) {
      const auto t = cells.Get(fs::path(args.dataset) / "tile-pairs" / image, cs.first, cs.second);
      for (std::size_t i = 0; i < t->ids.size(); ++i)
        if (t->ids[i] >= 0) observed[t->ids[i]].push_back(t->descriptors[i]);
      ++map_tiles;
    }
    cells.Forget();
  }
  std::map<std::int64_t, Eigen::Vector2d> truth;
  for (const auto& r : ReadCsv(dir / "map.csv")) {
    truth[std::stoll(r.at("cell_id"))] = {Number(r, "centre_x_mm"), Number(r, "centre_y_mm")};
  }
  std::vector<Descriptor> map_descriptors;
  map_descriptors.reserve(observed.size());
  std::vector<CellPoint> map_points;
  for (const auto& [id, ds] : observed) {
    const auto it = truth.find(id);
    if (it == truth.end()) continue;
    Descriptor mean{};
    for (const auto& d : ds)
      for (int k = 0; k < kDescriptorSize; ++k) mean[k] += d[k];
    double n = 0;
    for (float v : mean) n += v * v;
    for (float& v : mean) v = static_cast<float>(v / std::sqrt(std::max(n, 1e-12)));
    CellPoint p;
    p.position_mm = it->second;
    p.id = id;
    for (const auto& d : ds) registration::AddMatchedDistance(p, CosineDistance(mean, d));
    map_descriptors.push_back(mean);
    map_points.push_back(p);
  }
  for (std::size_t i = 0; i < map_points.size(); ++i) map_points[i].descriptor = &map_descriptors[i];
  const CellIndex map(std::move(map_points));

  std::vector<CorrespondenceCounts> rows = {{"spatial"}, {"visual"}, {"weighted_visual"}};
  registration::CellRegistrationOptions o = args.cells;
  o.g_threshold_mm = args.map_g_mm;
  int outside = 0;
  std::vector<json> within;
  for (const auto& p : map_pairs) {
    if ((Vec(p.at("odometry_mm")) - Vec(p.at("true_mm"))).norm() > args.map_g_mm) {
      ++outside;
    } else {
      within.push_back(p);
    }
  }
  within = Subsample(within, args.max_pairs);
  const int used = static_cast<int>(within.size());
  for (const auto& p : within) {
    const Eigen::Vector2d odo = Vec(p.at("odometry_mm"));
    const double scale = p.at("scale_mm_per_px").get<double>();
    const auto t = cells.Get(dir / p.at("image").get<std::string>(), p.at("cells"), scale);
    const auto moving = Place(*t, odo, scale, false);
    const auto same = [&](const Correspondence& c) { return t->ids[c.moving_index] >= 0 && t->ids[c.moving_index] == c.fixed_id; };
    for (int m = 0; m < 3; ++m) {
      o.criterion = m == 0 ? RegistrationCriterion::kSpatial
                           : (m == 1 ? RegistrationCriterion::kVisual : RegistrationCriterion::kWeightedVisual);
      Correspondences c;
      rows[m].seconds += Timed([&] { c = registration::RegisterCells(map, moving, o); });
      rows[m].Add(c, same);
    }
    cells.Forget();
  }
  std::cout << FormatCounts(rows, fmt::format("image to map (G_threshold {} mm; {} pairs, {} with odometry error above G left "
                                              "out; split {}; M_0: {} cells from {} tiles of {} initial scans; cells: {})",
                                              args.map_g_mm, used, outside, args.split, map.points().size(), map_tiles,
                                              initial.size(), args.detections))
            << "\n";
  json out = {{"pairs", used}, {"outside_g", outside}, {"map_cells", map.points().size()}, {"rows", json::array()}};
  for (const auto& r : rows) out["rows"].push_back(r.ToJson());
  return out;
}

}  // namespace

void AddEvalRegistrationCommand(CLI::App& app, Command* run) {
  CLI::App* eval = app.get_subcommand("eval");
  auto args = std::make_shared<EvalArgs>();
  auto* cmd = eval->add_subcommand("registration",
                                   "registration tables (thesis Tab. 6-10) on `dataset export --kind tile-pairs,map-pairs`");
  cmd->add_option("--dataset", args->dataset, "the export folder (holding tile-pairs/ and map-pairs/)")->required();
  cmd->add_option("--split", args->split, "which split(s) of the sets")->check(CLI::IsMember({"train", "val", "test", "all"}));
  cmd->add_option("--parts", args->parts, "tiles (Tab. 6/7), pairs (Tab. 8/9), map (Tab. 10)")
      ->delimiter(',')
      ->check(CLI::IsMember({"tiles", "pairs", "map"}));
  cmd->add_option("--detections", args->detections, "cells from: truth (the dataset's open cells), " + DetectorNamesText());
  cmd->add_option("--model", args->model, "descriptor net for the visual criteria (describe_cells.xresnet's model)");
  cmd->add_option("--max-pairs", args->max_pairs, "at most this many pairs per set (evenly spaced), 0 = all")->check(CLI::NonNegativeNumber);
  cmd->add_option("--map-g-mm", args->map_g_mm, "G_threshold for image to map (mm)")->check(CLI::PositiveNumber);
  cmd->add_option("--map-scans", args->map_scans, "initial scans whose tiles give M_0's descriptors")->check(CLI::PositiveNumber);
  cmd->add_option("--nn-gate-mm", args->nn_gate_mm, "CC+NN / SIFT+NN gate (mm)")->check(CLI::PositiveNumber);
  cmd->add_option("--window-mm", args->lsq_window_mm, "O_dev of NCC / SIFT for Tab. 6/7 (mm)")->check(CLI::PositiveNumber);
  cmd->add_option("--l-threshold-mm", args->cells.l_threshold_mm, "L_threshold of the cell methods (mm)")->check(CLI::PositiveNumber);
  cmd->add_option("--rejection-threshold", args->cells.rejection_threshold, "visual criteria: reject above this")
      ->check(CLI::Range(0.0, 2.0));
  cmd->add_option("--min-correspondence-share", args->cells.min_correspondence_share,
                  "visual criteria: least share of the best count (0 = plain Algorithm 1)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--json", args->json_out, "also write every figure to this JSON file");
  AddPluginPathOption(cmd, &args->plugin_path);
  cmd->callback([run, args] {
    *run = [args] {
      json out = {{"dataset", args->dataset}, {"split", args->split}, {"detections", args->detections}, {"model", args->model}};
      const auto has = [&](const char* p) { return std::find(args->parts.begin(), args->parts.end(), p) != args->parts.end(); };
      if (has("tiles")) {
        for (const char* set : {"IS1", "IS2"}) out["tiles"].push_back(EvaluateTiles(*args, set));
      }
      if (has("pairs") || has("map")) {
        CellSource cells(*args);
        if (has("pairs")) {
          for (const char* set : {"IP1", "IP2"}) out["pairs"].push_back(EvaluatePairs(*args, set, cells));
        }
        if (has("map")) out["map"] = EvaluateMap(*args, cells);
      }
      if (!args->json_out.empty()) {
        std::ofstream f(args->json_out);
        f << out.dump(1) << "\n";
        if (!f) throw std::runtime_error("cannot write " + args->json_out);
        std::cout << "figures: " << args->json_out << "\n";
      }
      return kExitOk;
    };
  });
}

}  // namespace combmap::cli

#include "combmap/eval/map_metrics.hpp"

#include "combmap/csv.hpp"
#include "combmap/season_time.hpp"
#include "combmap/registration/cell_index.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <stdexcept>

namespace combmap::eval {
namespace {

constexpr const char* kTruthHeader = "cell_id,x_mm,y_mm,class,ever_visible,ever_visible_open,in_view_now";
constexpr const char* kOpenOnlyTruthHeader = "cell_id,x_mm,y_mm,class,ever_visible,in_view_now";  // before issue 14

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

constexpr double kSpuriousSearchMm = 20;

SpuriousCell DescribeSpurious(const Cell& cell, const Eigen::Vector2d& offset_mm, const std::vector<TrueCellState>& truth,
                              const registration::CellIndex& index, const std::vector<int>& map_of_true) {
  SpuriousCell s;
  s.map_cell_id = cell.id;
  s.position_mm = cell.position_mm - offset_mm;
  s.predicted = cell.summary.predicted_class;
  s.last_observed_days = cell.last_observed_days;
  const int nearest = index.Nearest(s.position_mm, kSpuriousSearchMm);
  if (nearest >= 0) {
    s.nearest_true_mm = (s.position_mm - truth[nearest].centre_mm).norm();
    s.nearest_true_id = truth[nearest].cell_id;
    s.nearest_true_mapped = map_of_true[nearest] >= 0;
  }
  return s;
}

PredictedCell DescribePredicted(const Cell& cell, const TrueCellState& truth) {
  PredictedCell p;
  p.map_cell_id = cell.id;
  p.true_cell_id = truth.cell_id;
  p.truly = truth.observation;
  p.predicted = cell.summary.predicted_class;
  p.confidence = cell.class_probabilities[static_cast<int>(p.predicted)];
  p.last_observed = cell.last_observed_class;
  p.last_observed_days = cell.last_observed_days;
  p.observations = cell.observations;
  return p;
}

}  // namespace

MapMetrics EvaluateMap(const CombMap& map, const std::vector<TrueCellState>& truth, const MapMetricsOptions& options) {
  MapMetrics m;
  m.time_days = map.time_days;
  m.recent_days = options.recent_days;
  std::vector<const Cell*> cells;
  for (const Cell& c : map.cells) {
    if (c.confirmed) cells.push_back(&c);
    else ++m.tentative_cells;
  }
  m.map_cells = static_cast<std::int64_t>(cells.size());
  const double search = std::max(3.0, options.match_distance_mm);
  std::vector<registration::CellPoint> points(truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i) points[i].position_mm = truth[i].centre_mm;
  const registration::CellIndex index(std::move(points));  // point i is truth[i]
  // 1. The map's global offset: median of each map cell's offset to its nearest true cell (near
  //    the prior offset when one is given).
  const Eigen::Vector2d prior = options.prior_offset_mm.value_or(Eigen::Vector2d::Zero());
  std::vector<double> dx, dy;
  for (const Cell* c : cells) {
    const Eigen::Vector2d p = c->position_mm - prior;
    const int nearest = index.Nearest(p, search);
    if (nearest < 0) continue;
    const Eigen::Vector2d d = p - truth[nearest].centre_mm;
    dx.push_back(d.x());
    dy.push_back(d.y());
  }
  m.map_offset_mm = prior + Eigen::Vector2d(Quantile(dx, 0.5), Quantile(dy, 0.5));
  // 2. One-to-one matching, closest pairs first.
  struct Pair {
    double d;
    int map_cell, true_cell;
  };
  std::vector<Pair> pairs;
  for (std::size_t c = 0; c < cells.size(); ++c) {
    const Eigen::Vector2d p = cells[c]->position_mm - m.map_offset_mm;
    for (int i : index.WithinRadius(p, options.match_distance_mm))
      pairs.push_back({(p - truth[i].centre_mm).norm(), static_cast<int>(c), i});
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.d < b.d; });
  std::vector<int> true_of_map(cells.size(), -1), map_of_true(truth.size(), -1);
  std::vector<double> errors;
  for (const Pair& p : pairs) {
    if (true_of_map[p.map_cell] >= 0 || map_of_true[p.true_cell] >= 0) continue;
    true_of_map[p.map_cell] = p.true_cell;
    map_of_true[p.true_cell] = p.map_cell;
    errors.push_back(p.d);
  }
  m.median_error_mm = Quantile(errors, 0.5);
  m.p95_error_mm = Quantile(errors, 0.95);
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (truth[i].ever_visible) {
      ++m.ever_visible_cells;
      m.ever_visible_mapped += map_of_true[i] >= 0;
    }
    if (truth[i].ever_visible_open) {
      ++m.ever_open_cells;
      m.ever_open_mapped += map_of_true[i] >= 0;
    }
    if (truth[i].in_view_now) ++m.true_count[static_cast<int>(truth[i].observation)];
  }
  for (std::size_t c = 0; c < cells.size(); ++c) {
    const Cell& cell = *cells[c];
    for (int k = 0; k < kNumObservationClasses; ++k) m.expected_count[k] += cell.class_probabilities[k];
    if (true_of_map[c] < 0) {
      ++m.spurious_cells;
      m.spurious.push_back(DescribeSpurious(cell, m.map_offset_mm, truth, index, map_of_true));
      continue;
    }
    const ObservationClass truly = truth[true_of_map[c]].observation;
    const bool correct = cell.summary.predicted_class == truly;
    if (truly == ObservationClass::kCappedBrood || truly == ObservationClass::kHoney) {
      ++m.capped_cells;
      m.capped_correct += correct;
    }
    if (map.time_days - cell.last_observed_days <= options.recent_days) {
      ++m.recent_cells;
      m.recent_correct += correct;
    } else {
      ++m.predicted_cells;
      m.predicted_correct += correct;
      m.predicted.push_back(DescribePredicted(cell, truth[true_of_map[c]]));
    }
  }
  return m;
}

std::string MapMetricsCsvHeader() {
  std::string h =
      "time_days,map_cells,tentative_cells,ever_visible_cells,ever_visible_mapped,coverage,spurious_cells,spurious_share,"
      "offset_x_mm,offset_y_mm,median_error_mm,p95_error_mm,recent_cells,recent_accuracy,predicted_cells,predicted_accuracy,"
      "ever_open_cells,ever_open_mapped,open_coverage,capped_cells,capped_accuracy";
  for (auto n : kObservationClassNames) h += fmt::format(",{0}_expected,{0}_true,{0}_count_error", n);
  return h + ",time_utc";
}

std::string MapMetricsCsvLine(const MapMetrics& m, double epoch_unix_s) {
  std::string s = fmt::format("{:.4f},{},{},{},{},{:.4f},{},{:.4f},{:.3f},{:.3f},{:.4f},{:.4f},{},{:.4f},{},{:.4f}", m.time_days,
                              m.map_cells, m.tentative_cells, m.ever_visible_cells, m.ever_visible_mapped, m.coverage(), m.spurious_cells,
                              m.spurious_share(), m.map_offset_mm.x(), m.map_offset_mm.y(), m.median_error_mm,
                              m.p95_error_mm, m.recent_cells, m.recent_accuracy(), m.predicted_cells,
                              m.predicted_accuracy());
  s += fmt::format(",{},{},{:.4f},{},{:.4f}", m.ever_open_cells, m.ever_open_mapped, m.open_coverage(), m.capped_cells,
                   m.capped_accuracy());
  for (int k = 0; k < kNumObservationClasses; ++k) {
    const auto e = m.count_error(k);
    s += fmt::format(",{:.1f},{},{}", m.expected_count[k], m.true_count[k], e ? fmt::format("{:.4f}", *e) : "");
  }
  return s + "," + SeasonTimeUtc(m.time_days, epoch_unix_s);
}

std::string FormatMapMetrics(const MapMetrics& m) {
  std::string s = fmt::format("map at day {:.2f}: {} cells (+ {} tentative, not scored)\n", m.time_days, m.map_cells,
                              m.tentative_cells);
  s += fmt::format("  all cells ever in view, mapped {:>6.1f} %  ({} of {}; open or capped, not hidden by bees)\n",
                   100 * m.coverage(), m.ever_visible_mapped, m.ever_visible_cells);
  s += fmt::format("  cells ever seen open, mapped   {:>6.1f} %  ({} of {}; the thesis's coverage)\n", 100 * m.open_coverage(),
                   m.ever_open_mapped, m.ever_open_cells);
  s += fmt::format("  spurious cells              {:>6.1f} %  ({})\n", 100 * m.spurious_share(), m.spurious_cells);
  s += fmt::format("  position error median / p95 {:>6.3f} / {:.3f} mm (map offset {:.2f}, {:.2f} mm)\n",
                   m.median_error_mm, m.p95_error_mm, m.map_offset_mm.x(), m.map_offset_mm.y());
  const std::string days = fmt::format("{:g} d", m.recent_days);
  s += fmt::format("  class accuracy, seen <= {:<5}{:>5.1f} %  ({} cells)\n", days, 100 * m.recent_accuracy(), m.recent_cells);
  s += fmt::format("  class accuracy, unseen > {:<4}{:>5.1f} %  ({} cells, predicted by the filter)\n", days,
                   100 * m.predicted_accuracy(), m.predicted_cells);
  s += fmt::format("  class accuracy, capped now  {:>6.1f} %  ({} cells truly capped brood or honey)\n", 100 * m.capped_accuracy(),
                   m.capped_cells);
  s += "  counts (map expectation vs true, latest scan's view; error = |expected - true| / true):\n";
  for (int k = 0; k < kNumObservationClasses; ++k) {
    const auto e = m.count_error(k);
    s += fmt::format("    {:<13} {:>8.1f} {:>8}  {}\n", kObservationClassNames[k], m.expected_count[k], m.true_count[k],
                     e ? fmt::format("{:5.1f} %", 100 * *e) : "");
  }
  return s;
}

void WriteTruthCsv(const std::filesystem::path& path, const std::vector<TrueCellState>& truth) {
  std::ofstream out(path);
  out << kTruthHeader << "\n";
  for (const auto& t : truth)
    out << fmt::format("{},{:.4f},{:.4f},{},{},{},{}\n", t.cell_id, t.centre_mm.x(), t.centre_mm.y(), ToString(t.observation),
                       int(t.ever_visible), int(t.ever_visible_open), int(t.in_view_now));
  if (!out) throw std::runtime_error(fmt::format("cannot write '{}'", path.string()));
}

std::vector<TrueCellState> ReadTruthCsv(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(fmt::format("cannot read ground truth '{}'", path.string()));
  std::string line;
  std::getline(in, line);
  const bool with_open = line == kTruthHeader;
  if (!with_open && line != kOpenOnlyTruthHeader)
    throw std::runtime_error(fmt::format("'{}' is not a ground-truth file (header '{}')", path.string(), line));
  const std::size_t fields = with_open ? 7 : 6;
  std::vector<TrueCellState> out;
  int n = 1;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    std::vector<std::string> f;
    if (!csv::SplitRecord(line, &f)) throw std::runtime_error(fmt::format("{}:{}: a quoted field is not closed", path.string(), n));
    if (f.size() != fields)
      throw std::runtime_error(fmt::format("{}:{}: expected {} fields, got {}", path.string(), n, fields, f.size()));
    TrueCellState t;
    try {
      t.cell_id = std::stoll(f[0]);
      t.centre_mm = {std::stod(f[1]), std::stod(f[2])};
      t.ever_visible = f[4] == "1";
      t.ever_visible_open = with_open ? f[5] == "1" : t.ever_visible;
      t.in_view_now = f[fields - 1] == "1";
    } catch (const std::exception&) {
      throw std::runtime_error(fmt::format("{}:{}: malformed number", path.string(), n));
    }
    const auto c = ParseObservationClass(f[3]);
    if (!c) throw std::runtime_error(fmt::format("{}:{}: unknown class '{}'", path.string(), n, f[3]));
    t.observation = *c;
    out.push_back(t);
  }
  return out;
}

void WriteMapAnchorCsv(const std::filesystem::path& path, const Eigen::Vector2d& anchor_error_mm) {
  std::ofstream out(path);
  out << "anchor_error_x_mm,anchor_error_y_mm\n" << fmt::format("{:.4f},{:.4f}\n", anchor_error_mm.x(), anchor_error_mm.y());
  if (!out) throw std::runtime_error(fmt::format("cannot write '{}'", path.string()));
}

Eigen::Vector2d ReadMapAnchorCsv(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(fmt::format("cannot read map anchor '{}'", path.string()));
  std::string header, line;
  std::getline(in, header);
  if (header != "anchor_error_x_mm,anchor_error_y_mm")
    throw std::runtime_error(fmt::format("{}:1: not a map anchor file (header '{}')", path.string(), header));
  std::getline(in, line);
  std::vector<std::string> f;
  double x = 0, y = 0;
  if (!csv::SplitRecord(line, &f) || f.size() != 2 || !csv::ParseNumber(f[0], &x) || !csv::ParseNumber(f[1], &y))
    throw std::runtime_error(fmt::format("{}:2: expected 'x_mm,y_mm', got '{}'", path.string(), line));
  return {x, y};
}

void WriteSpuriousCellsCsv(const std::filesystem::path& path, const MapMetrics& m) {
  std::ofstream out(path);
  out << "map_cell_id,x_mm,y_mm,nearest_true_mm,nearest_true_id,nearest_true_mapped,predicted_class,last_observed_days\n";
  for (const SpuriousCell& s : m.spurious)
    out << fmt::format("{},{:.3f},{:.3f},{:.3f},{},{},{},{:.3f}\n", s.map_cell_id, s.position_mm.x(), s.position_mm.y(),
                       s.nearest_true_mm, s.nearest_true_id, s.nearest_true_mapped ? 1 : 0, ToString(s.predicted),
                       s.last_observed_days);
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

void WritePredictedCellsCsv(const std::filesystem::path& path, const std::vector<MapMetrics>& rows) {
  std::ofstream out(path);
  out << "time_days,map_cell_id,true_cell_id,true_class,predicted_class,confidence,last_observed_class,"
         "last_observed_days,unseen_days,observations\n";
  for (const MapMetrics& m : rows)
    for (const PredictedCell& p : m.predicted)
      out << fmt::format("{:.4f},{},{},{},{},{:.4f},{},{:.4f},{:.4f},{}\n", m.time_days, p.map_cell_id, p.true_cell_id,
                         ToString(p.truly), ToString(p.predicted), p.confidence, ToString(p.last_observed),
                         p.last_observed_days, m.time_days - p.last_observed_days, p.observations);
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

}  // namespace combmap::eval

#include "colony_counts_sink.hpp"
#include "counts_plot.hpp"

#include "combmap/csv.hpp"
#include "combmap/season_time.hpp"

#include <fmt/format.h>

#include <fstream>
#include <stdexcept>

namespace combmap::map {

namespace fs = std::filesystem;

std::string ColonyCountsHeader() {
  std::string h = "scan,time_days,mapped_cells,unmapped_cells";
  for (auto name : kObservationClassNames) h += fmt::format(",{0}_mean,{0}_std", name);
  h += ",forecast_days,forecast_time_days";
  for (auto name : kObservationClassNames) h += fmt::format(",forecast_{0}_mean,forecast_{0}_std", name);
  return h + ",time_utc,forecast_time_utc";  // last: the columns before keep their places
}

// Times in their shortest round-trip form ("{}"): a resumed run reads them back exactly and
// writes the same time_utc again.
std::string ColonyCountsLine(const ColonyCountSink::Row& r, double epoch_unix_s) {
  std::string s = fmt::format("{},{},{},{}", r.scan_id, r.now.time_days, r.now.mapped_cells, r.now.unmapped_cells);
  for (int k = 0; k < kNumObservationClasses; ++k) s += fmt::format(",{:.2f},{:.2f}", r.now.mean[k], r.now.stddev[k]);
  if (r.forecast) {
    s += fmt::format(",{:g},{}", r.forecast_days, r.forecast->time_days);
    for (int k = 0; k < kNumObservationClasses; ++k)
      s += fmt::format(",{:.2f},{:.2f}", r.forecast->mean[k], r.forecast->stddev[k]);
  } else {
    s += ",,";
    for (int k = 0; k < kNumObservationClasses; ++k) s += ",,";
  }
  s += "," + SeasonTimeUtc(r.now.time_days, epoch_unix_s) + ",";
  if (r.forecast) s += SeasonTimeUtc(r.forecast->time_days, epoch_unix_s);
  return s;
}

std::vector<ColonyCountSink::Row> ReadColonyCounts(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(fmt::format("cannot read '{}'", path.string()));
  std::string line;
  std::getline(in, line);
  if (line != ColonyCountsHeader())
    throw std::runtime_error(fmt::format("'{}' is not a colony-count file of this version (header differs)", path.string()));
  std::vector<ColonyCountSink::Row> rows;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    std::vector<std::string> f;
    if (!csv::SplitRecord(line, &f))
      throw std::runtime_error(fmt::format("{}:{}: a quoted field is not closed", path.string(), line_no));
    while (f.size() < 6 + 4 * static_cast<std::size_t>(kNumObservationClasses)) f.emplace_back();
    try {
      ColonyCountSink::Row r;
      r.scan_id = std::stoll(f[0]);
      r.now.time_days = std::stod(f[1]);
      r.now.mapped_cells = std::stoll(f[2]);
      r.now.unmapped_cells = std::stoll(f[3]);
      for (int k = 0; k < kNumObservationClasses; ++k) {
        r.now.mean[k] = std::stod(f[4 + 2 * k]);
        r.now.stddev[k] = std::stod(f[5 + 2 * k]);
      }
      const std::size_t fc = 4 + 2 * kNumObservationClasses;
      if (!f[fc].empty()) {
        r.forecast_days = std::stod(f[fc]);
        ColonyCount c;
        c.time_days = std::stod(f[fc + 1]);
        for (int k = 0; k < kNumObservationClasses; ++k) {
          c.mean[k] = std::stod(f[fc + 2 + 2 * k]);
          c.stddev[k] = std::stod(f[fc + 3 + 2 * k]);
        }
        r.forecast = c;
      }
      rows.push_back(r);
    } catch (const std::exception& e) {
      throw std::runtime_error(fmt::format("{}:{}: malformed row ({})", path.string(), line_no, e.what()));
    }
  }
  return rows;
}

StageInfo ColonyCountSink::Info() {
  return {.name = "map.counts",
          .summary = "colony counts per class after every scan (mean and std over sampled combs), with forecast",
          .yaml_example = R"(- id: counts
  stage: map.counts
  inputs: {map: map/map, forecast: map/forecast}
  params: {samples: 5000, comb_width_mm: 420, comb_height_mm: 220})",
          .inputs = {kMap, kForecast},
          .outputs = {}};
}

ColonyCountSink::ColonyCountSink(const Options& options, const StageContext& context)
    : options_(options), context_(context), path_(context.output_dir / options.file) {}

void ColonyCountSink::Process(const Inputs& in, Outputs& out) {
  (void)out;
  const CombMap* map = in.Get(kMap);
  Row row;
  row.scan_id = map->last_scan_id;
  auto options = options_.counts;
  options.seed = static_cast<std::int64_t>((static_cast<std::uint64_t>(options.seed) ^
                                           (static_cast<std::uint64_t>(map->last_scan_id) * 0x9E3779B97F4A7C15ULL)) >> 1);
  row.now = EstimateColony(*map, options);
  if (const CombMap* forecast = in.Get(kForecast)) {
    row.forecast = EstimateColony(*forecast, options);
    row.forecast_days = forecast->time_days - map->time_days;
  }
  rows_.push_back(row);
  histogram_ = ObservationHistogram(*map);
  Rewrite();
  // Every scan, not only at the end: a run resumed after its last scan still has it (RestoreCheckpoint).
  WriteHistogram();
}

fs::path ColonyCountSink::HistogramPath() const { return context_.output_dir / "observations_per_cell.csv"; }

void ColonyCountSink::WriteHistogram() const {
  const fs::path path = HistogramPath();
  const fs::path tmp = fs::path(path).concat(".tmp");
  {
    std::ofstream h(tmp);
    h << "observations,cells\n";
    for (std::size_t k = 0; k < histogram_.size(); ++k) h << k << "," << histogram_[k] << "\n";
    if (!h) throw std::runtime_error(fmt::format("cannot write '{}'", tmp.string()));
  }
  fs::rename(tmp, path);
}

// observations_per_cell.csv as WriteHistogram wrote it; empty when there is none.
std::vector<std::int64_t> ColonyCountSink::ReadHistogram() const {
  std::vector<std::int64_t> histogram;
  std::ifstream in(HistogramPath());
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    if (++line_no == 1) continue;  // the header
    std::vector<std::string> f;
    try {
      if (!csv::SplitRecord(line, &f) || f.size() != 2 || std::stoll(f[0]) != static_cast<long long>(histogram.size()))
        throw std::invalid_argument("expected 'observations,cells' in order");
      histogram.push_back(std::stoll(f[1]));
    } catch (const std::exception& e) {
      throw std::runtime_error(fmt::format("{}:{}: malformed row ({})", HistogramPath().string(), line_no, e.what()));
    }
  }
  return histogram;
}

void ColonyCountSink::Rewrite() const {
  const fs::path tmp = fs::path(path_).concat(".tmp");
  {
    std::ofstream out(tmp);
    out << ColonyCountsHeader() << "\n";
    for (const Row& r : rows_) out << ColonyCountsLine(r, context_.season_epoch_unix_s) << "\n";
    if (!out) throw std::runtime_error(fmt::format("cannot write '{}'", tmp.string()));
  }
  fs::rename(tmp, path_);
}

void ColonyCountSink::EndOfStream(Outputs& out) {
  (void)out;
  if (!rows_.empty()) Rewrite();  // a resume after the last scan has rewritten nothing yet
  WriteHistogram();
  if (options_.plot) PlotCounts(rows_, histogram_, context_.output_dir);
}

std::optional<std::int64_t> ColonyCountSink::CheckpointedScan() const {
  if (!fs::is_regular_file(path_)) return std::nullopt;
  const auto rows = ReadColonyCounts(path_);
  if (rows.empty()) return std::nullopt;
  return rows.back().scan_id;
}

void ColonyCountSink::RestoreCheckpoint(std::int64_t scan_id) {
  rows_ = ReadColonyCounts(path_);
  std::erase_if(rows_, [&](const Row& r) { return r.scan_id > scan_id; });
  // The histogram of the latest map: if the resume point is before it, the replayed scans replace it.
  histogram_ = ReadHistogram();
  // Nothing is written here: the next scan (or the end) rewrites the file, once the resume goes on.
}

}  // namespace combmap::map

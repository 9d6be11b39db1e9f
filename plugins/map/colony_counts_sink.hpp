#pragma once
// map.counts — colony counts after every scan (docs/method.md §4.8, the thesis's Fig. 27-28): per
// observation class the mean and standard deviation over sampled whole combs, for the map and
// for its forecast, one CSV row per scan (colony_counts.csv, the spreadsheet comb-counting
// tools give; times also as ISO-8601 UTC from the pipeline's season_epoch); at the end a plot of the counts over time and the histogram of observations per
// cell (observations_per_cell.csv/.png).
//
//   - id: counts
//     stage: map.counts
//     inputs: {map: map/map, forecast: map/forecast}
//     params: {samples: 5000, comb_width_mm: 420, comb_height_mm: 220}

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "colony_counts.hpp"
#include "combmap/stage.hpp"

namespace combmap::map {

struct ColonyCountSinkOptions {
  ColonyCountOptions counts;
  std::string file = "colony_counts.csv";
  bool plot = true;
  template <class V>
  void VisitParams(V&& v) {
    counts.VisitParams(v);
    v("file", file, Param().Doc("CSV in the output directory, one row per scan"));
    v("plot", plot, Param().Doc("also draw the counts and the observation histogram as PNG at the end"));
  }
  bool IsValid(std::string* error) const {
    *error = CheckOutputName("file", file);
    return error->empty();
  }
};

class ColonyCountSink final : public Stage {
 public:
  using Options = ColonyCountSinkOptions;
  static constexpr Input<CombMap> kMap{"map", "the map after a scan"};
  static constexpr Input<CombMap> kForecast{"forecast", "the map predicted ahead", true};
  static StageInfo Info();

  ColonyCountSink(const Options& options, const StageContext& context);
  void Process(const Inputs& in, Outputs& out) override;
  void EndOfStream(Outputs& out) override;
  bool Resumable() const override { return true; }
  std::optional<std::int64_t> CheckpointedScan() const override;
  void RestoreCheckpoint(std::int64_t scan_id) override;

  struct Row {
    std::int64_t scan_id = 0;
    ColonyCount now;
    std::optional<ColonyCount> forecast;
    double forecast_days = 0;
  };

 private:
  void Rewrite() const;
  std::filesystem::path HistogramPath() const;
  void WriteHistogram() const;
  std::vector<std::int64_t> ReadHistogram() const;

  Options options_;
  StageContext context_;
  std::filesystem::path path_;
  std::vector<Row> rows_;
  std::vector<std::int64_t> histogram_;
};

// The CSV layout: header and one line per row. time_utc and forecast_time_utc: the season's
// epoch (StageContext::season_epoch_unix_s) + time_days, ISO-8601 UTC.
std::string ColonyCountsHeader();
std::string ColonyCountsLine(const ColonyCountSink::Row& row, double epoch_unix_s);
std::vector<ColonyCountSink::Row> ReadColonyCounts(const std::filesystem::path& path);

}  // namespace combmap::map

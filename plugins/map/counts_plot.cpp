#include "counts_plot.hpp"

#include "combmap/class_colours.hpp"
#include "combmap/eval/plot.hpp"

namespace combmap::map {

void PlotCounts(const std::vector<ColonyCountSink::Row>& rows, const std::vector<std::int64_t>& histogram,
                const std::filesystem::path& dir) {
  if (!rows.empty()) {
    eval::LinePlot counts;
    counts.title = "colony counts per class (mean +- std over sampled combs; dashed: forecast)";
    counts.x_label = "time (days)";
    counts.y_label = "cells";
    counts.y_min = 0;
    for (int k = 0; k < kNumObservationClasses; ++k) {
      eval::PlotSeries now{.label = std::string(kObservationClassNames[k])};
      eval::PlotSeries ahead{.label = "", .markers = false, .dashed = true};
      now.colour = ahead.colour = ClassColourBgr(static_cast<ObservationClass>(k));
      for (const auto& r : rows) {
        now.x.push_back(r.now.time_days);
        now.y.push_back(r.now.mean[k]);
        now.y_std.push_back(r.now.stddev[k]);
        if (r.forecast) {
          ahead.x.push_back(r.forecast->time_days);
          ahead.y.push_back(r.forecast->mean[k]);
        }
      }
      counts.series.push_back(std::move(now));
      if (!ahead.x.empty()) {
        ahead.label = std::string(kObservationClassNames[k]) + " forecast";
        counts.series.push_back(std::move(ahead));
      }
    }
    eval::WritePlotPng(dir / "colony_counts.png", counts);
  }
  if (!histogram.empty()) {
    eval::LinePlot h;
    h.title = "observations per cell";
    h.x_label = "observations";
    h.y_label = "cells";
    h.y_min = 0;
    eval::PlotSeries s{.label = "cells"};
    for (std::size_t k = 0; k < histogram.size(); ++k) {
      s.x.push_back(static_cast<double>(k));
      s.y.push_back(static_cast<double>(histogram[k]));
    }
    h.series.push_back(std::move(s));
    eval::WritePlotPng(dir / "observations_per_cell.png", h);
  }
}

}  // namespace combmap::map

#pragma once
// example.count_csv — a sink: writes the number of detections per tile to a CSV file in the run's
// output directory, one row per tile, flushed per scan, and reports the totals as metrics.
//
//   - id: counts
//     stage: example.count_csv
//     inputs: {detections: spots/detections}
//     params: {file: spot_counts.csv}

#include <fstream>

#include "combmap/stage.hpp"

namespace combmap::example {

class CountCsv final : public Stage {
 public:
  struct Options {
    std::string file = "spot_counts.csv";
    template <class V> void VisitParams(V&& v) {
      v("file", file, Param().Doc("CSV file name, relative to the run's output directory"));
    }
    bool IsValid(std::string* error) const;
  };
  static constexpr Input<Detections> kDetections{"detections", "detections of one tile"};
  static StageInfo Info();

  CountCsv(const Options& options, const StageContext& context);
  void Process(const Inputs& in, Outputs& out) override;
  void EndOfScan(const ScanBoundary& scan, Outputs& out) override;
  void Close() override;

 private:
  StageContext context_;
  std::ofstream csv_;
  std::int64_t tiles_ = 0;
  std::int64_t cells_ = 0;
};

}  // namespace combmap::example

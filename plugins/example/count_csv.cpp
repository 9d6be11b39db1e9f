#include "count_csv.hpp"

#include <fmt/format.h>

#include <stdexcept>

namespace combmap::example {

bool CountCsv::Options::IsValid(std::string* error) const {
  *error = CheckOutputName("file", file);
  return error->empty();
}

StageInfo CountCsv::Info() {
  return {.name = "example.count_csv",
          .summary = "writes detections per tile to CSV and reports totals",
          .yaml_example = "id: counts\n"
                          "stage: example.count_csv\n"
                          "inputs: {detections: spots/detections}\n"
                          "params: {file: spot_counts.csv}",
          .inputs = {kDetections}};
}

CountCsv::CountCsv(const Options& options, const StageContext& context)
    : context_(context), csv_(context.output_dir / options.file) {
  if (!csv_) throw std::runtime_error("cannot write " + (context.output_dir / options.file).string());
  csv_ << "scan,tile,cells,fully_visible,partially_occluded\n";
}

void CountCsv::Process(const Inputs& in, Outputs&) {
  const Detections& d = *in.Get(kDetections);
  int full = 0;
  for (const auto& c : d.cells) full += c.detection_class == DetectionClass::kFullyVisible;
  csv_ << fmt::format("{},{},{},{},{}\n", d.key.scan, d.key.tile, d.cells.size(), full,
                      static_cast<int>(d.cells.size()) - full);
  ++tiles_;
  cells_ += static_cast<std::int64_t>(d.cells.size());
  context_.metrics->Set("tiles", static_cast<double>(tiles_), "count", "tiles counted");
  context_.metrics->Set("cells", static_cast<double>(cells_), "count", "detections over all tiles");
  context_.metrics->Set("cells_per_tile", static_cast<double>(cells_) / static_cast<double>(tiles_), "count",
                        "mean detections per tile");
}

void CountCsv::EndOfScan(const ScanBoundary&, Outputs&) { csv_.flush(); }

void CountCsv::Close() { csv_.close(); }

}  // namespace combmap::example

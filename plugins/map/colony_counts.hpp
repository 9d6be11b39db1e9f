#pragma once
// Colony counts from a map (docs/method.md §4.8): how many cells of each observation class the comb
// side holds, as the mean and standard deviation over sampled whole combs. Each mapped cell's
// class is drawn from its belief (summed per class). Cells of the comb the map does not hold are
// reported as unmapped (`unmapped: report`, the default: a count of the mapped area that a
// researcher can trust, issue 14) or, as the thesis did, drawn uniformly over the classes
// (`unmapped: uniform`).

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "combmap/map.hpp"
#include "combmap/options.hpp"

namespace combmap::map {

struct ColonyCountOptions {
  int samples = 5000;
  double comb_width_mm = 420;
  double comb_height_mm = 220;
  double cell_pitch_mm = 5.37;  // centre-to-centre distance of the hexagonal lattice
  std::int64_t seed = 0;
  std::string unmapped = "report";
  template <class V>
  void VisitParams(V&& v) {
    v("unmapped", unmapped,
      Param().OneOf({"report", "uniform"}).Doc("cells the map lacks: reported as unmapped, or drawn uniformly into the classes (the thesis)"));
    v("samples", samples, Param().Min(1).Max(1000000).Doc("whole-comb samples per estimate"));
    v("comb_width_mm", comb_width_mm, Param().Unit("mm").Min(0).Max(5000).Doc("comb side width (for the unmapped cells)"));
    v("comb_height_mm", comb_height_mm, Param().Unit("mm").Min(0).Max(5000).Doc("comb side height"));
    v("cell_pitch_mm", cell_pitch_mm, Param().Unit("mm").Above(0).Max(20).Doc("distance between neighbouring cell centres"));
    v("seed", seed, Param().Min(0).Doc("sampling seed"));
  }
};

struct ColonyCount {
  double time_days = 0;
  std::int64_t mapped_cells = 0;
  std::int64_t unmapped_cells = 0;  // comb cells the map does not hold (drawn uniformly only with unmapped: uniform)
  std::array<double, kNumObservationClasses> mean{};
  std::array<double, kNumObservationClasses> stddev{};
};

// Cells of a hexagonal lattice of `pitch` on the comb side.
std::int64_t CombCells(const ColonyCountOptions& options);

// The sampling estimate over `map` (its cells' class_probabilities). Deterministic for a seed.
ColonyCount EstimateColony(const CombMap& map, const ColonyCountOptions& options);

// Number of cells with each observation count: result[k] = cells observed k times.
std::vector<std::int64_t> ObservationHistogram(const CombMap& map);

}  // namespace combmap::map

#include "colony_counts.hpp"

#include <algorithm>
#include <cmath>
#include <random>

namespace combmap::map {

std::int64_t CombCells(const ColonyCountOptions& o) {
  const double cell_area = std::sqrt(3.0) / 2 * o.cell_pitch_mm * o.cell_pitch_mm;
  return static_cast<std::int64_t>(std::llround(o.comb_width_mm * o.comb_height_mm / cell_area));
}

ColonyCount EstimateColony(const CombMap& map, const ColonyCountOptions& options) {
  constexpr int K = kNumObservationClasses;
  ColonyCount out;
  out.time_days = map.time_days;
  // Cumulative class distributions, one row per confirmed cell (tentative ones count as
  // unmapped), so each draw is a short linear search.
  std::vector<std::array<float, K>> cumulative;
  for (const Cell& cell : map.cells) {
    if (!cell.confirmed) continue;
    auto& c = cumulative.emplace_back();
    float acc = 0;
    for (int k = 0; k < K; ++k) c[k] = acc += cell.class_probabilities[k];
    for (int k = 0; k < K; ++k) c[k] = acc > 0 ? c[k] / acc : float(k + 1) / K;
  }
  out.mapped_cells = static_cast<std::int64_t>(cumulative.size());
  out.unmapped_cells = std::max<std::int64_t>(0, CombCells(options) - out.mapped_cells);
  std::mt19937_64 rng(static_cast<std::uint64_t>(options.seed));
  std::uniform_real_distribution<float> unit(0.f, 1.f);
  std::array<double, K> sum{}, sum_sq{};
  for (int s = 0; s < options.samples; ++s) {
    std::array<std::int64_t, K> counts{};
    for (const auto& c : cumulative) {
      const float u = unit(rng);
      int k = 0;
      while (k < K - 1 && u >= c[k]) ++k;
      ++counts[k];
    }
    // The unmapped cells: a multinomial with equal shares, drawn as successive binomials.
    std::int64_t left = options.unmapped == "uniform" ? out.unmapped_cells : 0;
    for (int k = 0; k < K - 1 && left > 0; ++k) {
      std::binomial_distribution<std::int64_t> share(left, 1.0 / (K - k));
      const std::int64_t n = share(rng);
      counts[k] += n;
      left -= n;
    }
    counts[K - 1] += left;  // 0 unless drawn
    for (int k = 0; k < K; ++k) {
      sum[k] += static_cast<double>(counts[k]);
      sum_sq[k] += static_cast<double>(counts[k]) * static_cast<double>(counts[k]);
    }
  }
  const double n = options.samples;
  for (int k = 0; k < K; ++k) {
    out.mean[k] = sum[k] / n;
    out.stddev[k] = n > 1 ? std::sqrt(std::max(0.0, (sum_sq[k] - n * out.mean[k] * out.mean[k]) / (n - 1))) : 0.0;
  }
  return out;
}

std::vector<std::int64_t> ObservationHistogram(const CombMap& map) {
  std::vector<std::int64_t> h;
  for (const Cell& c : map.cells) {
    const auto k = static_cast<std::size_t>(std::max(0, c.observations));
    if (h.size() <= k) h.resize(k + 1, 0);
    ++h[k];
  }
  return h;
}

}  // namespace combmap::map

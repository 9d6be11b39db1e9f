#include "scan_pairing.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <numeric>

namespace combmap::gantry {

namespace {

// Ranks of values along one axis, values closer than `tolerance` to their sorted neighbour
// sharing a rank: the grid column (x) or row (y) of each tile of a scan.
std::vector<int> AxisRanks(const std::vector<double>& values, double tolerance) {
  std::vector<std::size_t> order(values.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return values[a] < values[b]; });
  std::vector<int> ranks(values.size(), 0);
  int rank = 0;
  for (std::size_t k = 0; k < order.size(); ++k) {
    if (k > 0 && values[order[k]] - values[order[k - 1]] > tolerance) ++rank;
    ranks[order[k]] = rank;
  }
  return ranks;
}

}  // namespace

const bag::Position* NearestInTime(const std::vector<bag::Position>& sorted, double stamp_s, double tolerance_s) {
  const auto it = std::lower_bound(sorted.begin(), sorted.end(), stamp_s,
                                   [](const bag::Position& q, double t) { return q.stamp_s < t; });
  const bag::Position* best = nullptr;
  if (it != sorted.end()) best = &*it;
  if (it != sorted.begin() && (!best || stamp_s - std::prev(it)->stamp_s <= best->stamp_s - stamp_s)) {
    best = &*std::prev(it);
  }
  if (!best || std::abs(best->stamp_s - stamp_s) > tolerance_s) return nullptr;
  return best;
}

std::vector<GridPlace> GridOfScan(const std::vector<Eigen::Vector2d>& positions_mm, double tolerance_mm) {
  std::vector<double> xs, ys;
  for (const auto& p : positions_mm) {
    xs.push_back(p.x());
    ys.push_back(p.y());
  }
  const auto cols = AxisRanks(xs, tolerance_mm);
  const auto rows = AxisRanks(ys, tolerance_mm);
  std::vector<GridPlace> places(positions_mm.size());
  for (std::size_t k = 0; k < places.size(); ++k) places[k] = {static_cast<int>(k), rows[k], cols[k]};
  return places;
}

}  // namespace combmap::gantry

#include <doctest/doctest.h>

#include <cmath>
#include <set>

#include "test_util.hpp"

using namespace combmap::sim;

namespace {

// Nearest neighbour of every cell (brute force over the bucket index).
struct Neighbour { int index = -1; double dist = 1e9; };
std::vector<Neighbour> NearestNeighbours(const Comb& comb) {
  std::vector<Neighbour> out(comb.cells.size());
  for (std::size_t i = 0; i < comb.cells.size(); ++i) {
    const auto& p = comb.cells[i].centre_mm;
    for (int j : comb.CellsIn({p.x(), p.y(), p.x(), p.y()}, 9)) {
      if (j == static_cast<int>(i)) continue;
      const double d = (comb.cells[j].centre_mm - p).norm();
      if (d < out[i].dist) out[i] = {j, d};
    }
  }
  return out;
}

}  // namespace

TEST_CASE("worker cells have a mean nearest-neighbour spacing of 5.1-5.5 mm and six neighbours inside the comb") {
  const HiveSimulator sim(testing::FastOptions());
  for (int side = 0; side < sim.num_sides(); ++side) {
    const Comb& comb = sim.comb(side);
    REQUIRE(comb.cells.size() > 2000);
    const auto nn = NearestNeighbours(comb);
    double sum = 0;
    int n = 0;
    for (std::size_t i = 0; i < nn.size(); ++i)
      if (!comb.cells[i].drone && nn[i].index >= 0 && !comb.cells[nn[i].index].drone) { sum += nn[i].dist; ++n; }
    const double mean = sum / n;
    CHECK(mean > 5.1);
    CHECK(mean < 5.5);

    // Interior worker cells: away from the frame and from drone cells.
    const Rect_mm& in = comb.interiors[0];
    int interior = 0, six = 0;
    for (const Cell& c : comb.cells) {
      const auto& p = c.centre_mm;
      if (c.drone || p.x() < in.x0 + 15 || p.x() > in.x1 - 15 || p.y() < in.y0 + 15 || p.y() > in.y1 - 15) continue;
      bool near_drone = false;
      int neighbours = 0;
      for (int j : comb.CellsIn({p.x(), p.y(), p.x(), p.y()}, 14)) {
        const double d = (comb.cells[j].centre_mm - p).norm();
        if (comb.cells[j].drone && d < 14) near_drone = true;
        if (d > 0 && d < 1.25 * 5.3) ++neighbours;
      }
      if (near_drone) continue;
      ++interior;
      six += neighbours == 6;
    }
    REQUIRE(interior > 1000);
    CHECK(static_cast<double>(six) / interior > 0.85);
  }
}

TEST_CASE("drone patches have 6.2-6.9 mm spacing") {
  const HiveSimulator sim(testing::FastOptions());
  int total = 0;
  for (int side = 0; side < sim.num_sides(); ++side) {
    const Comb& comb = sim.comb(side);
    const auto nn = NearestNeighbours(comb);
    double sum = 0;
    int n = 0;
    for (std::size_t i = 0; i < nn.size(); ++i)
      if (comb.cells[i].drone && nn[i].index >= 0 && comb.cells[nn[i].index].drone) { sum += nn[i].dist; ++n; }
    REQUIRE(n > 30);
    total += n;
    CHECK(sum / n > 6.2);
    CHECK(sum / n < 6.9);
    for (const Cell& c : comb.cells)
      if (c.drone) CHECK(c.radius_mm > 2.6);
  }
  CHECK(total > 100);
}

TEST_CASE("cell ids are unique, stable for a seed, and cells stay off the wooden frame") {
  const HiveSimulator a(testing::FastOptions()), b(testing::FastOptions());
  for (int side = 0; side < a.num_sides(); ++side) {
    const Comb& ca = a.comb(side);
    const Comb& cb = b.comb(side);
    REQUIRE(ca.cells.size() == cb.cells.size());
    std::set<std::int64_t> ids;
    for (std::size_t i = 0; i < ca.cells.size(); ++i) {
      ids.insert(ca.cells[i].id);
      CHECK(ca.cells[i].id == cb.cells[i].id);
      CHECK(ca.cells[i].centre_mm == cb.cells[i].centre_mm);
      CHECK(ca.IndexOf(ca.cells[i].id) == static_cast<int>(i));
      const Rect_mm& in = ca.interiors[ca.cells[i].comb_index];
      CHECK(in.Contains(ca.cells[i].centre_mm));
    }
    CHECK(ids.size() == ca.cells.size());
  }
}

TEST_CASE("two stacked combs double the cells of a side") {
  auto o = testing::FastOptions();
  o.comb.stacked_combs = 2;
  o.gantry.scan_region_side0_mm = {0, 0, 420, 440};
  const HiveSimulator two(o);
  const HiveSimulator one(testing::FastOptions());
  const double ratio = static_cast<double>(two.comb(0).cells.size()) / one.comb(0).cells.size();
  CHECK(ratio > 1.8);
  CHECK(ratio < 2.2);
  CHECK(two.comb(0).frames.size() == 2);
  CHECK(two.Grid(0).tiles.size() > one.Grid(0).tiles.size());
}

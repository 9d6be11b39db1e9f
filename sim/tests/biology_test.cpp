#include <doctest/doctest.h>

#include <map>

#include "test_util.hpp"

using namespace combmap::sim;
using combmap::TrueCellContent;

TEST_CASE("an egg laid on day d is capped worker brood on day d+8, give or take a day") {
  const HiveSimulator sim(testing::FastOptions(40));
  const int days = 40;
  int laid = 0, on_time = 0, exact = 0;
  for (int side = 0; side < sim.num_sides(); ++side) {
    const Comb& comb = sim.comb(side);
    std::vector<std::vector<CellState>> by_day;
    for (int d = 0; d < days; ++d) by_day.push_back(sim.StatesAt(side, d));
    for (std::size_t i = 0; i < comb.cells.size(); ++i) {
      if (comb.cells[i].drone) continue;
      for (int d = 1; d + 12 < days; ++d) {
        const CellState& s = by_day[d][i];
        if (s.content != TrueCellContent::kEgg || s.day_in_stage != 0) continue;
        // Follow the brood; skip cells whose brood was removed before capping.
        int capped_day = -1;
        for (int e = d; e <= d + 12; ++e) {
          const auto c = by_day[e][i].content;
          if (c == TrueCellContent::kWorkerCapped) { capped_day = e; break; }
          if (c != TrueCellContent::kEgg && c != TrueCellContent::kWorkerLarva) break;
        }
        if (capped_day < 0) continue;
        ++laid;
        on_time += std::abs(capped_day - (d + 8)) <= 1;
        exact += capped_day == d + 8;
      }
    }
  }
  REQUIRE(laid > 500);
  CHECK(static_cast<double>(on_time) / laid > 0.95);
  CHECK(static_cast<double>(exact) / laid > 0.6);
}

TEST_CASE("capped worker brood lasts about 13 days and then the cell is empty") {
  const HiveSimulator sim(testing::FastOptions(40));
  const Comb& comb = sim.comb(0);
  std::vector<std::vector<CellState>> by_day;
  for (int d = 0; d < 40; ++d) by_day.push_back(sim.StatesAt(0, d));
  int n = 0, ok = 0, emerged_empty = 0;
  for (std::size_t i = 0; i < comb.cells.size(); ++i)
    for (int d = 1; d + 16 < 40; ++d) {
      const CellState& s = by_day[d][i];
      if (s.content != TrueCellContent::kWorkerCapped || s.day_in_stage != 0) continue;
      int e = d;
      while (e < 40 && by_day[e][i].content == TrueCellContent::kWorkerCapped) ++e;
      if (e >= 40 || e - d < 5) continue;  // removed early (rare) or past the season
      ++n;
      ok += std::abs((e - d) - 13) <= 1;
      emerged_empty += by_day[e][i].content == TrueCellContent::kEmpty;
      break;
    }
  REQUIRE(n > 200);
  CHECK(static_cast<double>(ok) / n > 0.95);
  CHECK(emerged_empty == n);
}

TEST_CASE("the colony shows every content, drone brood only in drone cells, brood inside the nest") {
  const HiveSimulator sim(testing::FastOptions(10));
  std::map<TrueCellContent, int> counts;
  const Comb& comb = sim.comb(0);
  const auto states = sim.StatesAt(0, 5.5);
  for (std::size_t i = 0; i < states.size(); ++i) {
    counts[states[i].content]++;
    const bool drone_brood = states[i].content == TrueCellContent::kDroneLarva || states[i].content == TrueCellContent::kDroneCapped;
    const bool worker_brood = states[i].content == TrueCellContent::kWorkerLarva || states[i].content == TrueCellContent::kWorkerCapped;
    if (drone_brood) CHECK(comb.cells[i].drone);
    if (worker_brood) CHECK_FALSE(comb.cells[i].drone);
    if (drone_brood || worker_brood || states[i].content == TrueCellContent::kEgg)
      CHECK(comb.nests[comb.cells[i].comb_index].Rho(comb.cells[i].centre_mm) < 1.0);
    CHECK(sim.StateAt(0, comb.cells[i].id, 5.5).content == states[i].content);
  }
  for (int c = 0; c <= static_cast<int>(TrueCellContent::kHoney); ++c)
    CHECK_MESSAGE(counts[static_cast<TrueCellContent>(c)] > 0, "content ", c);
  // Worker brood outnumbers drone brood by far (the thesis: 20 : 1 among new brood).
  const int workers = counts[TrueCellContent::kWorkerLarva] + counts[TrueCellContent::kWorkerCapped];
  const int drones = counts[TrueCellContent::kDroneLarva] + counts[TrueCellContent::kDroneCapped];
  CHECK(workers > 8 * drones);
  CHECK_THROWS_AS(sim.StateAt(0, comb.cells[0].id, 100.0), std::out_of_range);
  CHECK_THROWS_AS(sim.StateAt(0, -5, 1.0), std::out_of_range);
}

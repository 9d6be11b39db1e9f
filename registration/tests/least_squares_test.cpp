// Global least squares over tile positions (eq. 2).
#include <doctest/doctest.h>

#include <random>
#include <stdexcept>
#include <string>

#include "combmap/registration/least_squares.hpp"

using combmap::registration::OffsetResidualRms_mm;
using combmap::registration::SolveTilePositions;
using combmap::registration::TileOffset;
using Eigen::Vector2d;

namespace {

// A rows x cols grid of tiles 34.7 x 19.5 mm apart, offsets between 4-neighbours.
std::vector<Vector2d> Grid(int rows, int cols) {
  std::vector<Vector2d> p;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) p.emplace_back(34.7 * c, 19.5 * r);
  return p;
}

std::vector<TileOffset> NeighbourOffsets(const std::vector<Vector2d>& truth, int rows, int cols, double noise_mm,
                                         std::mt19937& rng) {
  std::normal_distribution<double> n(0, noise_mm);
  std::vector<TileOffset> offsets;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const int i = r * cols + c;
      for (int j : {c + 1 < cols ? i + 1 : -1, r + 1 < rows ? i + cols : -1}) {
        if (j < 0) continue;
        offsets.push_back({.a = i, .b = j, .offset_mm = truth[j] - truth[i] + Vector2d(n(rng), n(rng))});
      }
    }
  return offsets;
}

}  // namespace

TEST_CASE("least squares recovers the true layout from exact offsets, anchored at the first tile's prior") {
  const auto truth = Grid(4, 5);
  std::mt19937 rng(1);
  std::normal_distribution<double> odometry_error(0, 1.0);
  std::vector<Vector2d> prior = truth;
  for (auto& p : prior) p += Vector2d(odometry_error(rng), odometry_error(rng));
  const auto offsets = NeighbourOffsets(truth, 4, 5, 0.0, rng);
  const auto solved = SolveTilePositions(prior, offsets);
  REQUIRE(solved.size() == truth.size());
  CHECK((solved[0] - prior[0]).norm() == doctest::Approx(0));
  for (std::size_t i = 0; i < truth.size(); ++i) {
    CHECK((solved[i] - (truth[i] - truth[0] + prior[0])).norm() < 1e-9);
  }
  CHECK(OffsetResidualRms_mm(solved, offsets) < 1e-9);
}

TEST_CASE("least squares spreads a loop's closure error evenly over its edges") {
  // 0 -> 1 -> 2 -> 0 measured with 0.3 mm too much along x in total.
  const std::vector<Vector2d> prior = {{0, 0}, {10, 0}, {5, 8}};
  const std::vector<TileOffset> offsets = {{.a = 0, .b = 1, .offset_mm = {10.1, 0}},
                                           {.a = 1, .b = 2, .offset_mm = {-4.9, 8}},
                                           {.a = 2, .b = 0, .offset_mm = {-4.9, -8}}};
  const auto p = SolveTilePositions(prior, offsets);
  for (const auto& o : offsets) {
    const Vector2d residual = p[o.b] - p[o.a] - o.offset_mm;
    CHECK(residual.x() == doctest::Approx(-0.1));
    CHECK(residual.y() == doctest::Approx(0));
  }
}

TEST_CASE("least squares beats chaining noisy pairwise offsets over a grid") {
  const int rows = 6, cols = 8;
  const auto truth = Grid(rows, cols);
  std::mt19937 rng(7);
  const auto offsets = NeighbourOffsets(truth, rows, cols, 0.2, rng);
  const auto solved = SolveTilePositions(truth, offsets);
  // Chain along the first row then down each column: what pairwise registration alone gives.
  std::vector<TileOffset> chain;
  for (const auto& o : offsets) {
    const bool along_first_row = o.a / cols == 0 && o.b == o.a + 1;
    const bool down = o.b == o.a + cols;
    if (along_first_row || down) chain.push_back(o);
  }
  const auto chained = SolveTilePositions(truth, chain);
  double error_lsq = 0, error_chain = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    error_lsq += (solved[i] - truth[i]).squaredNorm();
    error_chain += (chained[i] - truth[i]).squaredNorm();
  }
  CHECK(error_lsq < 0.5 * error_chain);
}

TEST_CASE("least squares: a heavier offset dominates, a disconnected group keeps its first tile's prior") {
  const std::vector<Vector2d> prior = {{0, 0}, {10, 0}, {50, 50}, {60, 50}, {99, 99}};
  const std::vector<TileOffset> offsets = {{.a = 0, .b = 1, .offset_mm = {10, 0}, .weight = 100},
                                           {.a = 0, .b = 1, .offset_mm = {11, 0}, .weight = 1},
                                           {.a = 2, .b = 3, .offset_mm = {10.5, 0.5}}};
  const auto p = SolveTilePositions(prior, offsets);
  CHECK(p[1].x() == doctest::Approx(10 + 1.0 / 101));
  CHECK((p[2] - prior[2]).norm() == doctest::Approx(0));
  CHECK((p[3] - Vector2d(60.5, 50.5)).norm() < 1e-9);
  CHECK((p[4] - prior[4]).norm() == doctest::Approx(0));  // no offsets at all
}

TEST_CASE("least squares anchors the tile it is told to") {
  const std::vector<Vector2d> prior = {{0, 0}, {10, 0}, {20, 0}};
  const std::vector<TileOffset> offsets = {{.a = 0, .b = 1, .offset_mm = {9, 0}}, {.a = 1, .b = 2, .offset_mm = {9, 0}}};
  const auto p = SolveTilePositions(prior, offsets, 2);
  CHECK((p[2] - prior[2]).norm() == doctest::Approx(0));
  CHECK(p[1].x() == doctest::Approx(11));
  CHECK(p[0].x() == doctest::Approx(2));
}

TEST_CASE("least squares rejects offsets that name no tile, bad weights and a bad anchor") {
  const std::vector<Vector2d> prior = {{0, 0}, {10, 0}};
  auto message = [&](std::vector<TileOffset> offsets, int anchor = 0) {
    try {
      SolveTilePositions(prior, offsets, anchor);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK(message({{.a = 0, .b = 2}}).find("tiles 0 and 2") != std::string::npos);
  CHECK(message({{.a = 1, .b = 1}}).find("to itself") != std::string::npos);
  CHECK(message({{.a = 0, .b = 1, .weight = 0}}).find("weight 0") != std::string::npos);
  CHECK(message({{.a = 0, .b = 1}}, 5).find("anchor = 5") != std::string::npos);
  CHECK(SolveTilePositions({}, {}).empty());
}

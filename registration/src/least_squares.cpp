#include "combmap/registration/least_squares.hpp"

#include <fmt/format.h>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace combmap::registration {

namespace {

int Root(std::vector<int>& parent, int i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

void CheckOffsets(std::size_t n, const std::vector<TileOffset>& offsets, int anchor) {
  if (anchor < 0 || static_cast<std::size_t>(anchor) >= std::max<std::size_t>(n, 1)) {
    throw std::invalid_argument(fmt::format("SolveTilePositions: anchor = {} is outside the {} tiles", anchor, n));
  }
  for (std::size_t k = 0; k < offsets.size(); ++k) {
    const auto& o = offsets[k];
    if (o.a < 0 || o.b < 0 || static_cast<std::size_t>(o.a) >= n || static_cast<std::size_t>(o.b) >= n) {
      throw std::invalid_argument(
          fmt::format("SolveTilePositions: offset {} joins tiles {} and {}, outside the {} tiles", k, o.a, o.b, n));
    }
    if (o.a == o.b) throw std::invalid_argument(fmt::format("SolveTilePositions: offset {} joins tile {} to itself", k, o.a));
    if (!(o.weight > 0) || !std::isfinite(o.weight)) {
      throw std::invalid_argument(fmt::format("SolveTilePositions: offset {} has weight {}: must be > 0 and finite", k, o.weight));
    }
    if (!o.offset_mm.allFinite()) throw std::invalid_argument(fmt::format("SolveTilePositions: offset {} is not finite", k));
  }
}

}  // namespace

std::vector<Eigen::Vector2d> SolveTilePositions(const std::vector<Eigen::Vector2d>& prior_positions_mm,
                                                const std::vector<TileOffset>& offsets, int anchor) {
  const std::size_t n = prior_positions_mm.size();
  if (n == 0) return {};
  CheckOffsets(n, offsets, anchor);

  // Connected components: each needs one fixed tile, or its positions are determined only up to a
  // common shift (the normal matrix would be singular).
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  for (const auto& o : offsets) parent[Root(parent, o.a)] = Root(parent, o.b);
  std::vector<int> fixed_of_root(n, -1);
  fixed_of_root[Root(parent, anchor)] = anchor;
  for (std::size_t i = 0; i < n; ++i) {
    int& f = fixed_of_root[Root(parent, static_cast<int>(i))];
    if (f < 0) f = static_cast<int>(i);
  }
  std::vector<int> variable(n, -1);  // index of the tile's unknown, -1 if fixed
  int unknowns = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (fixed_of_root[Root(parent, static_cast<int>(i))] != static_cast<int>(i)) variable[i] = unknowns++;
  }
  std::vector<Eigen::Vector2d> positions = prior_positions_mm;
  if (unknowns == 0) return positions;

  // Normal equations of sum w (p_b - p_a - d)^2, the fixed tiles moved to the right-hand side.
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(offsets.size() * 4);
  Eigen::MatrixX2d rhs = Eigen::MatrixX2d::Zero(unknowns, 2);
  for (const auto& o : offsets) {
    const int va = variable[o.a], vb = variable[o.b];
    const Eigen::RowVector2d wd = o.weight * o.offset_mm.transpose();
    if (vb >= 0) {
      triplets.emplace_back(vb, vb, o.weight);
      rhs.row(vb) += wd;
      if (va < 0) rhs.row(vb) += o.weight * prior_positions_mm[o.a].transpose();
    }
    if (va >= 0) {
      triplets.emplace_back(va, va, o.weight);
      rhs.row(va) -= wd;
      if (vb < 0) rhs.row(va) += o.weight * prior_positions_mm[o.b].transpose();
    }
    if (va >= 0 && vb >= 0) {
      triplets.emplace_back(va, vb, -o.weight);
      triplets.emplace_back(vb, va, -o.weight);
    }
  }
  Eigen::SparseMatrix<double> normal(unknowns, unknowns);
  normal.setFromTriplets(triplets.begin(), triplets.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(normal);
  if (solver.info() != Eigen::Success) throw std::runtime_error("SolveTilePositions: the normal matrix could not be factorised");
  const Eigen::MatrixX2d solution = solver.solve(rhs);
  for (std::size_t i = 0; i < n; ++i) {
    if (variable[i] >= 0) positions[i] = solution.row(variable[i]).transpose();
  }
  return positions;
}

double OffsetResidualRms_mm(const std::vector<Eigen::Vector2d>& positions_mm, const std::vector<TileOffset>& offsets) {
  if (offsets.empty()) return 0;
  double sum = 0;
  for (const auto& o : offsets) sum += (positions_mm.at(o.b) - positions_mm.at(o.a) - o.offset_mm).squaredNorm();
  return std::sqrt(sum / static_cast<double>(offsets.size()));
}

}  // namespace combmap::registration

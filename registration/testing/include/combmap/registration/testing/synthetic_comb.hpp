#pragma once
// A synthetic hexagonal comb with a random descriptor per cell, and views of it as a tile would
// see them (a window, moved by an odometry error, with noisy descriptors): the test world of the
// cell registrations (Algorithm 1, offset votes).

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <map>
#include <random>
#include <vector>

#include "combmap/cell_observation.hpp"
#include "combmap/registration/cell_index.hpp"

namespace combmap::registration::testing {

constexpr double kSpacing = 5.3;  // worker cell centre distance, mm

inline Descriptor RandomUnit(std::mt19937_64& rng) {
  std::normal_distribution<float> n;
  Descriptor d;
  float s = 0;
  for (float& x : d) {
    x = n(rng);
    s += x * x;
  }
  for (float& x : d) x /= std::sqrt(s);
  return d;
}

// The same cell seen again: its descriptor plus noise of the given size, renormalised.
inline Descriptor Noisy(const Descriptor& base, double noise, std::mt19937_64& rng) {
  std::normal_distribution<float> n(0.f, static_cast<float>(noise / std::sqrt(64.0)));
  Descriptor d;
  float s = 0;
  for (int i = 0; i < combmap::kDescriptorSize; ++i) {
    d[i] = base[i] + n(rng);
    s += d[i] * d[i];
  }
  for (float& x : d) x /= std::sqrt(s);
  return d;
}

// A hexagonal comb: cell id -> centre, ids row-major.
struct Comb {
  std::map<std::int64_t, Eigen::Vector2d> centres;
  std::map<std::int64_t, Descriptor> descriptors;
  explicit Comb(std::uint64_t seed, int rows = 40, int cols = 60) {
    std::mt19937_64 rng(seed);
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) {
        const std::int64_t id = r * cols + c;
        centres[id] = {c * kSpacing + (r % 2) * kSpacing / 2, r * kSpacing * std::sqrt(3.0) / 2};
        descriptors[id] = RandomUnit(rng);
      }
  }
};

// The cells of `comb` inside a window [x0, x0+w] x [y0, y0+h], moved by `offset` (what odometry
// gets wrong); descriptors stored in `storage` (kept alive by the caller), noisy by `noise`.
inline std::vector<CellPoint> View(const Comb& comb, double x0, double y0, double w, double h, const Eigen::Vector2d& offset,
                            std::vector<Descriptor>& storage, double noise, std::uint64_t seed,
                            std::vector<std::int64_t>* true_ids = nullptr) {
  std::mt19937_64 rng(seed);
  std::vector<CellPoint> out;
  storage.clear();
  storage.reserve(comb.centres.size());
  for (const auto& [id, p] : comb.centres) {
    if (p.x() < x0 || p.x() > x0 + w || p.y() < y0 || p.y() > y0 + h) continue;
    storage.push_back(noise > 0 ? Noisy(comb.descriptors.at(id), noise, rng) : comb.descriptors.at(id));
    CellPoint cp;
    cp.position_mm = p + offset;
    cp.id = id;
    out.push_back(cp);
    if (true_ids) true_ids->push_back(id);
  }
  for (std::size_t i = 0; i < out.size(); ++i) out[i].descriptor = &storage[i];
  return out;
}

}  // namespace combmap::registration::testing

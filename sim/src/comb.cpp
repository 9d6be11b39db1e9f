// Comb lattice generation: a hexagonal worker lattice bent by a smooth conformal map (slow
// drift of spacing and orientation that keeps every cell hexagonal), dislocation lines,
// irregular patches and drone-cell patches, cut to the wax area inside the wooden frame.

#include <algorithm>
#include <complex>
#include <stdexcept>

#include <Eigen/Geometry>

#include "internal.hpp"

namespace combmap::sim {

int Comb::IndexOf(std::int64_t id) const {
  auto it = by_id_.find(id);
  return it == by_id_.end() ? -1 : it->second;
}

void Comb::BuildIndex() {
  by_id_.clear();
  for (int i = 0; i < static_cast<int>(cells.size()); ++i) by_id_[cells[i].id] = i;
  bx_ = std::max(1, static_cast<int>(std::ceil((extent.x1 - extent.x0) / kBucket_mm)));
  by_ = std::max(1, static_cast<int>(std::ceil((extent.y1 - extent.y0) / kBucket_mm)));
  buckets_.assign(static_cast<std::size_t>(bx_) * by_, {});
  for (int i = 0; i < static_cast<int>(cells.size()); ++i) {
    const auto& p = cells[i].centre_mm;
    const int ix = std::clamp(static_cast<int>((p.x() - extent.x0) / kBucket_mm), 0, bx_ - 1);
    const int iy = std::clamp(static_cast<int>((p.y() - extent.y0) / kBucket_mm), 0, by_ - 1);
    buckets_[static_cast<std::size_t>(iy) * bx_ + ix].push_back(i);
  }
}

std::vector<int> Comb::CellsIn(const Rect_mm& r, double margin_mm) const {
  const Rect_mm g{r.x0 - margin_mm, r.y0 - margin_mm, r.x1 + margin_mm, r.y1 + margin_mm};
  std::vector<int> out;
  if (buckets_.empty()) return out;
  const int ix0 = std::clamp(static_cast<int>(std::floor((g.x0 - extent.x0) / kBucket_mm)), 0, bx_ - 1);
  const int ix1 = std::clamp(static_cast<int>(std::floor((g.x1 - extent.x0) / kBucket_mm)), 0, bx_ - 1);
  const int iy0 = std::clamp(static_cast<int>(std::floor((g.y0 - extent.y0) / kBucket_mm)), 0, by_ - 1);
  const int iy1 = std::clamp(static_cast<int>(std::floor((g.y1 - extent.y0) / kBucket_mm)), 0, by_ - 1);
  for (int iy = iy0; iy <= iy1; ++iy)
    for (int ix = ix0; ix <= ix1; ++ix)
      for (int i : buckets_[static_cast<std::size_t>(iy) * bx_ + ix])
        if (g.Contains(cells[i].centre_mm)) out.push_back(i);
  std::sort(out.begin(), out.end());  // cell order, so drawing order never depends on buckets
  return out;
}

namespace detail {
namespace {

using C = std::complex<double>;

// Buckets of points for "is there a point closer than d" queries while the lattice is built.
class PointHash {
 public:
  explicit PointHash(double cell) : cell_(cell) {}
  void Insert(const Eigen::Vector2d& p, int id) { map_[Key(p)].push_back({p, id}); }
  // Nearest inserted point within d of p whose id differs from `skip`, as (distance, id).
  std::pair<double, int> Nearest(const Eigen::Vector2d& p, double d, int skip = -1) const {
    std::pair<double, int> best{d, -1};
    const auto [kx, ky] = Coords(p);
    const int reach = static_cast<int>(std::ceil(d / cell_));
    for (int dy = -reach; dy <= reach; ++dy)
      for (int dx = -reach; dx <= reach; ++dx) {
        auto it = map_.find(Pack(kx + dx, ky + dy));
        if (it == map_.end()) continue;
        for (const auto& [q, id] : it->second) {
          if (id == skip) continue;
          const double dist = (q - p).norm();
          if (dist < best.first) best = {dist, id};
        }
      }
    return best;
  }

 private:
  std::pair<std::int64_t, std::int64_t> Coords(const Eigen::Vector2d& p) const {
    return {static_cast<std::int64_t>(std::floor(p.x() / cell_)), static_cast<std::int64_t>(std::floor(p.y() / cell_))};
  }
  static std::int64_t Pack(std::int64_t x, std::int64_t y) { return (x + (1 << 20)) * (1 << 22) + (y + (1 << 20)); }
  std::int64_t Key(const Eigen::Vector2d& p) const { auto [x, y] = Coords(p); return Pack(x, y); }
  double cell_;
  std::unordered_map<std::int64_t, std::vector<std::pair<Eigen::Vector2d, int>>> map_;
};

struct Proto {
  Eigen::Vector2d p;
  double radius;
  double orientation;
  bool drone;
  bool alive = true;
};

// Lattice points of spacing s and orientation theta inside the ellipse/rectangle test `inside`,
// bent by the conformal map f(z) = z + eps z^2 around `centre` (z in units of L).
template <class Inside>
void AddLattice(std::vector<Proto>& out, const Rect_mm& box, double s, double theta, const Eigen::Vector2d& phase,
                const Eigen::Vector2d& centre, double L, C eps, double radius, bool drone, Inside inside) {
  const Eigen::Vector2d a1(std::cos(theta), std::sin(theta));
  const Eigen::Vector2d a2(std::cos(theta + kPi / 3), std::sin(theta + kPi / 3));
  const double reach = std::hypot(box.x1 - box.x0, box.y1 - box.y0) / s + 4;
  const Eigen::Vector2d mid(0.5 * (box.x0 + box.x1), 0.5 * (box.y0 + box.y1));
  const int n = static_cast<int>(reach);
  for (int j = -n; j <= n; ++j)
    for (int i = -n; i <= n; ++i) {
      const Eigen::Vector2d q = mid + phase + s * (i * a1 + j * a2);
      const C z((q.x() - centre.x()) / L, (q.y() - centre.y()) / L);
      const C fz = z + eps * z * z;
      const C dfz = 1.0 + 2.0 * eps * z;
      const Eigen::Vector2d p(centre.x() + L * fz.real(), centre.y() + L * fz.imag());
      if (p.x() < box.x0 || p.x() > box.x1 || p.y() < box.y0 || p.y() > box.y1 || !inside(p)) continue;
      out.push_back({p, radius * std::abs(dfz), theta + std::arg(dfz) + kPi / 6, drone});
    }
}

}  // namespace

std::vector<Comb> BuildCombs(const SimulatorOptions& o) {
  const CombOptions& co = o.comb;
  const BiologyOptions& bo = o.biology;
  std::vector<Comb> combs;
  for (int side = 0; side < o.gantry.num_sides; ++side) {
    Comb comb;
    comb.side = side;
    std::vector<Cell> all;
    for (int k = 0; k < co.stacked_combs; ++k) {
      Rng rng(StreamSeed({static_cast<std::uint64_t>(o.seed), kTagComb, static_cast<std::uint64_t>(side),
                          static_cast<std::uint64_t>(k)}));
      const double y0 = k * (co.comb_height_mm + co.comb_gap_mm);
      const Rect_mm frame{0, y0, co.comb_width_mm, y0 + co.comb_height_mm};
      const double b = co.frame_border_mm;
      const Rect_mm in{frame.x0 + b, frame.y0 + b, frame.x1 - b, frame.y1 - b};
      comb.frames.push_back(frame);
      comb.interiors.push_back(in);

      const Eigen::Vector2d centre(0.5 * (in.x0 + in.x1), 0.5 * (in.y0 + in.y1));
      NestEllipse nest;
      nest.centre_mm = centre + Eigen::Vector2d(bo.nest_offset_x_mm + rng.Normal(0, bo.nest_jitter_mm),
                                                bo.nest_offset_y_mm + rng.Normal(0, bo.nest_jitter_mm));
      nest.semi_x_mm = bo.nest_semi_axis_x_mm * rng.Uniform(0.9, 1.1);
      nest.semi_y_mm = bo.nest_semi_axis_y_mm * rng.Uniform(0.9, 1.1);
      comb.nests.push_back(nest);

      const double s = co.cell_spacing_mm;
      const double L = 0.5 * std::hypot(in.x1 - in.x0, in.y1 - in.y0);
      const C eps = std::polar(0.5 * co.spacing_drift, rng.Uniform(0, 2 * kPi));
      const double theta0 = rng.Normal(0, co.lattice_rotation_jitter_deg * kPi / 180);
      const Eigen::Vector2d phase(rng.Uniform(0, s), rng.Uniform(0, s));

      // Drone patches sit on the lower rim of the brood nest, where colonies raise drones.
      struct Ell { Eigen::Vector2d c; double ax, ay, rot; };
      std::vector<Ell> drone_patches;
      for (int d = 0; d < co.drone_patches_per_comb; ++d) {
        const double ang = rng.Uniform(0.15 * kPi, 0.85 * kPi);  // y down: lower half
        const double rho = rng.Uniform(0.85, 1.1);
        Ell e{nest.centre_mm + Eigen::Vector2d(rho * nest.semi_x_mm * std::cos(ang), rho * nest.semi_y_mm * std::sin(ang)),
              co.drone_patch_radius_mm * rng.Uniform(0.8, 1.25), co.drone_patch_radius_mm * rng.Uniform(0.55, 0.85),
              rng.Uniform(0, kPi)};
        drone_patches.push_back(e);
      }
      auto in_ellipse = [](const Ell& e, const Eigen::Vector2d& p) {
        const Eigen::Vector2d d = p - e.c;
        const double u = std::cos(e.rot) * d.x() + std::sin(e.rot) * d.y();
        const double v = -std::sin(e.rot) * d.x() + std::cos(e.rot) * d.y();
        return (u * u) / (e.ax * e.ax) + (v * v) / (e.ay * e.ay) < 1;
      };
      auto in_any_drone = [&](const Eigen::Vector2d& p) {
        for (const auto& e : drone_patches) if (in_ellipse(e, p)) return true;
        return false;
      };

      std::vector<Proto> protos;
      AddLattice(protos, in, s, theta0, phase, centre, L, eps, co.cell_radius_mm, false,
                 [&](const Eigen::Vector2d& p) { return !in_any_drone(p); });

      // Dislocation lines: the lattice on one side of a line is turned and shifted.
      for (int d = 0; d < co.dislocations_per_comb; ++d) {
        const Eigen::Vector2d P(rng.Uniform(in.x0, in.x1), rng.Uniform(in.y0, in.y1));
        const double dir = rng.Uniform(0, kPi);
        const Eigen::Vector2d nrm(-std::sin(dir), std::cos(dir));
        const double delta = rng.Uniform(-1, 1) * co.dislocation_rotation_deg * kPi / 180;
        const Eigen::Vector2d shift = rng.Uniform(0.25, 0.5) * s * Eigen::Vector2d(std::cos(dir), std::sin(dir)) +
                                      rng.Uniform(-0.3, 0.3) * s * nrm;
        const Eigen::Matrix2d R = Eigen::Rotation2Dd(delta).toRotationMatrix();
        for (auto& c : protos) {
          if (!c.alive || c.drone || (c.p - P).dot(nrm) <= 0) continue;
          c.p = P + R * (c.p - P) + shift;
          c.orientation += delta;
          if ((c.p - P).dot(nrm) <= 0 || !in.Contains(c.p) || in_any_drone(c.p)) c.alive = false;
        }
        // Where the two lattices meet, cells that would overlap are not built.
        PointHash hash(s);
        for (int i = 0; i < static_cast<int>(protos.size()); ++i)
          if (protos[i].alive && (protos[i].p - P).dot(nrm) <= 0) hash.Insert(protos[i].p, i);
        for (auto& c : protos) {
          if (!c.alive || (c.p - P).dot(nrm) <= 0 || (c.p - P).dot(nrm) > 1.5 * s) continue;
          if (hash.Nearest(c.p, 0.78 * s).second >= 0) c.alive = false;
        }
      }

      // Drone lattices fill the patches; worker cells crowding them are dropped.
      for (const auto& e : drone_patches) {
        const double ds = co.drone_cell_spacing_mm;
        const std::size_t first = protos.size();
        AddLattice(protos, in, ds, theta0 + rng.Normal(0, 0.1), Eigen::Vector2d(rng.Uniform(0, ds), rng.Uniform(0, ds)),
                   centre, L, eps, co.drone_cell_radius_mm, true,
                   [&](const Eigen::Vector2d& p) { return in_ellipse(e, p); });
        PointHash hash(ds);
        for (std::size_t i = first; i < protos.size(); ++i) hash.Insert(protos[i].p, static_cast<int>(i));
        const double gap = 0.5 * (s + ds) * 0.85;
        for (std::size_t i = 0; i < first; ++i)
          if (protos[i].alive && hash.Nearest(protos[i].p, gap).second >= 0) protos[i].alive = false;
      }

      // Irregular patches: repaired or hastily built comb, cells scattered and of uneven size.
      for (int d = 0; d < co.irregular_patches_per_comb; ++d) {
        const Eigen::Vector2d P(rng.Uniform(in.x0, in.x1), rng.Uniform(in.y0, in.y1));
        const double R = co.irregular_patch_radius_mm * rng.Uniform(0.6, 1.4);
        for (auto& c : protos) {
          if (!c.alive || (c.p - P).norm() > R) continue;
          c.p += Eigen::Vector2d(rng.Normal(0, co.irregular_jitter_mm), rng.Normal(0, co.irregular_jitter_mm));
          c.radius *= std::max(0.7, 1 + rng.Normal(0, 0.06));
          c.orientation += rng.Normal(0, 0.15);
        }
      }

      // Final pass: frame border, per-cell radius jitter, and no two cells overlapping.
      PointHash hash(s);
      std::vector<int> kept;
      for (int i = 0; i < static_cast<int>(protos.size()); ++i) {
        auto& c = protos[i];
        if (!c.alive) continue;
        c.radius *= std::max(0.8, 1 + rng.Normal(0, co.cell_radius_jitter));
        const double m = c.radius + 0.3;
        if (c.p.x() < in.x0 + m || c.p.x() > in.x1 - m || c.p.y() < in.y0 + m || c.p.y() > in.y1 - m) continue;
        const auto [dist, j] = hash.Nearest(c.p, 2 * co.drone_cell_radius_mm + 1);
        if (j >= 0 && dist < c.radius + protos[j].radius + 0.1) continue;
        hash.Insert(c.p, i);
        kept.push_back(i);
      }
      // Ids in reading order (rows top to bottom), fixed by the seed.
      std::sort(kept.begin(), kept.end(), [&](int a, int b) {
        const double ra = std::floor(protos[a].p.y() / s), rb = std::floor(protos[b].p.y() / s);
        if (ra != rb) return ra < rb;
        return protos[a].p.x() < protos[b].p.x();
      });
      std::int64_t n = 0;
      for (int i : kept) {
        Cell cell;
        cell.id = side * 10'000'000LL + k * 1'000'000LL + n++;
        cell.centre_mm = protos[i].p;
        cell.radius_mm = protos[i].radius;
        cell.orientation_rad = protos[i].orientation;
        cell.drone = protos[i].drone;
        cell.comb_index = k;
        all.push_back(cell);
      }
    }
    comb.cells = std::move(all);
    comb.extent = comb.frames.front();
    for (const auto& f : comb.frames) {
      comb.extent.x0 = std::min(comb.extent.x0, f.x0); comb.extent.y0 = std::min(comb.extent.y0, f.y0);
      comb.extent.x1 = std::max(comb.extent.x1, f.x1); comb.extent.y1 = std::max(comb.extent.y1, f.y1);
    }
    comb.BuildIndex();
    combs.push_back(std::move(comb));
  }
  return combs;
}

}  // namespace detail
}  // namespace combmap::sim

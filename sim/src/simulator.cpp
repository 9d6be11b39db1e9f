// HiveSimulator: ties combs, biology, gantry plans and the renderer together.

#include <stdexcept>
#include <string>

#include "internal.hpp"

namespace combmap::sim {

struct HiveSimulator::Impl {
  std::vector<Comb> combs;
  std::vector<detail::Biology> biology;  // per side
  std::unique_ptr<detail::Renderer> renderer;
  int days = 0;
};

HiveSimulator::HiveSimulator(const SimulatorOptions& options) : options_(options) {
  ValidateOrThrow(options_);
  auto impl = std::make_unique<Impl>();
  impl->combs = detail::BuildCombs(options_);
  // Days 0 .. ceil(season) inclusive: the last scans of the season may run past midnight.
  impl->days = static_cast<int>(std::ceil(options_.gantry.season_days)) + 1;
  for (const Comb& comb : impl->combs) impl->biology.emplace_back(options_, comb, impl->days);
  impl->renderer = std::make_unique<detail::Renderer>(options_);
  impl_ = std::move(impl);
}

HiveSimulator::~HiveSimulator() = default;

const Comb& HiveSimulator::comb(int side) const {
  if (side < 0 || side >= num_sides()) throw std::out_of_range("HiveSimulator: no side " + std::to_string(side));
  return impl_->combs[side];
}

TileGrid HiveSimulator::Grid(int side) const {
  comb(side);  // range check
  return detail::MakeGrid(options_, side);
}

std::vector<ScanPlan> HiveSimulator::PlanScans() const { return detail::MakePlans(options_); }

Tile HiveSimulator::RenderTile(const ScanPlan& plan, int tile_index, TileExtras* extras) const {
  if (tile_index < 0 || tile_index >= static_cast<int>(plan.tiles.size()))
    throw std::out_of_range("HiveSimulator::RenderTile: tile_index " + std::to_string(tile_index) + " outside the scan");
  const PlannedTile& pt = plan.tiles[tile_index];
  const Comb& cb = comb(plan.side);
  Tile tile;
  tile.scan_id = plan.scan_id;
  tile.side = plan.side;
  tile.time_days = pt.time_days;
  tile.tile_index = pt.tile_index;
  tile.grid_row = pt.grid_row;
  tile.grid_col = pt.grid_col;
  tile.camera_position_mm = pt.odometry_position_mm;
  tile.scale_mm_per_px = options_.render.scale_mm_per_px;
  const int day = std::clamp(static_cast<int>(std::floor(pt.time_days)), 0, impl_->days - 1);
  auto truth = std::make_shared<TileGroundTruth>();
  impl_->renderer->Render(cb, impl_->biology[plan.side], day, plan.scan_id, tile_index, pt.true_position_mm, &tile.image,
                          truth.get(), extras ? &extras->bee_mask : nullptr);
  tile.ground_truth = std::move(truth);
  return tile;
}

CellState HiveSimulator::StateAt(int side, std::int64_t cell_id, double time_days) const {
  const Comb& cb = comb(side);
  const int index = cb.IndexOf(cell_id);
  if (index < 0) throw std::out_of_range("HiveSimulator::StateAt: no cell " + std::to_string(cell_id) + " on side " + std::to_string(side));
  const double day = std::floor(time_days);
  if (!(day >= 0 && day < impl_->days))
    throw std::out_of_range("HiveSimulator::StateAt: time " + std::to_string(time_days) + " days outside [0, " +
                            std::to_string(impl_->days) + ")");
  return impl_->biology[side].At(static_cast<int>(day), index);
}

std::vector<CellState> HiveSimulator::StatesAt(int side, double time_days) const {
  const Comb& cb = comb(side);
  std::vector<CellState> out;
  out.reserve(cb.cells.size());
  for (const Cell& c : cb.cells) out.push_back(StateAt(side, c.id, time_days));
  return out;
}

}  // namespace combmap::sim

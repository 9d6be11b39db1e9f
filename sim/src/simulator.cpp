// HiveSimulator: ties combs, biology, gantry plans and the renderer together.

#include <algorithm>
#include <stdexcept>
#include <string>

#include "internal.hpp"
#include "surface.hpp"

namespace combmap::sim {

struct HiveSimulator::Impl {
  std::shared_ptr<const detail::Surface> surface;  // a real comb face, or null for the simulated comb
  std::vector<Comb> combs;
  std::vector<detail::Biology> biology;  // per side
  std::unique_ptr<detail::Renderer> renderer;
  int days = 0;
};

HiveSimulator::HiveSimulator(const SimulatorOptions& options) : options_(options) {
  ValidateOrThrow(options_);
  auto impl = std::make_unique<Impl>();
  impl->surface = detail::LoadSurface(options_);
  // Days 0 .. ceil(season) inclusive: the last scans of the season may run past midnight.
  impl->days = static_cast<int>(std::ceil(options_.gantry.season_days)) + 1;
  if (impl->surface) {
    impl->combs = {impl->surface->comb};
    impl->biology.emplace_back(impl->surface->states, impl->days);
  } else {
    impl->combs = detail::BuildCombs(options_);
    for (const Comb& comb : impl->combs) impl->biology.emplace_back(options_, comb, impl->days);
  }
  impl->renderer = std::make_unique<detail::Renderer>(options_, impl->surface);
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
  return RenderFrame(plan, tile_index, 0, extras);
}

const PlannedTile& HiveSimulator::Planned(const ScanPlan& plan, int tile_index) const {
  if (tile_index < 0 || tile_index >= static_cast<int>(plan.tiles.size()))
    throw std::out_of_range("HiveSimulator: tile_index " + std::to_string(tile_index) + " outside the scan");
  return plan.tiles[tile_index];
}

int HiveSimulator::DayOf(const PlannedTile& pt) const {
  return std::clamp(static_cast<int>(std::floor(pt.time_days)), 0, impl_->days - 1);
}

Tile HiveSimulator::RenderFrame(const ScanPlan& plan, int tile_index, int frame, TileExtras* extras) const {
  const PlannedTile& pt = Planned(plan, tile_index);
  if (frame < 0 || frame >= options_.burst.frames_per_stop)
    throw std::out_of_range("HiveSimulator::RenderFrame: frame " + std::to_string(frame) + " outside frames_per_stop = " +
                            std::to_string(options_.burst.frames_per_stop));
  const Comb& cb = comb(plan.side);
  Tile tile;
  tile.scan_id = plan.scan_id;
  tile.side = plan.side;
  tile.time_days = pt.time_days + frame * options_.burst.seconds_per_frame / 86400.0;
  tile.tile_index = pt.tile_index;
  tile.grid_row = pt.grid_row;
  tile.grid_col = pt.grid_col;
  tile.camera_position_mm = pt.odometry_position_mm;
  tile.scale_mm_per_px = options_.render.scale_mm_per_px;
  auto truth = std::make_shared<TileGroundTruth>();
  impl_->renderer->Render(cb, impl_->biology[plan.side], DayOf(pt), plan.scan_id, tile_index, frame, pt.true_position_mm,
                          &tile.image, truth.get(), extras ? &extras->bee_mask : nullptr);
  tile.ground_truth = std::move(truth);
  return tile;
}

RenderedBurst HiveSimulator::RenderBurst(const ScanPlan& plan, int tile_index) const {
  RenderedBurst burst;
  for (int k = 0; k < options_.burst.frames_per_stop; ++k) {
    TileExtras extras;
    burst.frames.push_back(RenderFrame(plan, tile_index, k, &extras));
    burst.images.push_back(burst.frames.back().image);
    burst.bee_masks.push_back(extras.bee_mask);
  }
  return burst;
}

TileGroundTruth HiveSimulator::TruthUnderBeeMask(const ScanPlan& plan, int tile_index, const cv::Mat& bee_mask) const {
  const PlannedTile& pt = Planned(plan, tile_index);
  const auto& ro = options_.render;
  if (bee_mask.type() != CV_8UC1 || bee_mask.cols != ro.image_width_px || bee_mask.rows != ro.image_height_px)
    throw std::invalid_argument("HiveSimulator::TruthUnderBeeMask: the mask must be 8-bit and " +
                                std::to_string(ro.image_width_px) + " x " + std::to_string(ro.image_height_px) + " px");
  TileGroundTruth truth;
  impl_->renderer->TruthUnderMask(comb(plan.side), impl_->biology[plan.side], DayOf(pt), pt.true_position_mm, bee_mask,
                                  &truth);
  return truth;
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

#include "sim_source.hpp"

#include <fmt/format.h>

namespace combmap::gantry {

bool SimulatedGantry::Options::IsValid(std::string* error) const {
  if (side >= simulator.gantry.num_sides) {
    *error = fmt::format("side = {} must be < num_sides = {}", side, simulator.gantry.num_sides);
    return false;
  }
  if (simulator.burst.frames_per_stop == 1 && burst.burst_fuse != "first") {
    *error = fmt::format("burst_fuse = {} needs frames_per_stop > 1 (one frame per stop is its own tile)", burst.burst_fuse);
    return false;
  }
  return simulator.IsValid(error);
}

StageInfo SimulatedGantry::Info() {
  return {.name = "gantry.sim",
          .summary = "simulated gantry scans of a living comb, with ground truth",
          .yaml_example = "id: gantry\n"
                          "stage: gantry.sim\n"
                          "params: {side: 0, season_days: 2, scans_per_day: 2, bee_coverage: 0.3, seed: 7}",
          .outputs = {kTile}};
}

namespace {
// A relative surface_image is the pipeline's, like every other path a stage reads.
sim::SimulatorOptions Resolved(sim::SimulatorOptions o, const StageContext& context) {
  if (!o.comb.surface_image.empty()) o.comb.surface_image = context.Resolve(o.comb.surface_image).lexically_normal().string();
  return o;
}
}  // namespace

SimulatedGantry::SimulatedGantry(const Options& options, const StageContext& context)
    : options_(options), simulator_(Resolved(options.simulator, context)) {
  if (!options_.simulator.comb.surface_image.empty())
    context.Note(fmt::format("comb surface: the photo {} and its {} marked cells", simulator_.options().comb.surface_image,
                             simulator_.comb(0).cells.size()));
  for (auto& plan : simulator_.PlanScans()) {
    if (options_.side >= 0 && plan.side != options_.side) continue;
    if (options_.max_scans > 0 && static_cast<int>(scans_.size()) >= options_.max_scans) break;
    scans_.push_back(std::move(plan));
  }
  for (std::size_t s = 0; s < scans_.size(); ++s) {
    for (std::size_t t = 0; t < scans_[s].tiles.size(); ++t) {
      // A tile the gantry missed is not emitted; the end of scan counts it as skipped.
      jobs_.push_back({s, scans_[s].tiles[t].missing ? -2 : static_cast<int>(t)});
      expected_ += !scans_[s].tiles[t].missing;
    }
    jobs_.push_back({s, -1});
  }
}

void SimulatedGantry::SkipThroughScan(std::int64_t scan_id) {
  // Nothing is rendered before the first Next(), so skipped scans cost nothing.
  std::erase_if(jobs_, [&](const Job& job) {
    const bool skip = scans_[job.scan].scan_id <= scan_id;
    if (skip && job.tile >= 0) --expected_;
    return skip;
  });
}

SimulatedGantry::~SimulatedGantry() {
  for (auto& [job, f] : ahead_) f.wait();
}

Tile SimulatedGantry::RenderStop(const sim::ScanPlan& plan, int tile) const {
  const int n = options_.simulator.burst.frames_per_stop;
  const imaging::BurstFusion fusion = options_.burst.fusion();
  if (n == 1 || fusion == imaging::BurstFusion::kFirst) return simulator_.RenderTile(plan, tile);
  const sim::RenderedBurst burst = simulator_.RenderBurst(plan, tile);
  const imaging::FusedBurst fused = imaging::FuseBurst(burst.images, fusion);
  Tile out = burst.frames.front();  // the stop's place and time
  out.image = fused.image;
  if (fused.frame >= 0) {
    out.ground_truth = burst.frames[static_cast<std::size_t>(fused.frame)].ground_truth;
  } else {
    out.ground_truth = std::make_shared<TileGroundTruth>(
        simulator_.TruthUnderBeeMask(plan, tile, imaging::FusedOcclusion(burst.bee_masks, fused)));
  }
  return out;
}

void SimulatedGantry::Refill() {
  while (next_job_ < jobs_.size() && ahead_.size() <= static_cast<std::size_t>(options_.prefetch_tiles)) {
    const Job job = jobs_[next_job_++];
    std::shared_future<Tile> f;
    if (job.tile >= 0) {
      const auto policy = options_.prefetch_tiles > 0 ? std::launch::async : std::launch::deferred;
      f = std::async(policy, [this, job] { return RenderStop(scans_[job.scan], job.tile); }).share();
    }
    ahead_.emplace_back(job, std::move(f));
  }
}

bool SimulatedGantry::Next(SourceOutputs& out) {
  while (true) {
    Refill();
    if (ahead_.empty()) return false;
    auto [job, tile] = std::move(ahead_.front());
    ahead_.pop_front();
    const auto& plan = scans_[job.scan];
    if (job.tile == -2) {
      ++skipped_in_scan_;
      continue;
    }
    if (job.tile == -1) {
      out.EndScan({plan.scan_id, plan.side, plan.time_days, emitted_in_scan_, skipped_in_scan_});
      emitted_in_scan_ = skipped_in_scan_ = 0;
      return true;
    }
    Tile t = tile.get();
    out.SetKey(t.key());
    out.Emit(kTile, std::move(t));
    ++emitted_in_scan_;
    return true;
  }
}

}  // namespace combmap::gantry

// The simulator's own colony model, stepped one day at a time. The queen lays into empty
// cells of the brood nest (an ellipse per comb), brood develops through egg, larva and capped
// stages with jittered durations and may be removed at any stage, a pollen ring surrounds the
// nest and nectar (ripening into capped honey) fills the cells further out.

#include <algorithm>

#include "internal.hpp"

namespace combmap::sim::detail {
namespace {

enum class Zone : std::uint8_t { kNest, kPollenRing, kStorage };

struct Live {
  TrueCellContent content = TrueCellContent::kEmpty;
  int day = 0;  // days in the current stage
  int len = 0;  // planned stage length (brood) or ripening time (nectar)
};

}  // namespace

Biology::Biology(const SimulatorOptions& o, const Comb& comb, int days) : days_(days), n_(comb.cells.size()) {
  const BiologyOptions& b = o.biology;
  Rng rng(StreamSeed({static_cast<std::uint64_t>(o.seed), kTagBiology, static_cast<std::uint64_t>(comb.side)}));
  auto duration = [&](double nominal) {
    return std::max(1, static_cast<int>(std::lround(nominal + rng.Normal(0, b.development_jitter_days))));
  };
  auto ripening = [&] {
    return std::max(1, static_cast<int>(std::lround(rng.Normal(b.nectar_ripening_days, b.nectar_ripening_jitter_days))));
  };
  const double c_egg = PerDay(b.egg_removal_per_stage, b.egg_days);
  const double c_wlarva = PerDay(b.larva_removal_per_stage, b.worker_larva_days);
  const double c_dlarva = PerDay(b.larva_removal_per_stage, b.drone_larva_days);
  const double c_wcap = PerDay(b.capped_removal_per_stage, b.worker_capped_days);
  const double c_dcap = PerDay(b.capped_removal_per_stage, b.drone_capped_days);

  std::vector<Zone> zone(n_);
  std::vector<double> taper(n_);  // queen prefers the nest's core; laying fades towards its rim
  std::vector<Live> live(n_);
  for (std::size_t i = 0; i < n_; ++i) {
    const Cell& c = comb.cells[i];
    const NestEllipse& nest = comb.nests[c.comb_index];
    const double rho = nest.Rho(c.centre_mm);
    const double outside_mm = (rho - 1) * std::sqrt(nest.semi_x_mm * nest.semi_y_mm);
    zone[i] = rho < 1 ? Zone::kNest : (outside_mm < b.pollen_ring_width_mm ? Zone::kPollenRing : Zone::kStorage);
    taper[i] = std::clamp((1.02 - rho) / 0.25, 0.0, 1.0);
  }
  // Start close to a steady state: brood of every age in the nest, food in the stores.
  const double worker_cycle = b.egg_days + b.worker_larva_days + b.worker_capped_days;
  const double drone_cycle = b.egg_days + b.drone_larva_days + b.drone_capped_days;
  for (std::size_t i = 0; i < n_; ++i) {
    Live& s = live[i];
    const bool drone = comb.cells[i].drone;
    if (zone[i] == Zone::kNest) {
      if (!rng.Bernoulli(0.8 * taper[i])) continue;
      const double cycle = drone ? drone_cycle : worker_cycle;
      double age = rng.Uniform(0, cycle);
      const double larva = drone ? b.drone_larva_days : b.worker_larva_days;
      const double capped = drone ? b.drone_capped_days : b.worker_capped_days;
      if (age < b.egg_days) {
        s = {TrueCellContent::kEgg, static_cast<int>(age), duration(b.egg_days)};
      } else if ((age -= b.egg_days) < larva) {
        s = {drone ? TrueCellContent::kDroneLarva : TrueCellContent::kWorkerLarva, static_cast<int>(age), duration(larva)};
      } else {
        age -= larva;
        s = {drone ? TrueCellContent::kDroneCapped : TrueCellContent::kWorkerCapped, static_cast<int>(age), duration(capped)};
      }
      s.len = std::max(s.len, s.day + 1);
    } else if (rng.Bernoulli(b.initial_storage_fill)) {
      if (zone[i] == Zone::kPollenRing) {
        s = {TrueCellContent::kPollen, rng.UniformInt(10), 0};
      } else if (rng.Bernoulli(0.7)) {
        s = {TrueCellContent::kHoney, rng.UniformInt(20), 0};
      } else {
        s = {TrueCellContent::kNectar, 0, ripening()};
      }
    }
  }

  states_.resize(static_cast<std::size_t>(days_) * n_);
  for (int day = -b.warmup_days; day < days_; ++day) {
    for (std::size_t i = 0; i < n_; ++i) {
      Live& s = live[i];
      const bool drone = comb.cells[i].drone;
      switch (s.content) {
        case TrueCellContent::kEmpty: {
          if (zone[i] == Zone::kNest) {
            // A cell is cleaned for at least a day before the queen lays into it again.
            const double p = b.queen_lay_probability * taper[i] * (drone ? b.drone_lay_factor : 1.0);
            if (s.day >= 1 && rng.Bernoulli(p)) s = {TrueCellContent::kEgg, 0, duration(b.egg_days)};
            else if (rng.Bernoulli(b.nectar_in_nest_probability)) s = {TrueCellContent::kNectar, 0, ripening()};
            else ++s.day;
          } else if (zone[i] == Zone::kPollenRing) {
            if (rng.Bernoulli(b.pollen_fill_probability)) s = {TrueCellContent::kPollen, 0, 0};
            else if (rng.Bernoulli(0.25 * b.nectar_fill_probability)) s = {TrueCellContent::kNectar, 0, ripening()};
            else ++s.day;
          } else {
            if (rng.Bernoulli(b.nectar_fill_probability)) s = {TrueCellContent::kNectar, 0, ripening()};
            else ++s.day;
          }
          break;
        }
        case TrueCellContent::kEgg:
          if (rng.Bernoulli(c_egg)) s = {};
          else if (++s.day >= s.len)
            s = drone ? Live{TrueCellContent::kDroneLarva, 0, duration(b.drone_larva_days)}
                      : Live{TrueCellContent::kWorkerLarva, 0, duration(b.worker_larva_days)};
          break;
        case TrueCellContent::kWorkerLarva:
          if (rng.Bernoulli(c_wlarva)) s = {};
          else if (++s.day >= s.len) s = {TrueCellContent::kWorkerCapped, 0, duration(b.worker_capped_days)};
          break;
        case TrueCellContent::kDroneLarva:
          if (rng.Bernoulli(c_dlarva)) s = {};
          else if (++s.day >= s.len) s = {TrueCellContent::kDroneCapped, 0, duration(b.drone_capped_days)};
          break;
        case TrueCellContent::kWorkerCapped:
        case TrueCellContent::kDroneCapped: {
          const double c = s.content == TrueCellContent::kWorkerCapped ? c_wcap : c_dcap;
          if (rng.Bernoulli(c)) s = {};
          else if (++s.day >= s.len) s = {};  // the adult emerges
          break;
        }
        case TrueCellContent::kPollen:
          if (rng.Bernoulli(b.pollen_consume_probability)) s = {};
          else ++s.day;
          break;
        case TrueCellContent::kNectar:
          if (rng.Bernoulli(b.nectar_consume_probability)) s = {};
          else if (++s.day >= s.len) s = {TrueCellContent::kHoney, 0, 0};
          break;
        case TrueCellContent::kHoney:
          if (rng.Bernoulli(b.honey_uncap_probability)) s = {TrueCellContent::kNectar, 0, ripening()};
          else ++s.day;
          break;
      }
      if (day >= 0) states_[static_cast<std::size_t>(day) * n_ + i] = {s.content, s.day};
    }
  }
}

Biology::Biology(const std::vector<CellState>& fixed, int days) : days_(days), n_(fixed.size()) {
  states_.reserve(static_cast<std::size_t>(days_) * n_);
  for (int day = 0; day < days_; ++day)
    for (const CellState& c : fixed) states_.push_back({c.content, day});
}

}  // namespace combmap::sim::detail

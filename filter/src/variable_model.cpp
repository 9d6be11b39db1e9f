// The variable transition model (docs/filter.md, "The variable model"): each brood stage's
// duration is a distribution, turned into a phase-type chain of day-states whose per-day exit
// probabilities follow from it, and the stores fill, ripen, are eaten and are reused.

#include <fmt/format.h>

#include "combmap/filter/filter_model.hpp"

namespace combmap::filter {
namespace {

struct BroodStage {
  Stage stage;
  Caste caste;
  const StageDuration* duration;
  double removal_over_stage;
};

std::string_view PrefixOf(Caste c) { return c == Caste::kWorker ? "worker" : "drone"; }

const CasteDurations& Of(const DevelopmentDurations& d, Caste caste) {
  return caste == Caste::kWorker ? d.worker : d.drone;
}

const StageDuration& DurationOf(const DevelopmentDurations& d, Stage stage, Caste caste) {
  const CasteDurations& c = Of(d, caste);
  return stage == Stage::kEgg ? c.egg : stage == Stage::kLarva ? c.larva : c.capped;
}

ObservationClass ClassOf(Stage stage) {
  return stage == Stage::kEgg     ? ObservationClass::kEgg
         : stage == Stage::kLarva ? ObservationClass::kLarva
                                  : ObservationClass::kCappedBrood;
}

double RemovalOverStage(const FilterOptions& o, Stage stage) {
  return stage == Stage::kEgg ? o.p_egg : stage == Stage::kLarva ? o.p_larva : o.p_capped;
}

// The stage that follows the last day of `stage`, or -1 for the emergence (the cell empties).
int NextStageStart(const StateList& states, Stage stage, Caste caste) {
  if (stage == Stage::kEgg) return states.IndexOf(Stage::kLarva, caste, 1);
  if (stage == Stage::kLarva) return states.IndexOf(Stage::kCapped, caste, 1);
  return -1;
}

double DroneShare(const FilterOptions& o) { return 1.0 / (o.worker_to_drone_ratio + 1.0); }

void AddBroodRow(Eigen::MatrixXd& t, int i, const State& s, const FilterOptions& o, const DevelopmentDurations& d,
                 const StateList& states) {
  const StageDuration& duration = DurationOf(d, s.stage, s.caste);
  const std::vector<double> exit = ExitProbabilities(DurationProbabilities(duration));
  const double removal = PerDayRemovalProbability(RemovalOverStage(o, s.stage), duration.mean_days);
  const double survive = 1.0 - removal;
  const double leave = exit[static_cast<std::size_t>(s.day - 1)];
  const int empty = states.empty_index();
  t(i, empty) += removal;
  if (leave < 1) t(i, states.IndexOf(s.stage, s.caste, s.day + 1)) += survive * (1.0 - leave);
  const int next = NextStageStart(states, s.stage, s.caste);
  t(i, next < 0 ? empty : next) += survive * leave;
}

void AddStoreRow(Eigen::MatrixXd& t, int i, const State& s, const FilterOptions& o, const StateList& states) {
  const int empty = states.empty_index();
  const int pollen = states.IndexOf(Stage::kPollen), nectar = states.IndexOf(Stage::kNectar),
            honey = states.IndexOf(Stage::kHoney);
  switch (s.stage) {
    case Stage::kPollen:
      t(i, empty) = o.pollen_eaten_per_day;
      t(i, i) = 1.0 - o.pollen_eaten_per_day;
      break;
    case Stage::kNectar:
      t(i, empty) = o.nectar_eaten_per_day;
      t(i, honey) = o.ripening_per_day;
      t(i, i) = 1.0 - o.nectar_eaten_per_day - o.ripening_per_day;
      break;
    case Stage::kHoney:
      // Honey is eaten from an opened cell, which looks like nectar until it is empty.
      t(i, nectar) = o.honey_uncapping_per_day;
      t(i, i) = 1.0 - o.honey_uncapping_per_day;
      break;
    default: {  // empty: reused for brood (the laying's caste follows the worker : drone ratio) or stores
      const double drone = DroneShare(o);
      t(i, states.IndexOf(Stage::kEgg, Caste::kWorker, 1)) = o.laying_per_day * (1.0 - drone);
      t(i, states.IndexOf(Stage::kEgg, Caste::kDrone, 1)) += o.laying_per_day * drone;
      t(i, pollen) = o.pollen_storing_per_day;
      t(i, nectar) = o.nectar_storing_per_day;
      t(i, i) = 1.0 - o.laying_per_day - o.pollen_storing_per_day - o.nectar_storing_per_day;
      break;
    }
  }
}

bool IsBrood(Stage s) { return s == Stage::kEgg || s == Stage::kLarva || s == Stage::kCapped; }

// A cell vacated during a day (the bee emerges, brood is removed, a store is eaten) is empty for
// the rest of that day, on average half of it, and may be relaid or refilled in that time: the
// vacated mass follows half a day of the empty cell's row (its per-day rates halved). Without
// this a cell seen capped one day and holding an egg the next could only be a classifier error.
void RefillWithinTheDay(Eigen::MatrixXd& t, const StateList& states) {
  const int empty = states.empty_index();
  Eigen::RowVectorXd half_day = 0.5 * t.row(empty);
  half_day(empty) = 1.0 - (half_day.sum() - half_day(empty));
  for (int i = 0; i < states.size(); ++i) {
    if (i == empty) continue;
    const double vacated = t(i, empty);
    t(i, empty) = 0;
    t.row(i) += vacated * half_day;
  }
}

}  // namespace

DevelopmentDurations DurationsOf(const FilterOptions& options) {
  return options.durations_path.empty() ? DevelopmentDurations{} : ReadDevelopmentDurations(options.durations_path);
}

StateList VariableStateList(const DevelopmentDurations& durations) {
  std::vector<State> states;
  for (Stage stage : {Stage::kEgg, Stage::kLarva, Stage::kCapped}) {
    for (Caste caste : {Caste::kWorker, Caste::kDrone}) {
      const int days = static_cast<int>(DurationProbabilities(DurationOf(durations, stage, caste)).size());
      for (int day = 1; day <= days; ++day)
        states.push_back({fmt::format("{}_{}_{}", PrefixOf(caste), ToString(stage), day), stage, caste, day, ClassOf(stage)});
    }
  }
  states.push_back({"pollen", Stage::kPollen, Caste::kNone, 0, ObservationClass::kPollen});
  states.push_back({"nectar", Stage::kNectar, Caste::kNone, 0, ObservationClass::kNectar});
  states.push_back({"honey", Stage::kHoney, Caste::kNone, 0, ObservationClass::kHoney});
  // Last, so that empty_index() is size() - 1.
  states.push_back({"empty", Stage::kEmpty, Caste::kNone, 0, ObservationClass::kOther});
  return StateList(std::move(states));
}

Eigen::MatrixXd BuildVariableTransitionMatrix(const FilterOptions& o, const DevelopmentDurations& d,
                                              const StateList& states) {
  const int n = states.size();
  Eigen::MatrixXd t = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i) {
    if (IsBrood(states[i].stage)) AddBroodRow(t, i, states[i], o, d, states);
    else AddStoreRow(t, i, states[i], o, states);
  }
  RefillWithinTheDay(t, states);
  return t;
}

Eigen::VectorXd VariableStateWeights(const FilterOptions& o, const DevelopmentDurations& d, const StateList& states) {
  Eigen::VectorXd w = Eigen::VectorXd::Ones(states.size());
  const double drone = DroneShare(o);
  for (int i = 0; i < states.size(); ++i) {
    const State& s = states[i];
    if (!IsBrood(s.stage)) continue;
    const std::vector<double> p = DurationProbabilities(DurationOf(d, s.stage, s.caste));
    double reaches_day = 0;  // P(D >= day)
    for (std::size_t k = static_cast<std::size_t>(s.day - 1); k < p.size(); ++k) reaches_day += p[k];
    w(i) = reaches_day * (s.caste == Caste::kDrone ? drone : 1.0 - drone);
  }
  return w;
}

}  // namespace combmap::filter

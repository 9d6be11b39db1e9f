#pragma once
// The temporal Bayes filter's model (docs/method.md §2, §4.7; docs/filter.md): the state list derived
// from the stage durations, the per-day transition matrix and the sensor model p(z | S). Two
// transition models: `variable` (stage durations as distributions, a phase-type chain; stores
// that ripen, are eaten and are reused) and `thesis` (each stage exactly its nominal days, the
// thesis's storage rates), kept exactly as the thesis describes it.
//
// YAML (every field optional; these are the defaults):
//
//   params:
//     model: thesis          # or variable
//     # variable model
//     durations_path: ""     # durations file (config/filter_durations.yaml); empty: built-in defaults
//     laying_per_day: 0.1
//     pollen_storing_per_day: 0.05
//     nectar_storing_per_day: 0.05
//     pollen_eaten_per_day: 0.05
//     nectar_eaten_per_day: 0.05
//     ripening_per_day: 0.2
//     honey_uncapping_per_day: 0.005
//     # thesis model
//     egg_days: 3
//     worker_larva_days: 5
//     worker_capped_days: 13
//     drone_larva_days: 7
//     drone_capped_days: 14
//     empty_to_egg: 0.05
//     empty_to_pollen: 0.02
//     pollen_to_empty: 0.005
//     empty_to_nectar: 0.02
//     nectar_to_empty: 0.005
//     nectar_to_honey: 0.005
//     honey_to_nectar: 0.003
//     # both
//     p_egg: 0.05            # total removal probability over the whole egg stage
//     p_larva: 0.01
//     p_capped: 0.001
//     worker_to_drone_ratio: 20
//     sensor_noise: 0.10
//     deployment_noise: 0.20
//     measurement: one_hot   # or softmax
//     confusion_matrix_path: ""   # empty: identity confusion matrix
//
// Example:
//
//   combmap::filter::FilterModel model(options);           // validates, reads the CSV
//   Eigen::VectorXf b = model.InitialBelief();
//   b = (b.transpose() * model.transition()).transpose();  // one day
//   b = b.cwiseProduct(model.Likelihood(combmap::ObservationClass::kLarva));
//   b /= b.sum();
//
// Queen cells are not modelled: they are rare, their cells are shaped differently and the
// classifier has no class for them (docs/method.md §4.6).

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <array>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "combmap/observation_class.hpp"
#include "combmap/options.hpp"
#include "combmap/stage.hpp"
#include "combmap/filter/confusion_matrix.hpp"
#include "combmap/filter/development_durations.hpp"

namespace combmap::filter {

struct FilterOptions {
  // Which transition model: "variable" (phase-type durations, changing stores) or "thesis". The
  // variable model is the default since it met issue 16's targets on held-out world 106
  // (docs/filter.md); the thesis's filter is `model: thesis` with `sensor_noise: 0.1`.
  std::string model = "variable";
  // Variable model: the durations file (empty: DevelopmentDurations' defaults) and the stores'
  // per-day rates (docs/filter.md says where each default comes from).
  std::string durations_path;
  double laying_per_day = 0.1;
  double pollen_storing_per_day = 0.05;
  double nectar_storing_per_day = 0.05;
  double pollen_eaten_per_day = 0.05;
  double nectar_eaten_per_day = 0.05;
  double ripening_per_day = 0.2;
  double honey_uncapping_per_day = 0.005;
  // Thesis model: stage durations (docs/method.md §2, Tab. 1); one filter state per day of each stage.
  int egg_days = 3;
  int worker_larva_days = 5;
  int worker_capped_days = 13;
  int drone_larva_days = 7;
  int drone_capped_days = 14;
  // Probability that brood is removed at some time during a whole stage.
  double p_egg = 0.05;
  double p_larva = 0.01;
  double p_capped = 0.001;
  // Workers per drone among new brood (20 : 1).
  double worker_to_drone_ratio = 20;
  // Thesis model: per-day storage transitions; whatever is left stays put.
  double empty_to_egg = 0.05;
  double empty_to_pollen = 0.02;
  double pollen_to_empty = 0.005;
  double empty_to_nectar = 0.02;
  double nectar_to_empty = 0.005;
  double nectar_to_honey = 0.005;
  double honey_to_nectar = 0.003;
  // Uniform mixes into every sensor row: the classifier's own noise, then deployment noise.
  // sensor_noise 0.01: fitted on world 11's val split for the variable model (the thesis used 0.1).
  double sensor_noise = 0.01;
  double deployment_noise = 0.20;
  std::string measurement = "one_hot";
  std::string confusion_matrix_path;

  template <class V>
  void VisitParams(V&& v) {
    v("model", model,
      Param().OneOf({"variable", "thesis"}).Doc("transition model: variable durations and stores, or the thesis's chain"));
    v("durations_path", durations_path,
      Param().Doc("variable model: YAML durations file (mean, spread per caste and stage); empty: built-in"));
    v("laying_per_day", laying_per_day,
      Param().Unit("1/day").Min(0).Max(1).Doc("variable model: chance the queen lays into an empty cell (reuse for brood)"));
    v("pollen_storing_per_day", pollen_storing_per_day,
      Param().Unit("1/day").Min(0).Max(1).Doc("variable model: chance an empty cell is filled with pollen"));
    v("nectar_storing_per_day", nectar_storing_per_day,
      Param().Unit("1/day").Min(0).Max(1).Doc("variable model: chance an empty cell is filled with nectar"));
    v("pollen_eaten_per_day", pollen_eaten_per_day,
      Param().Unit("1/day").Min(0).Max(1).Doc("variable model: chance a pollen cell is eaten or cleaned out"));
    v("nectar_eaten_per_day", nectar_eaten_per_day,
      Param().Unit("1/day").Min(0).Max(1).Doc("variable model: chance a nectar cell is eaten or moved away"));
    v("ripening_per_day", ripening_per_day,
      Param().Unit("1/day").Min(0).Max(1).Doc("variable model: chance nectar is ripe and capped as honey"));
    v("honey_uncapping_per_day", honey_uncapping_per_day,
      Param().Unit("1/day").Min(0).Max(1).Doc("variable model: chance a honey cell is opened to be eaten"));
    v("egg_days", egg_days, Param().Unit("days").Min(1).Max(100).Doc("thesis model: days an egg takes to hatch"));
    v("worker_larva_days", worker_larva_days,
      Param().Unit("days").Min(1).Max(100).Doc("thesis model: days a worker larva stays uncapped"));
    v("worker_capped_days", worker_capped_days,
      Param().Unit("days").Min(1).Max(100).Doc("thesis model: days a worker pupa stays capped before emerging"));
    v("drone_larva_days", drone_larva_days,
      Param().Unit("days").Min(1).Max(100).Doc("thesis model: days a drone larva stays uncapped"));
    v("drone_capped_days", drone_capped_days,
      Param().Unit("days").Min(1).Max(100).Doc("thesis model: days a drone pupa stays capped before emerging"));
    v("p_egg", p_egg,
      Param().Unit("probability").Min(0).Max(1).Doc("chance an egg is removed during the egg stage"));
    v("p_larva", p_larva,
      Param().Unit("probability").Min(0).Max(1).Doc("chance a larva is removed during the larva stage"));
    v("p_capped", p_capped,
      Param().Unit("probability").Min(0).Max(1).Doc("chance a pupa is removed during the capped stage"));
    v("worker_to_drone_ratio", worker_to_drone_ratio,
      Param().Min(0).Max(1e6).Doc("workers per drone among hatching eggs"));
    v("empty_to_egg", empty_to_egg,
      Param().Unit("probability").Min(0).Max(1).Doc("thesis model: per-day chance the queen lays into an empty cell"));
    v("empty_to_pollen", empty_to_pollen,
      Param().Unit("probability").Min(0).Max(1).Doc("thesis model: per-day chance an empty cell gets pollen"));
    v("pollen_to_empty", pollen_to_empty,
      Param().Unit("probability").Min(0).Max(1).Doc("thesis model: per-day chance a pollen cell is emptied"));
    v("empty_to_nectar", empty_to_nectar,
      Param().Unit("probability").Min(0).Max(1).Doc("thesis model: per-day chance an empty cell gets nectar"));
    v("nectar_to_empty", nectar_to_empty,
      Param().Unit("probability").Min(0).Max(1).Doc("thesis model: per-day chance a nectar cell is emptied"));
    v("nectar_to_honey", nectar_to_honey,
      Param().Unit("probability").Min(0).Max(1).Doc("thesis model: per-day chance a nectar cell is capped as honey"));
    v("honey_to_nectar", honey_to_nectar,
      Param().Unit("probability").Min(0).Max(1).Doc("thesis model: per-day chance a honey cell is uncapped"));
    v("sensor_noise", sensor_noise,
      Param().Unit("probability").Min(0).Max(1).Doc("uniform noise mixed into each confusion-matrix row"));
    v("deployment_noise", deployment_noise,
      Param().Unit("probability").Min(0).Max(1).Doc("further uniform noise at deployment; 0 disables"));
    v("measurement", measurement,
      Param().OneOf({"one_hot", "softmax"}).Doc("use the classifier's argmax or its softmax vector"));
    v("confusion_matrix_path", confusion_matrix_path,
      Param().Doc("CSV confusion matrix of the classifier; empty: identity"));
  }

  // Cross-field checks: the outgoing probabilities of empty and of nectar leave room for the
  // self-loop. Per-field bounds are checked by combmap::ValidateOptions.
  bool IsValid(std::string* error) const;
};

enum class Stage : std::uint8_t { kEgg, kLarva, kCapped, kPollen, kNectar, kHoney, kEmpty };
// Eggs have no caste in the model: which path they take is decided at hatching (20 : 1).
enum class Caste : std::uint8_t { kNone, kUndetermined, kWorker, kDrone };

std::string_view ToString(Stage s);
std::string_view ToString(Caste c);

struct State {
  std::string name;  // "egg_1", "worker_larva_5", "pollen", "empty", ...
  Stage stage = Stage::kEmpty;
  Caste caste = Caste::kNone;
  int day = 0;  // 1-based day within a brood stage; 0 for storage and empty
  ObservationClass observation_class = ObservationClass::kOther;
};

// The states in filter order: egg_1..E, worker_larva_1.., drone_larva_1.., worker_capped_1..,
// drone_capped_1.., pollen, nectar, honey, empty.
class StateList {
 public:
  StateList() = default;
  // The states of options.model (the variable model's from DurationsOf(options)).
  explicit StateList(const FilterOptions& options);
  explicit StateList(std::vector<State> states) : states_(std::move(states)) {}

  int size() const { return static_cast<int>(states_.size()); }
  const State& operator[](int i) const { return states_[i]; }
  const std::vector<State>& states() const { return states_; }
  auto begin() const { return states_.begin(); }
  auto end() const { return states_.end(); }

  // Index of a brood state (day is 1-based; an egg of undetermined caste matches any caste) or
  // of a storage/empty state (caste and day ignored); -1 if there is no such state.
  int IndexOf(Stage stage, Caste caste = Caste::kNone, int day = 0) const;
  int IndexOf(std::string_view name) const;  // -1 if absent
  int empty_index() const { return size() - 1; }

 private:
  std::vector<State> states_;
};

std::vector<std::string> state_names(const StateList& states);
ObservationClass observation_class_of(const State& state);

// Per-day removal probability c of a stage of n days whose total removal probability is p:
// 1 - (1 - c)^n = p  =>  c = 1 - (1 - p)^(1/n).
double PerDayRemovalProbability(double p_stage, double stage_days);

// The durations the variable model uses: the file options.durations_path, or the defaults.
DevelopmentDurations DurationsOf(const FilterOptions& options);
// The variable model's states: per caste, one state per day of each stage up to the longest
// duration its distribution allows (worker_egg_1.., drone_egg_1.., worker_larva_1..,
// drone_larva_1.., worker_capped_1.., drone_capped_1..), then pollen, nectar, honey, empty.
StateList VariableStateList(const DevelopmentDurations& durations);
// The variable model's per-day transitions (docs/filter.md): day k of a stage is left with
// P(D = k | D >= k), brood is removed with the stage's per-day c, stores fill, ripen, are eaten.
Eigen::MatrixXd BuildVariableTransitionMatrix(const FilterOptions& options, const DevelopmentDurations& durations,
                                              const StateList& states);
// How likely a cell of unknown age in a brood stage is on each of its days (P(D >= k) times the
// caste's share of new brood); 1 for storage and empty. The variable model's initial belief
// splits each class's 1/7 in these proportions.
Eigen::VectorXd VariableStateWeights(const FilterOptions& options, const DevelopmentDurations& durations,
                                     const StateList& states);

class FilterModel {
 public:
  // Validates the options (std::invalid_argument naming the field and bound) and reads the
  // confusion matrix from options.confusion_matrix_path (identity when empty; std::runtime_error
  // naming the file and line when malformed).
  explicit FilterModel(const FilterOptions& options);
  // Same, with the confusion matrix given (options.confusion_matrix_path is ignored).
  FilterModel(const FilterOptions& options, const ConfusionMatrix& confusion);

  const FilterOptions& options() const { return options_; }
  bool is_thesis() const { return options_.model == "thesis"; }
  // The variable model's durations (defaults for the thesis model, which does not use them).
  const DevelopmentDurations& durations() const { return durations_; }
  const StateList& states() const { return states_; }
  int num_states() const { return states_.size(); }

  // T(i, j) = p(S_t+1 = j | S_t = i) for one day; rows sum to 1.
  const Eigen::MatrixXf& transition() const { return transition_; }
  // The same matrix, sparse (at most four entries a row): batch prediction multiplies by this.
  const Eigen::SparseMatrix<float>& transition_sparse() const { return transition_sparse_; }

  // Rows = true observable class, columns = predicted class z; normalised, noise mixed in.
  const Eigen::Matrix<float, kNumObservationClasses, kNumObservationClasses>& class_sensor() const {
    return class_sensor_;
  }
  // sensor()(s, z) = p(z | S = s): the class_sensor() row of the state's observable class.
  const Eigen::MatrixXf& sensor() const { return sensor_; }
  // membership()(s, k) = 1 if state s is observed as class k: beliefs * membership() gives the
  // per-class sums.
  const Eigen::MatrixXf& membership() const { return membership_; }

  // Likelihood over states of a one-hot measurement (the column of z in sensor()).
  Eigen::VectorXf Likelihood(ObservationClass observed) const;
  // Likelihood over states of a softmax vector q: sum_z q_z p(z | S). Throws
  // std::invalid_argument on a negative or non-finite entry or an all-zero vector.
  Eigen::VectorXf Likelihood(const std::array<float, kNumObservationClasses>& softmax) const;
  // Per options().measurement: the argmax class of `class_probabilities` (one_hot) or the
  // whole vector (softmax).
  Eigen::VectorXf MeasurementLikelihood(
      const std::array<float, kNumObservationClasses>& class_probabilities) const;

  // Uniform over the 7 observable classes, each class's 1/7 spread evenly over its states
  // (thesis) or as VariableStateWeights (variable).
  const Eigen::VectorXf& InitialBelief() const { return initial_belief_; }

 private:
  void Build(const ConfusionMatrix& confusion);

  FilterOptions options_;
  DevelopmentDurations durations_;
  StateList states_;
  Eigen::MatrixXf transition_;
  Eigen::SparseMatrix<float> transition_sparse_;
  Eigen::Matrix<float, kNumObservationClasses, kNumObservationClasses> class_sensor_;
  Eigen::MatrixXf sensor_;
  Eigen::MatrixXf membership_;
  Eigen::VectorXf initial_belief_;
};

// The per-day transition matrix of options.model in double precision, built from the options
// alone (the variable model reads DurationsOf(options)).
Eigen::MatrixXd BuildTransitionMatrix(const FilterOptions& options, const StateList& states);

// The options with confusion_matrix_path and durations_path looked up like model files (the
// pipeline's folder, $COMBMAP_MODEL_PATH, the source tree's models/); empty paths stay empty.
FilterOptions WithResolvedFiles(FilterOptions options, const StageContext& context);

// CSV for `combmap filter matrix`: header `from\to,<state names>`, then one row per state
// starting with its name.
void WriteTransitionMatrixCsv(std::ostream& out, const FilterModel& model);
// CSV: `index,name,class,caste,day`, one row per state.
void WriteStateListCsv(std::ostream& out, const StateList& states);

}  // namespace combmap::filter

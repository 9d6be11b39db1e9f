#pragma once
// Per-cell Bayes filtering over the FilterModel's states (docs/method.md §4.7): one prediction step is
// one day, an observation first advances the belief by the whole days that passed since its
// last prediction, then multiplies in the measurement's likelihood.
//
//   combmap::filter::CellFilter filter(options);            // see filter_model.hpp for YAML
//   combmap::Belief b = filter.InitialBelief(/*time_days=*/1.0);
//   filter.Observe(b, 1.0, combmap::ObservationClass::kEgg);
//   combmap::Belief later = filter.Forecast(b, 4);        // b itself is unchanged
//   combmap::BeliefSummary s = filter.Summarize(later);    // kLarva
//
// Many cells at once: stack their beliefs into a BeliefMatrix (one row per cell) and call
// PredictBatch, which is one sparse matrix product for all of them.

#include <Eigen/Core>
#include <array>
#include <vector>

#include "combmap/belief.hpp"
#include "combmap/observation_class.hpp"
#include "combmap/filter/filter_model.hpp"

namespace combmap::filter {

// Beliefs of many cells, cells x states. Column-major: prediction multiplies by the sparse
// transition matrix, which then walks contiguous columns (about 10x faster than dense or
// row-major at 46 states; see bench/filter_bench.cpp).
using BeliefMatrix = Eigen::MatrixXf;

enum class UpdateResult {
  kUpdated,    // posterior = likelihood * prior, renormalised
  kRestarted,  // the prior gave the observation zero probability: restarted from the initial belief
  kIgnored,    // the likelihood is zero everywhere: belief left as it was
};

class CellFilter {
 public:
  explicit CellFilter(FilterModel model);
  // Builds the model (validates, reads the confusion matrix); see FilterModel.
  explicit CellFilter(const FilterOptions& options);

  const FilterModel& model() const { return model_; }
  int num_states() const { return model_.num_states(); }

  // The model's initial belief, stamped with the time it is valid for.
  Belief InitialBelief(double time_days) const;

  // `days` prediction steps in place; last_predicted_days advances by `days`.
  // Throws std::invalid_argument for days < 0 or a belief of the wrong size.
  void Predict(Belief& belief, int days = 1) const;
  // Prediction only, `days` ahead; returns a new belief and leaves `belief` alone.
  Belief Forecast(const Belief& belief, int days) const;

  // b <- likelihood .* b, renormalised; no prediction, time unchanged.
  UpdateResult Update(Belief& belief, const Eigen::VectorXf& likelihood) const;

  // Number of predictions an observation at `time_days` triggers: time - last rounded to the
  // nearest whole day (half a day rounds up), 0 for a time before the last prediction.
  static int PredictionDays(const Belief& belief, double time_days);

  // An observation at `time_days`: PredictionDays() predictions, then Update.
  UpdateResult Observe(Belief& belief, double time_days, const Eigen::VectorXf& likelihood) const;
  // One-hot measurement of class `observed`.
  UpdateResult Observe(Belief& belief, double time_days, ObservationClass observed) const;
  // The classifier's output, used as options().measurement says (argmax or softmax).
  UpdateResult Observe(Belief& belief, double time_days,
                       const std::array<float, kNumObservationClasses>& class_probabilities) const;

  // Rows of the matrix are the cells' state_probabilities, in order.
  BeliefMatrix Stack(const std::vector<Belief>& beliefs) const;
  // `days` predictions of every row: beliefs <- beliefs * T, as one sparse product per day.
  void PredictBatch(BeliefMatrix& beliefs, int days = 1) const;
  // Stack, PredictBatch, write back; every cell's last_predicted_days advances by `days`.
  void PredictBatch(std::vector<Belief>& beliefs, int days = 1) const;

  // Belief summed per observable class, in kObservationClassNames order.
  std::array<float, kNumObservationClasses> ClassProbabilities(const Belief& belief) const;
  // Argmax class, its probability and the entropy (nats) over states.
  BeliefSummary Summarize(const Belief& belief) const;
  // The same for every row of a BeliefMatrix.
  std::vector<BeliefSummary> Summarize(const BeliefMatrix& beliefs) const;

 private:
  void CheckSize(const Eigen::VectorXf& v, const char* what) const;

  FilterModel model_;
};

}  // namespace combmap::filter

#include "combmap/filter/cell_filter.hpp"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>
#include <utility>

namespace combmap::filter {
namespace {

template <class ClassRow, class StateRow>
BeliefSummary SummaryOf(const ClassRow& class_sums, const StateRow& states) {
  BeliefSummary summary;
  int best = 0;
  for (int k = 1; k < kNumObservationClasses; ++k)
    if (class_sums(k) > class_sums(best)) best = k;
  summary.predicted_class = static_cast<ObservationClass>(best);
  summary.confidence = class_sums(best);
  float entropy = 0;
  for (Eigen::Index i = 0; i < states.size(); ++i) {
    const float p = states(i);
    if (p > 0) entropy -= p * std::log(p);
  }
  summary.entropy_nats = entropy;
  return summary;
}

void CheckDays(int days) {
  if (days < 0) throw std::invalid_argument(fmt::format("cannot predict {} days: days must be >= 0", days));
}

}  // namespace

CellFilter::CellFilter(FilterModel model) : model_(std::move(model)) {}

CellFilter::CellFilter(const FilterOptions& options) : model_(options) {}

void CellFilter::CheckSize(const Eigen::VectorXf& v, const char* what) const {
  if (v.size() != num_states())
    throw std::invalid_argument(
        fmt::format("{} has {} entries, the filter has {} states", what, v.size(), num_states()));
}

Belief CellFilter::InitialBelief(double time_days) const {
  return Belief{model_.InitialBelief(), time_days};
}

void CellFilter::Predict(Belief& belief, int days) const {
  CheckDays(days);
  CheckSize(belief.state_probabilities, "belief");
  // b'_j = sum_i b_i T(i, j), i.e. b' = T^T b.
  const auto tt = model_.transition_sparse().transpose();
  Eigen::VectorXf next(num_states());
  for (int d = 0; d < days; ++d) {
    next.noalias() = tt * belief.state_probabilities;
    belief.state_probabilities = next;  // 46 floats; a swap trips GCC 12's -Wuse-after-free
  }
  belief.last_predicted_days += days;
}

Belief CellFilter::Forecast(const Belief& belief, int days) const {
  Belief ahead = belief;
  Predict(ahead, days);
  return ahead;
}

UpdateResult CellFilter::Update(Belief& belief, const Eigen::VectorXf& likelihood) const {
  CheckSize(belief.state_probabilities, "belief");
  CheckSize(likelihood, "likelihood");
  Eigen::VectorXf posterior = likelihood.cwiseProduct(belief.state_probabilities);
  float total = posterior.sum();
  if (total > 0 && std::isfinite(total)) {
    belief.state_probabilities = posterior / total;
    return UpdateResult::kUpdated;
  }
  // Only reachable with zero noise and a confusion matrix with zeros: the belief ruled out
  // what was seen. Trust the observation rather than keep an impossible belief.
  posterior = likelihood.cwiseProduct(model_.InitialBelief());
  total = posterior.sum();
  if (total > 0 && std::isfinite(total)) {
    belief.state_probabilities = posterior / total;
    return UpdateResult::kRestarted;
  }
  return UpdateResult::kIgnored;
}

int CellFilter::PredictionDays(const Belief& belief, double time_days) {
  // Nearest whole day: the belief's clock then stays within half a day of the observations'. With
  // floor it lagged by half a day on average, and scans a little less than a day apart (0.96 d)
  // were taken as the same day, so a change seen at the next scan was weighed as if no time had passed.
  const double elapsed = time_days - belief.last_predicted_days;
  return elapsed < 0.5 ? 0 : static_cast<int>(std::floor(elapsed + 0.5));
}

UpdateResult CellFilter::Observe(Belief& belief, double time_days, const Eigen::VectorXf& likelihood) const {
  Predict(belief, PredictionDays(belief, time_days));
  return Update(belief, likelihood);
}

UpdateResult CellFilter::Observe(Belief& belief, double time_days, ObservationClass observed) const {
  return Observe(belief, time_days, model_.Likelihood(observed));
}

UpdateResult CellFilter::Observe(Belief& belief, double time_days,
                                 const std::array<float, kNumObservationClasses>& class_probabilities) const {
  return Observe(belief, time_days, model_.MeasurementLikelihood(class_probabilities));
}

BeliefMatrix CellFilter::Stack(const std::vector<Belief>& beliefs) const {
  BeliefMatrix matrix(static_cast<Eigen::Index>(beliefs.size()), num_states());
  for (std::size_t c = 0; c < beliefs.size(); ++c) {
    CheckSize(beliefs[c].state_probabilities, "belief");
    matrix.row(static_cast<Eigen::Index>(c)) = beliefs[c].state_probabilities.transpose();
  }
  return matrix;
}

void CellFilter::PredictBatch(BeliefMatrix& beliefs, int days) const {
  CheckDays(days);
  if (beliefs.cols() != num_states())
    throw std::invalid_argument(fmt::format("belief matrix has {} columns, the filter has {} states",
                                            beliefs.cols(), num_states()));
  BeliefMatrix next(beliefs.rows(), beliefs.cols());
  for (int d = 0; d < days; ++d) {
    next.noalias() = beliefs * model_.transition_sparse();
    beliefs.swap(next);
  }
}

void CellFilter::PredictBatch(std::vector<Belief>& beliefs, int days) const {
  BeliefMatrix matrix = Stack(beliefs);
  PredictBatch(matrix, days);
  for (std::size_t c = 0; c < beliefs.size(); ++c) {
    beliefs[c].state_probabilities = matrix.row(static_cast<Eigen::Index>(c)).transpose();
    beliefs[c].last_predicted_days += days;
  }
}

std::array<float, kNumObservationClasses> CellFilter::ClassProbabilities(const Belief& belief) const {
  CheckSize(belief.state_probabilities, "belief");
  std::array<float, kNumObservationClasses> sums{};
  Eigen::Map<Eigen::Matrix<float, kNumObservationClasses, 1>>(sums.data()) =
      model_.membership().transpose() * belief.state_probabilities;
  return sums;
}

BeliefSummary CellFilter::Summarize(const Belief& belief) const {
  const auto sums = ClassProbabilities(belief);
  return SummaryOf(Eigen::Map<const Eigen::Matrix<float, kNumObservationClasses, 1>>(sums.data()),
                   belief.state_probabilities);
}

std::vector<BeliefSummary> CellFilter::Summarize(const BeliefMatrix& beliefs) const {
  if (beliefs.cols() != num_states())
    throw std::invalid_argument(fmt::format("belief matrix has {} columns, the filter has {} states",
                                            beliefs.cols(), num_states()));
  const Eigen::MatrixXf class_sums = beliefs * model_.membership();
  std::vector<BeliefSummary> summaries;
  summaries.reserve(static_cast<std::size_t>(beliefs.rows()));
  for (Eigen::Index c = 0; c < beliefs.rows(); ++c)
    summaries.push_back(SummaryOf(class_sums.row(c), beliefs.row(c)));
  return summaries;
}

}  // namespace combmap::filter

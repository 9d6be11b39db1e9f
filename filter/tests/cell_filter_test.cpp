#include "combmap/filter/cell_filter.hpp"
#include "thesis_options.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <random>
#include <vector>

namespace combmap::filter {
namespace {

float MaxAbsDiff(const Eigen::VectorXf& a, const Eigen::VectorXf& b) { return (a - b).cwiseAbs().maxCoeff(); }

Eigen::VectorXf RandomBelief(int n, std::mt19937& rng) {
  std::uniform_real_distribution<float> u(0, 1);
  Eigen::VectorXf b(n);
  for (int i = 0; i < n; ++i) b(i) = u(rng);
  return b / b.sum();
}

}  // namespace

TEST_CASE("a cell seen as an egg on day 1 and never again is most likely larva on day 5 and capped brood on day 10") {
  const CellFilter filter{Thesis()};
  Belief b = filter.InitialBelief(1.0);
  CHECK(filter.Observe(b, 1.0, ObservationClass::kEgg) == UpdateResult::kUpdated);
  CHECK(filter.Summarize(b).predicted_class == ObservationClass::kEgg);

  const BeliefSummary day5 = filter.Summarize(filter.Forecast(b, 4));
  CHECK(day5.predicted_class == ObservationClass::kLarva);
  CHECK(day5.confidence > 0.5f);
  const BeliefSummary day10 = filter.Summarize(filter.Forecast(b, 9));
  CHECK(day10.predicted_class == ObservationClass::kCappedBrood);
  CHECK(day10.confidence > 0.5f);
  // Long after emergence the cell is empty again.
  CHECK(filter.Summarize(filter.Forecast(b, 30)).predicted_class == ObservationClass::kOther);
}

TEST_CASE("Forecast predicts N days ahead without changing the belief") {
  const CellFilter filter{Thesis()};
  Belief b = filter.InitialBelief(2.5);
  filter.Observe(b, 2.5, ObservationClass::kLarva);
  const Belief before = b;
  const Belief ahead = filter.Forecast(b, 5);
  CHECK(ahead.last_predicted_days == doctest::Approx(7.5));
  CHECK(b.last_predicted_days == before.last_predicted_days);
  CHECK(MaxAbsDiff(b.state_probabilities, before.state_probabilities) == 0.0f);
  Belief stepped = b;
  for (int d = 0; d < 5; ++d) filter.Predict(stepped, 1);
  CHECK(MaxAbsDiff(stepped.state_probabilities, ahead.state_probabilities) < 1e-6f);
  CHECK(ahead.state_probabilities.sum() == doctest::Approx(1.0).epsilon(1e-5));
  CHECK_THROWS_AS(filter.Forecast(b, -1), std::invalid_argument);
}

TEST_CASE("an update less than half a day after the last prediction does no prediction") {
  const CellFilter filter{Thesis()};
  Belief b = filter.InitialBelief(1.0);
  filter.Observe(b, 1.0, ObservationClass::kEgg);

  Belief expected = b;
  filter.Update(expected, filter.model().Likelihood(ObservationClass::kEgg));

  Belief observed = b;
  CHECK(CellFilter::PredictionDays(observed, 1.49) == 0);
  filter.Observe(observed, 1.49, ObservationClass::kEgg);
  CHECK(observed.last_predicted_days == doctest::Approx(1.0));
  CHECK(MaxAbsDiff(observed.state_probabilities, expected.state_probabilities) == 0.0f);

  // An observation from before the last prediction is an update only, too.
  CHECK(CellFilter::PredictionDays(b, 0.5) == 0);
}

TEST_CASE("an observation runs the elapsed time's nearest whole number of predictions") {
  const CellFilter filter{Thesis()};
  Belief b = filter.InitialBelief(1.0);
  filter.Observe(b, 1.0, ObservationClass::kEgg);

  Belief expected = filter.Forecast(b, 4);
  filter.Update(expected, filter.model().Likelihood(ObservationClass::kLarva));

  CHECK(CellFilter::PredictionDays(b, 4.9) == 4);
  CHECK(CellFilter::PredictionDays(b, 4.4) == 3);
  CHECK(CellFilter::PredictionDays(b, 1.96) == 1);  // a daily scan 23 hours later is the next day
  CHECK(CellFilter::PredictionDays(b, 1.5) == 1);   // half a day rounds up
  filter.Observe(b, 4.9, ObservationClass::kLarva);
  CHECK(b.last_predicted_days == doctest::Approx(5.0));  // advanced by whole days, to within half a day of 4.9
  CHECK(MaxAbsDiff(b.state_probabilities, expected.state_probabilities) < 1e-7f);
  // Scans 0.96 days apart: the belief's clock never falls behind by more than half a day.
  for (int scan = 1; scan <= 20; ++scan) {
    const double t = 4.9 + 0.96 * scan;
    filter.Observe(b, t, ObservationClass::kOther);
    CHECK(std::abs(b.last_predicted_days - t) <= 0.5 + 1e-9);
  }
}

TEST_CASE("one-hot and softmax measurements both work") {
  FilterOptions o = Thesis();
  SUBCASE("softmax with a one-hot vector equals one-hot") {
    o.measurement = "softmax";
    const CellFilter filter{o};
    for (int k = 0; k < kNumObservationClasses; ++k) {
      std::array<float, kNumObservationClasses> q{};
      q[k] = 1;
      Belief a = filter.InitialBelief(0), b = filter.InitialBelief(0);
      filter.Observe(a, 3.0, q);
      filter.Observe(b, 3.0, static_cast<ObservationClass>(k));
      CAPTURE(k);
      CHECK(MaxAbsDiff(a.state_probabilities, b.state_probabilities) < 1e-6f);
    }
  }
  SUBCASE("softmax weighs the classes; one_hot uses the argmax") {
    const std::array<float, kNumObservationClasses> q = {0.45f, 0.55f, 0, 0, 0, 0, 0};
    o.measurement = "softmax";
    const CellFilter soft{o};
    Belief s = soft.InitialBelief(0);
    soft.Observe(s, 0, q);
    const auto soft_classes = soft.ClassProbabilities(s);
    CHECK(soft_classes[0] > 0.3f);  // egg keeps much of the mass
    CHECK(soft_classes[1] > soft_classes[0]);

    o.measurement = "one_hot";
    const CellFilter hard{o};
    Belief h = hard.InitialBelief(0);
    hard.Observe(h, 0, q);
    const auto hard_classes = hard.ClassProbabilities(h);
    CHECK(hard_classes[1] > 0.7f);
    CHECK(hard_classes[0] < 0.1f);
    Belief by_class = hard.InitialBelief(0);
    hard.Observe(by_class, 0, ObservationClass::kLarva);
    CHECK(MaxAbsDiff(h.state_probabilities, by_class.state_probabilities) == 0.0f);
  }
}

TEST_CASE("update renormalises and guards against an all-zero posterior") {
  FilterOptions o = Thesis();
  o.sensor_noise = 0;
  o.deployment_noise = 0;  // identity confusion: likelihoods are exactly 0 off-class
  const CellFilter filter{o};
  Belief b = filter.InitialBelief(0);
  CHECK(filter.Update(b, filter.model().Likelihood(ObservationClass::kCappedBrood)) == UpdateResult::kUpdated);
  CHECK(b.state_probabilities.sum() == doctest::Approx(1.0));
  CHECK(filter.ClassProbabilities(b)[2] == doctest::Approx(1.0));

  // Capped brood cannot be an egg the same day: restart from the initial belief.
  CHECK(filter.Update(b, filter.model().Likelihood(ObservationClass::kEgg)) == UpdateResult::kRestarted);
  CHECK(filter.ClassProbabilities(b)[0] == doctest::Approx(1.0));
  CHECK(b.state_probabilities(0) == doctest::Approx(1.0 / 3));

  const Belief before = b;
  CHECK(filter.Update(b, Eigen::VectorXf::Zero(filter.num_states())) == UpdateResult::kIgnored);
  CHECK(MaxAbsDiff(b.state_probabilities, before.state_probabilities) == 0.0f);
  CHECK_THROWS_AS(filter.Update(b, Eigen::VectorXf::Ones(3)), std::invalid_argument);
}

TEST_CASE("batch predict equals per-cell predict") {
  FilterOptions o = Thesis();
  o.drone_larva_days = 6;  // not the defaults, so nothing depends on 46
  const CellFilter filter{o};
  std::mt19937 rng(7);
  std::vector<Belief> cells;
  for (int c = 0; c < 257; ++c) cells.push_back({RandomBelief(filter.num_states(), rng), 0.25 * c});

  for (int days : {1, 3}) {
    CAPTURE(days);
    std::vector<Belief> batch = cells;
    filter.PredictBatch(batch, days);
    BeliefMatrix matrix = filter.Stack(cells);
    const BeliefMatrix dense = matrix * filter.model().transition();  // the formula, one day
    filter.PredictBatch(matrix, days);
    for (std::size_t c = 0; c < cells.size(); ++c) {
      Belief single = cells[c];
      filter.Predict(single, days);
      CHECK(MaxAbsDiff(batch[c].state_probabilities, single.state_probabilities) < 1e-6f);
      CHECK(batch[c].last_predicted_days == doctest::Approx(single.last_predicted_days));
      CHECK(MaxAbsDiff(matrix.row(static_cast<Eigen::Index>(c)).transpose(), single.state_probabilities) < 1e-6f);
      if (days == 1)
        CHECK(MaxAbsDiff(dense.row(static_cast<Eigen::Index>(c)).transpose(), single.state_probabilities) < 1e-6f);
    }
    const std::vector<BeliefSummary> summaries = filter.Summarize(matrix);
    for (std::size_t c = 0; c < cells.size(); ++c) {
      const BeliefSummary one = filter.Summarize(batch[c]);
      CHECK(summaries[c].predicted_class == one.predicted_class);
      CHECK(summaries[c].confidence == doctest::Approx(one.confidence));
      CHECK(summaries[c].entropy_nats == doctest::Approx(one.entropy_nats));
    }
  }
  BeliefMatrix wrong(4, 5);
  CHECK_THROWS_AS(filter.PredictBatch(wrong, 1), std::invalid_argument);
}

TEST_CASE("summary: class of the largest per-class sum, that sum, entropy over states") {
  const CellFilter filter{Thesis()};
  const Belief initial = filter.InitialBelief(0);
  const BeliefSummary s = filter.Summarize(initial);
  CHECK(s.confidence == doctest::Approx(1.0 / 7));
  double entropy = 0;
  for (int i = 0; i < filter.num_states(); ++i) {
    const double p = initial.state_probabilities(i);
    entropy -= p * std::log(p);
  }
  CHECK(s.entropy_nats == doctest::Approx(entropy).epsilon(1e-5));

  Belief certain{Eigen::VectorXf::Zero(filter.num_states()), 0};
  certain.state_probabilities(filter.model().states().IndexOf("honey")) = 1;
  const BeliefSummary h = filter.Summarize(certain);
  CHECK(h.predicted_class == ObservationClass::kHoney);
  CHECK(h.confidence == doctest::Approx(1.0));
  CHECK(h.entropy_nats == doctest::Approx(0.0));

  // Mass spread over many states of one class beats a bigger single state of another.
  Belief spread{Eigen::VectorXf::Zero(filter.num_states()), 0};
  for (int d = 1; d <= 13; ++d) spread.state_probabilities(filter.model().states().IndexOf(Stage::kCapped, Caste::kWorker, d)) = 0.05f;
  spread.state_probabilities(filter.model().states().empty_index()) = 0.35f;
  CHECK(filter.Summarize(spread).predicted_class == ObservationClass::kCappedBrood);
  CHECK(filter.Summarize(spread).confidence == doctest::Approx(0.65));
}

}  // namespace combmap::filter

#include <doctest/doctest.h>
#include <fmt/format.h>

#include <random>
#include <string>

#include "combmap/filter/cell_filter.hpp"
#include "combmap/filter/filter_model.hpp"
#include "thesis_options.hpp"

namespace combmap::filter {
namespace {

FilterOptions Variable() {
  FilterOptions o;
  o.model = "variable";
  return o;
}

double Mass(const CellFilter& f, const Belief& b, std::initializer_list<const char*> names) {
  double m = 0;
  for (const char* n : names) {
    const int i = f.model().states().IndexOf(n);
    REQUIRE_MESSAGE(i >= 0, n);
    m += b.state_probabilities(i);
  }
  return m;
}

double CasteMass(const CellFilter& f, const Belief& b, Caste caste) {
  double m = 0;
  for (int i = 0; i < f.num_states(); ++i)
    if (f.model().states()[i].caste == caste) m += b.state_probabilities(i);
  return m;
}

float ClassProbability(const CellFilter& f, const Belief& b, ObservationClass c) {
  return f.ClassProbabilities(b)[static_cast<int>(c)];
}

// Egg on day 1, larva on days 4 and 9, then the prediction for day 10.
Belief EggThenLarvaOnDays4And9(const CellFilter& f) {
  Belief b = f.InitialBelief(1);
  f.Observe(b, 1, ObservationClass::kEgg);
  f.Observe(b, 4, ObservationClass::kLarva);
  f.Observe(b, 9, ObservationClass::kLarva);
  return f.Forecast(b, 1);
}

std::string RandomDurationsYaml(std::mt19937& rng) {
  std::uniform_real_distribution<double> mean(1, 30), spread(0, 3);
  std::bernoulli_distribution no_spread(0.2);
  std::string yaml;
  for (const char* caste : {"worker", "drone"}) {
    yaml += fmt::format("{}:\n", caste);
    for (const char* stage : {"egg", "larva", "capped"})
      yaml += fmt::format("  {}: {{mean_days: {:.3f}, spread_days: {:.3f}}}\n", stage, mean(rng),
                          no_spread(rng) ? 0.0 : spread(rng));
  }
  return yaml;
}

}  // namespace

TEST_CASE("a brood cell seen as egg, then larva on days 4 and 9: larva or capped on day 10 (variable), the nominal path (thesis)") {
  SUBCASE("variable model: a worker larva a day late is likely, so larva or capped brood") {
    const CellFilter f(Variable());
    const Belief day10 = EggThenLarvaOnDays4And9(f);
    const auto summary = f.Summarize(day10);
    CHECK((summary.predicted_class == ObservationClass::kLarva || summary.predicted_class == ObservationClass::kCappedBrood));
    CHECK(ClassProbability(f, day10, ObservationClass::kLarva) + ClassProbability(f, day10, ObservationClass::kCappedBrood) > 0.95);
    // Twenty workers per drone: a worker larva that stays a day longer explains day 9 best.
    CHECK(CasteMass(f, day10, Caste::kWorker) > CasteMass(f, day10, Caste::kDrone));
  }
  SUBCASE("thesis model: only states a nominal chain reaches from those observations") {
    const CellFilter f(Thesis());
    const Belief day10 = EggThenLarvaOnDays4And9(f);
    // Egg on day 1 was its day 1, 2 or 3. A worker larva lasts exactly 5 days, so on day 9 it was
    // capped (the larva seen was a misclassification) — worker_capped_2..4 on day 10 — or it is
    // a drone: drone_larva_7, drone_capped_1 or drone_capped_2.
    CHECK(Mass(f, day10, {"worker_capped_2", "worker_capped_3", "worker_capped_4", "drone_larva_7", "drone_capped_1",
                          "drone_capped_2"}) > 0.95);
    CHECK(Mass(f, day10, {"worker_larva_5"}) < 0.01);  // a worker larva on its 5th day on day 10 fits nothing seen
  }
}

TEST_CASE("a nectar cell unseen for 10 days is most likely honey (variable); the thesis keeps it nectar") {
  const CellFilter variable(Variable());
  Belief b = variable.InitialBelief(0);
  variable.Observe(b, 0, ObservationClass::kNectar);
  CHECK(variable.Summarize(variable.Forecast(b, 10)).predicted_class == ObservationClass::kHoney);

  const CellFilter thesis(Thesis());
  Belief t = thesis.InitialBelief(0);
  thesis.Observe(t, 0, ObservationClass::kNectar);
  CHECK(thesis.Summarize(thesis.Forecast(t, 10)).predicted_class == ObservationClass::kNectar);
}

TEST_CASE("a cell vacated during a day may be relaid in it: capped brood until emergence, an egg the next day, is an egg (variable)") {
  const CellFilter variable(Variable());
  Belief b = variable.InitialBelief(0);
  for (int day = 0; day <= 12; ++day) variable.Observe(b, day, ObservationClass::kCappedBrood);
  variable.Observe(b, 13, ObservationClass::kEgg);
  CHECK(variable.Summarize(b).predicted_class == ObservationClass::kEgg);
}

TEST_CASE("every row of the variable model sums to 1 for any durations file") {
  std::mt19937 rng(16);
  std::uniform_real_distribution<double> u(0, 1);
  for (int trial = 0; trial < 60; ++trial) {
    const std::string yaml = RandomDurationsYaml(rng);
    CAPTURE(yaml);
    const DevelopmentDurations d = ParseDevelopmentDurations(yaml, "random.yaml");
    FilterOptions o = Variable();
    o.laying_per_day = u(rng) / 3, o.pollen_storing_per_day = u(rng) / 3, o.nectar_storing_per_day = u(rng) / 3;
    o.nectar_eaten_per_day = u(rng) / 2, o.ripening_per_day = u(rng) / 2;
    o.pollen_eaten_per_day = u(rng), o.honey_uncapping_per_day = u(rng);
    o.p_egg = u(rng), o.p_larva = u(rng), o.p_capped = u(rng);
    o.worker_to_drone_ratio = trial % 7 == 0 ? 0 : 100 * u(rng);
    const StateList states = VariableStateList(d);
    const Eigen::MatrixXd t = BuildVariableTransitionMatrix(o, d, states);
    CHECK(t.minCoeff() >= 0);
    CHECK((t.rowwise().sum().array() - 1).abs().maxCoeff() < 1e-12);
    // The state list is derived: one state per day each stage's distribution allows.
    const std::size_t worker_larva_days = DurationProbabilities(d.worker.larva).size();
    CHECK(states.IndexOf(fmt::format("worker_larva_{}", worker_larva_days)) >= 0);
    CHECK(states.IndexOf(fmt::format("worker_larva_{}", worker_larva_days + 1)) == -1);
    const Eigen::VectorXd w = VariableStateWeights(o, d, states);
    CHECK(w.minCoeff() >= 0);
  }
}

TEST_CASE("without spread the variable chain keeps each stage exactly its mean days") {
  DevelopmentDurations d;
  for (CasteDurations* c : {&d.worker, &d.drone})
    for (StageDuration* s : {&c->egg, &c->larva, &c->capped}) s->spread_days = 0;
  FilterOptions o = Variable();
  o.p_egg = o.p_larva = o.p_capped = 0;
  const StateList states = VariableStateList(d);
  CHECK(states.size() == 2 * 3 + 5 + 7 + 13 + 14 + 4);
  const Eigen::MatrixXd t = BuildVariableTransitionMatrix(o, d, states);
  Eigen::RowVectorXd b = Eigen::RowVectorXd::Zero(states.size());
  b(states.IndexOf("worker_egg_1")) = 1;
  for (int day = 0; day < 3; ++day) b = b * t;
  CHECK(b(states.IndexOf("worker_larva_1")) == doctest::Approx(1));
  for (int day = 0; day < 5; ++day) b = b * t;
  CHECK(b(states.IndexOf("worker_capped_1")) == doctest::Approx(1));
  for (int day = 0; day < 13; ++day) b = b * t;
  // Emerged: empty, or relaid or refilled in the half day left on average.
  const double refilled = 0.5 * (o.laying_per_day + o.pollen_storing_per_day + o.nectar_storing_per_day);
  CHECK(b(states.empty_index()) == doctest::Approx(1 - refilled));
  CHECK(b(states.IndexOf("worker_egg_1")) + b(states.IndexOf("drone_egg_1")) == doctest::Approx(0.5 * o.laying_per_day));
}

TEST_CASE("the variable model's state list, transitions and initial belief") {
  const FilterModel model(Variable());
  const StateList& s = model.states();
  CHECK(s[0].name == "worker_egg_1");
  CHECK(s[s.size() - 1].name == "empty");
  CHECK(s.IndexOf(Stage::kEgg, Caste::kDrone, 1) == s.IndexOf("drone_egg_1"));
  // A stage can last a day more or less than its mean.
  CHECK(s.IndexOf("worker_larva_6") >= 0);
  CHECK(s.IndexOf("worker_capped_14") >= 0);
  const Eigen::MatrixXf& t = model.transition();
  const int larva5 = s.IndexOf("worker_larva_5"), larva4 = s.IndexOf("worker_larva_4");
  CHECK(t(larva4, s.IndexOf("worker_capped_1")) > 0.01);  // capped a day early
  CHECK(t(larva5, s.IndexOf("worker_larva_6")) > 0.1);    // or a day late
  CHECK(t(larva5, s.IndexOf("worker_capped_1")) > 0.5);   // usually on time
  // Nectar ripens into honey; cells are reused for brood by caste share.
  const int empty = s.empty_index();
  CHECK(t(s.IndexOf("nectar"), s.IndexOf("honey")) == doctest::Approx(model.options().ripening_per_day));
  CHECK(t(empty, s.IndexOf("worker_egg_1")) == doctest::Approx(model.options().laying_per_day * 20 / 21));
  CHECK(t(empty, s.IndexOf("drone_egg_1")) == doctest::Approx(model.options().laying_per_day / 21));
  // A cell emptied during the day may be relaid in the half day left on average.
  const int pollen = s.IndexOf("pollen");
  CHECK(t(pollen, s.IndexOf("worker_egg_1")) ==
        doctest::Approx(model.options().pollen_eaten_per_day * 0.5 * model.options().laying_per_day * 20 / 21));
  CHECK((t.rowwise().sum().array() - 1).abs().maxCoeff() < 1e-5);

  const Eigen::VectorXf& b0 = model.InitialBelief();
  CHECK(b0.sum() == doctest::Approx(1));
  const Eigen::VectorXf per_class = model.membership().transpose() * b0;
  for (int k = 0; k < kNumObservationClasses; ++k) CHECK(per_class(k) == doctest::Approx(1.0 / 7));
  CHECK(b0(s.IndexOf("worker_larva_1")) == doctest::Approx(20 * b0(s.IndexOf("drone_larva_1"))));
  CHECK(b0(s.IndexOf("worker_larva_6")) < b0(s.IndexOf("worker_larva_5")));  // few larvae reach day 6
}

TEST_CASE("a durations_path is read by the model; a bad one is refused naming the file") {
  FilterOptions o = Variable();
  o.durations_path = "../config/filter_durations.yaml";
  CHECK(FilterModel(o).num_states() == FilterModel(Variable()).num_states());
  o.durations_path = "/nonexistent/durations.yaml";
  CHECK_THROWS_WITH(FilterModel{o}, doctest::Contains("/nonexistent/durations.yaml"));
}

TEST_CASE("model is thesis or variable") {
  FilterOptions o;
  o.model = "markov";
  std::string error;
  CHECK_FALSE(ValidateOptions(o, &error));
  CHECK(error.find("model") != std::string::npos);
}

}  // namespace combmap::filter

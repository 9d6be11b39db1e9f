// Classification metrics on hand-made confusion matrices with answers worked out by hand.
#include "combmap/eval/classification_metrics.hpp"

#include <doctest/doctest.h>

using combmap::ObservationClass;
using combmap::eval::ClassConfusion;

TEST_CASE("macro precision and recall of a hand-made two-class case") {
  // 3 eggs: 2 right, 1 seen as larva; 1 larva: right. Larva precision 1/2, egg precision 2/2.
  ClassConfusion c = ClassConfusion::Zero();
  combmap::eval::AddPrediction(c, ObservationClass::kEgg, ObservationClass::kEgg);
  combmap::eval::AddPrediction(c, ObservationClass::kEgg, ObservationClass::kEgg);
  combmap::eval::AddPrediction(c, ObservationClass::kEgg, ObservationClass::kLarva);
  combmap::eval::AddPrediction(c, ObservationClass::kLarva, ObservationClass::kLarva);
  const auto s = combmap::eval::Score(c);
  CHECK(s.total == 4);
  CHECK(s.recall[0] == doctest::Approx(200.0 / 3));
  CHECK(s.recall[1] == doctest::Approx(100.0));
  CHECK(s.precision[0] == doctest::Approx(100.0));
  CHECK(s.precision[1] == doctest::Approx(50.0));
  // Only egg and larva occur in the truth: the macro means run over those two.
  CHECK(s.macro_recall == doctest::Approx((200.0 / 3 + 100.0) / 2));
  CHECK(s.macro_precision == doctest::Approx(75.0));
  CHECK(s.accuracy == doctest::Approx(75.0));
  CHECK_FALSE(s.present[2]);
}

TEST_CASE("a present class never predicted has precision 0; a predicted class absent from the truth is not averaged") {
  ClassConfusion c = ClassConfusion::Zero();
  c(0, 6) = 4;  // 4 eggs, all predicted as other
  c(6, 6) = 4;  // 4 other, right
  c(6, 3) = 2;  // 2 other predicted as pollen, which is absent from the truth
  const auto s = combmap::eval::Score(c);
  CHECK(s.precision[0] == 0.0);
  CHECK(s.recall[0] == 0.0);
  CHECK(s.precision[6] == doctest::Approx(50.0));
  CHECK(s.recall[6] == doctest::Approx(400.0 / 6));  // 4 of its 6
  CHECK(s.macro_precision == doctest::Approx(25.0));
  CHECK(s.macro_recall == doctest::Approx(200.0 / 6));
  CHECK(combmap::eval::Score(ClassConfusion::Zero()).macro_recall == 0.0);
}

TEST_CASE("a perfect diagonal gives 100 and uniform noise flips the expected share") {
  ClassConfusion c = ClassConfusion::Identity() * 10;
  const auto s = combmap::eval::Score(c);
  CHECK(s.macro_precision == doctest::Approx(100.0));
  CHECK(s.macro_recall == doctest::Approx(100.0));

  std::mt19937_64 rng(7);
  CHECK(combmap::eval::WithUniformNoise(ObservationClass::kHoney, 0.0, rng) == ObservationClass::kHoney);
  // p = 0.7: a prediction changes with probability 0.7 * 6/7 = 0.6.
  int changed = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) changed += combmap::eval::WithUniformNoise(ObservationClass::kHoney, 0.7, rng) != ObservationClass::kHoney;
  CHECK(static_cast<double>(changed) / n == doctest::Approx(0.6).epsilon(0.03));
}

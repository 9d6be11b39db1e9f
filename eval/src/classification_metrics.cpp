#include "combmap/eval/classification_metrics.hpp"

namespace combmap::eval {

ClassificationScores Score(const ClassConfusion& counts) {
  ClassificationScores s;
  s.total = counts.sum();
  if (s.total <= 0) return s;
  int present = 0;
  for (int k = 0; k < kNumObservationClasses; ++k) {
    const double tp = counts(k, k), truth = counts.row(k).sum(), predicted = counts.col(k).sum();
    s.present[k] = truth > 0;
    s.recall[k] = truth > 0 ? 100.0 * tp / truth : 0.0;
    s.precision[k] = predicted > 0 ? 100.0 * tp / predicted : 0.0;
    if (s.present[k]) {
      ++present;
      s.macro_precision += s.precision[k];
      s.macro_recall += s.recall[k];
    }
  }
  s.macro_precision /= present;
  s.macro_recall /= present;
  s.accuracy = 100.0 * counts.trace() / s.total;
  return s;
}

ObservationClass WithUniformNoise(ObservationClass predicted, double p, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  if (u(rng) >= p) return predicted;
  std::uniform_int_distribution<int> k(0, kNumObservationClasses - 1);
  return static_cast<ObservationClass>(k(rng));
}

}  // namespace combmap::eval

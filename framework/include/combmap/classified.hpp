#pragma once
// Whether a detection's ClassProbabilities are a classification: a softmax is never all zero, so
// all zeros stand for "not classified in this view" (classify.xresnet with views: central
// classifies each cell in the central window of a tile only; review's observation log already
// writes zeros for a run without a classifier). The map fuses only classified views.

#include <algorithm>

#include "combmap/cell_observation.hpp"

namespace combmap {

inline bool IsClassified(const ClassProbabilities& p) {
  return std::any_of(p.begin(), p.end(), [](float v) { return v > 0; });
}

}  // namespace combmap

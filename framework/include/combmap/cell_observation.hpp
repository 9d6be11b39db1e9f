#pragma once
// What the describe and classify stages add to each detection of a tile: its 64-d visual
// descriptor (docs/method.md §4.3) and the classifier's softmax (docs/method.md §4.6).

#include <array>
#include <opencv2/core.hpp>
#include <vector>

#include "combmap/detection.hpp"
#include "combmap/message_key.hpp"
#include "combmap/observation_class.hpp"

namespace combmap {

inline constexpr int kDescriptorSize = 64;
using Descriptor = std::array<float, kDescriptorSize>;  // L2-normalised
using ClassProbabilities = std::array<float, kNumObservationClasses>;

// Cosine distance 1 - a.b of two L2-normalised descriptors, in [0, 2].
float CosineDistance(const Descriptor& a, const Descriptor& b);

// One descriptor per detection of a tile, in the order of that tile's Detections (describe
// stage, docs/method.md §4.3). The map stage joins it with the detections by key.
struct CellDescriptors {
  MessageKey key;
  std::vector<Descriptor> descriptors;
};

// The classifier's softmax per detection of a tile, in the order of that tile's Detections
// (classify stage, docs/method.md §4.6).
struct CellClasses {
  MessageKey key;
  std::vector<ClassProbabilities> probabilities;
};

}  // namespace combmap

#pragma once
// Which of a simulated tile's cells a detector is asked to find (issue 14: a capped cell is a
// cell). The simulator marks every cell whose centre is in view, open or capped, with its
// content; its visibility is that of its opening or capping (fully visible, partially occluded,
// hidden by a bee). CellVisibility::kCapped is no longer set: whether a cell is capped is its
// content.

#include "combmap/ground_truth.hpp"

namespace combmap {

// Closed with wax: capped brood (worker or drone) or honey.
constexpr bool IsCapped(TrueCellContent c) {
  return c == TrueCellContent::kWorkerCapped || c == TrueCellContent::kDroneCapped || c == TrueCellContent::kHoney;
}
inline bool IsCapped(const CellTruth& c) { return IsCapped(c.content); }
// Seen at least in part (what a detector of every cell can find).
inline bool InView(const CellTruth& c) { return c.visibility != CellVisibility::kHiddenByBee; }
// Seen at least in part and open (what the thesis's open-cell detectors find).
inline bool OpenInView(const CellTruth& c) { return InView(c) && !IsCapped(c); }

}  // namespace combmap

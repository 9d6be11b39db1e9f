#pragma once
// One image from a burst: the frames a gantry takes at one stop (the Scanning Bee recordings take
// a series about 1.07 s apart) while bees walk over a comb that does not change. The gantry
// sources take the first frame, the sharpest one, or a per-pixel median, which shows the comb
// wherever bees covered a pixel in fewer than half of the frames (docs/recordings.md, "Bursts").
//
//   const FusedBurst fused = combmap::imaging::FuseBurst(frames, BurstFusion::kMedian);

#include <optional>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

namespace combmap::imaging {

enum class BurstFusion { kFirst, kSharpest, kMedian };
// "first", "sharpest" or "median"; nullopt for any other name.
std::optional<BurstFusion> ParseBurstFusion(std::string_view name);
const char* ToString(BurstFusion fusion);

// Focus measure: the variance of the 3 x 3 Laplacian. Comb walls are sharp edges; bees are hairy,
// above the focal plane and soft, so among frames of one stop the frame that shows the most
// comb and the least motion blur scores highest.
double Sharpness(const cv::Mat& gray);

struct FusedBurst {
  cv::Mat image;
  int frame = 0;  // the frame taken (first, sharpest); -1 for a median of all of them
};

// Frames: CV_8UC1, all of one size; std::invalid_argument naming the frame otherwise. Ties of
// sharpness go to the earlier frame.
FusedBurst FuseBurst(const std::vector<cv::Mat>& frames, BurstFusion fusion);

// The per-pixel median; for an even number of frames the mean of the two middle values, rounded.
cv::Mat MedianOfFrames(const std::vector<cv::Mat>& frames);

// Where the fused image still shows what hid the comb, from each frame's occluder mask (CV_8UC1,
// non-zero where e.g. a bee covers the pixel): the taken frame's mask, or for a median the pixels
// covered in more than (n - 1) / 2 of the n frames (there the comb is not the majority).
cv::Mat FusedOcclusion(const std::vector<cv::Mat>& masks, const FusedBurst& fused);

}  // namespace combmap::imaging

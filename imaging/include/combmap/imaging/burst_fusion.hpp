#pragma once
// One image from a burst: the frames a gantry takes at one stop (the Scanning Bee recordings take
// a series about 1.07 s apart) while bees walk over a comb that does not change. The gantry
// sources take the first frame, the sharpest one, a per-pixel median, which shows the comb
// wherever bees covered a pixel in fewer than half of the frames, or the frames' consensus, which
// shows it wherever the frames that saw the comb outnumber every group of frames that agree on
// something else (docs/recordings.md, "Bursts").
//
//   const FusedBurst fused = combmap::imaging::FuseBurst(frames, BurstFusion::kMedian);

#include <optional>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

namespace combmap::imaging {

enum class BurstFusion { kFirst, kSharpest, kMedian, kConsensus };
// "first", "sharpest", "median" or "consensus"; nullopt for any other name.
std::optional<BurstFusion> ParseBurstFusion(std::string_view name);
const char* ToString(BurstFusion fusion);

// Focus measure: the variance of the 3 x 3 Laplacian. Comb walls are sharp edges; bees are hairy,
// above the focal plane and soft, so among frames of one stop the frame that shows the most
// comb and the least motion blur scores highest.
double Sharpness(const cv::Mat& gray);

struct FusedBurst {
  cv::Mat image;
  int frame = 0;  // the frame taken (first, sharpest); -1 for a per-pixel fusion (median, consensus)
  cv::Mat source_frame;  // consensus: per pixel (CV_8UC1), the frame its agreeing group formed around
};

// Frames: CV_8UC1, all of one size; std::invalid_argument naming the frame otherwise. Ties of
// sharpness go to the earlier frame.
FusedBurst FuseBurst(const std::vector<cv::Mat>& frames, BurstFusion fusion);

// The per-pixel median; for an even number of frames the mean of the two middle values, rounded.
cv::Mat MedianOfFrames(const std::vector<cv::Mat>& frames);

// The frames' consensus. A bee that walks over a pixel shows a different part of itself in each
// frame it covers, while the frames that see the comb there agree with each other (up to sensor
// noise), so at every pixel the largest group of frames that agree on the neighbourhood is the
// comb even where bees covered it in most frames, which is where the median mixes bee parts into
// ghosts. Two frames agree at a pixel when the mean absolute difference of their 7 x 7
// neighbourhoods is at most the tolerance: 4 grey levels plus twice the noise floor (the median
// of that difference between frames 0 and 1 over the image, so independent sensor noise in real
// frames does not split the comb's group). Each pixel takes the mean of the largest group (ties:
// the one closest to the others); `source_frame` gets the frame it formed around. A bee that
// rests through the whole burst is its own largest group, as for every fusion.
cv::Mat ConsensusOfFrames(const std::vector<cv::Mat>& frames, cv::Mat* source_frame = nullptr);

// Where the fused image still shows what hid the comb, from each frame's occluder mask (CV_8UC1,
// non-zero where e.g. a bee covers the pixel): the taken frame's mask, for a median the pixels
// covered in more than (n - 1) / 2 of the n frames (there the comb is not the majority), for the
// consensus the mask of the frame each pixel's group formed around.
cv::Mat FusedOcclusion(const std::vector<cv::Mat>& masks, const FusedBurst& fused);

}  // namespace combmap::imaging

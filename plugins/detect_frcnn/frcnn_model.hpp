#pragma once
// torchvision's Faster R-CNN (ResNet-FPN) at inference, as two ONNX graphs run by OpenCV DNN and
// the rest in C++ (docs/method.md §4.1). training/frcnn/export.py writes the graphs and the settings
// YAML this reads:
//   (a) <name>_backbone.onnx: normalised, padded image [1, 3, H, W] -> feature_{0,1,2,3,pool},
//       objectness_{...} [1, A, h, w] and deltas_{...} [1, 4A, h, w] per FPN level;
//   (b) <name>_box_head.onnx: RoI features [N, C, 7, 7] -> class_logits [N, K], box_regression
//       [N, 4K].
// Between and around them, the steps of torchvision 0.14's GeneralizedRCNN.eval(), in its order
// and float32 arithmetic: resize (bilinear, align_corners=False = cv::resize INTER_LINEAR on a
// float image; training resizes with the same call), normalise, zero-pad to a multiple of 32,
// anchors, proposal decoding (weights 1,1,1,1), clipping, small-box removal, per-level top-k,
// per-level NMS, post-NMS top-k, MultiScaleRoIAlign (k0 = 4, canonical 224, aligned = False),
// box decoding (10,10,5,5), softmax, score threshold, per-class NMS, detections per image, and
// rescaling to the input image.

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "combmap/options.hpp"

namespace combmap::detect_frcnn {

// The sidecar YAML (keys as export.py writes them; torchvision's names), loaded as every model's
// sidecar is (combmap/model_sidecar.hpp: `format:` first, every key required).
struct FrcnnSettings {
  std::string format = "combmap-frcnn-1";
  std::string backbone_onnx;
  std::string box_head_onnx;
  int num_classes = 3;
  int fpn_channels = 256;
  int size_divisible = 32;
  int roi_output_size = 7;
  int roi_sampling_ratio = 2;
  int min_size = 800;
  int max_size = 1333;
  std::vector<double> image_mean{0.485, 0.456, 0.406};
  std::vector<double> image_std{0.229, 0.224, 0.225};
  std::vector<int> anchor_sizes{32, 64, 128, 256, 512};
  std::vector<double> aspect_ratios{0.5, 1.0, 2.0};
  int rpn_pre_nms_top_n = 1000;
  int rpn_post_nms_top_n = 1000;
  double rpn_nms_thresh = 0.7;
  double rpn_score_thresh = 0.0;
  double box_score_thresh = 0.05;
  double box_nms_thresh = 0.5;
  int box_detections_per_img = 1000;
  template <class V> void VisitParams(V&& v) {
    v("format", format, Param().OneOf({"combmap-frcnn-1"}).Doc("settings format written by training/frcnn/export.py"));
    v("backbone_onnx", backbone_onnx, Param().Doc("graph (a): backbone + FPN + RPN head, relative to this file"));
    v("box_head_onnx", box_head_onnx, Param().Doc("graph (b): box head + predictor, relative to this file"));
    v("num_classes", num_classes, Param().Min(2).Max(1000).Doc("classes including background"));
    v("fpn_channels", fpn_channels, Param().Min(1).Max(4096).Doc("channels of every FPN map"));
    v("size_divisible", size_divisible, Param().Min(32).Max(32).Doc("padding multiple (the graph upsamples by exactly 2)"));
    v("roi_output_size", roi_output_size, Param().Min(1).Max(64).Doc("RoIAlign output side"));
    v("roi_sampling_ratio", roi_sampling_ratio, Param().Min(1).Max(16).Doc("RoIAlign samples per bin side"));
    v("min_size", min_size, Param().Unit("px").Min(1).Max(10000).Doc("short side after resize (torchvision min_size)"));
    v("max_size", max_size, Param().Unit("px").Min(1).Max(10000).Doc("long side bound after resize (torchvision max_size)"));
    v("image_mean", image_mean, Param().Size(3).Min(-10).Max(10).Doc("per-channel mean of [0, 1] pixels"));
    v("image_std", image_std, Param().Size(3).Above(0).Max(10).Doc("per-channel std of [0, 1] pixels"));
    v("anchor_sizes", anchor_sizes, Param().Size(5).Min(1).Max(4096).Doc("anchor size per FPN level P2..P6, px"));
    v("aspect_ratios", aspect_ratios, Param().Above(0).Max(100).Doc("anchor aspect ratios (h/w), the same on every level"));
    v("rpn_pre_nms_top_n", rpn_pre_nms_top_n, Param().Min(1).Max(1000000).Doc("proposals per level before NMS"));
    v("rpn_post_nms_top_n", rpn_post_nms_top_n, Param().Min(1).Max(1000000).Doc("proposals kept after NMS"));
    v("rpn_nms_thresh", rpn_nms_thresh, Param().Min(0).Max(1).Doc("RPN NMS IoU"));
    v("rpn_score_thresh", rpn_score_thresh, Param().Min(0).Max(1).Doc("least proposal probability"));
    v("box_score_thresh", box_score_thresh, Param().Min(0).Max(1).Doc("detections must score above this"));
    v("box_nms_thresh", box_nms_thresh, Param().Min(0).Max(1).Doc("per-class NMS IoU"));
    v("box_detections_per_img", box_detections_per_img, Param().Min(1).Max(1000000).Doc("most detections per image"));
  }
  bool IsValid(std::string* error) const;
};

// Reads and validates a settings file; errors name the file, the line and the key.
FrcnnSettings LoadFrcnnSettings(const std::filesystem::path& file);

struct BoxF {
  float x1 = 0, y1 = 0, x2 = 0, y2 = 0;
};

// One torchvision output row: box in input-image pixels, label 1..K-1, score.
struct RawDetection {
  BoxF box;
  int label = 0;
  float score = 0;
};

// The steps between the graphs, exposed for tests.
// torchvision's resized size (scale in float32, then floor).
cv::Size ResizedSize(cv::Size image, int min_size, int max_size);
// AnchorGenerator for one level: (y, x, anchor) order, as torchvision concatenates them.
std::vector<BoxF> LevelAnchors(int size, const std::vector<double>& aspect_ratios, int feature_h, int feature_w,
                               int stride_h, int stride_w);
// torchvision.ops.roi_align (aligned=False) of one level's [1, C, H, W] map into `out`
// ([N, C, S, S] contiguous), for the RoIs at `rows` of `boxes`.
void RoiAlign(const cv::Mat& feature, const std::vector<BoxF>& boxes, const std::vector<int>& rows, float spatial_scale,
              int output_size, int sampling_ratio, float* out);

// The model; thread-safe (each concurrent call takes a pair of networks from a pool).
class FasterRcnn {
 public:
  // Throws std::runtime_error naming the file when the settings or a graph cannot be read, or
  // a graph's outputs do not fit the settings.
  explicit FasterRcnn(const std::filesystem::path& settings_file);
  ~FasterRcnn();
  const FrcnnSettings& settings() const { return settings_; }
  // An 8-bit grey (replicated to the 3 input channels) or 8-bit BGR image. With
  // `torchvision_resize` the image is first resized to min_size/max_size as torchvision does
  // (whatever its scale); without, it is taken as it is (already at the model's working scale).
  std::vector<RawDetection> Detect(const cv::Mat& image, bool torchvision_resize = true) const;

 private:
  class NetPool;
  FrcnnSettings settings_;
  std::unique_ptr<NetPool> nets_;
};

}  // namespace combmap::detect_frcnn

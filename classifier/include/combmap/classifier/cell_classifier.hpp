#pragma once
// The cell content classifier (docs/method.md §4.6) without a pipeline: an ONNX net run through OpenCV
// DNN, with the description that came with it (a YAML sidecar written by
// training/classifier/train.py next to the .onnx: input size, normalisation, class order).
// Used by the classify.xresnet stage (plugins/classify), `combmap eval classification` and the benchmark, so that
// all three crop, normalise and batch the same way.
//
//   combmap::classifier::CellClassifier net("models/cell_classifier.onnx");   // reads .yaml beside it
//   std::vector<cv::Mat> crops = net.CropDetections(tile.image, detections, tile.scale_mm_per_px, 10.6);
//   std::vector<combmap::ClassProbabilities> p = net.Classify(crops, /*batch_size=*/64);

#include <filesystem>
#include <memory>

#include "combmap/onnx_net_pool.hpp"
#include <string>
#include <vector>

#include <opencv2/dnn.hpp>

#include "combmap/cell_observation.hpp"
#include "combmap/detection.hpp"
#include "combmap/model_sidecar.hpp"

namespace combmap::classifier {

// What the sidecar says about the net (combmap/model_sidecar.hpp: every key required).
struct ModelCard {
  std::string format = "combmap_cell_classifier_v1";
  int input_size_px = 128;
  double crop_mm = 10.6;  // crop side the net was trained on (informational; the stage's param decides)
  double mean = 0;        // pixel v in [0, 255] enters the net as (v / 255 - mean) / std
  double std = 1;
  std::vector<std::string> classes;  // must be kObservationClassNames, in that order
  std::string output = "probabilities";
  template <class V>
  void VisitParams(V&& v) {
    v("format", format, Param().OneOf({"combmap_cell_classifier_v1"}).Doc("sidecar schema and version"));
    v("input_size_px", input_size_px, Param().Unit("px").Min(8).Max(1024).Doc("side of the square grey crop the net takes"));
    v("crop_mm", crop_mm, Param().Unit("mm").Above(0).Max(100).Doc("crop side the net was trained on"));
    v("mean", mean, Param().Min(-1e6).Max(1e6).Doc("pixel v in [0, 255] enters the net as (v / 255 - mean) / std"));
    v("std", std, Param().Above(0).Max(1e6).Doc("see mean"));
    v("classes", classes, Param().Doc("the net's output order: the observation classes, in order"));
    v("output", output, Param().OneOf({"probabilities"}).Doc("what the net gives per crop (a softmax)"));
  }
  bool IsValid(std::string* error) const;  // classes are kObservationClassNames, in order
};

// Reads and validates the sidecar; std::runtime_error naming the file and the key.
ModelCard ReadModelCard(const std::filesystem::path& yaml_path);

class CellClassifier {
 public:
  // Loads the net and its sidecar, then runs one dummy batch to check that the net takes
  // [N, 1, size, size] and returns [N, 7]; std::runtime_error naming the file otherwise.
  explicit CellClassifier(const std::filesystem::path& onnx_path);

  const ModelCard& card() const { return card_; }
  const std::filesystem::path& path() const { return path_; }

  // One crop per detection: the square of crop_mm around its centre (black outside the image),
  // resized to the net's input size as the dataset export does (imaging::CropSquare).
  std::vector<cv::Mat> CropDetections(const cv::Mat& image, const std::vector<Detection>& detections,
                                      double scale_mm_per_px, double crop_mm) const;

  // Softmax per crop (CV_8UC1, input_size_px square), in order, batch_size crops per forward.
  // Thread-safe: concurrent calls each borrow a network of their own.
  std::vector<ClassProbabilities> Classify(const std::vector<cv::Mat>& crops, int batch_size) const;

 private:
  std::vector<ClassProbabilities> Forward(cv::dnn::Net& net, const std::vector<cv::Mat>& crops, std::size_t begin,
                                          std::size_t end) const;

  std::filesystem::path path_;
  ModelCard card_;
  std::unique_ptr<OnnxNetPool> nets_;  // one network per concurrent caller
};

}  // namespace combmap::classifier

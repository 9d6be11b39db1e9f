#pragma once
// classify.xresnet — the content of every detected cell (docs/method.md §4.6): a square of crop_mm
// around each detection, resized to the net's input (128 x 128), classified by the XResNet-18
// (models/cell_classifier.onnx, trained by training/classifier/) through OpenCV DNN, in batches
// per tile. Output: the softmax over the seven observation classes per detection, in the
// detections' order. The normalisation and class order come from the model's sidecar YAML.
//
//   - id: classify
//     stage: classify.xresnet
//     inputs: {tile: gantry/tile, detections: detect/detections}
//     params: {model: cell_classifier.onnx, crop_mm: 10.6, batch_size: 50}

#include <string>

#include "combmap/classifier/cell_classifier.hpp"
#include "combmap/stage.hpp"
#include "combmap/tile.hpp"

namespace combmap::classify {

struct XResNetOptions {
  std::string model = "cell_classifier.onnx";
  double crop_mm = 10.6;  // the dataset export's classification_crop_mm: ~2 cell diameters
  // 64 hits a slow path of OpenCV 4.6 DNN with this net (1.6x the time of 50 or 100 per crop).
  int batch_size = 50;
  template <class V>
  void VisitParams(V&& v) {
    v("model", model,
      Param().Doc("ONNX classifier with its .yaml sidecar; relative: pipeline dir, $COMBMAP_MODEL_PATH, models/"));
    v("crop_mm", crop_mm, Param().Unit("mm").Min(1).Max(100).Doc("side of the square cropped around each cell centre"));
    v("batch_size", batch_size, Param().Min(1).Max(4096).Doc("crops per forward pass of the net"));
  }
};

class XResNetClassifier final : public Stage {
 public:
  using Options = XResNetOptions;
  static constexpr Input<Tile> kTile{"tile", "the tile the detections were found in"};
  static constexpr Input<Detections> kDetections{"detections", "cells to classify"};
  static constexpr Output<CellClasses> kClasses{"classes", "softmax over the 7 observation classes per detection"};
  static StageInfo Info();

  XResNetClassifier(const Options& options, const StageContext& context);
  void Process(const Inputs& in, Outputs& out) override;

 private:
  Options options_;
  classifier::CellClassifier classifier_;
};

}  // namespace combmap::classify

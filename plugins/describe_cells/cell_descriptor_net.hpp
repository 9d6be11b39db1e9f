#pragma once
// The cell descriptor net of docs/method.md §4.3 (training/descriptor/, models/cell_descriptor.md) run
// through OpenCV DNN, usable without a pipeline (combmap eval registration, benchmarks). A model
// is an ONNX file with a sidecar YAML of the same stem giving its input contract
// (combmap/model_sidecar.hpp: every key required):
//
//   format: combmap_cell_descriptor_v1
//   input_size_px: 64  # square grey crop, resized with INTER_AREA
//   crop_mm: 15.9      # crop side on the comb, centred on the cell
//   mean: 0.5          # input = (pixel / 255 - mean) / std
//   std: 0.25
//   embedding: 64      # output size (L2-normalised by the caller)
//
//   CellDescriptorNet net("models/cell_descriptor.onnx");
//   std::vector<Descriptor> d = net.Describe(tile.image, centres_px, tile.scale_mm_per_px);

#include <Eigen/Core>
#include <filesystem>
#include <memory>
#include <mutex>

#include "combmap/onnx_net_pool.hpp"
#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>
#include <vector>

#include "combmap/cell_observation.hpp"
#include "combmap/model_sidecar.hpp"

namespace combmap::describe_cells {

struct DescriptorModelInfo {
  std::string format = "combmap_cell_descriptor_v1";
  int input_size_px = 64;
  double crop_mm = 15.9;
  double mean = 0.5;
  double std = 0.25;
  int embedding = kDescriptorSize;
  template <class V>
  void VisitParams(V&& v) {
    v("format", format, Param().OneOf({"combmap_cell_descriptor_v1"}).Doc("sidecar schema and version"));
    v("input_size_px", input_size_px, Param().Unit("px").Min(1).Max(1024).Doc("side of the square grey crop the net takes"));
    v("crop_mm", crop_mm, Param().Unit("mm").Above(0).Max(100).Doc("crop side on the comb, centred on the cell"));
    v("mean", mean, Param().Min(-1e6).Max(1e6).Doc("input = (pixel / 255 - mean) / std"));
    v("std", std, Param().Above(0).Max(1e6).Doc("see mean"));
    v("embedding", embedding, Param().Min(kDescriptorSize).Max(kDescriptorSize).Doc("descriptor size the net outputs"));
  }
};

// Reads the sidecar `<model stem>.yaml`; throws naming the file and the key at fault.
DescriptorModelInfo ReadDescriptorModelInfo(const std::filesystem::path& model);

class CellDescriptorNet {
 public:
  // crop_mm <= 0 takes the sidecar's. Throws if the file is missing or not a loadable model.
  explicit CellDescriptorNet(const std::filesystem::path& model, double crop_mm = 0, int batch_size = 64);
  ~CellDescriptorNet();

  const DescriptorModelInfo& info() const { return info_; }
  double crop_mm() const { return crop_mm_; }
  // One L2-normalised descriptor per centre. Safe to call from several threads.
  std::vector<Descriptor> Describe(const cv::Mat& image, const std::vector<Eigen::Vector2d>& centres_px,
                                   double scale_mm_per_px) const;
  // The same from ready crops (CV_8UC1, input_size_px square).
  std::vector<Descriptor> DescribeCrops(const std::vector<cv::Mat>& crops) const;

 private:
  std::filesystem::path model_;
  DescriptorModelInfo info_;
  double crop_mm_;
  int batch_size_;
  std::unique_ptr<OnnxNetPool> pool_;  // one network per concurrent caller
};

}  // namespace combmap::describe_cells

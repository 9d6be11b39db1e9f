#include "xresnet_describer.hpp"

#include <fmt/format.h>

#include "combmap/model_path.hpp"

namespace combmap::describe_cells {

StageInfo XResNetDescriber::Info() {
  return {.name = "describe_cells.xresnet",
          .summary = "64-d cell descriptors (cell + neighbourhood crops through the descriptor net), L2-normalised",
          .yaml_example = "id: describe\n"
                          "stage: describe_cells.xresnet\n"
                          "inputs: {tile: gantry/tile, detections: detect/detections}\n"
                          "params: {model: cell_descriptor.onnx, batch_size: 64}",
          .inputs = {kTile, kDetections},
          .outputs = {kDescriptors}};
}

XResNetDescriber::XResNetDescriber(const Options& options, const StageContext& context)
    : net_(std::make_unique<CellDescriptorNet>(ResolveModelPath(context, options.model), options.crop_mm, options.batch_size)),
      metrics_(context.metrics) {}

void XResNetDescriber::Process(const Inputs& in, Outputs& out) {
  const Tile& tile = *in.Get(kTile);
  const Detections& detections = *in.Get(kDetections);
  CellDescriptors d;
  d.key = detections.key;
  if (!detections.cells.empty()) {
    std::vector<Eigen::Vector2d> centres;
    centres.reserve(detections.cells.size());
    for (const auto& c : detections.cells) centres.push_back(c.centre_px);
    d.descriptors = net_->Describe(tile.image, centres, tile.scale_mm_per_px);
  }
  if (metrics_) metrics_->Add("cells_described", static_cast<double>(d.descriptors.size()));
  out.Emit(kDescriptors, std::move(d));
}

}  // namespace combmap::describe_cells

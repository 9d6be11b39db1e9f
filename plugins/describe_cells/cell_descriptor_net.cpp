#include "cell_descriptor_net.hpp"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "combmap/imaging/cell_crop.hpp"

namespace combmap::describe_cells {

DescriptorModelInfo ReadDescriptorModelInfo(const std::filesystem::path& model) {
  return LoadModelSidecar<DescriptorModelInfo>(SidecarPath(model), "describe_cells: the model's sidecar",
                                               "training/descriptor/train.py");
}

CellDescriptorNet::CellDescriptorNet(const std::filesystem::path& model, double crop_mm, int batch_size)
    : model_(model), info_(ReadDescriptorModelInfo(model)), crop_mm_(crop_mm > 0 ? crop_mm : info_.crop_mm),
      batch_size_(std::max(1, batch_size)), pool_(std::make_unique<OnnxNetPool>(model, "describe_cells")) {}

CellDescriptorNet::~CellDescriptorNet() = default;

std::vector<Descriptor> CellDescriptorNet::Describe(const cv::Mat& image, const std::vector<Eigen::Vector2d>& centres_px,
                                                    double scale_mm_per_px) const {
  if (centres_px.empty()) return {};
  if (image.empty() || image.type() != CV_8UC1) {
    throw std::invalid_argument("describe_cells: expected a non-empty 8-bit grayscale tile image");
  }
  if (!(scale_mm_per_px > 0)) throw std::invalid_argument(fmt::format("describe_cells: scale_mm_per_px = {} must be > 0", scale_mm_per_px));
  std::vector<cv::Mat> crops;
  crops.reserve(centres_px.size());
  for (const auto& c : centres_px) crops.push_back(imaging::CropSquare(image, c, crop_mm_ / scale_mm_per_px, info_.input_size_px));
  return DescribeCrops(crops);
}

std::vector<Descriptor> CellDescriptorNet::DescribeCrops(const std::vector<cv::Mat>& crops) const {
  std::vector<Descriptor> out(crops.size());
  auto lease = pool_->Borrow();
  cv::dnn::Net& net = *lease;
  {
    for (std::size_t start = 0; start < crops.size(); start += batch_size_) {
      const std::size_t n = std::min<std::size_t>(batch_size_, crops.size() - start);
      const int shape[4] = {static_cast<int>(n), 1, info_.input_size_px, info_.input_size_px};
      cv::Mat blob(4, shape, CV_32F);
      for (std::size_t i = 0; i < n; ++i) {
        const cv::Mat& c = crops[start + i];
        if (c.type() != CV_8UC1 || c.rows != info_.input_size_px || c.cols != info_.input_size_px) {
          throw std::invalid_argument(fmt::format("describe_cells: crop {} is not a {} x {} grey image", start + i,
                                                  info_.input_size_px, info_.input_size_px));
        }
        cv::Mat plane(info_.input_size_px, info_.input_size_px, CV_32F, blob.ptr<float>(static_cast<int>(i)));
        c.convertTo(plane, CV_32F, 1.0 / (255.0 * info_.std), -info_.mean / info_.std);
      }
      net.setInput(blob);
      cv::Mat e;
      try {
        e = net.forward();
      } catch (const cv::Exception& ex) {
        throw std::runtime_error(fmt::format("describe_cells: '{}' failed on a {}x1x{}x{} input: {}", model_.string(), n,
                                             info_.input_size_px, info_.input_size_px, ex.what()));
      }
      if (e.total() != n * kDescriptorSize) {
        throw std::runtime_error(fmt::format("describe_cells: '{}' gives {} values for {} crops, not {}-d descriptors",
                                             model_.string(), e.total(), n, kDescriptorSize));
      }
      const float* v = e.ptr<float>();
      for (std::size_t i = 0; i < n; ++i) {
        Descriptor& d = out[start + i];
        double s = 0;
        for (int k = 0; k < kDescriptorSize; ++k) s += static_cast<double>(d[k] = v[i * kDescriptorSize + k]) * d[k];
        const float inv = s > 0 ? static_cast<float>(1.0 / std::sqrt(s)) : 0.f;
        for (float& x : d) x *= inv;
      }
    }
  }
  return out;
}

}  // namespace combmap::describe_cells

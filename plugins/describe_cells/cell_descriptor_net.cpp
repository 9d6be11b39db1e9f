#include "cell_descriptor_net.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace combmap::describe_cells {

DescriptorModelInfo ReadDescriptorModelInfo(const std::filesystem::path& model) {
  const auto sidecar = std::filesystem::path(model).replace_extension(".yaml");
  YAML::Node y;
  try {
    y = YAML::LoadFile(sidecar.string());
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(fmt::format("describe_cells: cannot read the model's sidecar '{}' (input size and "
                                         "normalisation; training/descriptor/train.py writes it): {}",
                                         sidecar.string(), e.what()));
  }
  DescriptorModelInfo info;
  const auto get = [&](const char* key, auto& field, double lo, double hi) {
    if (!y[key]) throw std::runtime_error(fmt::format("describe_cells: '{}' lacks the key '{}'", sidecar.string(), key));
    try {
      field = y[key].as<std::decay_t<decltype(field)>>();
    } catch (const YAML::Exception&) {
      throw std::runtime_error(fmt::format("describe_cells: '{}': '{}' is not a number", sidecar.string(), key));
    }
    if (!(field > lo && field <= hi)) {
      throw std::runtime_error(fmt::format("describe_cells: '{}': {} = {} is outside ({}, {}]", sidecar.string(), key, field, lo, hi));
    }
  };
  get("input_px", info.input_px, 0, 1024);
  get("crop_mm", info.crop_mm, 0, 100);
  get("mean", info.mean, -1e6, 1e6);
  get("std", info.std, 0, 1e6);
  return info;
}

cv::Mat CropAround(const cv::Mat& image, const Eigen::Vector2d& centre_px, double side_px, int out_px) {
  const int s = std::max(1, static_cast<int>(std::lround(side_px)));
  const int x0 = static_cast<int>(std::lround(centre_px.x() - s / 2.0));
  const int y0 = static_cast<int>(std::lround(centre_px.y() - s / 2.0));
  cv::Mat patch(s, s, CV_8U, cv::Scalar(0));
  const cv::Rect src = cv::Rect(x0, y0, s, s) & cv::Rect(0, 0, image.cols, image.rows);
  if (src.area() > 0) image(src).copyTo(patch(cv::Rect(src.x - x0, src.y - y0, src.width, src.height)));
  cv::Mat out;
  cv::resize(patch, out, cv::Size(out_px, out_px), 0, 0, s > out_px ? cv::INTER_AREA : cv::INTER_LINEAR);
  return out;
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
  for (const auto& c : centres_px) crops.push_back(CropAround(image, c, crop_mm_ / scale_mm_per_px, info_.input_px));
  return DescribeCrops(crops);
}

std::vector<Descriptor> CellDescriptorNet::DescribeCrops(const std::vector<cv::Mat>& crops) const {
  std::vector<Descriptor> out(crops.size());
  auto lease = pool_->Borrow();
  cv::dnn::Net& net = *lease;
  {
    for (std::size_t start = 0; start < crops.size(); start += batch_size_) {
      const std::size_t n = std::min<std::size_t>(batch_size_, crops.size() - start);
      const int shape[4] = {static_cast<int>(n), 1, info_.input_px, info_.input_px};
      cv::Mat blob(4, shape, CV_32F);
      for (std::size_t i = 0; i < n; ++i) {
        const cv::Mat& c = crops[start + i];
        if (c.type() != CV_8UC1 || c.rows != info_.input_px || c.cols != info_.input_px) {
          throw std::invalid_argument(fmt::format("describe_cells: crop {} is not a {} x {} grey image", start + i,
                                                  info_.input_px, info_.input_px));
        }
        cv::Mat plane(info_.input_px, info_.input_px, CV_32F, blob.ptr<float>(static_cast<int>(i)));
        c.convertTo(plane, CV_32F, 1.0 / (255.0 * info_.std), -info_.mean / info_.std);
      }
      net.setInput(blob);
      cv::Mat e;
      try {
        e = net.forward();
      } catch (const cv::Exception& ex) {
        throw std::runtime_error(fmt::format("describe_cells: '{}' failed on a {}x1x{}x{} input: {}", model_.string(), n,
                                             info_.input_px, info_.input_px, ex.what()));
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

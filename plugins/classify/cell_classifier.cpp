#include "cell_classifier.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <stdexcept>

#include "combmap/sim/datasets.hpp"

namespace combmap::classify {

std::filesystem::path SidecarPath(const std::filesystem::path& onnx_path) {
  auto p = onnx_path;
  return p.replace_extension(".yaml");
}

ModelCard ReadModelCard(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path))
    throw std::runtime_error(fmt::format("classifier description {} not found (train.py writes it next to the .onnx)",
                                         path.string()));
  YAML::Node y;
  try {
    y = YAML::LoadFile(path.string());
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(fmt::format("{}: not valid YAML: {}", path.string(), e.what()));
  }
  const auto need = [&](const char* key) {
    if (!y[key]) throw std::runtime_error(fmt::format("{}: missing key '{}'", path.string(), key));
    return y[key];
  };
  ModelCard c;
  try {
    if (need("format").as<std::string>() != "combmap_cell_classifier_v1")
      throw std::runtime_error(fmt::format("{}: format '{}' is not combmap_cell_classifier_v1", path.string(),
                                           y["format"].as<std::string>()));
    c.input_size_px = need("input_size_px").as<int>();
    c.crop_mm = need("crop_mm").as<double>();
    c.mean = need("mean").as<double>();
    c.std = need("std").as<double>();
    c.classes = need("classes").as<std::vector<std::string>>();
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(fmt::format("{}: {}", path.string(), e.what()));
  }
  if (c.input_size_px < 8 || c.input_size_px > 1024)
    throw std::runtime_error(fmt::format("{}: input_size_px = {} is outside [8, 1024]", path.string(), c.input_size_px));
  if (!(c.std > 0) || !std::isfinite(c.mean))
    throw std::runtime_error(fmt::format("{}: std must be > 0 and mean finite (got mean {}, std {})", path.string(),
                                         c.mean, c.std));
  if (c.classes.size() != kObservationClassNames.size())
    throw std::runtime_error(fmt::format("{}: classes lists {} classes, the classifier must output {} ({})",
                                         path.string(), c.classes.size(), kNumObservationClasses,
                                         fmt::join(kObservationClassNames, ", ")));
  for (int i = 0; i < kNumObservationClasses; ++i)
    if (c.classes[i] != kObservationClassNames[i])
      throw std::runtime_error(fmt::format("{}: classes[{}] is '{}', expected '{}' (order {})", path.string(), i,
                                           c.classes[i], kObservationClassNames[i],
                                           fmt::join(kObservationClassNames, ", ")));
  return c;
}

CellClassifier::CellClassifier(const std::filesystem::path& onnx_path) : path_(onnx_path) {
  if (!std::filesystem::exists(onnx_path))
    throw std::runtime_error(fmt::format("classifier model {} not found", onnx_path.string()));
  card_ = ReadModelCard(SidecarPath(onnx_path));
  nets_ = std::make_unique<OnnxNetPool>(onnx_path, "classify");
  // One dummy crop: the net must take the sidecar's input size and give 7 classes.
  const std::vector<cv::Mat> probe{cv::Mat(card_.input_size_px, card_.input_size_px, CV_8UC1, cv::Scalar(0))};
  cv::Mat out;
  try {
    auto net = nets_->Borrow();
    net->setInput(cv::dnn::blobFromImages(probe, 1.0 / 255.0));
    out = net->forward();
  } catch (const cv::Exception& e) {
    throw std::runtime_error(fmt::format("{}: the net does not take [N, 1, {}, {}] input (input_size_px of {}): {}",
                                         onnx_path.string(), card_.input_size_px, card_.input_size_px,
                                         SidecarPath(onnx_path).string(), e.what()));
  }
  if (out.dims != 2 || out.size[1] != kNumObservationClasses)
    throw std::runtime_error(fmt::format("{}: the net outputs {} values per crop, expected {} classes",
                                         onnx_path.string(), out.dims == 2 ? out.size[1] : static_cast<int>(out.total()),
                                         kNumObservationClasses));
}

std::vector<cv::Mat> CellClassifier::CropDetections(const cv::Mat& image, const std::vector<Detection>& detections,
                                                    double scale_mm_per_px, double crop_mm) const {
  if (!(scale_mm_per_px > 0)) throw std::invalid_argument("classify: the tile's scale_mm_per_px must be > 0");
  std::vector<cv::Mat> crops;
  crops.reserve(detections.size());
  for (const auto& d : detections)
    crops.push_back(sim::CropSquare(image, d.centre_px, crop_mm / scale_mm_per_px, card_.input_size_px));
  return crops;
}

std::vector<ClassProbabilities> CellClassifier::Forward(cv::dnn::Net& net, const std::vector<cv::Mat>& crops,
                                                        std::size_t begin, std::size_t end) const {
  const std::vector<cv::Mat> batch(crops.begin() + begin, crops.begin() + end);
  // (v / 255 - mean) / std == (v - 255 mean) * 1 / (255 std): blobFromImages subtracts, then scales.
  net.setInput(cv::dnn::blobFromImages(batch, 1.0 / (255.0 * card_.std), cv::Size(), cv::Scalar::all(255.0 * card_.mean)));
  const cv::Mat out = net.forward();
  std::vector<ClassProbabilities> result(end - begin);
  for (std::size_t i = 0; i < result.size(); ++i)
    for (int k = 0; k < kNumObservationClasses; ++k) result[i][k] = out.at<float>(static_cast<int>(i), k);
  return result;
}

std::vector<ClassProbabilities> CellClassifier::Classify(const std::vector<cv::Mat>& crops, int batch_size) const {
  if (batch_size < 1) throw std::invalid_argument("classify: batch_size must be >= 1");
  for (std::size_t i = 0; i < crops.size(); ++i) {
    const auto& c = crops[i];
    if (c.type() != CV_8UC1 || c.rows != card_.input_size_px || c.cols != card_.input_size_px)
      throw std::invalid_argument(fmt::format("classify: crop {} is {}x{} type {}, the net takes {}x{} 8-bit grey", i,
                                              c.cols, c.rows, c.type(), card_.input_size_px, card_.input_size_px));
  }
  std::vector<ClassProbabilities> all;
  all.reserve(crops.size());
  if (crops.empty()) return all;
  auto net = nets_->Borrow();
  for (std::size_t b = 0; b < crops.size(); b += batch_size) {
    auto part = Forward(*net, crops, b, std::min(crops.size(), b + batch_size));
    all.insert(all.end(), part.begin(), part.end());
  }
  return all;
}

}  // namespace combmap::classify

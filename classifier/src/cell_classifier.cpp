#include "combmap/classifier/cell_classifier.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <cmath>
#include <stdexcept>

#include "combmap/imaging/cell_crop.hpp"

namespace combmap::classifier {

bool ModelCard::IsValid(std::string* error) const {
  if (classes.size() != kObservationClassNames.size()) {
    *error = fmt::format("classes lists {} classes, the classifier must output {} ({})", classes.size(),
                         kNumObservationClasses, fmt::join(kObservationClassNames, ", "));
    return false;
  }
  for (int i = 0; i < kNumObservationClasses; ++i) {
    if (classes[i] != kObservationClassNames[i]) {
      *error = fmt::format("classes[{}] is '{}', expected '{}' (order {})", i, classes[i], kObservationClassNames[i],
                           fmt::join(kObservationClassNames, ", "));
      return false;
    }
  }
  return true;
}

ModelCard ReadModelCard(const std::filesystem::path& path) {
  return LoadModelSidecar<ModelCard>(path, "classifier description", "training/classifier/train.py");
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
    crops.push_back(imaging::CropSquare(image, d.centre_px, crop_mm / scale_mm_per_px, card_.input_size_px));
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

}  // namespace combmap::classifier

#pragma once
// OpenCV DNN networks made from one ONNX file, one per concurrent caller. cv::dnn::Net is not
// safe for concurrent forward passes, and a stage may run with concurrency > 1: each call
// borrows a network (a new one is made when all are busy) and the lease gives it back.
//
//   combmap::OnnxNetPool nets(model_path, "classify.xresnet");  // reads and checks the file once
//   auto net = nets.Borrow();
//   net->setInput(blob);
//   cv::Mat out = net->forward();

#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>
#include <opencv2/dnn.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace combmap {

class OnnxNetPool {
 public:
  // Throws std::runtime_error naming `who` and the file when it cannot be read or loaded.
  OnnxNetPool(std::filesystem::path file, std::string who) : file_(std::move(file)), who_(std::move(who)) {
    std::ifstream in(file_, std::ios::binary);
    if (!in) throw std::runtime_error(fmt::format("{}: cannot read model file '{}'", who_, file_.string()));
    bytes_.assign(std::istreambuf_iterator<char>(in), {});
    free_.push_back(Make());  // a corrupt file fails here, when the stage is built
  }

  class Lease {
   public:
    Lease(OnnxNetPool* pool, cv::dnn::Net net) : pool_(pool), net_(std::move(net)) {}
    Lease(const Lease&) = delete;
    Lease& operator=(const Lease&) = delete;
    ~Lease() {
      std::lock_guard lock(pool_->mutex_);
      pool_->free_.push_back(std::move(net_));
    }
    cv::dnn::Net& operator*() { return net_; }
    cv::dnn::Net* operator->() { return &net_; }

   private:
    OnnxNetPool* pool_;
    cv::dnn::Net net_;
  };

  Lease Borrow() {
    {
      std::lock_guard lock(mutex_);
      if (!free_.empty()) {
        cv::dnn::Net net = std::move(free_.back());
        free_.pop_back();
        return Lease(this, std::move(net));
      }
    }
    return Lease(this, Make());
  }

  const std::filesystem::path& file() const { return file_; }

 private:
  cv::dnn::Net Make() const {
    try {
      cv::dnn::Net net = cv::dnn::readNetFromONNX(bytes_.data(), bytes_.size());
      if (net.empty()) throw std::runtime_error("no network in the file");
      return net;
    } catch (const std::exception& e) {
      throw std::runtime_error(fmt::format("{}: '{}' is not an ONNX model OpenCV DNN can load (export at opset 12): {}",
                                           who_, file_.string(), e.what()));
    }
  }

  std::filesystem::path file_;
  std::string who_;
  std::vector<char> bytes_;
  std::mutex mutex_;
  std::vector<cv::dnn::Net> free_;
};

}  // namespace combmap

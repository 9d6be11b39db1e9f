#include "frcnn_model.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <numeric>

#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "combmap/model_sidecar.hpp"
#include "combmap/options_yaml.hpp"

namespace combmap::detect_frcnn {
namespace {

constexpr int kLevels = 5;  // P2..P6 ('0'..'3', 'pool')
const char* const kLevelNames[kLevels] = {"0", "1", "2", "3", "pool"};
// torchvision's BoxCoder clamp of dw, dh: log(1000 / 16).
const float kBoxXformClip = std::log(1000.0f / 16.0f);

// BoxCoder.decode_single for one box, float32 as torchvision.
BoxF Decode(const BoxF& ref, float dx, float dy, float dw, float dh, const float weights[4]) {
  const float width = ref.x2 - ref.x1, height = ref.y2 - ref.y1;
  const float ctr_x = ref.x1 + 0.5f * width, ctr_y = ref.y1 + 0.5f * height;
  dx /= weights[0];
  dy /= weights[1];
  dw = std::min(dw / weights[2], kBoxXformClip);
  dh = std::min(dh / weights[3], kBoxXformClip);
  const float pcx = dx * width + ctr_x, pcy = dy * height + ctr_y;
  const float pw = std::exp(dw) * width, ph = std::exp(dh) * height;
  return {pcx - 0.5f * pw, pcy - 0.5f * ph, pcx + 0.5f * pw, pcy + 0.5f * ph};
}

BoxF Clip(BoxF b, int height, int width) {
  const float w = static_cast<float>(width), h = static_cast<float>(height);
  b.x1 = std::clamp(b.x1, 0.0f, w);
  b.x2 = std::clamp(b.x2, 0.0f, w);
  b.y1 = std::clamp(b.y1, 0.0f, h);
  b.y2 = std::clamp(b.y2, 0.0f, h);
  return b;
}

// torchvision's batched_nms: NMS within each group, the kept indices in decreasing score order.
std::vector<int> BatchedNms(const std::vector<BoxF>& boxes, const std::vector<float>& scores,
                            const std::vector<int>& groups, double iou) {
  std::vector<int> keep;
  if (boxes.empty()) return keep;
  const int num_groups = *std::max_element(groups.begin(), groups.end()) + 1;
  std::vector<std::vector<int>> members(num_groups);
  for (std::size_t i = 0; i < boxes.size(); ++i) members[groups[i]].push_back(static_cast<int>(i));
  for (const auto& m : members) {
    if (m.empty()) continue;
    std::vector<cv::Rect2d> rects;
    std::vector<float> s;
    rects.reserve(m.size());
    s.reserve(m.size());
    for (int i : m) {
      rects.emplace_back(boxes[i].x1, boxes[i].y1, boxes[i].x2 - boxes[i].x1, boxes[i].y2 - boxes[i].y1);
      s.push_back(scores[i]);
    }
    std::vector<int> kept;
    // NMSBoxes keeps scores above its (non-negative) threshold: only a probability that
    // underflowed to exactly 0 (a logit below -100) is lost, which torchvision would keep last.
    cv::dnn::NMSBoxes(rects, s, 0.0f, static_cast<float>(iou), kept);
    for (int k : kept) keep.push_back(m[k]);
  }
  std::stable_sort(keep.begin(), keep.end(), [&](int a, int b) { return scores[a] > scores[b]; });
  return keep;
}

cv::Mat BlobOutput(const std::vector<cv::Mat>& outs, const std::vector<std::string>& names, const std::string& name) {
  const auto it = std::find(names.begin(), names.end(), name);
  return outs[it - names.begin()];
}

}  // namespace

bool FrcnnSettings::IsValid(std::string* error) const {
  if (max_size < min_size) {
    *error = fmt::format("max_size = {} must be >= min_size = {}", max_size, min_size);
    return false;
  }
  if (aspect_ratios.empty()) {
    *error = "aspect_ratios must list at least one ratio";
    return false;
  }
  if (backbone_onnx.empty() || box_head_onnx.empty()) {
    *error = "backbone_onnx and box_head_onnx must name the two graphs";
    return false;
  }
  return true;
}

FrcnnSettings LoadFrcnnSettings(const std::filesystem::path& file) {
  return LoadModelSidecar<FrcnnSettings>(file, "detect_frcnn: Faster R-CNN settings", "training/frcnn/export.py");
}

cv::Size ResizedSize(cv::Size image, int min_size, int max_size) {
  // GeneralizedRCNNTransform: scale = min(min_size / short, max_size / long) in float32, then
  // interpolate(scale_factor=scale, recompute_scale_factor=True) -> floor(side * scale).
  const float shorter = static_cast<float>(std::min(image.width, image.height));
  const float longer = static_cast<float>(std::max(image.width, image.height));
  const float scale = std::min(static_cast<float>(min_size) / shorter, static_cast<float>(max_size) / longer);
  return {static_cast<int>(std::floor(image.width * static_cast<double>(scale))),
          static_cast<int>(std::floor(image.height * static_cast<double>(scale)))};
}

std::vector<BoxF> LevelAnchors(int size, const std::vector<double>& aspect_ratios, int feature_h, int feature_w,
                               int stride_h, int stride_w) {
  // AnchorGenerator.generate_anchors: ratio-major, rounded half to even (torch.round).
  std::vector<BoxF> base;
  for (double ar : aspect_ratios) {
    const float h_ratio = std::sqrt(static_cast<float>(ar));
    const float w_ratio = 1.0f / h_ratio;
    const float ws = w_ratio * static_cast<float>(size), hs = h_ratio * static_cast<float>(size);
    base.push_back({std::nearbyint(-ws / 2), std::nearbyint(-hs / 2), std::nearbyint(ws / 2), std::nearbyint(hs / 2)});
  }
  std::vector<BoxF> anchors;
  anchors.reserve(static_cast<std::size_t>(feature_h) * feature_w * base.size());
  for (int y = 0; y < feature_h; ++y) {
    const float sy = static_cast<float>(y * stride_h);
    for (int x = 0; x < feature_w; ++x) {
      const float sx = static_cast<float>(x * stride_w);
      for (const auto& b : base) anchors.push_back({sx + b.x1, sy + b.y1, sx + b.x2, sy + b.y2});
    }
  }
  return anchors;
}

void RoiAlign(const cv::Mat& feature, const std::vector<BoxF>& boxes, const std::vector<int>& rows, float spatial_scale,
              int output_size, int sampling_ratio, float* out) {
  // torchvision/csrc/ops/cpu/roi_align_kernel.cpp with aligned = false, float32.
  const int channels = feature.size[1], height = feature.size[2], width = feature.size[3];
  const float* data = feature.ptr<float>();
  const int grid = sampling_ratio;
  const int samples = output_size * output_size * grid * grid;
  struct Sample {
    int o1, o2, o3, o4;
    float w1, w2, w3, w4;
  };
  std::vector<Sample> pre(samples);
  const std::size_t out_stride = static_cast<std::size_t>(channels) * output_size * output_size;
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const BoxF& b = boxes[rows[r]];
    const float start_w = b.x1 * spatial_scale, start_h = b.y1 * spatial_scale;
    const float roi_w = std::max(b.x2 * spatial_scale - start_w, 1.0f);
    const float roi_h = std::max(b.y2 * spatial_scale - start_h, 1.0f);
    const float bin_h = roi_h / static_cast<float>(output_size), bin_w = roi_w / static_cast<float>(output_size);
    int i = 0;
    for (int ph = 0; ph < output_size; ++ph) {
      for (int pw = 0; pw < output_size; ++pw) {
        for (int iy = 0; iy < grid; ++iy) {
          const float yy = start_h + ph * bin_h + (iy + 0.5f) * bin_h / static_cast<float>(grid);
          for (int ix = 0; ix < grid; ++ix, ++i) {
            const float xx = start_w + pw * bin_w + (ix + 0.5f) * bin_w / static_cast<float>(grid);
            Sample& s = pre[i];
            if (yy < -1.0f || yy > height || xx < -1.0f || xx > width) {
              s = {0, 0, 0, 0, 0, 0, 0, 0};
              continue;
            }
            float y = std::max(yy, 0.0f), x = std::max(xx, 0.0f);
            int y_low = static_cast<int>(y), x_low = static_cast<int>(x), y_high, x_high;
            if (y_low >= height - 1) {
              y_high = y_low = height - 1;
              y = static_cast<float>(y_low);
            } else {
              y_high = y_low + 1;
            }
            if (x_low >= width - 1) {
              x_high = x_low = width - 1;
              x = static_cast<float>(x_low);
            } else {
              x_high = x_low + 1;
            }
            const float ly = y - y_low, lx = x - x_low, hy = 1.0f - ly, hx = 1.0f - lx;
            s = {y_low * width + x_low, y_low * width + x_high, y_high * width + x_low, y_high * width + x_high,
                 hy * hx,           hy * lx,            ly * hx,            ly * lx};
          }
        }
      }
    }
    const float count = static_cast<float>(std::max(grid * grid, 1));
    float* o = out + r * out_stride;
    for (int c = 0; c < channels; ++c) {
      const float* plane = data + static_cast<std::size_t>(c) * height * width;
      const Sample* s = pre.data();
      for (int bin = 0; bin < output_size * output_size; ++bin) {
        float sum = 0;
        for (int k = 0; k < grid * grid; ++k, ++s)
          sum += s->w1 * plane[s->o1] + s->w2 * plane[s->o2] + s->w3 * plane[s->o3] + s->w4 * plane[s->o4];
        *o++ = sum / count;
      }
    }
  }
}

// One pair of networks per concurrent caller: cv::dnn::Net is not thread-safe.
class FasterRcnn::NetPool {
 public:
  struct Nets {
    cv::dnn::Net backbone, box_head;
  };
  NetPool(std::filesystem::path backbone, std::filesystem::path head) : backbone_(std::move(backbone)), head_(std::move(head)) {
    free_.push_back(Load());  // load once up front so a bad file fails at construction
  }
  std::unique_ptr<Nets> Take() {
    {
      std::lock_guard lock(mutex_);
      if (!free_.empty()) {
        auto n = std::move(free_.back());
        free_.pop_back();
        return n;
      }
    }
    return Load();
  }
  void Give(std::unique_ptr<Nets> n) {
    std::lock_guard lock(mutex_);
    free_.push_back(std::move(n));
  }

 private:
  std::unique_ptr<Nets> Load() const {
    auto n = std::make_unique<Nets>();
    n->backbone = ReadNet(backbone_);
    n->box_head = ReadNet(head_);
    return n;
  }
  static cv::dnn::Net ReadNet(const std::filesystem::path& p) {
    if (!std::filesystem::exists(p)) throw std::runtime_error("detect_frcnn: graph not found: " + p.string());
    try {
      cv::dnn::Net net = cv::dnn::readNetFromONNX(p.string());
      net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
      return net;
    } catch (const cv::Exception& e) {
      throw std::runtime_error("detect_frcnn: cannot load ONNX graph " + p.string() + ": " + e.what());
    }
  }
  std::filesystem::path backbone_, head_;
  std::mutex mutex_;
  std::vector<std::unique_ptr<Nets>> free_;
};

FasterRcnn::FasterRcnn(const std::filesystem::path& settings_file) : settings_(LoadFrcnnSettings(settings_file)) {
  const auto dir = settings_file.parent_path();
  nets_ = std::make_unique<NetPool>(dir / settings_.backbone_onnx, dir / settings_.box_head_onnx);
  // Check the graphs fit the settings on a small input, so a mismatch fails at load, naming files.
  const auto probe = Detect(cv::Mat(64, 64, CV_8UC1, cv::Scalar(128)));
  (void)probe;
}

FasterRcnn::~FasterRcnn() = default;

std::vector<RawDetection> FasterRcnn::Detect(const cv::Mat& image, bool torchvision_resize) const {
  const FrcnnSettings& s = settings_;
  if (image.empty()) return {};
  cv::Mat grey3;
  if (image.type() == CV_8UC1) {
    grey3 = image;
  } else if (image.type() == CV_8UC3) {
    cv::cvtColor(image, grey3, cv::COLOR_BGR2RGB);  // torchvision models take RGB
  } else {
    throw std::invalid_argument("detect_frcnn: expected an 8-bit grey or BGR image");
  }
  // 1. GeneralizedRCNNTransform: [0, 1], resize, normalise, zero-pad to a multiple of 32.
  cv::Mat unit;
  grey3.convertTo(unit, CV_32F, 1.0 / 255.0);
  const cv::Size resized = torchvision_resize ? ResizedSize(image.size(), s.min_size, s.max_size) : image.size();
  if (resized != image.size()) cv::resize(unit, unit, resized, 0, 0, cv::INTER_LINEAR);
  const int div = s.size_divisible;
  const int ph = (resized.height + div - 1) / div * div, pw = (resized.width + div - 1) / div * div;
  const int blob_shape[4] = {1, 3, ph, pw};
  cv::Mat blob(4, blob_shape, CV_32F, cv::Scalar(0));
  std::vector<cv::Mat> channels;
  cv::split(unit, channels);
  for (int c = 0; c < 3; ++c) {
    const cv::Mat& src = channels[channels.size() == 1 ? 0 : c];
    cv::Mat dst(ph, pw, CV_32F, blob.ptr<float>(0, c));
    const float mean = static_cast<float>(s.image_mean[c]), std_dev = static_cast<float>(s.image_std[c]);
    for (int y = 0; y < resized.height; ++y) {
      const float* in = src.ptr<float>(y);
      float* o = dst.ptr<float>(y);
      for (int x = 0; x < resized.width; ++x) o[x] = (in[x] - mean) / std_dev;
    }
  }

  auto nets = nets_->Take();
  struct Return {
    NetPool* pool;
    std::unique_ptr<NetPool::Nets>* nets;
    ~Return() { pool->Give(std::move(*nets)); }
  } give_back{nets_.get(), &nets};

  std::vector<std::string> names;
  for (const char* p : {"feature_", "objectness_", "deltas_"})
    for (const char* l : kLevelNames) names.push_back(std::string(p) + l);
  std::vector<cv::Mat> outs;
  try {
    nets->backbone.setInput(blob);
    nets->backbone.forward(outs, names);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(std::string("detect_frcnn: backbone graph ") + s.backbone_onnx +
                             " failed (outputs must be feature_/objectness_/deltas_{0,1,2,3,pool}): " + e.what());
  }
  const int num_anchors = static_cast<int>(s.aspect_ratios.size());

  // 2. RPN: anchors, decode, per-level top-k, clip, small boxes, per-level NMS, post-NMS top-k.
  std::vector<BoxF> proposals;
  std::vector<float> prob;
  std::vector<int> level_of;
  const float rpn_weights[4] = {1, 1, 1, 1};
  for (int l = 0; l < kLevels; ++l) {
    const cv::Mat& obj = BlobOutput(outs, names, std::string("objectness_") + kLevelNames[l]);
    const cv::Mat& del = BlobOutput(outs, names, std::string("deltas_") + kLevelNames[l]);
    if (obj.dims != 4 || obj.size[1] != num_anchors || del.size[1] != 4 * num_anchors)
      throw std::runtime_error(fmt::format("detect_frcnn: {} has {} anchors per location, the settings' aspect_ratios {}",
                                           s.backbone_onnx, obj.dims == 4 ? obj.size[1] : -1, num_anchors));
    const int fh = obj.size[2], fw = obj.size[3], hw = fh * fw;
    const auto anchors = LevelAnchors(s.anchor_sizes[l], s.aspect_ratios, fh, fw, ph / fh, pw / fw);
    const float* o = obj.ptr<float>();
    const float* d = del.ptr<float>();
    const int n = hw * num_anchors;
    // Logit of (y, x, a) in torchvision's flattened order.
    std::vector<float> logit(n);
    for (int y = 0; y < fh; ++y)
      for (int x = 0; x < fw; ++x)
        for (int a = 0; a < num_anchors; ++a) logit[(y * fw + x) * num_anchors + a] = o[a * hw + y * fw + x];
    std::vector<int> order(n);
    std::iota(order.begin(), order.end(), 0);
    const int k = std::min(s.rpn_pre_nms_top_n, n);
    std::partial_sort(order.begin(), order.begin() + k, order.end(), [&](int a, int b) { return logit[a] > logit[b]; });
    for (int i = 0; i < k; ++i) {
      const int idx = order[i];
      const int a = idx % num_anchors, loc = idx / num_anchors;
      const float* dd = d + static_cast<std::size_t>(a) * 4 * hw + loc;
      BoxF b = Clip(Decode(anchors[idx], dd[0], dd[hw], dd[2 * hw], dd[3 * hw], rpn_weights), resized.height, resized.width);
      const float p = 1.0f / (1.0f + std::exp(-logit[idx]));
      if (b.x2 - b.x1 < 1e-3f || b.y2 - b.y1 < 1e-3f) continue;
      if (p < static_cast<float>(s.rpn_score_thresh)) continue;
      proposals.push_back(b);
      prob.push_back(p);
      level_of.push_back(l);
    }
  }
  auto keep = BatchedNms(proposals, prob, level_of, s.rpn_nms_thresh);
  if (static_cast<int>(keep.size()) > s.rpn_post_nms_top_n) keep.resize(s.rpn_post_nms_top_n);
  std::vector<BoxF> rois;
  rois.reserve(keep.size());
  for (int i : keep) rois.push_back(proposals[i]);
  if (rois.empty()) return {};

  // 3. MultiScaleRoIAlign over '0'..'3': LevelMapper (k0 4, canonical 224, eps 1e-6), scale
  // 2^round(log2(feature / image)) from the height, as torchvision infers it.
  const int pool = s.roi_output_size;
  const int n_rois = static_cast<int>(rois.size());
  std::vector<std::vector<int>> by_level(4);
  for (int i = 0; i < n_rois; ++i) {
    const float area = (rois[i].x2 - rois[i].x1) * (rois[i].y2 - rois[i].y1);
    const float lvl = std::floor(4.0f + std::log2(std::sqrt(area) / 224.0f) + 1e-6f);
    by_level[static_cast<int>(std::clamp(lvl, 2.0f, 5.0f)) - 2].push_back(i);
  }
  const int roi_shape[4] = {n_rois, s.fpn_channels, pool, pool};
  cv::Mat roi_blob(4, roi_shape, CV_32F);
  const std::size_t per_roi = static_cast<std::size_t>(s.fpn_channels) * pool * pool;
  for (int l = 0; l < 4; ++l) {
    if (by_level[l].empty()) continue;
    const cv::Mat& f = BlobOutput(outs, names, std::string("feature_") + kLevelNames[l]);
    if (f.size[1] != s.fpn_channels)
      throw std::runtime_error(fmt::format("detect_frcnn: {} gives {} FPN channels, the settings say fpn_channels = {}",
                                           s.backbone_onnx, f.size[1], s.fpn_channels));
    const float scale = std::exp2(std::nearbyint(std::log2(static_cast<float>(f.size[2]) / resized.height)));
    std::vector<float> pooled(by_level[l].size() * per_roi);
    RoiAlign(f, rois, by_level[l], scale, pool, s.roi_sampling_ratio, pooled.data());
    for (std::size_t j = 0; j < by_level[l].size(); ++j)
      std::copy_n(pooled.data() + j * per_roi, per_roi, roi_blob.ptr<float>() + by_level[l][j] * per_roi);
  }

  // 4. Box head, softmax, decode (10, 10, 5, 5), clip, threshold, per-class NMS, top-k.
  std::vector<cv::Mat> head_out;
  try {
    nets->box_head.setInput(roi_blob);
    nets->box_head.forward(head_out, std::vector<std::string>{"class_logits", "box_regression"});
  } catch (const cv::Exception& e) {
    throw std::runtime_error(std::string("detect_frcnn: box head graph ") + s.box_head_onnx +
                             " failed (outputs must be class_logits, box_regression): " + e.what());
  }
  const int nc = s.num_classes;
  const cv::Mat logits = head_out[0].reshape(1, n_rois), regression = head_out[1].reshape(1, n_rois);
  if (logits.cols != nc || regression.cols != 4 * nc)
    throw std::runtime_error(fmt::format("detect_frcnn: {} gives {} classes, the settings say num_classes = {}",
                                         s.box_head_onnx, logits.cols, nc));
  const float box_weights[4] = {10, 10, 5, 5};
  std::vector<BoxF> boxes;
  std::vector<float> scores;
  std::vector<int> labels;
  for (int i = 0; i < n_rois; ++i) {
    const float* lg = logits.ptr<float>(i);
    const float* rg = regression.ptr<float>(i);
    const float mx = *std::max_element(lg, lg + nc);
    float sum = 0;
    std::vector<float> p(nc);
    for (int c = 0; c < nc; ++c) sum += (p[c] = std::exp(lg[c] - mx));
    for (int c = 1; c < nc; ++c) {
      const float score = p[c] / sum;
      if (!(score > static_cast<float>(s.box_score_thresh))) continue;
      const BoxF b = Clip(Decode(rois[i], rg[4 * c], rg[4 * c + 1], rg[4 * c + 2], rg[4 * c + 3], box_weights),
                          resized.height, resized.width);
      if (b.x2 - b.x1 < 1e-2f || b.y2 - b.y1 < 1e-2f) continue;
      boxes.push_back(b);
      scores.push_back(score);
      labels.push_back(c);
    }
  }
  auto kept = BatchedNms(boxes, scores, labels, s.box_nms_thresh);
  if (static_cast<int>(kept.size()) > s.box_detections_per_img) kept.resize(s.box_detections_per_img);

  // 5. Back to the input image (transform.postprocess: ratio per axis, float32).
  const float rw = static_cast<float>(image.cols) / static_cast<float>(resized.width);
  const float rh = static_cast<float>(image.rows) / static_cast<float>(resized.height);
  std::vector<RawDetection> result;
  result.reserve(kept.size());
  for (int i : kept) {
    const BoxF& b = boxes[i];
    result.push_back({{b.x1 * rw, b.y1 * rh, b.x2 * rw, b.y2 * rh}, labels[i], scores[i]});
  }
  return result;
}

}  // namespace combmap::detect_frcnn

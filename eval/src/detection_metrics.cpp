#include "combmap/eval/detection_metrics.hpp"

#include "combmap/eval/coco_eval.hpp"

#include <fmt/format.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <fstream>
#include <numeric>
#include <set>
#include <stdexcept>

#include "combmap/detection.hpp"

namespace combmap::eval {

namespace {

struct Matching {
  std::vector<char> is_true_positive;  // per detection, in decreasing score order
  std::vector<double> scores;
  std::int64_t ground_truth = 0;
};

// Greedy matching in decreasing score: each detection takes the unmatched ground-truth box of its
// image with the highest IoU, if that IoU reaches the threshold (COCO's rule).
Matching Match(const std::vector<GroundTruthBox>& gt, const std::vector<DetectedBox>& dets, double iou) {
  std::map<std::int64_t, std::vector<int>> gt_by_image;
  for (int i = 0; i < static_cast<int>(gt.size()); ++i) gt_by_image[gt[i].image_id].push_back(i);
  std::vector<int> order(dets.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return dets[a].score > dets[b].score; });
  std::vector<char> taken(gt.size(), 0);
  Matching m;
  m.ground_truth = static_cast<std::int64_t>(gt.size());
  for (int d : order) {
    int best = -1;
    double best_iou = iou;
    auto it = gt_by_image.find(dets[d].image_id);
    if (it != gt_by_image.end()) {
      for (int g : it->second) {
        if (taken[g]) continue;
        const double v = IoU(dets[d].box, gt[g].box);
        if (v >= best_iou) {
          best_iou = v;
          best = g;
        }
      }
    }
    if (best >= 0) taken[best] = 1;
    m.is_true_positive.push_back(best >= 0);
    m.scores.push_back(dets[d].score);
  }
  return m;
}

}  // namespace

double AveragePrecision(const std::vector<GroundTruthBox>& gt, const std::vector<DetectedBox>& dets, double iou) {
  if (gt.empty()) return 0;
  const Matching m = Match(gt, dets, iou);
  const std::size_t n = m.is_true_positive.size();
  std::vector<double> precision(n), recall(n);
  double tp = 0;
  for (std::size_t i = 0; i < n; ++i) {
    tp += m.is_true_positive[i];
    precision[i] = tp / static_cast<double>(i + 1);
    recall[i] = tp / static_cast<double>(m.ground_truth);
  }
  // Precision envelope: the best precision at any recall at least as high.
  for (std::size_t i = n; i-- > 1;) precision[i - 1] = std::max(precision[i - 1], precision[i]);
  double sum = 0;
  // pycocotools' recall points (numpy.linspace(0, 1, 101)), so AP reads as any COCO tool's would.
  const auto& points = CocoRecallThresholds();
  for (double r : points) {
    const auto it = std::lower_bound(recall.begin(), recall.end(), r);
    if (it != recall.end()) sum += precision[static_cast<std::size_t>(it - recall.begin())];
  }
  return sum / static_cast<double>(points.size());
}

std::vector<ClassDetectionMetrics> EvaluateDetections(const std::vector<GroundTruthBox>& gt_in,
                                                      const std::vector<DetectedBox>& dets_in,
                                                      const std::map<int, std::string>& categories,
                                                      const DetectionEvalOptions& options) {
  std::vector<GroundTruthBox> gt = gt_in;
  std::vector<DetectedBox> dets = dets_in;
  std::map<int, std::string> cats = categories;
  if (options.class_agnostic) {
    for (auto& g : gt) g.category_id = 0;
    for (auto& d : dets) d.category_id = 0;
    cats = {{0, "all"}};
  }
  std::vector<ClassDetectionMetrics> out;
  for (const auto& [id, name] : cats) {
    std::vector<GroundTruthBox> g;
    std::vector<DetectedBox> d;
    for (const auto& b : gt) if (b.category_id == id) g.push_back(b);
    for (const auto& b : dets) if (b.category_id == id) d.push_back(b);
    ClassDetectionMetrics m;
    m.category_id = id;
    m.name = name;
    m.ground_truth = static_cast<std::int64_t>(g.size());
    m.detections = static_cast<std::int64_t>(d.size());
    if (!g.empty()) {
      double sum = 0;
      const auto& thresholds = CocoIouThresholds();
      for (std::size_t k = 0; k < thresholds.size(); ++k) {
        const double ap = AveragePrecision(g, d, thresholds[k]);
        sum += ap;
        if (k == 0) m.ap50 = ap;
        if (k == 5) m.ap75 = ap;
      }
      m.ap = sum / static_cast<double>(thresholds.size());
    }
    std::vector<DetectedBox> confident;
    for (const auto& b : d) if (b.score >= options.score_threshold) confident.push_back(b);
    const Matching pr = Match(g, confident, options.pr_iou);
    m.true_positives = std::count(pr.is_true_positive.begin(), pr.is_true_positive.end(), 1);
    m.false_positives = static_cast<std::int64_t>(confident.size()) - m.true_positives;
    m.false_negatives = m.ground_truth - m.true_positives;
    m.precision = confident.empty() ? 0 : static_cast<double>(m.true_positives) / static_cast<double>(confident.size());
    m.recall = g.empty() ? 0 : static_cast<double>(m.true_positives) / static_cast<double>(g.size());
    out.push_back(m);
  }
  return out;
}

namespace {
nlohmann::json ReadJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw std::runtime_error(fmt::format("{}: not valid JSON: {}", path, e.what()));
  }
}

cv::Rect2d ReadBox(const nlohmann::json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 4) throw std::runtime_error(where + ": bbox must be [x, y, width, height]");
  const cv::Rect2d r(j[0].get<double>(), j[1].get<double>(), j[2].get<double>(), j[3].get<double>());
  if (r.width < 0 || r.height < 0) throw std::runtime_error(where + ": bbox has a negative size");
  return r;
}
}  // namespace

CocoGroundTruth ReadCocoGroundTruth(const std::string& path) {
  const auto j = ReadJson(path);
  CocoGroundTruth gt;
  try {
    for (const auto& img : j.at("images")) gt.image_files[img.at("id").get<std::int64_t>()] = img.value("file_name", "");
    for (const auto& c : j.at("categories")) gt.categories[c.at("id").get<int>()] = c.at("name").get<std::string>();
    const auto& anns = j.at("annotations");
    for (std::size_t i = 0; i < anns.size(); ++i) {
      const auto where = fmt::format("{}: annotations[{}]", path, i);
      GroundTruthBox b;
      b.image_id = anns[i].at("image_id").get<std::int64_t>();
      b.category_id = anns[i].at("category_id").get<int>();
      if (!gt.image_files.count(b.image_id)) throw std::runtime_error(fmt::format("{}: image_id {} is not in 'images'", where, b.image_id));
      if (!gt.categories.count(b.category_id)) throw std::runtime_error(fmt::format("{}: category_id {} is not in 'categories'", where, b.category_id));
      b.box = ReadBox(anns[i].at("bbox"), where);
      b.area_px2 = anns[i].value("area", b.box.width * b.box.height);
      b.is_crowd = anns[i].value("iscrowd", 0) != 0;
      gt.boxes.push_back(b);
    }
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(fmt::format("{}: not a COCO ground-truth file: {}", path, e.what()));
  }
  return gt;
}

std::int64_t ImageIdOfFile(const CocoGroundTruth& gt, const std::string& file) {
  std::vector<std::int64_t> same_name;
  const auto base = std::filesystem::path(file).filename();
  for (const auto& [id, f] : gt.image_files) {
    if (f == file) return id;
    if (std::filesystem::path(f).filename() == base) same_name.push_back(id);
  }
  if (same_name.size() == 1) return same_name.front();
  throw std::runtime_error("file_name '" + file + "' is " +
                           (same_name.empty() ? "not in the ground truth" : "ambiguous in the ground truth"));
}

std::vector<DetectedBox> ReadCocoResults(const std::string& path, const CocoGroundTruth& gt) {
  const auto j = ReadJson(path);
  if (!j.is_array()) throw std::runtime_error(path + ": a COCO results file is a JSON list of detections");
  // Results name their image by file (what `combmap detect` writes: the path it was given) or by
  // id. A file name wins over image_id, which only matches the ground truth's when `combmap
  // detect` was given it (--gt).
  std::vector<DetectedBox> out;
  for (std::size_t i = 0; i < j.size(); ++i) {
    const auto where = fmt::format("{}: [{}]", path, i);
    try {
      DetectedBox d;
      if (j[i].contains("file_name")) {
        try {
          d.image_id = ImageIdOfFile(gt, j[i].at("file_name").get<std::string>());
        } catch (const std::runtime_error& e) {
          throw std::runtime_error(where + ": " + e.what());
        }
      } else {
        d.image_id = j[i].at("image_id").get<std::int64_t>();
        if (!gt.image_files.count(d.image_id)) {
          throw std::runtime_error(fmt::format("{}: image_id {} is not in the ground truth's images (give `combmap detect` "
                                               "--gt, or name the image by file_name)", where, d.image_id));
        }
      }
      d.category_id = j[i].at("category_id").get<int>();
      d.box = ReadBox(j[i].at("bbox"), where);
      d.score = j[i].at("score").get<double>();
      out.push_back(d);
    } catch (const nlohmann::json::exception& e) {
      throw std::runtime_error(fmt::format("{}: {}", where, e.what()));
    }
  }
  return out;
}

std::string FormatDetectionTable(const std::vector<ClassDetectionMetrics>& metrics, const std::string& title) {
  auto pct = [](const std::optional<double>& v) { return v ? fmt::format("{:6.1f}", 100 * *v) : std::string("     -"); };
  std::string s = fmt::format("{}\n{:<20} {:>6} {:>6} {:>6} {:>6} {:>8} {:>8}\n", title, "class", "AP", "AP50", "P", "R",
                              "GT", "dets");
  for (const auto& m : metrics) {
    s += fmt::format("{:<20} {} {} {:6.1f} {:6.1f} {:8} {:8}\n", m.name, pct(m.ap), pct(m.ap50), 100 * m.precision,
                     100 * m.recall, m.ground_truth, m.detections);
  }
  return s;
}

}  // namespace combmap::eval

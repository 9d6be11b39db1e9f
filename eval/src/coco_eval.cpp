#include "combmap/eval/coco_eval.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cfloat>
#include <map>
#include <numeric>
#include <optional>
#include <stdexcept>

namespace combmap::eval {

std::vector<double> NumpyLinspace(double start, double stop, int num) {
  std::vector<double> v(static_cast<std::size_t>(std::max(num, 0)));
  const double step = num > 1 ? (stop - start) / (num - 1) : 0;
  for (int i = 0; i < num; ++i) v[static_cast<std::size_t>(i)] = i * step + start;
  if (num > 1) v.back() = stop;
  return v;
}

const std::vector<double>& CocoIouThresholds() {
  static const std::vector<double> t = NumpyLinspace(0.5, 0.95, 10);
  return t;
}

const std::vector<double>& CocoRecallThresholds() {
  static const std::vector<double> r = NumpyLinspace(0.0, 1.0, 101);
  return r;
}

const std::vector<CocoAreaRange>& CocoAreaRanges() {
  static const std::vector<CocoAreaRange> a = {
      {"all", 0, 1e10}, {"small", 0, 32.0 * 32}, {"medium", 32.0 * 32, 96.0 * 96}, {"large", 96.0 * 96, 1e10}};
  return a;
}

void CocoEvalOptions::Validate() const {
  if (max_dets.size() != 3) {
    throw std::invalid_argument(fmt::format("max_dets has {} values: must be 3 (pycocotools' 1,10,100)", max_dets.size()));
  }
  for (std::size_t i = 0; i < max_dets.size(); ++i) {
    if (max_dets[i] < 1) throw std::invalid_argument(fmt::format("max_dets[{}] = {} must be >= 1", i, max_dets[i]));
    if (i > 0 && max_dets[i] <= max_dets[i - 1]) {
      throw std::invalid_argument(fmt::format("max_dets[{}] = {} must be greater than max_dets[{}] = {}", i, max_dets[i],
                                              i - 1, max_dets[i - 1]));
    }
  }
}

namespace {

using GtList = std::vector<const GroundTruthBox*>;
using DetList = std::vector<const DetectedBox*>;

double GtArea(const GroundTruthBox& g) { return g.area_px2 >= 0 ? g.area_px2 : g.box.width * g.box.height; }

// IoU of boxes as pycocotools computes it (maskApi's bbIou): on a crowd box the union is the
// detection's own area, so a detection inside a crowd region overlaps it fully.
double CocoBoxIoU(const cv::Rect2d& d, const cv::Rect2d& g, bool crowd) {
  const double w = std::min(d.x + d.width, g.x + g.width) - std::max(d.x, g.x);
  if (w <= 0) return 0;
  const double h = std::min(d.y + d.height, g.y + g.height) - std::max(d.y, g.y);
  if (h <= 0) return 0;
  const double inter = w * h, det_area = d.width * d.height;
  return inter / (crowd ? det_area : det_area + g.width * g.height - inter);
}

// One image, one category, one area range (COCOeval.evaluateImg): which of the best max_det
// detections hit a ground-truth box at each IoU threshold, and which count neither way.
struct ImageEval {
  std::vector<double> scores;                       // best first
  std::vector<std::vector<char>> matched, ignored;  // [threshold][detection]
  std::int64_t gt_counted = 0;                      // ground truth neither crowd nor outside the range
};

std::vector<int> ByScoreDescending(const DetList& dets, int max_det) {
  std::vector<int> order(dets.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return dets[a]->score > dets[b]->score; });
  if (static_cast<int>(order.size()) > max_det) order.resize(static_cast<std::size_t>(max_det));
  return order;
}

std::optional<ImageEval> EvaluateImage(const GtList& gt_in, const DetList& det_in, const CocoAreaRange& range, int max_det) {
  if (gt_in.empty() && det_in.empty()) return std::nullopt;
  auto outside = [&](double area) { return area < range.min_area_px2 || area > range.max_area_px2; };
  // Ground truth that is crowd or outside the range goes last: a detection takes a counted box first.
  GtList gt = gt_in;
  std::vector<char> gt_ignored;
  std::stable_sort(gt.begin(), gt.end(), [&](const GroundTruthBox* a, const GroundTruthBox* b) {
    return !(a->is_crowd || outside(GtArea(*a))) && (b->is_crowd || outside(GtArea(*b)));
  });
  ImageEval e;
  for (const auto* g : gt) {
    gt_ignored.push_back(g->is_crowd || outside(GtArea(*g)));
    e.gt_counted += !gt_ignored.back();
  }
  const std::vector<int> order = ByScoreDescending(det_in, max_det);
  const std::size_t T = CocoIouThresholds().size(), D = order.size(), G = gt.size();
  std::vector<std::vector<double>> iou(D, std::vector<double>(G));
  for (std::size_t d = 0; d < D; ++d) {
    e.scores.push_back(det_in[order[d]]->score);
    for (std::size_t g = 0; g < G; ++g) iou[d][g] = CocoBoxIoU(det_in[order[d]]->box, gt[g]->box, gt[g]->is_crowd);
  }
  e.matched.assign(T, std::vector<char>(D, 0));
  e.ignored.assign(T, std::vector<char>(D, 0));
  for (std::size_t t = 0; t < T; ++t) {
    std::vector<char> taken(G, 0);
    for (std::size_t d = 0; d < D; ++d) {
      double best = std::min(CocoIouThresholds()[t], 1 - 1e-10);
      int m = -1;
      for (std::size_t g = 0; g < G; ++g) {
        if (taken[g] && !gt[g]->is_crowd) continue;           // a crowd box takes any number
        if (m > -1 && !gt_ignored[m] && gt_ignored[g]) break;  // a counted match beats every ignored box
        if (iou[d][g] < best) continue;
        best = iou[d][g];
        m = static_cast<int>(g);
      }
      if (m == -1) continue;
      e.matched[t][d] = 1;
      e.ignored[t][d] = gt_ignored[m];
      taken[m] = 1;
    }
    // An unmatched detection outside the area range is not a false positive there.
    for (std::size_t d = 0; d < D; ++d) {
      const cv::Rect2d& b = det_in[order[d]]->box;
      if (!e.matched[t][d] && outside(b.width * b.height)) e.ignored[t][d] = 1;
    }
  }
  return e;
}

struct PrecisionRecall {
  std::vector<std::vector<double>> precision;  // [threshold][recall threshold]
  std::vector<double> recall;                  // [threshold]
};

// COCOeval.accumulate for one category, area range and cap: every image's best max_det detections
// ranked together, the precision envelope, read at the recall thresholds.
std::optional<PrecisionRecall> Accumulate(const std::vector<const ImageEval*>& images, int max_det) {
  struct Ranked {
    const ImageEval* image;
    std::size_t d;
  };
  std::vector<Ranked> ranked;
  std::int64_t gt_counted = 0;
  for (const auto* e : images) {
    for (std::size_t d = 0; d < std::min(e->scores.size(), static_cast<std::size_t>(max_det)); ++d) ranked.push_back({e, d});
    gt_counted += e->gt_counted;
  }
  if (gt_counted == 0) return std::nullopt;
  std::stable_sort(ranked.begin(), ranked.end(),
                   [](const Ranked& a, const Ranked& b) { return a.image->scores[a.d] > b.image->scores[b.d]; });
  const auto& thresholds = CocoRecallThresholds();
  PrecisionRecall out;
  for (std::size_t t = 0; t < CocoIouThresholds().size(); ++t) {
    std::vector<double> rc, pr;
    double tp = 0, fp = 0;
    for (const auto& r : ranked) {
      if (!r.image->ignored[t][r.d]) (r.image->matched[t][r.d] ? tp : fp) += 1;
      rc.push_back(tp / static_cast<double>(gt_counted));
      pr.push_back(tp / (fp + tp + DBL_EPSILON));
    }
    out.recall.push_back(rc.empty() ? 0 : rc.back());
    for (std::size_t i = pr.size(); i-- > 1;) pr[i - 1] = std::max(pr[i - 1], pr[i]);
    std::vector<double> q(thresholds.size(), 0);
    for (std::size_t k = 0; k < thresholds.size(); ++k) {
      const auto at = std::lower_bound(rc.begin(), rc.end(), thresholds[k]);
      if (at == rc.end()) break;  // recall never reaches this threshold: precision 0 from here
      q[k] = pr[static_cast<std::size_t>(at - rc.begin())];
    }
    out.precision.push_back(std::move(q));
  }
  return out;
}

// The mean of the entries that are not -1 (COCOeval.summarize), -1 when there are none.
double MeanOfPresent(const std::vector<double>& values) {
  double sum = 0;
  int n = 0;
  for (double v : values) {
    if (v > -1) {
      sum += v;
      ++n;
    }
  }
  return n ? sum / n : -1;
}

struct Grouped {
  std::map<std::pair<std::int64_t, int>, GtList> gt;
  std::map<std::pair<std::int64_t, int>, DetList> dets;
};

Grouped GroupByImageAndCategory(const CocoGroundTruth& gt, const std::vector<DetectedBox>& detections) {
  Grouped g;
  for (const auto& b : gt.boxes) g.gt[{b.image_id, b.category_id}].push_back(&b);
  for (const auto& d : detections) g.dets[{d.image_id, d.category_id}].push_back(&d);
  return g;
}

}  // namespace

CocoEvalResult EvaluateCoco(const CocoGroundTruth& gt, const std::vector<DetectedBox>& detections,
                            const CocoEvalOptions& options) {
  options.Validate();
  const Grouped grouped = GroupByImageAndCategory(gt, detections);
  const auto& areas = CocoAreaRanges();
  CocoEvalResult r;
  r.T = static_cast<int>(CocoIouThresholds().size());
  r.R = static_cast<int>(CocoRecallThresholds().size());
  r.K = static_cast<int>(gt.categories.size());
  r.A = static_cast<int>(areas.size());
  r.M = static_cast<int>(options.max_dets.size());
  r.precision.assign(static_cast<std::size_t>(r.T * r.R * r.K * r.A * r.M), -1);
  r.recall.assign(static_cast<std::size_t>(r.T * r.K * r.A * r.M), -1);
  auto p_at = [&](int t, int q, int k, int a, int m) -> double& {
    return r.precision[static_cast<std::size_t>((((t * r.R + q) * r.K + k) * r.A + a) * r.M + m)];
  };
  auto r_at = [&](int t, int k, int a, int m) -> double& {
    return r.recall[static_cast<std::size_t>(((t * r.K + k) * r.A + a) * r.M + m)];
  };
  static const GtList kNoGt;
  static const DetList kNoDets;
  int k = 0;
  for (const auto& [category_id, name] : gt.categories) {
    CocoCategoryStats cs{.category_id = category_id, .name = name};
    for (int a = 0; a < r.A; ++a) {
      std::vector<ImageEval> evals;
      for (const auto& [image_id, file] : gt.image_files) {
        const auto g = grouped.gt.find({image_id, category_id});
        const auto d = grouped.dets.find({image_id, category_id});
        const GtList& gts = g == grouped.gt.end() ? kNoGt : g->second;
        const DetList& dets = d == grouped.dets.end() ? kNoDets : d->second;
        if (a == 0) {
          cs.ground_truth += static_cast<std::int64_t>(gts.size());
          cs.detections += static_cast<std::int64_t>(dets.size());
        }
        if (auto e = EvaluateImage(gts, dets, areas[a], options.max_dets.back())) evals.push_back(std::move(*e));
      }
      std::vector<const ImageEval*> present;
      for (const auto& e : evals) present.push_back(&e);
      for (int m = 0; m < r.M; ++m) {
        const auto pr = Accumulate(present, options.max_dets[m]);
        if (!pr) continue;
        for (int t = 0; t < r.T; ++t) {
          r_at(t, k, a, m) = pr->recall[t];
          for (int q = 0; q < r.R; ++q) p_at(t, q, k, a, m) = pr->precision[t][q];
        }
      }
    }
    r.categories.push_back(cs);
    ++k;
  }
  // Summaries: slices of the arrays, averaged over the entries that are not -1.
  auto ap = [&](std::optional<int> t_only, int k_only, int a, int m) {
    std::vector<double> v;
    for (int t = 0; t < r.T; ++t) {
      if (t_only && t != *t_only) continue;
      for (int q = 0; q < r.R; ++q) {
        for (int kk = 0; kk < r.K; ++kk) if (k_only < 0 || kk == k_only) v.push_back(p_at(t, q, kk, a, m));
      }
    }
    return MeanOfPresent(v);
  };
  auto ar = [&](int k_only, int a, int m) {
    std::vector<double> v;
    for (int t = 0; t < r.T; ++t) {
      for (int kk = 0; kk < r.K; ++kk) if (k_only < 0 || kk == k_only) v.push_back(r_at(t, kk, a, m));
    }
    return MeanOfPresent(v);
  };
  auto index_of = [](double iou) {
    const auto& t = CocoIouThresholds();
    return static_cast<int>(std::find(t.begin(), t.end(), iou) - t.begin());
  };
  const int last = r.M - 1, t50 = index_of(0.5), t75 = index_of(0.75);
  r.stats = {{"AP", ap({}, -1, 0, last)},        {"AP50", ap(t50, -1, 0, last)},     {"AP75", ap(t75, -1, 0, last)},
             {"AP_small", ap({}, -1, 1, last)},  {"AP_medium", ap({}, -1, 2, last)}, {"AP_large", ap({}, -1, 3, last)}};
  for (int m = 0; m < r.M; ++m) r.stats.emplace_back(fmt::format("AR@{}", options.max_dets[m]), ar(-1, 0, m));
  r.stats.insert(r.stats.end(), {{"AR_small", ar(-1, 1, last)}, {"AR_medium", ar(-1, 2, last)}, {"AR_large", ar(-1, 3, last)}});
  for (int kk = 0; kk < r.K; ++kk) {
    auto& c = r.categories[kk];
    c.ap = ap({}, kk, 0, last);
    c.ap50 = ap(t50, kk, 0, last);
    c.ap75 = ap(t75, kk, 0, last);
    c.ar = ar(kk, 0, last);
  }
  return r;
}

std::string FormatCocoSummary(const CocoEvalResult& result, const CocoEvalOptions& options) {
  std::string s;
  const int cap = options.max_dets.back();
  auto line = [&](bool is_ap, const std::string& iou, const std::string& area, int max_dets, double value) {
    s += fmt::format(" {:<18} {} @[ IoU={:<9} | area={:>6} | maxDets={:>3} ] = {:0.3f}\n",
                     is_ap ? "Average Precision" : "Average Recall", is_ap ? "(AP)" : "(AR)", iou, area, max_dets, value);
  };
  const auto& v = result.stats;
  line(true, "0.50:0.95", "all", cap, v[0].second);
  line(true, "0.50", "all", cap, v[1].second);
  line(true, "0.75", "all", cap, v[2].second);
  line(true, "0.50:0.95", "small", cap, v[3].second);
  line(true, "0.50:0.95", "medium", cap, v[4].second);
  line(true, "0.50:0.95", "large", cap, v[5].second);
  for (int m = 0; m < 3; ++m) line(false, "0.50:0.95", "all", options.max_dets[m], v[6 + m].second);
  line(false, "0.50:0.95", "small", cap, v[9].second);
  line(false, "0.50:0.95", "medium", cap, v[10].second);
  line(false, "0.50:0.95", "large", cap, v[11].second);
  s += fmt::format("\n{:<20} {:>7} {:>7} {:>7} {:>7} {:>8} {:>8}\n", "category", "AP", "AP50", "AP75", "AR", "GT", "dets");
  auto pct = [](double x) { return x < 0 ? std::string("      -") : fmt::format("{:7.1f}", 100 * x); };
  for (const auto& c : result.categories) {
    s += fmt::format("{:<20} {} {} {} {} {:8} {:8}\n", c.name, pct(c.ap), pct(c.ap50), pct(c.ap75), pct(c.ar),
                     c.ground_truth, c.detections);
  }
  return s;
}

}  // namespace combmap::eval

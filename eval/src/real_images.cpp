#include "combmap/eval/real_images.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "combmap/registration/cell_index.hpp"

namespace combmap::eval {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kCocoLikeFile = "marked_cells.json";

json ReadJson(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error(fmt::format("cannot read '{}'", file.string()));
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    throw std::runtime_error(fmt::format("{}: not valid JSON: {}", file.string(), e.what()));
  }
}

// IMAGE.json: [{center_x, center_y, radius, label}, ...] (Sturm 2025).
void ReadBiorobotics(const fs::path& file, MarkedImage* m) {
  const json j = ReadJson(file);
  if (!j.is_array()) throw std::runtime_error(fmt::format("{}: expected a list of cells {{center_x, center_y, radius}}", file.string()));
  for (std::size_t i = 0; i < j.size(); ++i) {
    const auto& c = j[i];
    if (!c.is_object() || !c.contains("center_x") || !c.contains("center_y") || !c["center_x"].is_number() ||
        !c["center_y"].is_number())
      throw std::runtime_error(fmt::format("{}: cell {} has no numeric center_x and center_y", file.string(), i));
    MarkedCell cell;
    cell.centre_px = {c["center_x"].get<double>(), c["center_y"].get<double>()};
    cell.radius_px = c.contains("radius") && c["radius"].is_number() ? c["radius"].get<double>() : 0;
    m->cells.push_back(cell);
  }
  m->format = "biorobotics";
  m->every_cell_marked = true;
  m->open_capped_from_grey = true;
}

// IMAGE_annotations.txt: "x y" per line, '#' comments; capped cells only.
void ReadBroodCounter(const fs::path& file, MarkedImage* m) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error(fmt::format("cannot read '{}'", file.string()));
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (const auto hash = line.find('#'); hash != std::string::npos) line.erase(hash);
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream ss(line);
    double x = 0, y = 0;
    std::string rest;
    if (!(ss >> x >> y) || (ss >> rest))
      throw std::runtime_error(fmt::format("{}:{}: expected 'x y', got '{}'", file.string(), n, line));
    MarkedCell cell;
    cell.centre_px = {x, y};
    cell.capped = true;
    m->cells.push_back(cell);
  }
  m->format = "brood-counter";
  m->every_cell_marked = false;
}

// marked_cells.json (COCO-like) entries for `image`; false when it does not list the image.
bool ReadCocoLike(const fs::path& file, const fs::path& image, MarkedImage* m) {
  const json j = ReadJson(file);
  if (!j.is_object() || !j.contains("images") || !j.contains("annotations"))
    throw std::runtime_error(fmt::format("{}: expected COCO-like {{images, annotations, categories}}", file.string()));
  std::int64_t id = -1;
  for (const auto& im : j["images"]) {
    if (!im.contains("file_name") || !im.contains("id"))
      throw std::runtime_error(fmt::format("{}: every image needs id and file_name", file.string()));
    if (fs::path(im["file_name"].get<std::string>()).filename() != image.filename()) continue;
    id = im["id"].get<std::int64_t>();
    if (im.contains("scale_um_per_px")) m->scale_mm_per_px = im["scale_um_per_px"].get<double>() / 1000.0;
    m->every_cell_marked = im.value("every_cell_marked", true);
  }
  if (id < 0) return false;
  for (const auto& a : j["annotations"]) {
    if (a.value("image_id", std::int64_t{-1}) != id) continue;
    const auto& b = a.at("bbox");
    if (!b.is_array() || b.size() != 4) throw std::runtime_error(fmt::format("{}: annotation bbox must be [x, y, w, h]", file.string()));
    const int category = a.value("category_id", 0);
    if (category != 1 && category != 2)
      throw std::runtime_error(fmt::format("{}: category_id {} (1 = open_cell, 2 = capped_cell)", file.string(), category));
    MarkedCell cell;
    const double x = b[0].get<double>(), y = b[1].get<double>(), w = b[2].get<double>(), h = b[3].get<double>();
    cell.centre_px = {x + w / 2, y + h / 2};
    cell.radius_px = std::max(w, h) / 2;
    cell.capped = category == 2;
    m->cells.push_back(cell);
  }
  m->format = kCocoLikeFile;
  return true;
}

bool IsImageFile(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".tif" || ext == ".tiff";
}

std::string Pct(const std::optional<double>& v) { return v ? fmt::format("{:5.1f}", 100 * *v) : "  n/a"; }

}  // namespace

MarkedImage ReadMarkedImage(const fs::path& image) {
  MarkedImage m;
  m.image_file = image;
  const fs::path bio = fs::path(image).replace_extension(".json");
  const fs::path brood = image.parent_path() / (image.stem().string() + "_annotations.txt");
  const fs::path coco = image.parent_path() / kCocoLikeFile;
  if (fs::exists(coco) && ReadCocoLike(coco, image, &m)) {
    m.marks_file = coco;
  } else if (fs::exists(bio)) {
    m.marks_file = bio;
    ReadBiorobotics(bio, &m);
  } else if (fs::exists(brood)) {
    m.marks_file = brood;
    ReadBroodCounter(brood, &m);
  } else {
    throw std::runtime_error(fmt::format(
        "{}: no marked cells for this image (looked for {}, {} and an entry in {}); every image of the folder must have its marks",
        image.string(), bio.filename().string(), brood.filename().string(), coco.string()));
  }
  if (m.cells.empty()) throw std::runtime_error(fmt::format("{}: marks no cell of {}", m.marks_file.string(), image.string()));
  return m;
}

std::vector<MarkedImage> ReadMarkedFolder(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw std::runtime_error(fmt::format("'{}' is not a folder of marked images", dir.string()));
  std::vector<fs::path> images;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && IsImageFile(e.path())) images.push_back(e.path());
  std::sort(images.begin(), images.end());
  if (images.empty()) throw std::runtime_error(fmt::format("'{}' holds no image (.png, .jpg, .tif)", dir.string()));
  std::vector<MarkedImage> out;
  for (const auto& p : images) out.push_back(ReadMarkedImage(p));
  return out;
}

double MedianSpacingPx(const std::vector<MarkedCell>& cells) {
  if (cells.size() < 2) return 0;
  std::vector<registration::CellPoint> points(cells.size());
  for (std::size_t i = 0; i < cells.size(); ++i) points[i].position_mm = cells[i].centre_px;
  const registration::CellIndex index(std::move(points));
  std::vector<double> d;
  for (const auto& c : cells) {
    const auto near = index.WithinRadius(c.centre_px, 1e9);
    if (near.size() > 1) d.push_back((index.points()[near[1]].position_mm - c.centre_px).norm());
  }
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

double ScaleMmPerPx(const MarkedImage& marks) {
  if (marks.scale_mm_per_px > 0) return marks.scale_mm_per_px;
  const double spacing = MedianSpacingPx(marks.cells);
  if (!(spacing > 0))
    throw std::runtime_error(fmt::format("{}: too few marks to measure the scale; give scale_um_per_px", marks.marks_file.string()));
  return kWorkerCellSpacingMm / spacing;
}

void SplitOpenCappedByGrey(const cv::Mat& grey, MarkedImage* marks) {
  const double spacing = MedianSpacingPx(marks->cells);
  std::vector<std::uint8_t> means;
  for (const auto& c : marks->cells) {
    const double r = 0.6 * (c.radius_px > 0 ? c.radius_px : 0.43 * spacing);
    const cv::Rect box = cv::Rect(cvFloor(c.centre_px.x() - r), cvFloor(c.centre_px.y() - r), cvCeil(2 * r) + 1, cvCeil(2 * r) + 1) &
                         cv::Rect(0, 0, grey.cols, grey.rows);
    if (box.empty()) {
      means.push_back(0);
      continue;
    }
    cv::Mat roi_mask = cv::Mat::zeros(box.size(), CV_8U);
    cv::circle(roi_mask, cv::Point(cvRound(c.centre_px.x()) - box.x, cvRound(c.centre_px.y()) - box.y), std::max(1, cvRound(r)),
               cv::Scalar(255), cv::FILLED);
    means.push_back(cv::saturate_cast<std::uint8_t>(cv::mean(grey(box), roi_mask)[0]));
  }
  cv::Mat row(1, static_cast<int>(means.size()), CV_8U, means.data()), split;
  const double threshold = cv::threshold(row, split, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
  for (std::size_t i = 0; i < means.size(); ++i) marks->cells[i].capped = means[i] > threshold;
}

RealImageScore ScoreRealImage(const MarkedImage& marks, const std::vector<Detection>& detections,
                              const std::vector<bool>& called_capped, const RealScoreOptions& o, RealImageMatch* match) {
  RealImageScore s;
  s.image = marks.image_file.filename().string();
  s.scale_mm_per_px = ScaleMmPerPx(marks);
  s.spacing_px = MedianSpacingPx(marks.cells);
  if (!(s.spacing_px > 0)) s.spacing_px = kWorkerCellSpacingMm / s.scale_mm_per_px;
  s.every_cell_marked = marks.every_cell_marked;
  s.marked = static_cast<int>(marks.cells.size());
  for (const auto& c : marks.cells) (c.capped ? s.marked_capped : s.marked_open)++;
  std::vector<registration::CellPoint> points(marks.cells.size());
  for (std::size_t i = 0; i < marks.cells.size(); ++i) points[i].position_mm = marks.cells[i].centre_px;
  const registration::CellIndex index(std::move(points));
  RealImageMatch m;
  m.detection_of_mark.assign(marks.cells.size(), -1);
  m.mark_of_detection.assign(detections.size(), -2);
  m.outside.assign(detections.size(), false);
  // One to one, closest pairs first.
  struct Pair {
    double d;
    int det, mark;
  };
  std::vector<Pair> pairs;
  const double match_px = o.match_spacing * s.spacing_px;
  for (std::size_t i = 0; i < detections.size(); ++i) {
    if (detections[i].score < o.score_threshold) continue;
    ++s.detections;
    m.mark_of_detection[i] = -1;
    const auto& p = detections[i].centre_px;
    m.outside[i] = index.Nearest(p, o.region_spacing * s.spacing_px) < 0;
    for (int k : index.WithinRadius(p, match_px)) pairs.push_back({(index.points()[k].position_mm - p).norm(), static_cast<int>(i), k});
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.d < b.d; });
  for (const Pair& p : pairs) {
    if (m.mark_of_detection[p.det] >= 0 || m.detection_of_mark[p.mark] >= 0) continue;
    m.mark_of_detection[p.det] = p.mark;
    m.detection_of_mark[p.mark] = p.det;
    m.outside[p.det] = false;
  }
  for (std::size_t i = 0; i < detections.size(); ++i) {
    if (m.mark_of_detection[i] == -2) continue;
    if (m.mark_of_detection[i] >= 0) {
      const MarkedCell& cell = marks.cells[m.mark_of_detection[i]];
      ++s.matched;
      (cell.capped ? s.matched_capped : s.matched_open)++;
      if (i < called_capped.size()) {
        if (cell.capped) {
          ++s.classified_capped;
          s.capped_called_capped += called_capped[i];
        } else {
          ++s.classified_open;
          s.open_called_open += !called_capped[i];
        }
      }
    } else if (m.outside[i]) {
      ++s.outside_region;
    } else if (marks.every_cell_marked) {
      ++s.false_positives;
    } else {
      ++s.outside_region;  // only some cells are marked: an unmatched detection may be a real unmarked cell
    }
  }
  if (match) *match = std::move(m);
  return s;
}

cv::Mat DrawRealOverlay(const cv::Mat& grey, const MarkedImage& marks, const std::vector<Detection>& detections,
                        const std::vector<bool>& called_capped, const RealImageMatch& match, const RealImageScore& score) {
  cv::Mat out;
  cv::cvtColor(grey, out, cv::COLOR_GRAY2BGR);
  const int thick = std::max(1, cvRound(score.spacing_px / 25));
  const cv::Scalar green(60, 200, 60), yellow(0, 220, 255), red(40, 40, 230), blue(255, 120, 0), grey_c(160, 160, 160);
  for (std::size_t i = 0; i < detections.size(); ++i) {
    if (match.mark_of_detection[i] == -2) continue;
    const auto& d = detections[i];
    cv::Scalar colour = grey_c;
    if (match.mark_of_detection[i] >= 0) {
      const bool agree = i >= called_capped.size() || called_capped[i] == marks.cells[match.mark_of_detection[i]].capped;
      colour = agree ? green : yellow;
    } else if (!match.outside[i] && marks.every_cell_marked) {
      colour = red;
    }
    cv::circle(out, cv::Point(cvRound(d.centre_px.x()), cvRound(d.centre_px.y())), std::max(2, cvRound(d.radius_px)), colour, thick,
               cv::LINE_AA);
  }
  for (std::size_t k = 0; k < marks.cells.size(); ++k) {
    const auto& c = marks.cells[k];
    const cv::Point p(cvRound(c.centre_px.x()), cvRound(c.centre_px.y()));
    const int r = std::max(2, cvRound(score.spacing_px / 12));
    if (match.detection_of_mark[k] < 0) {
      cv::drawMarker(out, p, blue, cv::MARKER_TILTED_CROSS, 4 * r, thick + 1, cv::LINE_AA);
    } else {
      cv::circle(out, p, r, c.capped ? cv::Scalar(255, 255, 255) : cv::Scalar(0, 0, 0), cv::FILLED, cv::LINE_AA);
    }
  }
  // Legend.
  const double s = std::max(0.5, out.cols / 1800.0);
  const std::vector<std::pair<std::string, cv::Scalar>> lines = {
      {fmt::format("{}  ({:.0f} um/px)", score.image, 1000 * score.scale_mm_per_px), {}},
      {fmt::format("precision {}  recall all {}  open {}  capped {}", Pct(score.precision()), Pct(score.recall_all()),
                   Pct(score.recall_open()), Pct(score.recall_capped())), {}},
      {"matched (classifier agrees)", green},
      {"matched, classifier says otherwise", yellow},
      {"false positive", red},
      {"missed mark", blue}};
  const int line_h = cvRound(30 * s), pad = cvRound(10 * s);
  cv::rectangle(out, cv::Rect(0, 0, cvRound(820 * s), line_h * static_cast<int>(lines.size()) + 2 * pad), cv::Scalar(255, 255, 255),
                cv::FILLED);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const cv::Point at(pad + (i >= 2 ? cvRound(30 * s) : 0), pad + line_h * static_cast<int>(i + 1) - cvRound(8 * s));
    if (i >= 2) cv::circle(out, at + cv::Point(-cvRound(16 * s), -cvRound(8 * s)), cvRound(9 * s), lines[i].second, cv::FILLED);
    cv::putText(out, lines[i].first, at, cv::FONT_HERSHEY_SIMPLEX, 0.7 * s, cv::Scalar(20, 20, 20), std::max(1, cvRound(1.5 * s)),
                cv::LINE_AA);
  }
  return out;
}

namespace {

// The counts of several images as one (the pooled row); every_cell_marked only if every image is.
RealImageScore Pooled(const std::vector<RealImageScore>& scores) {
  RealImageScore all;
  all.image = "all images (pooled)";
  for (const auto& s : scores) {
    for (auto field : {&RealImageScore::marked, &RealImageScore::marked_open, &RealImageScore::marked_capped,
                       &RealImageScore::detections, &RealImageScore::outside_region, &RealImageScore::matched,
                       &RealImageScore::matched_open, &RealImageScore::matched_capped, &RealImageScore::false_positives,
                       &RealImageScore::classified_capped, &RealImageScore::capped_called_capped,
                       &RealImageScore::classified_open, &RealImageScore::open_called_open})
      all.*field += s.*field;
    all.every_cell_marked = all.every_cell_marked && s.every_cell_marked;
  }
  return all;
}

std::string ScoreRow(const RealImageScore& s, const std::string& um_per_px) {
  return fmt::format("{:<28} {:>6} {:>6} {:>5} {:>5} {:>6} {:>5} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6}\n", s.image, um_per_px, s.marked,
                     s.marked_open, s.marked_capped, s.detections, s.outside_region, Pct(s.precision()), Pct(s.recall_all()), Pct(s.recall_open()),
                     Pct(s.recall_capped()), Pct(s.capped_agreement()), Pct(s.open_agreement()));
}

}  // namespace

std::string FormatRealScores(const std::vector<RealImageScore>& scores) {
  std::string t = fmt::format("{:<28} {:>6} {:>6} {:>5} {:>5} {:>6} {:>5} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6}\n", "image", "um/px",
                              "marked", "open", "capd", "dets", "out", "prec%", "rec%", "open%", "capd%", "c->c%", "o->o%");
  for (const auto& s : scores) t += ScoreRow(s, fmt::format("{:.1f}", 1000 * s.scale_mm_per_px));
  t += ScoreRow(Pooled(scores), "");
  t += "out: detections outside the marked region (no cell is marked there, so they are not scored);\n"
       "prec: matched / (matched + detections on no mark in the marked region), images with every cell marked;\n"
       "rec: matched / marked (all, open, capped); c->c: capped marks the classifier calls capped_brood or honey;\n"
       "o->o: open marks it calls neither. n/a: not defined for the image's marks.\n";
  return t;
}

}  // namespace combmap::eval

#include "combmap/eval/real_images.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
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
    if (category < 1 || category > 4)
      throw std::runtime_error(fmt::format("{}: category_id {} (1 = open_cell, 2 = capped_cell, 3 = cell_under_bee, 4 = unclear_cell)",
                                           file.string(), category));
    MarkedCell cell;
    const double x = b[0].get<double>(), y = b[1].get<double>(), w = b[2].get<double>(), h = b[3].get<double>();
    cell.centre_px = {x + w / 2, y + h / 2};
    cell.radius_px = std::max(w, h) / 2;
    cell.capped = category == 2;
    cell.hidden = category == 3;
    cell.unclear = category == 4;
    m->cells.push_back(cell);
  }
  m->format = kCocoLikeFile;
  return true;
}

// The file_name of every image marked_cells.json lists, in its order.
std::vector<std::string> CocoLikeImageNames(const fs::path& file) {
  const json j = ReadJson(file);
  if (!j.is_object() || !j.contains("images") || !j["images"].is_array())
    throw std::runtime_error(fmt::format("{}: expected COCO-like {{images, annotations, categories}}", file.string()));
  std::vector<std::string> names;
  for (const auto& im : j["images"]) {
    if (!im.is_object() || !im.contains("file_name") || !im["file_name"].is_string())
      throw std::runtime_error(fmt::format("{}: every image needs id and file_name", file.string()));
    names.push_back(im["file_name"].get<std::string>());
  }
  return names;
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

namespace {

// marked_cells.json in `dir`, its images in `images_dir`.
std::vector<MarkedImage> ReadMarksApart(const fs::path& dir, const fs::path& images_dir) {
  const fs::path coco = dir / kCocoLikeFile;
  if (!fs::exists(coco))
    throw std::runtime_error(fmt::format("'{}' has no {}: marks kept apart from their images are read from that file", dir.string(),
                                         kCocoLikeFile));
  if (!fs::is_directory(images_dir))
    throw std::runtime_error(fmt::format("images folder '{}' not found: {} names images kept there", images_dir.string(), coco.string()));
  std::vector<MarkedImage> out;
  for (const auto& name : CocoLikeImageNames(coco)) {
    const fs::path image = images_dir / fs::path(name).filename();
    if (!fs::exists(image))
      throw std::runtime_error(fmt::format("{}: image '{}' not found in '{}'", coco.string(), name, images_dir.string()));
    MarkedImage m;
    m.image_file = image;
    m.marks_file = coco;
    ReadCocoLike(coco, image, &m);
    if (m.cells.empty()) throw std::runtime_error(fmt::format("{}: marks no cell of {}", coco.string(), image.string()));
    out.push_back(std::move(m));
  }
  if (out.empty()) throw std::runtime_error(fmt::format("{}: lists no image", coco.string()));
  return out;
}

}  // namespace

std::vector<MarkedImage> ReadMarkedFolder(const fs::path& dir, const fs::path& images_dir) {
  if (!fs::is_directory(dir)) throw std::runtime_error(fmt::format("'{}' is not a folder of marked images", dir.string()));
  if (!images_dir.empty()) return ReadMarksApart(dir, images_dir);
  std::vector<fs::path> images;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && IsImageFile(e.path())) images.push_back(e.path());
  std::sort(images.begin(), images.end());
  if (images.empty()) throw std::runtime_error(fmt::format("'{}' holds no image (.png, .jpg, .tif)", dir.string()));
  std::vector<MarkedImage> out;
  for (const auto& p : images) out.push_back(ReadMarkedImage(p));
  return out;
}

std::vector<double> NearestNeighbourDistancesPx(const std::vector<Eigen::Vector2d>& centres_px) {
  std::vector<double> d;
  if (centres_px.size() < 2) return d;
  std::vector<registration::CellPoint> points(centres_px.size());
  for (std::size_t i = 0; i < centres_px.size(); ++i) points[i].position_mm = centres_px[i];
  const registration::CellIndex index(std::move(points));
  for (const auto& c : centres_px) {
    const auto near = index.WithinRadius(c, 1e9);
    if (near.size() > 1) d.push_back((index.points()[near[1]].position_mm - c).norm());
  }
  return d;
}

double MedianSpacingPx(const std::vector<MarkedCell>& cells) {
  if (cells.size() < 2) return 0;
  std::vector<Eigen::Vector2d> centres;
  for (const auto& c : cells) centres.push_back(c.centre_px);
  std::vector<double> d = NearestNeighbourDistancesPx(centres);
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

cv::Mat LoadMarkedImageGrey(MarkedImage* marks) {
  cv::Mat grey = cv::imread(marks->image_file.string(), cv::IMREAD_GRAYSCALE);
  if (grey.empty()) throw std::runtime_error(marks->image_file.string() + ": cannot read the image");
  if (marks->open_capped_from_grey) SplitOpenCappedByGrey(grey, marks);
  marks->image_size = grey.size();
  return grey;
}

std::vector<Detection> MarksAsDetections(const MarkedImage& marks) {
  const double spacing = MedianSpacingPx(marks.cells);
  std::vector<Detection> out;
  for (const auto& c : marks.cells) {
    if (c.hidden) continue;  // under a bee: nothing of the cell to classify
    Detection d;
    d.centre_px = c.centre_px;
    d.radius_px = c.radius_px > 0 ? c.radius_px : 0.43 * spacing;
    d.box_px = cv::Rect2d(c.centre_px.x() - d.radius_px, c.centre_px.y() - d.radius_px, 2 * d.radius_px, 2 * d.radius_px);
    d.score = 1.0f;
    out.push_back(d);
  }
  return out;
}

namespace {

// One to one, closest pairs first: each detection at score >= threshold takes the nearest free mark
// within match_spacing of the spacing; `outside` marks those farther than region_spacing from every
// mark, or centred beyond the image (no cell is marked there), that match none.
RealImageMatch MatchToMarks(const MarkedImage& marks, const registration::CellIndex& index, const std::vector<Detection>& detections,
                            const RealScoreOptions& o, double spacing_px) {
  RealImageMatch m;
  m.detection_of_mark.assign(marks.cells.size(), -1);
  m.mark_of_detection.assign(detections.size(), -2);
  m.outside.assign(detections.size(), false);
  m.on_bee.assign(detections.size(), false);
  struct Pair {
    double d;
    int det, mark;
  };
  std::vector<Pair> pairs;
  const double match_px = o.match_spacing * spacing_px;
  for (std::size_t i = 0; i < detections.size(); ++i) {
    if (detections[i].score < o.score_threshold) continue;
    m.mark_of_detection[i] = -1;
    const auto& p = detections[i].centre_px;
    const int nearest = index.Nearest(p, o.region_spacing * spacing_px);
    const bool beyond_image = !marks.image_size.empty() && (p.x() < 0 || p.y() < 0 || p.x() >= marks.image_size.width ||
                                                            p.y() >= marks.image_size.height);
    m.outside[i] = nearest < 0 || beyond_image;  // beyond the image: a match below may still put it on a mark
    m.on_bee[i] = nearest >= 0 && marks.cells[nearest].hidden;
    for (int k : index.WithinRadius(p, match_px)) pairs.push_back({(index.points()[k].position_mm - p).norm(), static_cast<int>(i), k});
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.d < b.d; });
  for (const Pair& p : pairs) {
    if (m.mark_of_detection[p.det] >= 0 || m.detection_of_mark[p.mark] >= 0) continue;
    m.mark_of_detection[p.det] = p.mark;
    m.detection_of_mark[p.mark] = p.det;
    m.outside[p.det] = false;
    m.on_bee[p.det] = marks.cells[p.mark].hidden;
  }
  return m;
}

}  // namespace

std::vector<Detection> LocatedCells(const std::vector<Detection>& detections, const std::vector<Detection>& proposed) {
  std::vector<Detection> located = detections;
  for (const auto& p : proposed) {
    const bool known = std::any_of(detections.begin(), detections.end(), [&](const Detection& d) {
      return (d.centre_px - p.centre_px).norm() < 0.1 * std::max(1.0, p.radius_px);
    });
    if (!known) located.push_back(p);
  }
  return located;
}

namespace {

void CountLocated(const MarkedImage& marks, const RealImageMatch& m, RealImageScore* s) {
  for (std::size_t i = 0; i < m.mark_of_detection.size(); ++i) {
    const int k = m.mark_of_detection[i];
    if (k == -2 || (k < 0 && m.outside[i])) continue;
    ++s->located;
    if (k >= 0) {
      ++s->located_matched;
      s->located_matched_hidden += marks.cells[k].hidden;
    } else if (marks.every_cell_marked) {
      ++s->located_false;
    }
  }
}

}  // namespace

std::string LocatedCsv(const MarkedImage& marks, const std::vector<Detection>& located, const RealImageMatch& m) {
  std::string csv = "row,index,x_px,y_px,kind,score,match\n";  // match: the cell on a mark / the mark of a cell; -1 none, -2 below the score, -3 outside the marked region
  for (std::size_t k = 0; k < marks.cells.size(); ++k) {
    const MarkedCell& c = marks.cells[k];
    csv += fmt::format("mark,{},{:.1f},{:.1f},{},,{}\n", k, c.centre_px.x(), c.centre_px.y(),
                       c.hidden ? "under_bee" : c.unclear ? "unclear" : c.capped ? "capped" : "open", k < m.detection_of_mark.size() ? m.detection_of_mark[k] : -1);
  }
  for (std::size_t i = 0; i < located.size(); ++i) {
    const Detection& d = located[i];
    const char* kind = d.source == DetectionSource::kDetector ? "detector"
                       : d.detection_class == DetectionClass::kFullyVisible ? "lattice_seen"
                                                                              : "lattice_geometry";
    const int mark = i < m.mark_of_detection.size() ? m.mark_of_detection[i] : -1;
    csv += fmt::format("cell,{},{:.1f},{:.1f},{},{:.3f},{}\n", i, d.centre_px.x(), d.centre_px.y(), kind, d.score,
                       mark == -1 && i < m.outside.size() && m.outside[i] ? -3 : mark);
  }
  return csv;
}

RealImageScore ScoreRealImage(const MarkedImage& marks, const std::vector<Detection>& detections,
                              const std::vector<bool>& called_capped, const RealScoreOptions& o, RealImageMatch* match,
                              const std::vector<Detection>& proposed, RealImageMatch* located_match) {
  RealImageScore s;
  s.image = marks.image_file.filename().string();
  s.scale_mm_per_px = ScaleMmPerPx(marks);
  s.spacing_px = MedianSpacingPx(marks.cells);
  if (!(s.spacing_px > 0)) s.spacing_px = kWorkerCellSpacingMm / s.scale_mm_per_px;
  s.every_cell_marked = marks.every_cell_marked;
  for (const auto& c : marks.cells) {
    if (c.hidden) {
      ++s.marked_hidden;
    } else {
      ++s.marked;
      (c.unclear ? s.marked_unclear : c.capped ? s.marked_capped : s.marked_open)++;
    }
  }
  std::vector<registration::CellPoint> points(marks.cells.size());
  for (std::size_t i = 0; i < marks.cells.size(); ++i) points[i].position_mm = marks.cells[i].centre_px;
  const registration::CellIndex index(std::move(points));
  RealImageMatch m = MatchToMarks(marks, index, detections, o, s.spacing_px);
  for (std::size_t i = 0; i < detections.size(); ++i) {
    if (m.mark_of_detection[i] == -2) continue;
    ++s.detections;
    if (m.mark_of_detection[i] >= 0) {
      const MarkedCell& cell = marks.cells[m.mark_of_detection[i]];
      if (cell.hidden) {
        ++s.matched_hidden;
        ++s.on_bee;
        continue;
      }
      ++s.matched;
      (cell.unclear ? s.matched_unclear : cell.capped ? s.matched_capped : s.matched_open)++;
      if (i < called_capped.size()) {
        if (cell.unclear) {  // no truth to agree with: counted apart
          ++s.classified_unclear;
          s.unclear_called_capped += called_capped[i];
        } else if (cell.capped) {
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
      s.on_bee += m.on_bee[i];
    } else {
      ++s.outside_region;  // only some cells are marked: an unmatched detection may be a real unmarked cell
    }
  }
  // Located: the same matching over the detections and the proposals, hidden marks included.
  const RealImageMatch lm = proposed.empty() ? m : MatchToMarks(marks, index, LocatedCells(detections, proposed), o, s.spacing_px);
  CountLocated(marks, lm, &s);
  if (located_match) *located_match = lm;
  if (match) *match = std::move(m);
  return s;
}

cv::Mat DrawRealOverlay(const cv::Mat& grey, const MarkedImage& marks, const std::vector<Detection>& detections,
                        const std::vector<bool>& called_capped, const RealImageMatch& match, const RealImageScore& score,
                        const std::vector<Detection>& proposed, const RealImageMatch* located_match) {
  cv::Mat out;
  cv::cvtColor(grey, out, cv::COLOR_GRAY2BGR);
  const int thick = std::max(1, cvRound(score.spacing_px / 25));
  const cv::Scalar green(60, 200, 60), yellow(0, 220, 255), red(40, 40, 230), blue(255, 120, 0), grey_c(160, 160, 160),
      orange(0, 140, 255), magenta(220, 60, 220);
  const auto at = [](const Eigen::Vector2d& p) { return cv::Point(cvRound(p.x()), cvRound(p.y())); };
  for (std::size_t i = 0; i < detections.size(); ++i) {
    if (match.mark_of_detection[i] == -2) continue;
    const auto& d = detections[i];
    cv::Scalar colour = grey_c;
    if (match.on_bee[i]) {
      colour = orange;
    } else if (match.mark_of_detection[i] >= 0) {
      const MarkedCell& cell = marks.cells[match.mark_of_detection[i]];
      const bool agree = i >= called_capped.size() || cell.unclear || called_capped[i] == cell.capped;
      colour = agree ? green : yellow;
    } else if (!match.outside[i] && marks.every_cell_marked) {
      colour = red;
    }
    cv::circle(out, at(d.centre_px), std::max(2, cvRound(d.radius_px)), colour, thick, cv::LINE_AA);
  }
  for (const auto& p : proposed) cv::circle(out, at(p.centre_px), std::max(2, cvRound(0.8 * p.radius_px)), magenta, 1, cv::LINE_AA);
  const std::vector<int>& located_of_mark = located_match ? located_match->detection_of_mark : match.detection_of_mark;
  for (std::size_t k = 0; k < marks.cells.size(); ++k) {
    const auto& c = marks.cells[k];
    const cv::Point p = at(c.centre_px);
    const int r = std::max(2, cvRound(score.spacing_px / 12));
    if (c.hidden) {
      cv::circle(out, p, r, magenta, located_of_mark[k] >= 0 ? cv::FILLED : thick + 1, cv::LINE_AA);
    } else if (match.detection_of_mark[k] < 0) {
      cv::drawMarker(out, p, blue, cv::MARKER_TILTED_CROSS, 4 * r, thick + 1, cv::LINE_AA);
    } else {
      const cv::Scalar dot = c.unclear ? cv::Scalar(128, 128, 128) : c.capped ? cv::Scalar(255, 255, 255) : cv::Scalar(0, 0, 0);
      cv::circle(out, p, r, dot, cv::FILLED, cv::LINE_AA);
    }
  }
  // Legend.
  const double s = std::max(0.5, out.cols / 1800.0);
  std::vector<std::pair<std::string, cv::Scalar>> lines = {
      {fmt::format("{}  ({:.0f} um/px)", score.image, 1000 * score.scale_mm_per_px), {}},
      {fmt::format("precision {}  recall all {}  open {}  capped {}", Pct(score.precision()), Pct(score.recall_all()),
                   Pct(score.recall_open()), Pct(score.recall_capped())), {}},
      {fmt::format("on bees {}  located {} of all cells (under bees {}) at precision {}", score.on_bee, Pct(score.recall_located()),
                   Pct(score.recall_hidden_located()), Pct(score.precision_located())), {}},
      {"matched (classifier agrees)", green},
      {"matched, classifier says otherwise", yellow},
      {"false positive", red},
      {"on a bee (a cell under it, or nearest one)", orange},
      {"missed mark", blue},
      {"cell under a bee: located (filled) / not (ring)", magenta},
      {"the lattice's cell on geometry alone: located, not seen (thin ring)", magenta}};
  if (score.marked_unclear > 0)  // before the thin-ring line, which stays last
    lines.insert(lines.end() - 1, {"unclear mark, detected (grey dot): no open-vs-capped truth", cv::Scalar(128, 128, 128)});
  const int line_h = cvRound(30 * s), pad = cvRound(10 * s);
  cv::rectangle(out, cv::Rect(0, 0, cvRound(1050 * s), line_h * static_cast<int>(lines.size()) + 2 * pad), cv::Scalar(255, 255, 255),
                cv::FILLED);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const cv::Point at(pad + (i >= 3 ? cvRound(30 * s) : 0), pad + line_h * static_cast<int>(i + 1) - cvRound(8 * s));
    const bool thin_ring = i + 1 == lines.size();  // drawn as the geometry-only cells are, so it reads as their key
    if (i >= 3)
      cv::circle(out, at + cv::Point(-cvRound(16 * s), -cvRound(8 * s)), cvRound(9 * s), lines[i].second, thin_ring ? 1 : cv::FILLED,
                 cv::LINE_AA);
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
                       &RealImageScore::classified_open, &RealImageScore::open_called_open, &RealImageScore::marked_hidden,
                       &RealImageScore::matched_hidden, &RealImageScore::on_bee, &RealImageScore::located,
                       &RealImageScore::located_matched, &RealImageScore::located_matched_hidden, &RealImageScore::located_false,
                       &RealImageScore::marked_unclear, &RealImageScore::matched_unclear, &RealImageScore::classified_unclear,
                       &RealImageScore::unclear_called_capped})
      all.*field += s.*field;
    all.every_cell_marked = all.every_cell_marked && s.every_cell_marked;
  }
  return all;
}

std::string ScoreRow(const RealImageScore& s, const std::string& um_per_px) {
  return fmt::format("{:<28} {:>6} {:>6} {:>5} {:>5} {:>6} {:>5} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>5} {:>5} {:>6} {:>6} {:>6}\n",
                     s.image, um_per_px, s.marked, s.marked_open, s.marked_capped, s.detections, s.outside_region, Pct(s.precision()),
                     Pct(s.recall_all()), Pct(s.recall_open()), Pct(s.recall_capped()), Pct(s.capped_agreement()),
                     Pct(s.open_agreement()), s.marked_hidden, s.on_bee, Pct(s.recall_located()), Pct(s.recall_hidden_located()),
                     Pct(s.precision_located()));
}

}  // namespace

std::string FormatRealScores(const std::vector<RealImageScore>& scores) {
  std::string t = fmt::format("{:<28} {:>6} {:>6} {:>5} {:>5} {:>6} {:>5} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>5} {:>5} {:>6} {:>6} {:>6}\n",
                              "image", "um/px", "marked", "open", "capd", "dets", "out", "prec%", "rec%", "open%", "capd%", "c->c%",
                              "o->o%", "hid", "bee", "loc%", "hloc%", "lprc%");
  for (const auto& s : scores) t += ScoreRow(s, fmt::format("{:.1f}", 1000 * s.scale_mm_per_px));
  t += ScoreRow(Pooled(scores), "");
  t += "out: detections outside the marked region (no cell is marked there, so they are not scored);\n"
       "prec: matched / (matched + detections on no mark in the marked region), images with every cell marked;\n"
       "rec: matched / marked (all, open, capped); c->c: capped marks the classifier calls capped_brood or honey;\n"
       "o->o: open marks it calls neither. n/a: not defined for the image's marks.\n"
       "marked, open, capd: cells in view; hid: cells under bees (marked lattice sites; a detection there counts against prec);\n"
       "bee: detections on a cell under a bee or nearest one; loc: cells located (the detections and the lattice's\n"
       "geometry-only proposals) / every marked cell, hidden ones included; hloc: the same of the cells under bees;\n"
       "lprc: located on a mark / all located in the marked region.\n";
  for (const auto& s : scores)  // marks whose content was not told: detected, but no open-vs-capped truth
    if (s.marked_unclear > 0)
      t += fmt::format("{}: {} unclear marks (in marked and rec, not in open, capd, c->c, o->o): {} detected{}\n", s.image,
                       s.marked_unclear, s.matched_unclear,
                       s.classified_unclear ? fmt::format(", the classifier calls {} of them capped_brood or honey", s.unclear_called_capped)
                                            : "");
  return t;
}

}  // namespace combmap::eval

#pragma once
// Scoring a detector (and the classifier's capped-vs-open answer) on real comb images whose cells
// were marked by hand (`combmap eval real`, docs/coco.md "Marked real images"). Three marking formats
// are read:
//   - biorobotics: IMAGE.png + IMAGE.json, a list of {center_x, center_y, radius, label}: every
//     cell of the comb marked, open and capped alike (the label does not say which; the interior
//     grey does: Otsu's threshold over the marked cells' interior means, dark = open);
//   - brood-counter: IMAGE.png + IMAGE_annotations.txt, one "x y" centre per line ('#' comments):
//     capped cells only, so only the recall of capped cells is defined;
//   - marked_cells.json in the folder, COCO-like, for users' own images (docs/coco.md): images [{id,
//     file_name, scale_um_per_px (optional), every_cell_marked (optional, default true)}],
//     annotations [{image_id, bbox [x, y, w, h] px, category_id}], categories 1 = open_cell,
//     2 = capped_cell, 3 = cell_under_bee (a lattice site whose cell a bee hides: located, not seen),
//     4 = unclear_cell (in view, but open vs capped cannot be told: a cell for detection, left out of
//     the open and capped figures and the classifier's agreement).
//     The images may be kept apart from the marks (ReadMarkedFolder's images_dir).
// The scale of an image is the one its marks file gives, else the marked lattice's median
// nearest-neighbour spacing taken as 5.3 mm (worker cells): a detector must see real cells at
// their true size.

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "combmap/detection.hpp"

namespace combmap::eval {

inline constexpr double kWorkerCellSpacingMm = 5.3;

struct MarkedCell {
  Eigen::Vector2d centre_px{0, 0};
  double radius_px = 0;
  bool capped = false;
  bool hidden = false;  // under a bee: its lattice site is marked, its opening or capping is not in view
  bool unclear = false;  // in view, but whether open or capped cannot be told (blotches, debris): no content truth
};

struct MarkedImage {
  std::filesystem::path image_file;
  std::filesystem::path marks_file;
  std::string format;              // "biorobotics", "brood-counter" or "marked_cells.json"
  bool every_cell_marked = true;   // false: only capped cells are marked (precision undefined)
  bool open_capped_from_grey = false;  // open vs capped decided by the interior grey here
  double scale_mm_per_px = 0;      // from the marks file; 0 = measure from the lattice
  // Set by LoadMarkedImageGrey (empty: unknown). A cell is marked where its centre is in the
  // image, so a detection centred beyond it is on no marked cell: outside the marked region.
  cv::Size image_size;
  std::vector<MarkedCell> cells;
};

// The marks of `image` (one of the formats above, looked for beside it). Throws
// std::runtime_error naming the image and every marks file looked for when there is none, and
// the file and line when one is malformed.
MarkedImage ReadMarkedImage(const std::filesystem::path& image);
// Every image (.png, .jpg, .jpeg, .tif, .tiff) of `dir` with its marks, in name order; throws as
// ReadMarkedImage for the first image without marks, and when the folder holds no image.
// With `images_dir`, `dir` holds only marked_cells.json and its images are read from `images_dir`
// (each file_name there, in the JSON's order): real images that cannot be committed beside their
// marks. Throws naming the folder or the image when one is missing.
std::vector<MarkedImage> ReadMarkedFolder(const std::filesystem::path& dir, const std::filesystem::path& images_dir = {});

// Each centre's distance to its nearest other centre, px, in the centres' order (empty for < 2).
std::vector<double> NearestNeighbourDistancesPx(const std::vector<Eigen::Vector2d>& centres_px);
// Median distance from each marked cell to its nearest marked neighbour, px (0 for < 2 cells).
double MedianSpacingPx(const std::vector<MarkedCell>& cells);
// The image's pixel size: the marks file's, else kWorkerCellSpacingMm over the median spacing.
double ScaleMmPerPx(const MarkedImage& marks);
// Open vs capped of every cell by its interior's mean grey (within 0.6 radius): Otsu's threshold
// over the cells, lighter = capped (capped brood and honey are light wax, open cells dark holes).
void SplitOpenCappedByGrey(const cv::Mat& grey, MarkedImage* marks);

// The image of `marks` as `combmap eval real` and `combmap dataset from-real` see it: 8-bit grey
// (a colour file converted), with open vs capped split by grey where the format leaves it to the
// image. Throws std::runtime_error naming the file when it cannot be read.
cv::Mat LoadMarkedImageGrey(MarkedImage* marks);

// The marks in view (not under a bee) as a detector's output (score 1, the mark's radius, else
// 0.43 of the spacing): scores the classifier on every marked cell, whatever a detector would find.
std::vector<Detection> MarksAsDetections(const MarkedImage& marks);

struct RealScoreOptions {
  double score_threshold = 0.5;  // detections below it are not counted
  double match_spacing = 0.3;    // a detection matches a mark within this share of the spacing
  double region_spacing = 0.75;  // detections farther than this share from every mark are outside the marked region
};

struct RealImageScore {
  std::string image;
  double scale_mm_per_px = 0;
  double spacing_px = 0;
  int marked = 0, marked_open = 0, marked_capped = 0;  // cells in view (open, capped or unclear)
  int marked_unclear = 0;       // in view, content not told: in marked and recall_all, not in open or capped
  int marked_hidden = 0;        // cells under a bee (their lattice sites)
  int detections = 0;           // at score >= threshold
  int outside_region = 0;       // not scored: no cell marked there
  int matched = 0, matched_open = 0, matched_capped = 0;  // on a cell in view
  int matched_unclear = 0;
  int matched_hidden = 0;       // on a cell under a bee: the detector reports what it cannot see
  int false_positives = 0;      // in the marked region, on no mark (scored only where every cell is marked)
  int on_bee = 0;               // matched_hidden + false positives whose nearest mark is a cell under a bee
  // Located cells (the detections, and with the lattice the cells it proposes by geometry alone)
  // against every mark, cells under bees included (issue 14's figure).
  int located = 0, located_matched = 0, located_matched_hidden = 0, located_false = 0;
  bool every_cell_marked = true;
  // Classifier on matched cells: capped marks called capped_brood or honey, open marks called neither.
  int classified_capped = 0, capped_called_capped = 0;
  int classified_open = 0, open_called_open = 0;
  int classified_unclear = 0, unclear_called_capped = 0;  // what it answers where the truth is unclear (not scored)
  // A detection on a cell under a bee counts against precision: the cell is not in view.
  std::optional<double> precision() const {
    if (!every_cell_marked || matched + matched_hidden + false_positives == 0) return std::nullopt;
    return double(matched) / (matched + matched_hidden + false_positives);
  }
  std::optional<double> recall_all() const {
    if (!every_cell_marked || marked == 0) return std::nullopt;
    return double(matched) / marked;
  }
  std::optional<double> recall_open() const { return marked_open ? std::optional(double(matched_open) / marked_open) : std::nullopt; }
  std::optional<double> recall_capped() const {
    return marked_capped ? std::optional(double(matched_capped) / marked_capped) : std::nullopt;
  }
  std::optional<double> recall_hidden_located() const {
    return marked_hidden ? std::optional(double(located_matched_hidden) / marked_hidden) : std::nullopt;
  }
  std::optional<double> recall_located() const {
    if (!every_cell_marked || marked + marked_hidden == 0) return std::nullopt;
    return double(located_matched) / (marked + marked_hidden);
  }
  std::optional<double> precision_located() const {
    if (!every_cell_marked || located_matched + located_false == 0) return std::nullopt;
    return double(located_matched) / (located_matched + located_false);
  }
  std::optional<double> capped_agreement() const {
    return classified_capped ? std::optional(double(capped_called_capped) / classified_capped) : std::nullopt;
  }
  std::optional<double> open_agreement() const {
    return classified_open ? std::optional(double(open_called_open) / classified_open) : std::nullopt;
  }
};

// What the scoring decided per mark and per detection, for the overlay.
struct RealImageMatch {
  std::vector<int> detection_of_mark;  // -1: missed
  std::vector<int> mark_of_detection;  // -1: false positive or outside (see outside), -2: below threshold
  std::vector<bool> outside;           // per detection
  std::vector<bool> on_bee;            // per detection: on a cell under a bee, or a false positive nearest one
};

// Scores `detections` (tile px) against the marks; `called_capped[i]` is the classifier's answer
// for detection i (empty: no classifier). The located figures count the detections and
// `proposed`: cells located without being seen (lattice.complete's geometry-only proposals; a
// proposal on a detection's centre is that detection), matched against every mark, hidden ones
// included; `located_match` gets what was decided for the detections followed by `proposed`.
RealImageScore ScoreRealImage(const MarkedImage& marks, const std::vector<Detection>& detections,
                              const std::vector<bool>& called_capped, const RealScoreOptions& options,
                              RealImageMatch* match = nullptr, const std::vector<Detection>& proposed = {},
                              RealImageMatch* located_match = nullptr);

// The cells a tile's cells are located by: the detections, then the proposals that are not one
// of them (a proposal on a detection's centre); `located_match` of ScoreRealImage is in this order.
std::vector<Detection> LocatedCells(const std::vector<Detection>& detections, const std::vector<Detection>& proposed);

// One row per mark (its category, the located cell on it) and per located cell (detector, seen
// by the lattice, or the lattice's on geometry alone; the mark it is on: -1 none, -2 below the
// score threshold, -3 outside the marked region), for looking at misses (IMAGE_located.csv).
std::string LocatedCsv(const MarkedImage& marks, const std::vector<Detection>& located, const RealImageMatch& located_match);

// The image with every mark and detection drawn: matched cells green (yellow where the classifier
// disagrees with the mark), false positives red, detections on a bee orange, missed marks blue,
// unscored detections grey; cells under bees magenta (a filled dot where located, a ring where not)
// and the lattice's geometry-only proposals thin magenta circles; the figures in a legend.
cv::Mat DrawRealOverlay(const cv::Mat& grey, const MarkedImage& marks, const std::vector<Detection>& detections,
                        const std::vector<bool>& called_capped, const RealImageMatch& match, const RealImageScore& score,
                        const std::vector<Detection>& proposed = {}, const RealImageMatch* located_match = nullptr);

// One line per image and the totals (pooled over images), as `combmap eval real` prints them.
std::string FormatRealScores(const std::vector<RealImageScore>& scores);

}  // namespace combmap::eval

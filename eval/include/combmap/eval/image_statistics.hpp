#pragma once
// Calibration statistics of one comb image (issue 15, "a simulator calibrated against real
// images"): what a real IR tile and a rendered one are measured by, side by side
// (`combmap eval calibration`, docs/simulator.md "Measured against real images"). The input is a
// grey image, its cells in pixels (open, capped, under a bee) and its mm per pixel: the marks of a
// real image (real_images.hpp) or the truth of a rendered tile. Every figure is in units that
// compare across scales: lengths in mm, frequencies in cycles/mm, and grey levels also normalised
// by the image's own levels, n = (g - open interior) / (wall - open interior), so that exposure
// and contrast differences between cameras do not hide a difference of look.

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "combmap/eval/real_images.hpp"
#include "combmap/tile.hpp"

namespace combmap::eval {

enum class CalibrationCellKind : std::uint8_t {
  kOpen,         // the opening in view
  kCapped,       // a capping in view, brood or honey not known (real marks)
  kCappedBrood,  // the simulator's truth tells them apart
  kHoney,
  kUnderBee,     // the lattice site is known, the cell is hidden by a bee
};
inline bool IsCappedKind(CalibrationCellKind k) {
  return k == CalibrationCellKind::kCapped || k == CalibrationCellKind::kCappedBrood || k == CalibrationCellKind::kHoney;
}

struct CalibrationCell {
  Eigen::Vector2d centre_px{0, 0};
  CalibrationCellKind kind = CalibrationCellKind::kOpen;
};

struct CalibrationImage {
  std::string name;
  std::string source;        // "real: <format>" or "sim: seed .. scan .. tile .."
  cv::Mat grey;              // CV_8UC1
  double scale_mm_per_px = 0;
  std::vector<CalibrationCell> cells;
  bool open_cells_marked = true;  // false: only capped cells are marked (brood-counter)
  bool bees_marked = false;       // the marks say which cells are under bees (else the share is not known)
  cv::Mat bee_mask;               // rendered tiles: 255 where a bee body covers the pixel (else empty)
};

// A real image with its marks (ReadMarkedImage / ReadMarkedFolder), loaded as `combmap eval real`
// loads it. Throws std::runtime_error naming the file when it cannot be read.
CalibrationImage CalibrationImageOf(MarkedImage marks);
// A rendered tile with its truth (Tile::ground_truth required, else std::invalid_argument): every
// cell whose centre is in the image, open, capped brood, honey or hidden by a bee.
CalibrationImage CalibrationImageOf(const Tile& tile, const cv::Mat& bee_mask, const std::string& name);

// Median distance from each cell to its nearest neighbour, px (0 for < 2 cells).
double CellSpacingPx(const std::vector<CalibrationCell>& cells);

struct ImageStatisticsOptions {
  // Band of the capping texture's power-spectrum slope, cycles/mm: above the patch's lowest
  // frequency (a 3 mm patch) and below the Nyquist frequency of the coarsest image (brood-counter).
  double band_min_cycles_per_mm = 0.7;
  double band_max_cycles_per_mm = 2.0;
  double interior_spacing = 0.2;  // interiors: pixels within this share of the lattice spacing of a centre
  double min_neighbour_spacing = 0.75, max_neighbour_spacing = 1.3;  // two cells are neighbours within this

  bool IsValid(std::string* error) const;
};

struct GreyStats {
  double median = 0, iqr = 0;  // grey levels
  long n = 0;                  // pixels (or samples) measured; 0: not measured
};

struct WallSample {
  Eigen::Vector2d at_px{0, 0};
  double level = 0;  // the wall's top between two open cells
};

inline constexpr int kRadialBins = 12;  // radial profile of open cells, bins of 0.05 spacing from the centre

struct ImageStatistics {
  std::string name, source;
  double scale_mm_per_px = 0, spacing_mm = 0, spacing_px = 0;
  int cells_open = 0, cells_capped = 0, cells_under_bee = 0;
  GreyStats open_interior, wall, capping, capping_brood, capping_honey;
  // (capping - open) / (wall - open) and capping / wall; empty where a level is not measured.
  std::optional<double> capping_normalised, capping_wall_ratio;
  std::optional<double> wall_open_ratio;  // wall / open interior: the comb's own contrast
  // Open cells' mean grey per bin of distance from the centre, normalised (n above).
  std::array<std::optional<double>, kRadialBins> radial_profile{};
  std::optional<double> sheen_share;  // share of open-interior pixels brighter than the wall median
  // Slope of log10 power against log10 frequency of the capping interiors (mean spectrum of
  // Hann-windowed patches), over the band; 1/f^2 texture gives -2, a blur steepens it.
  std::optional<double> capping_spectrum_slope;
  // The rise from an open interior to a wall, averaged over the walls between open neighbours
  // (each aligned at its half height): 10-90 % width and the equivalent Gaussian blur
  // sigma (step height / (sqrt(2 pi) max slope)), mm.
  std::optional<double> edge_width_mm, blur_sigma_mm;
  int edges = 0;
  // Sensor noise: robust sd of Immerkaer's high-pass (which cancels every quadratic but x^2 y^2)
  // over the open interiors (the capped ones where no open cell is marked), grey levels.
  std::optional<double> noise_sigma;
  std::optional<double> noise_normalised;  // noise / (wall - open)
  // A quadratic surface fitted to the wall levels over the image: its mean at the four corners
  // over its value at the centre, and its range over the walls measured over its mean there.
  std::optional<double> illumination_corner_ratio, illumination_range;
  std::vector<WallSample> walls;
  // Lens distortion: the lattice's nearest-neighbour spacing beyond 0.7 of the half diagonal from
  // the image centre over that within 0.35 (barrel distortion < 1; marks or truth in raw pixels).
  std::optional<double> spacing_corner_ratio;
  // Mean |difference| across 8 x 8 block borders over elsewhere (1: no JPEG blocks).
  double jpeg_blockiness = 1;
  // Bees where they hide a cell (pixels within interior_spacing of the cells under bees): their
  // grey, normalised, and their fine texture (hair, wing veins, stripes' edges) as the robust sd
  // of the same high-pass as the noise, over (wall - open).
  GreyStats bee;
  std::optional<double> bee_normalised, bee_fine_texture;
  std::optional<double> bee_cell_share;   // cells under bees among the marked ones (where marked)
  std::optional<double> bee_pixel_share;  // rendered tiles: share of the image under bee bodies
};

// Measures `image`. Throws std::invalid_argument naming the image when it has no cells, no grey
// image or no scale, and when the options are invalid.
ImageStatistics MeasureImageStatistics(const CalibrationImage& image, const ImageStatisticsOptions& options = {});

// The statistics of several images, one column per image, one row per figure (markdown).
std::string FormatCalibrationTable(const std::vector<ImageStatistics>& stats);
// One line per image, every figure (the radial profile in its bins).
std::string CalibrationCsv(const std::vector<ImageStatistics>& stats);

// Side-by-side crops (open comb, capped comb, bees) of each image at `px_per_mm`, labelled: the
// picture of docs/simulator.md. Each block (e.g. real, rendered) is a column of images, one image
// a row. A crop whose kind the image lacks is grey; an image coarser than `px_per_mm` is not
// shown (a crop is only ever downscaled, so real images appear small).
cv::Mat DrawCalibrationCrops(const std::vector<std::vector<CalibrationImage>>& blocks, double px_per_mm, double crop_mm);

}  // namespace combmap::eval

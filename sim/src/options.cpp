// Cross-field checks of the simulator options; each message names the field and the bound.

#include <fmt/format.h>

#include <stdexcept>

#include "combmap/sim/options.hpp"

namespace combmap::sim {
namespace {

bool Fail(std::string* error, std::string message) {
  if (error) *error = std::move(message);
  return false;
}

bool CheckRegion(const std::vector<double>& r, const char* name, std::string* error) {
  if (r.size() != 4) return Fail(error, fmt::format("{}: needs 4 values (x_min y_min x_max y_max), got {}", name, r.size()));
  if (!(r[2] > r[0]) || !(r[3] > r[1]))
    return Fail(error, fmt::format("{}: x_max must exceed x_min and y_max must exceed y_min, got [{}, {}, {}, {}]",
                                   name, r[0], r[1], r[2], r[3]));
  return true;
}

}  // namespace

bool CombOptions::IsValid(std::string* error) const {
  if (cell_radius_mm >= 0.5 * cell_spacing_mm)
    return Fail(error, fmt::format("cell_radius_mm = {} must be below half of cell_spacing_mm = {}", cell_radius_mm, cell_spacing_mm));
  if (drone_cell_radius_mm >= 0.5 * drone_cell_spacing_mm)
    return Fail(error, fmt::format("drone_cell_radius_mm = {} must be below half of drone_cell_spacing_mm = {}",
                                   drone_cell_radius_mm, drone_cell_spacing_mm));
  if (drone_cell_spacing_mm <= cell_spacing_mm)
    return Fail(error, fmt::format("drone_cell_spacing_mm = {} must exceed cell_spacing_mm = {}", drone_cell_spacing_mm, cell_spacing_mm));
  if (2 * frame_border_mm + 2 * drone_cell_spacing_mm >= std::min(comb_width_mm, comb_height_mm))
    return Fail(error, fmt::format("frame_border_mm = {} leaves no room for cells in a {} x {} mm comb",
                                   frame_border_mm, comb_width_mm, comb_height_mm));
  return true;
}

bool BiologyOptions::IsValid(std::string*) const { return true; }

bool RenderOptions::IsValid(std::string* error) const {
  if (bee_length_min_mm > bee_length_max_mm)
    return Fail(error, fmt::format("bee_length_min_mm = {} must not exceed bee_length_max_mm = {}", bee_length_min_mm, bee_length_max_mm));
  if (defocus_sigma_min_mm > defocus_sigma_max_mm)
    return Fail(error, fmt::format("defocus_sigma_min_mm = {} must not exceed defocus_sigma_max_mm = {}",
                                   defocus_sigma_min_mm, defocus_sigma_max_mm));
  if (jpeg_quality_min > 0 && (jpeg_quality == 0 || jpeg_quality_min > jpeg_quality))
    return Fail(error, fmt::format("jpeg_quality_min = {} needs a JPEG round trip of at least its quality: jpeg_quality = {}",
                                   jpeg_quality_min, jpeg_quality));
  if (lens_distortion && (camera_matrix[0] <= 0 || camera_matrix[4] <= 0))
    return Fail(error, fmt::format("camera_matrix: focal lengths K[0] = {} and K[4] = {} must be positive",
                                   camera_matrix[0], camera_matrix[4]));
  return true;
}

bool GantryOptions::IsValid(std::string* error) const {
  return CheckRegion(scan_region_side0_mm, "scan_region_side0_mm", error) &&
         CheckRegion(scan_region_side1_mm, "scan_region_side1_mm", error);
}

double OdometryOptions::EffectiveSigma_mm() const {
  if (odometry_profile == "2023") return 1.95;
  if (odometry_profile == "fixed") return 1.2;
  return odometry_offset_sigma_mm;
}
double OdometryOptions::EffectiveTileNoise_mm() const {
  if (odometry_profile == "2023") return 0.6;
  if (odometry_profile == "fixed") return 0.1;
  return odometry_tile_noise_mm;
}
double OdometryOptions::EffectiveMax_mm() const {
  if (odometry_profile == "2023") return 8.0;
  if (odometry_profile == "fixed") return 4.0;
  return odometry_offset_max_mm;
}

bool SimulatorOptions::IsValid(std::string* error) const {
  if (!(comb.IsValid(error) && biology.IsValid(error) && render.IsValid(error) && gantry.IsValid(error))) return false;
  // A photo is one face of one comb: there is no second side to scan.
  if (!comb.surface_image.empty() && gantry.num_sides != 1)
    return Fail(error, fmt::format("surface_image = '{}' is one comb face: num_sides = {} must be 1", comb.surface_image,
                                   gantry.num_sides));
  // A stop's frames must be taken before the gantry moves on to the next stop.
  const double burst_s = (burst.frames_per_stop - 1) * burst.seconds_per_frame;
  if (burst_s > gantry.seconds_per_tile)
    return Fail(error, fmt::format("frames_per_stop = {} frames seconds_per_frame = {} s apart take {} s, more than "
                                   "seconds_per_tile = {} s: raise seconds_per_tile",
                                   burst.frames_per_stop, burst.seconds_per_frame, burst_s, gantry.seconds_per_tile));
  return true;
}

void ValidateOrThrow(const SimulatorOptions& options) {
  std::string error;
  if (!ValidateOptions(options, &error)) throw std::invalid_argument("simulator options: " + error);
}

}  // namespace combmap::sim

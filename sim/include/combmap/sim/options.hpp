#pragma once
// Options of the hive simulator (combmap::sim). Plain structs in the framework's options style
// (combmap/options.hpp): defaults at the declaration, one VisitParams listing every field.
// Field names are unique across all structs so that a plugin can flatten them into one YAML map.
// Lengths are millimetres, times days (hours or seconds where the name says so), image sizes pixels.
// docs/simulator.md explains every default.

#include <cstdint>
#include <string>
#include <vector>

#include "combmap/options.hpp"

namespace combmap::sim {

// Geometry of the combs on one side of the observation hive and of their cell lattice.
struct CombOptions {
  double comb_width_mm = 420;
  double comb_height_mm = 220;
  int stacked_combs = 1;            // combs stacked vertically on each side
  double comb_gap_mm = 0;           // extra space between stacked frames
  double frame_border_mm = 8;       // wooden frame strip along every comb edge, no cells
  double cell_spacing_mm = 5.3;     // worker cells, centre to centre
  double cell_radius_mm = 2.4;      // inner radius of a worker cell's opening
  double cell_radius_jitter = 0.03;  // relative sd of the radius per cell
  double spacing_drift = 0.02;      // +- relative spacing change across a comb (also rotates, rad)
  double lattice_rotation_jitter_deg = 4;  // sd of a comb's overall lattice orientation
  int dislocations_per_comb = 2;
  double dislocation_rotation_deg = 6;     // max orientation jump across a dislocation line
  int irregular_patches_per_comb = 3;
  double irregular_patch_radius_mm = 15;
  double irregular_jitter_mm = 0.35;       // sd of the position noise inside such a patch
  int drone_patches_per_comb = 2;
  double drone_patch_radius_mm = 32;
  double drone_cell_spacing_mm = 6.5;
  double drone_cell_radius_mm = 3.0;
  // A real comb instead of the simulated one (docs/simulator.md, "Real-texture comb"): a bee-free
  // grey photo of one comb face whose every cell is marked beside it (IMAGE.json or
  // marked_cells.json, the formats of `combmap eval real`). The photo is the comb's surface, its
  // marks the cells' truth; the lattice options above are then unused.
  std::string surface_image;              // "" = the simulated comb
  double surface_mm_per_px = 0;           // 0 = the marks file's, else the marked lattice's spacing as 5.3 mm
  std::string surface_capped_content = "capped_brood";  // what a light (capped) marked cell holds

  template <class V> void VisitParams(V&& v) {
    v("comb_width_mm", comb_width_mm, Param().Unit("mm").Min(50).Max(2000).Doc("width of one comb frame"));
    v("comb_height_mm", comb_height_mm, Param().Unit("mm").Min(50).Max(2000).Doc("height of one comb frame"));
    v("stacked_combs", stacked_combs, Param().Min(1).Max(4).Doc("combs stacked vertically on each side"));
    v("comb_gap_mm", comb_gap_mm, Param().Unit("mm").Min(0).Max(200).Doc("space between stacked frames"));
    v("frame_border_mm", frame_border_mm, Param().Unit("mm").Min(0).Max(50).Doc("wooden frame strip without cells"));
    v("cell_spacing_mm", cell_spacing_mm, Param().Unit("mm").Min(3).Max(8).Doc("worker cell centre-to-centre spacing"));
    v("cell_radius_mm", cell_radius_mm, Param().Unit("mm").Min(1).Max(4).Doc("inner radius of a worker cell opening"));
    v("cell_radius_jitter", cell_radius_jitter, Param().Min(0).Max(0.2).Doc("relative sd of the opening radius per cell"));
    v("spacing_drift", spacing_drift, Param().Min(0).Max(0.1).Doc("relative spacing drift across a comb; the lattice also turns by as many radians"));
    v("lattice_rotation_jitter_deg", lattice_rotation_jitter_deg, Param().Unit("deg").Min(0).Max(30).Doc("sd of each comb's lattice orientation"));
    v("dislocations_per_comb", dislocations_per_comb, Param().Min(0).Max(10).Doc("dislocation lines per comb"));
    v("dislocation_rotation_deg", dislocation_rotation_deg, Param().Unit("deg").Min(0).Max(30).Doc("largest orientation jump across a dislocation"));
    v("irregular_patches_per_comb", irregular_patches_per_comb, Param().Min(0).Max(20).Doc("patches of irregular cells per comb"));
    v("irregular_patch_radius_mm", irregular_patch_radius_mm, Param().Unit("mm").Min(1).Max(100).Doc("radius of an irregular patch"));
    v("irregular_jitter_mm", irregular_jitter_mm, Param().Unit("mm").Min(0).Max(1.5).Doc("sd of cell position noise in irregular patches"));
    v("drone_patches_per_comb", drone_patches_per_comb, Param().Min(0).Max(10).Doc("drone-cell patches per comb"));
    v("drone_patch_radius_mm", drone_patch_radius_mm, Param().Unit("mm").Min(5).Max(150).Doc("mean radius of a drone patch"));
    v("drone_cell_spacing_mm", drone_cell_spacing_mm, Param().Unit("mm").Min(4).Max(9).Doc("drone cell centre-to-centre spacing"));
    v("drone_cell_radius_mm", drone_cell_radius_mm, Param().Unit("mm").Min(1).Max(4.5).Doc("inner radius of a drone cell opening"));
    v("surface_image", surface_image,
      Param().Doc("bee-free photo of a real comb face, every cell marked beside it: the comb's surface and truth; '' = simulated comb"));
    v("surface_mm_per_px", surface_mm_per_px,
      Param().Unit("mm/px").Min(0).Max(1).Doc("pixel size of surface_image; 0 = from its marks (file, else 5.3 mm cell spacing)"));
    v("surface_capped_content", surface_capped_content,
      Param().OneOf({"capped_brood", "honey"}).Doc("content of the marked cells the photo shows capped"));
  }
  bool IsValid(std::string* error) const;
};

// The simulator's own generative model of the colony (not the Bayes filter's parameters).
// Probabilities are per day unless the name says "per stage".
struct BiologyOptions {
  int warmup_days = 40;             // simulated before day 0 so the nest starts in steady state
  double egg_days = 3;
  double worker_larva_days = 5;
  double worker_capped_days = 13;
  double drone_larva_days = 7;
  double drone_capped_days = 14;
  double development_jitter_days = 0.3;  // sd of each stage's duration
  double nest_semi_axis_x_mm = 110;      // brood nest ellipse per comb
  double nest_semi_axis_y_mm = 65;
  double nest_offset_x_mm = 0;           // nest centre relative to the comb centre (y down)
  double nest_offset_y_mm = 15;
  double nest_jitter_mm = 12;            // sd of the nest centre per comb
  double queen_lay_probability = 0.3;    // empty worker cell inside the nest gets an egg
  double drone_lay_factor = 0.6;         // relative laying rate into drone cells
  double egg_removal_per_stage = 0.08;
  double larva_removal_per_stage = 0.04;
  double capped_removal_per_stage = 0.01;
  double pollen_ring_width_mm = 22;
  double pollen_fill_probability = 0.12;
  double pollen_consume_probability = 0.03;
  double nectar_fill_probability = 0.08;
  double nectar_in_nest_probability = 0.004;
  double nectar_ripening_days = 6;       // nectar is capped as honey after this
  double nectar_ripening_jitter_days = 2;
  double nectar_consume_probability = 0.02;
  double honey_uncap_probability = 0.004;  // honey -> nectar (bees open a cap to feed)
  double initial_storage_fill = 0.6;       // share of storage cells holding food at warm-up start

  template <class V> void VisitParams(V&& v) {
    v("warmup_days", warmup_days, Param().Unit("days").Min(0).Max(365).Doc("days simulated before day 0"));
    v("egg_days", egg_days, Param().Unit("days").Min(1).Max(10).Doc("egg stage duration"));
    v("worker_larva_days", worker_larva_days, Param().Unit("days").Min(1).Max(15).Doc("worker larva stage duration"));
    v("worker_capped_days", worker_capped_days, Param().Unit("days").Min(1).Max(25).Doc("worker capped stage duration"));
    v("drone_larva_days", drone_larva_days, Param().Unit("days").Min(1).Max(15).Doc("drone larva stage duration"));
    v("drone_capped_days", drone_capped_days, Param().Unit("days").Min(1).Max(25).Doc("drone capped stage duration"));
    v("development_jitter_days", development_jitter_days, Param().Unit("days").Min(0).Max(2).Doc("sd of a stage duration"));
    v("nest_semi_axis_x_mm", nest_semi_axis_x_mm, Param().Unit("mm").Min(5).Max(1000).Doc("brood nest half width"));
    v("nest_semi_axis_y_mm", nest_semi_axis_y_mm, Param().Unit("mm").Min(5).Max(1000).Doc("brood nest half height"));
    v("nest_offset_x_mm", nest_offset_x_mm, Param().Unit("mm").Min(-500).Max(500).Doc("nest centre right of the comb centre"));
    v("nest_offset_y_mm", nest_offset_y_mm, Param().Unit("mm").Min(-500).Max(500).Doc("nest centre below the comb centre"));
    v("nest_jitter_mm", nest_jitter_mm, Param().Unit("mm").Min(0).Max(100).Doc("sd of the nest centre per comb"));
    v("queen_lay_probability", queen_lay_probability, Param().Unit("1/day").Min(0).Max(1).Doc("egg into an empty worker cell in the nest"));
    v("drone_lay_factor", drone_lay_factor, Param().Min(0).Max(2).Doc("laying rate of drone cells relative to worker cells"));
    v("egg_removal_per_stage", egg_removal_per_stage, Param().Min(0).Max(1).Doc("probability an egg is removed during its stage"));
    v("larva_removal_per_stage", larva_removal_per_stage, Param().Min(0).Max(1).Doc("probability a larva is removed during its stage"));
    v("capped_removal_per_stage", capped_removal_per_stage, Param().Min(0).Max(1).Doc("probability capped brood is removed during its stage"));
    v("pollen_ring_width_mm", pollen_ring_width_mm, Param().Unit("mm").Min(0).Max(200).Doc("width of the pollen ring around the nest"));
    v("pollen_fill_probability", pollen_fill_probability, Param().Unit("1/day").Min(0).Max(1).Doc("empty ring cell gets pollen"));
    v("pollen_consume_probability", pollen_consume_probability, Param().Unit("1/day").Min(0).Max(1).Doc("pollen cell is emptied"));
    v("nectar_fill_probability", nectar_fill_probability, Param().Unit("1/day").Min(0).Max(1).Doc("empty storage cell gets nectar"));
    v("nectar_in_nest_probability", nectar_in_nest_probability, Param().Unit("1/day").Min(0).Max(1).Doc("empty nest cell gets nectar"));
    v("nectar_ripening_days", nectar_ripening_days, Param().Unit("days").Min(1).Max(60).Doc("days until nectar is capped as honey"));
    v("nectar_ripening_jitter_days", nectar_ripening_jitter_days, Param().Unit("days").Min(0).Max(30).Doc("sd of the ripening time"));
    v("nectar_consume_probability", nectar_consume_probability, Param().Unit("1/day").Min(0).Max(1).Doc("nectar cell is emptied"));
    v("honey_uncap_probability", honey_uncap_probability, Param().Unit("1/day").Min(0).Max(1).Doc("honey cell is opened (becomes nectar)"));
    v("initial_storage_fill", initial_storage_fill, Param().Min(0).Max(1).Doc("share of storage cells full when the warm-up starts"));
  }
  bool IsValid(std::string* error) const;
};

// How a tile image is rendered.
struct RenderOptions {
  int image_width_px = 1920;
  int image_height_px = 1080;
  double scale_mm_per_px = 0.067;
  double bee_coverage = 0.35;         // mean share of the comb covered by bee bodies
  double bee_nest_preference = 0.2;   // share of bees placed on the brood nest
  double bee_length_min_mm = 12;
  double bee_length_max_mm = 15;
  double exposure_jitter = 0.1;       // sd of the per-tile gain, relative
  double illumination_gradient = 0.15;  // largest relative brightness change across a tile
  double vignetting = 0.25;           // relative darkening in the image corners
  double defocus_sigma_min_mm = 0.02;  // Gaussian blur sigma, drawn per tile
  double defocus_sigma_max_mm = 0.07;
  double noise_sigma = 3;             // sensor noise sd, grey levels
  int jpeg_quality = 90;              // 0 = no JPEG round trip
  // Domain randomisation measured on real images (docs/simulator.md, "Measured against real
  // images"), off by default: the shipped models were trained on the defaults.
  double noise_sigma_spread = 0;      // the tile's noise sd uniform in noise_sigma +- this
  double contrast_jitter = 0;         // sd of the tile's contrast factor about its mean grey
  int jpeg_quality_min = 0;           // > 0: the tile's JPEG quality uniform in [this, jpeg_quality]
  // The look of bees and cells, measured against real IR tiles (docs/simulator.md); the defaults
  // are the look the shipped models were trained on, config/sim_look_scanning_bee.yaml the
  // measured one.
  double bee_level_shift = 0;         // added to the grey of bee bodies (negative: darker)
  int wing_level = 205;               // grey of the folded wings before the comb shows through
  double bee_soften_mm = 0.06;        // blur of the bees (hair, motion, above the focal plane)
  int larva_level = 206;              // grey of a larva (its glossy rim 14 lighter)
  bool nectar_glints = true;          // specular glints on open nectar
  double capping_level_shift = 0;     // added to the grey of cappings, brood and honey
  double capping_level_jitter = 0;    // sd of a per-cell shift of a capping's grey
  bool lens_distortion = false;       // apply the plumb-bob model below
  std::vector<double> camera_matrix = {2102.357666015625, 0, 1048.859375, 0, 2093.36474609375,
                                       554.166748046875, 0, 0, 1};
  std::vector<double> distortion_coeffs = {-0.3014509975910187, 0.20257699489593506,
                                           0.0012929999502375722, 0.0012049999786540866,
                                           0.478083997964859};

  template <class V> void VisitParams(V&& v) {
    v("image_width_px", image_width_px, Param().Unit("px").Min(64).Max(8192).Doc("tile width"));
    v("image_height_px", image_height_px, Param().Unit("px").Min(64).Max(8192).Doc("tile height"));
    v("scale_mm_per_px", scale_mm_per_px, Param().Unit("mm/px").Min(0.01).Max(0.2).Doc("pixel size on the comb"));
    v("bee_coverage", bee_coverage, Param().Min(0).Max(0.7).Doc("mean share of the comb covered by bee bodies"));
    v("bee_nest_preference", bee_nest_preference, Param().Min(0).Max(1).Doc("share of bees placed on the brood nest"));
    v("bee_length_min_mm", bee_length_min_mm, Param().Unit("mm").Min(5).Max(25).Doc("shortest bee"));
    v("bee_length_max_mm", bee_length_max_mm, Param().Unit("mm").Min(5).Max(25).Doc("longest bee"));
    v("exposure_jitter", exposure_jitter, Param().Min(0).Max(0.5).Doc("sd of the relative per-tile gain"));
    v("illumination_gradient", illumination_gradient, Param().Min(0).Max(0.8).Doc("largest relative brightness change across a tile"));
    v("vignetting", vignetting, Param().Min(0).Max(0.9).Doc("relative darkening in the corners"));
    v("defocus_sigma_min_mm", defocus_sigma_min_mm, Param().Unit("mm").Min(0).Max(1).Doc("smallest defocus blur sigma"));
    v("defocus_sigma_max_mm", defocus_sigma_max_mm, Param().Unit("mm").Min(0).Max(1).Doc("largest defocus blur sigma"));
    v("noise_sigma", noise_sigma, Param().Unit("grey levels").Min(0).Max(50).Doc("sensor noise sd"));
    v("jpeg_quality", jpeg_quality, Param().Min(0).Max(100).Doc("JPEG round-trip quality, 0 = none"));
    v("noise_sigma_spread", noise_sigma_spread, Param().Unit("grey levels").Min(0).Max(50).Doc("per-tile noise sd uniform in noise_sigma +- this (0 = fixed)"));
    v("contrast_jitter", contrast_jitter, Param().Min(0).Max(0.5).Doc("sd of the per-tile contrast factor about the tile's mean grey (0 = off)"));
    v("jpeg_quality_min", jpeg_quality_min, Param().Min(0).Max(100).Doc("per-tile JPEG quality uniform in [this, jpeg_quality] (0 = fixed)"));
    v("bee_level_shift", bee_level_shift, Param().Unit("grey levels").Min(-150).Max(50).Doc("added to the grey of bee bodies (negative: darker)"));
    v("bee_soften_mm", bee_soften_mm, Param().Unit("mm").Min(0).Max(2).Doc("Gaussian sd of the blur of the bees (hair, motion, above the focal plane)"));
    v("wing_level", wing_level, Param().Unit("grey levels").Min(0).Max(255).Doc("grey of the folded wings over the comb"));
    v("larva_level", larva_level, Param().Unit("grey levels").Min(0).Max(240).Doc("grey of a larva; its glossy rim is 14 lighter"));
    v("nectar_glints", nectar_glints, Param().Doc("specular glints on open nectar"));
    v("capping_level_shift", capping_level_shift, Param().Unit("grey levels").Min(-120).Max(50).Doc("added to the grey of cappings (brood and honey)"));
    v("capping_level_jitter", capping_level_jitter, Param().Unit("grey levels").Min(0).Max(50).Doc("sd of a per-cell shift of a capping's grey (0 = off)"));
    v("lens_distortion", lens_distortion, Param().Doc("distort with camera_matrix and distortion_coeffs"));
    v("camera_matrix", camera_matrix, Param().Unit("px").Size(9).Doc("K, row major, for the full image"));
    v("distortion_coeffs", distortion_coeffs, Param().Size(5).Min(-10).Max(10).Doc("plumb-bob k1 k2 p1 p2 k3"));
  }
  bool IsValid(std::string* error) const;
};

// The gantry: tile grid, snake path and when scans happen.
struct GantryOptions {
  double tile_overlap = 0.73;  // share of a tile's width/height shared with its neighbour
  // Rectangle the tiles must cover, hive frame: x_min, y_min, x_max, y_max.
  std::vector<double> scan_region_side0_mm = {0, 0, 420, 220};
  std::vector<double> scan_region_side1_mm = {0, 0, 420, 195};
  int num_sides = 2;
  double season_days = 30;
  int scans_per_day = 2;        // per side
  double first_scan_hour = 0;
  double scan_time_jitter_hours = 1;
  double seconds_per_tile = 3;
  double missing_tile_probability = 0.002;

  template <class V> void VisitParams(V&& v) {
    v("tile_overlap", tile_overlap, Param().Min(0).Max(0.95).Doc("overlap of neighbouring tiles, share of the field of view"));
    v("scan_region_side0_mm", scan_region_side0_mm, Param().Unit("mm").Size(4).Min(-1000).Max(3000).Doc("x_min y_min x_max y_max covered on side 0"));
    v("scan_region_side1_mm", scan_region_side1_mm, Param().Unit("mm").Size(4).Min(-1000).Max(3000).Doc("x_min y_min x_max y_max covered on side 1"));
    v("num_sides", num_sides, Param().Min(1).Max(2).Doc("sides scanned"));
    v("season_days", season_days, Param().Unit("days").Above(0).Max(1000).Doc("length of the simulated season"));
    v("scans_per_day", scans_per_day, Param().Min(1).Max(48).Doc("scans of each side per day"));
    v("first_scan_hour", first_scan_hour, Param().Unit("h").Min(0).Below(24).Doc("nominal time of the day's first scan"));
    v("scan_time_jitter_hours", scan_time_jitter_hours, Param().Unit("h").Min(0).Max(12).Doc("sd of a scan's start time"));
    v("seconds_per_tile", seconds_per_tile, Param().Unit("s").Min(0).Max(600).Doc("time between two tiles of a scan"));
    v("missing_tile_probability", missing_tile_probability, Param().Min(0).Max(0.5).Doc("a planned tile is not taken"));
  }
  bool IsValid(std::string* error) const;
};

// Odometry errors (docs/method.md §1): a per-scan offset plus per-tile noise.
struct OdometryOptions {
  // "2023": the buggy 2023 system (97.5 % of scans under 5.7 mm, max 8 mm; tile noise 0.6 mm,
  // which gives neighbouring tiles the thesis's IS1 odometry error of ~0.7-0.8 mm);
  // "fixed": the corrected system (under 4.1 mm; tile noise 0.1 mm, IS2's ~0.11 mm);
  // "custom": the three fields below.
  std::string odometry_profile = "2023";
  double odometry_offset_sigma_mm = 2.0;  // Rayleigh sigma of the per-scan offset (custom)
  double odometry_offset_max_mm = 8.0;    // truncation of the per-scan offset (custom)
  double odometry_tile_noise_mm = 0.3;    // sd per axis of each tile's own error (custom)

  template <class V> void VisitParams(V&& v) {
    v("odometry_profile", odometry_profile, Param().OneOf({"2023", "fixed", "custom"}).Doc("per-scan offset model"));
    v("odometry_offset_sigma_mm", odometry_offset_sigma_mm, Param().Unit("mm").Min(0).Max(50).Doc("Rayleigh sigma of the scan offset (custom profile)"));
    v("odometry_offset_max_mm", odometry_offset_max_mm, Param().Unit("mm").Min(0).Max(100).Doc("largest scan offset (custom profile)"));
    v("odometry_tile_noise_mm", odometry_tile_noise_mm, Param().Unit("mm").Min(0).Max(10).Doc("sd per axis of the per-tile error (custom profile)"));
  }
  // The effective (sigma, max) of the per-scan offset for the chosen profile.
  double EffectiveSigma_mm() const;
  double EffectiveMax_mm() const;
  double EffectiveTileNoise_mm() const;
};

// Bursts: the gantry takes several frames at each stop (the Scanning Bee recordings: a series
// about 1.07 s apart). Between two frames each bee walks on, turns a little, or leaves (and
// another lands somewhere on the comb); resting bees stay put. The comb, the lighting and the
// sensor noise are those of the stop's first frame, so only bees differ between frames.
struct BurstOptions {
  int frames_per_stop = 1;
  double seconds_per_frame = 1.07;
  double bee_still_share = 0.5;          // bees that do not move during a stop
  double bee_walk_speed_mm_per_s = 5;    // mean speed of the others (each draws 0.5x to 1.5x)
  double bee_turn_sd_deg = 30;           // sd of a walking bee's turn between frames
  double bee_leave_probability = 0.05;   // per frame: a bee leaves, another lands elsewhere

  template <class V> void VisitParams(V&& v) {
    v("frames_per_stop", frames_per_stop, Param().Min(1).Max(32).Doc("frames the camera takes at each stop (a burst)"));
    v("seconds_per_frame", seconds_per_frame, Param().Unit("s").Above(0).Max(60).Doc("time between two frames of a burst"));
    v("bee_still_share", bee_still_share, Param().Min(0).Max(1).Doc("share of bees that stay put during a stop"));
    v("bee_walk_speed_mm_per_s", bee_walk_speed_mm_per_s, Param().Unit("mm/s").Min(0).Max(50).Doc("mean walking speed of the bees that move"));
    v("bee_turn_sd_deg", bee_turn_sd_deg, Param().Unit("deg").Min(0).Max(180).Doc("sd of a walking bee's turn between two frames"));
    v("bee_leave_probability", bee_leave_probability, Param().Min(0).Max(1).Doc("per frame: a bee leaves and another lands elsewhere"));
  }
};

struct SimulatorOptions {
  std::int64_t seed = 1;
  CombOptions comb;
  BiologyOptions biology;
  RenderOptions render;
  GantryOptions gantry;
  OdometryOptions odometry;
  BurstOptions burst;

  template <class V> void VisitParams(V&& v) {
    v("seed", seed, Param().Min(0).Doc("seeds every random stream of the simulation"));
    comb.VisitParams(v);
    biology.VisitParams(v);
    render.VisitParams(v);
    gantry.VisitParams(v);
    odometry.VisitParams(v);
    burst.VisitParams(v);
  }
  bool IsValid(std::string* error) const;  // the sub-structs' cross-field checks
};

// Field bounds and cross-field checks; throws std::invalid_argument naming the field.
void ValidateOrThrow(const SimulatorOptions& options);

}  // namespace combmap::sim

#pragma once
// lattice.complete — the comb is a hexagonal lattice: use it (issue 14, docs/lattice.md). From a
// tile's confident detections it fits the local lattice around every detected cell (spacing,
// orientation and the local distortion, from the cell's own neighbours, so worker ~5.3 mm and
// drone ~6.4 mm patches and the bends and dislocations between them each keep their own), and
// proposes cells at lattice sites nothing detected: a capping with faint walls, a cell under a
// bee. A site is proposed only
//   - with repeated geometric support: at least `min_support` detected cells predict it, and they
//     surround it (no half-plane holds them all): a hole in the lattice, never a site beyond the
//     last row of cells (frame, wood, empty margin) nor across a dislocation, where the two
//     lattices predict sites that disagree; nothing in the image shows such a cell (typically
//     under a bee), so it goes to `proposed` only: the classifier's answer there would not be an
//     observation of its content; or
//   - with image evidence: a hexagonal wall outline fits the image gradient centred on the site,
//     and better than half a cell away (open, capped and honey cells show walls; flat wax,
//     wood, housing and bees do not), with `min_wall_edges` > 0 (off by default) at least that
//     many of its six edges show a wall of their own (a steady line lighter or darker than the
//     cell's inside: unbuilt wax beside cells fits the whole outline with its neighbours' walls,
//     but shows none itself), at least
//     `min_growth_support` cells' lattices agree on the site, and detected cells within
//     `max_patch_radius_mm` surround it (never beyond the comb's last detected row); these
//     cells are seen, and grow ring by ring (`max_rings`) into patches no detector found a cell in.
// With `max_geometry_rings` > 0, the located cells then grow that many rings more by geometry
// alone into what is still empty inside the comb (a patch under bees, filled from its rim): a site
// that `geometry_growth_support` located cells predict. Off by default: on bee-free comb those
// rings also fill unbuilt wax. With `out_of_view_mm` > 0 (off by default) a ring's site near the
// tile's border is judged inside the comb on the directions in view: those that leave the tile
// within that distance look at comb the tile does not show, so bees along a gantry tile's border
// no longer stop the rings there, while a frame or wax in view still does (docs/lattice.md).
// Detections below `min_score` neither anchor the lattice nor occupy a site; a proposed cell on
// one is that detection, its score lifted to `proposal_score` (the lattice confirms it).
// Output `detections`: the detector's cells, then the proposed cells the image shows (classified
// and mapped like detections); output `proposed`: every proposed cell, those the image shows
// fully visible, those of geometry alone partially occluded (under a bee: located, not seen).
// `enabled: false` passes the detections on unchanged and proposes nothing (the thesis's
// open-cell map).
//
//   - id: lattice
//     stage: lattice.complete
//     inputs: {tile: gantry/tile, detections: detect/detections}
//     params: {min_score: 0.4, min_support: 3, evidence_threshold: 0, max_patch_radius_mm: 30, max_rings: 6}
//
// Gantry tiles with bees (cells under bees located; docs/lattice.md "Real gantry tiles with bees"):
//     params: {min_wall_edges: 4, max_geometry_rings: 3, out_of_view_mm: 20}

#include <vector>

#include "combmap/detection.hpp"
#include "combmap/stage.hpp"
#include "combmap/tile.hpp"

namespace combmap::lattice {

struct LatticeOptions {
  bool enabled = true;
  double min_score = 0.4;          // detections that anchor the lattice (weaker ones it may confirm)
  double min_spacing_mm = 4.4;     // neighbours closer than this are not lattice neighbours
  double max_spacing_mm = 7.4;     // nor farther (worker 5.2-5.4, drone 6.2-6.9 mm)
  double site_tolerance = 0.3;     // a site this share of the spacing from a cell is that cell
  int min_support = 3;             // detected cells that must predict a site proposed by geometry alone
  int min_growth_support = 2;      // cells whose lattices must agree on a site grown by image evidence
  double evidence_threshold = 0;   // wall evidence of a seen cell (WallEvidence)
  double max_patch_radius_mm = 30; // detected cells this near must surround a cell grown by image evidence
  double out_of_view_mm = 0;       // near the tile's border, directions leaving the tile within this do not count against the enclosure (0: off)
  int max_rings = 6;               // growth steps from detected cells into undetected patches
  int min_wall_edges = 0;          // edges of six whose wall must show for a cell grown by image evidence (0: off; 4 measured, docs/lattice.md)
  double wall_edge_t = 2;          // how surely an edge's wall must differ from the cell's inside (EdgeWallContrast)
  int max_geometry_rings = 0;      // rings grown by geometry alone from the located cells into a hidden patch
  int geometry_growth_support = 2; // located cells that must predict a site of such a ring
  double proposal_score = 0.5;     // score of a proposed cell
  template <class V> void VisitParams(V&& v) {
    v("enabled", enabled, Param().Doc("false: pass the detections on unchanged (no lattice completion)"));
    v("min_score", min_score, Param().Min(0).Max(1).Doc("detections that anchor the lattice"));
    v("min_spacing_mm", min_spacing_mm, Param().Unit("mm").Above(0).Max(50).Doc("shortest centre distance of lattice neighbours"));
    v("max_spacing_mm", max_spacing_mm, Param().Unit("mm").Above(0).Max(50).Doc("longest centre distance of lattice neighbours"));
    v("site_tolerance", site_tolerance, Param().Above(0).Max(0.5).Doc("share of the spacing within which a site is an existing cell"));
    v("min_support", min_support, Param().Min(2).Max(6).Doc("detected cells predicting a site proposed by geometry alone"));
    v("min_growth_support", min_growth_support,
      Param().Min(1).Max(6).Doc("cells (detected or grown) whose lattices must agree on a site grown by image evidence"));
    v("evidence_threshold", evidence_threshold,
      Param().Min(-2).Max(2).Doc("wall evidence a seen cell needs: how much better the hexagonal wall outline fits the image gradient at the site than half a cell away"));
    v("max_patch_radius_mm", max_patch_radius_mm,
      Param().Unit("mm").Above(0).Max(500).Doc("detected cells within this distance must surround a cell grown by image evidence"));
    v("out_of_view_mm", out_of_view_mm,
      Param().Unit("mm").Min(0).Max(100).Doc("a direction from a site that leaves the tile within this distance is out of view (the comb may go on there) and does not count against the enclosure; 0: the tile's border is the comb's"));
    v("max_rings", max_rings, Param().Min(0).Max(50).Doc("rings of cells grown by image evidence beyond the detected ones"));
    v("min_wall_edges", min_wall_edges,
      Param().Min(0).Max(6).Doc("edges of six whose wall must show (a steady line lighter or darker than the cell's inside) for a cell grown by image evidence; 0: no per-edge check"));
    v("wall_edge_t", wall_edge_t, Param().Min(0).Max(20).Doc("t statistic an edge's wall contrast must reach to count as a wall"));
    v("max_geometry_rings", max_geometry_rings,
      Param().Min(0).Max(20).Doc("rings of cells located by geometry alone, grown from the located cells into a patch nothing shows (under bees); 0: only holes that detected cells surround"));
    v("geometry_growth_support", geometry_growth_support,
      Param().Min(2).Max(6).Doc("located cells whose lattices must agree on a site of a geometry ring"));
    v("proposal_score", proposal_score, Param().Min(0).Max(1).Doc("score given to a proposed cell"));
  }
  bool IsValid(std::string* error) const;
};

// The local lattice at one cell: its six neighbour vectors (px), as measured where a neighbour
// was detected and mirrored or rotated from the others where not.
struct LocalLattice {
  Eigen::Vector2d centre_px{0, 0};
  double spacing_px = 0;
  double radius_px = 0;
  std::array<Eigen::Vector2d, 6> neighbour_px{};
  std::array<bool, 6> neighbour_present{};
};

struct Completion {
  std::vector<Detection> cells;     // the detections (in their order), then the proposed cells the image shows
  std::vector<Detection> proposed;  // every proposed cell: image evidence fully visible, geometry alone partially occluded
};
Completion CompleteLattice(const cv::Mat& image, double scale_mm_per_px, const std::vector<Detection>& detections,
                           const LatticeOptions& options);

// The image the wall check runs on: the gradient magnitude, divided by its RMS over one cell, of a
// copy resampled so that cells are ~16 px apart (factor: that copy's size over the image's).
cv::Mat WallEvidenceImage(const cv::Mat& image, double scale_mm_per_px, double* factor);
// Wall evidence at `site_px` (in the shrunk copy) for the lattice vectors `a_px`, `b_px`: the NCC
// of the gradient magnitude with the outline of a hexagonal cell's walls centred there, minus the
// best NCC with the outline moved half a cell along any of the six lattice directions. Positive
// where a cell's walls are centred on the site (open, capped or honey); at or below 0 on wood,
// flat wax, housing, a bee's body, and half a cell off the lattice.
double WallEvidence(const cv::Mat& gradient, const Eigen::Vector2d& site_px, const Eigen::Vector2d& a_px, const Eigen::Vector2d& b_px);

// The grey image the per-edge check reads: resampled so that cells are ~32 px apart, lightly blurred.
cv::Mat EdgeEvidenceImage(const cv::Mat& image, double scale_mm_per_px, double* factor);
// Per edge k of the hexagon at `site_px` (edge k faces the neighbour at site + u_k; u_0 = a,
// u_1 = b, then b - a, -a, -b, a - b): how surely the wall line differs from the cell's inside
// next to it, as a t statistic over five points along the edge's middle (the mean of wall minus
// inside, over its spread). A wall is a steady line: lighter than an open cell's inside, darker
// than a capping's. Unbuilt wax beside a cell has no wall of its own, a bee's stripes and hair
// are not steady along an edge.
std::array<double, 6> EdgeWallContrast(const cv::Mat& grey, const Eigen::Vector2d& site_px, const Eigen::Vector2d& a_px,
                                       const Eigen::Vector2d& b_px);
// How many of the six edges show a wall (contrast_t beyond min_t), with the sign most share.
int WallEdges(const std::array<double, 6>& contrast_t, double min_t);

class LatticeCompletion final : public Stage {
 public:
  using Options = LatticeOptions;
  static constexpr Input<Tile> kTile{"tile", "the tile the detections were found in"};
  static constexpr Input<Detections> kDetections{"detections", "the detector's cells"};
  static constexpr Output<Detections> kCompleted{"detections", "the detector's cells, then the proposed cells the image shows"};
  static constexpr Output<Detections> kProposed{"proposed", "every proposed cell (geometry alone: partially occluded)"};
  static StageInfo Info();

  LatticeCompletion(const Options& options, const StageContext& context);
  void Process(const Inputs& in, Outputs& out) override;

 private:
  Options options_;
  StageContext context_;
};

}  // namespace combmap::lattice

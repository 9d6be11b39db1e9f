#include "map_builder.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "combmap/classified.hpp"
#include "combmap/detection.hpp"
#include "combmap/registration/image_registration.hpp"
#include "combmap/registration/least_squares.hpp"
#include "combmap/registration/offset_votes.hpp"

namespace combmap::map {

namespace {

using registration::CellIndex;
using registration::CellPoint;

ObservationClass Argmax(const ClassProbabilities& p) {
  return static_cast<ObservationClass>(std::max_element(p.begin(), p.end()) - p.begin());
}

void Normalise(Descriptor& d) {
  double n = 0;
  for (float x : d) n += double(x) * x;
  n = std::sqrt(n);
  if (n > 0)
    for (float& x : d) x = static_cast<float>(x / n);
}

// Welford update of a running mean/M2 pair.
void AddSample(int& n, double& mean, double& m2, double x) {
  ++n;
  const double delta = x - mean;
  mean += delta / n;
  m2 += delta * (x - mean);
}

cv::Rect2d BoxOf(const Cell& c) {
  return {c.position_mm.x() - c.radius_mm, c.position_mm.y() - c.radius_mm, 2 * c.radius_mm, 2 * c.radius_mm};
}

// Registration seeds differ per tile so that results do not depend on processing order.
std::int64_t SeedFor(std::int64_t seed, const MessageKey& key, std::uint64_t salt = 0) {
  std::uint64_t h = static_cast<std::uint64_t>(seed) ^ 0x9E3779B97F4A7C15ULL;
  for (std::uint64_t v : {static_cast<std::uint64_t>(key.scan), static_cast<std::uint64_t>(key.tile)}) {
    h ^= v + 0x9E3779B97F4A7C15ULL + (h << 6) + (h >> 2);
  }
  h ^= salt * 0xBF58476D1CE4E5B9ULL;
  return static_cast<std::int64_t>(h & 0x7FFFFFFFFFFFFFFFULL);  // seeds are non-negative
}

std::vector<CellPoint> PointsOf(const TileCells& tile, const Eigen::Vector2d& shift_mm) {
  std::vector<CellPoint> points(tile.size());
  for (std::size_t i = 0; i < tile.size(); ++i) {
    points[i].position_mm = tile.centres_mm[i] + shift_mm;
    points[i].descriptor = tile.descriptors.empty() ? nullptr : &tile.descriptors[i];
    points[i].id = static_cast<std::int64_t>(i);
  }
  return points;
}

CellPoint PointOf(const Cell& c, std::int64_t id, bool with_descriptor) {
  CellPoint p;
  p.position_mm = c.position_mm;
  p.descriptor = with_descriptor ? &c.descriptor : nullptr;
  p.id = id;
  p.matched_distances = c.matched_distances;
  p.matched_distance_mean = c.matched_distance_mean;
  p.matched_distance_m2 = c.matched_distance_m2;
  return p;
}

// Algorithm 1 takes its translation from one cell pair; the least-squares translation over all
// its correspondences (their mean offset) is less noisy. `fixed_at(id)` and `moving_at(i)` give
// the positions the registration saw.
template <class FixedAt, class MovingAt>
void RefineTranslation(Correspondences& r, FixedAt fixed_at, MovingAt moving_at) {
  if (r.pairs.empty()) return;
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (const Correspondence& p : r.pairs) sum += fixed_at(p.fixed_id) - moving_at(p.moving_index);
  r.translation_mm = sum / static_cast<double>(r.pairs.size());
}

}  // namespace

Tile MapBuilder::ThumbnailTile(const cv::Mat& thumbnail, const Eigen::Vector2d& position_mm) const {
  Tile t;
  t.image = thumbnail;
  t.camera_position_mm = position_mm;
  t.scale_mm_per_px = options_.scan_offset_image_mm_per_px;
  return t;
}

namespace {

// NCC of two thumbnails within +-window_mm per axis: no coarse pass (they are coarse already).
registration::NccOptions ThumbnailNcc(double window_mm) {
  registration::NccOptions ncc;
  ncc.search_window_mm = window_mm;
  ncc.working_scale = 1;
  ncc.min_overlap_mm = 10;
  return ncc;
}

// Union-find over member indices.
struct DisjointSets {
  explicit DisjointSets(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  std::size_t Find(std::size_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  }
  void Join(std::size_t a, std::size_t b) { parent[Find(a)] = Find(b); }
  std::vector<std::size_t> parent;
};

std::vector<std::size_t> AllIndices(std::size_t n) {
  std::vector<std::size_t> all(n);
  std::iota(all.begin(), all.end(), 0);
  return all;
}

// The indices of the cells whose centre lies in the box centre_mm +- half_extent_mm.
std::vector<std::size_t> CellsInBox(const std::vector<Cell>& cells, const Eigen::Vector2d& centre_mm,
                                    const Eigen::Vector2d& half_extent_mm) {
  std::vector<std::size_t> inside;
  for (std::size_t c = 0; c < cells.size(); ++c) {
    const Eigen::Vector2d d = (cells[c].position_mm - centre_mm).cwiseAbs();
    if (d.x() <= half_extent_mm.x() && d.y() <= half_extent_mm.y()) inside.push_back(c);
  }
  return inside;
}

// Registration points of `cells[indices]`, each with its index into `cells` as id.
std::vector<CellPoint> PointsOfCells(const std::vector<Cell>& cells, const std::vector<std::size_t>& indices,
                                     bool with_descriptor) {
  std::vector<CellPoint> points;
  points.reserve(indices.size());
  for (std::size_t c : indices) points.push_back(PointOf(cells[c], static_cast<std::int64_t>(c), with_descriptor));
  return points;
}

// Greedy NMS over cells: the better-observed cell (then the older one) wins. Returns the
// indices (into `cells`) to remove.
std::vector<std::size_t> OverlappingCells(const std::vector<Cell>& cells, const std::vector<std::size_t>& candidates,
                                          double iou_threshold) {
  std::vector<std::size_t> order = candidates;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    if (cells[a].observations != cells[b].observations) return cells[a].observations > cells[b].observations;
    return cells[a].id < cells[b].id;
  });
  std::vector<char> removed(order.size(), 0);
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < order.size(); ++i) {
    if (removed[i]) continue;
    const Cell& keep = cells[order[i]];
    const cv::Rect2d kb = BoxOf(keep);
    for (std::size_t j = i + 1; j < order.size(); ++j) {
      if (removed[j]) continue;
      const Cell& other = cells[order[j]];
      const double reach = keep.radius_mm + other.radius_mm;
      if ((keep.position_mm - other.position_mm).squaredNorm() >= reach * reach) continue;
      if (IoU(kb, BoxOf(other)) > iou_threshold) {
        removed[j] = 1;
        out.push_back(order[j]);
      }
    }
  }
  return out;
}

// Removes the elements at `indices` (any order), keeping the others' order.
template <class T>
void EraseIndices(std::vector<T>& items, std::vector<std::size_t> indices) {
  std::sort(indices.begin(), indices.end());
  std::size_t next = 0, write = 0;
  for (std::size_t read = 0; read < items.size(); ++read) {
    if (next < indices.size() && indices[next] == read) {
      ++next;
      continue;
    }
    if (write != read) items[write] = std::move(items[read]);
    ++write;
  }
  items.resize(write);
}

// One moving point per fixed one: when two moving points take the same fixed point, the closer
// one keeps it and the other stays unmatched. Returns each moving point's fixed id (-1: none).
std::vector<int> FixedMatchOfEachMoving(const Correspondences& r, std::size_t moving_count) {
  std::vector<int> match(moving_count, -1);
  std::map<std::int64_t, std::pair<double, int>> best_for_fixed;
  for (const Correspondence& p : r.pairs) {
    auto [it, inserted] = best_for_fixed.try_emplace(p.fixed_id, p.distance_mm, p.moving_index);
    if (!inserted && p.distance_mm < it->second.first) it->second = {p.distance_mm, p.moving_index};
  }
  for (const auto& [fixed, best] : best_for_fixed) match[best.second] = static_cast<int>(fixed);
  return match;
}

}  // namespace

MapBuilder::Member MapBuilder::MemberOf(const TileCells& tile, std::size_t i, const Eigen::Vector2d& position_mm) {
  return {position_mm,
          tile.radii_mm[i],
          tile.descriptors.empty() ? nullptr : &tile.descriptors[i],
          tile.probabilities.empty() ? nullptr : &tile.probabilities[i],
          tile.time_days,
          tile.key.scan,
          tile.ByDetector(i)};
}

std::vector<std::size_t> MapBuilder::EraseOverlapping(std::vector<Cell>& cells, const std::vector<std::size_t>& candidates) {
  const auto removed = OverlappingCells(cells, candidates, options_.nms_iou);
  EraseIndices(cells, removed);
  diagnostics_.cells_excluded += static_cast<std::int64_t>(removed.size());
  return removed;
}

MapBuilder::MapBuilder(const MapOptions& options, int side) : options_(options), filter_(options.filter) {
  initial_registration_ = options.registration;
  initial_registration_.criterion = registration::ParseCriterion(options.initial_criterion);
  update_registration_ = options.registration;
  update_registration_.criterion = registration::ParseCriterion(options.update_criterion);
  map_.side = side;
  map_.state_names = filter::state_names(filter_.model().states());
}

void MapBuilder::Restore(CombMap map, const MapDiagnostics& diagnostics, ReferenceTiles references) {
  if (map.state_names != map_.state_names)
    throw std::invalid_argument(fmt::format(
        "the saved map has {} filter states, this pipeline's filter has {}: resume with the options the map was built with",
        map.state_names.size(), map_.state_names.size()));
  map_ = std::move(map);
  diagnostics_ = diagnostics;
  references_ = std::move(references);
  initialised_ = true;
  initial_scans_.clear();
  initial_scan_ids_.clear();
  scan_tiles_.clear();
}

Cell MapBuilder::CellFromMembers(std::vector<Member> members) {
  std::sort(members.begin(), members.end(), [](const Member& a, const Member& b) { return a.time_days < b.time_days; });
  Cell c;
  c.id = map_.next_cell_id++;
  c.confirmed = options_.confirm_views <= 0;  // tentative until judged
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  Eigen::Matrix2d m2 = Eigen::Matrix2d::Zero();
  Descriptor descriptor{};
  bool has_descriptor = false;
  int n = 0;
  for (const Member& m : members) {
    ++n;
    const Eigen::Vector2d delta = m.position_mm - mean;
    mean += delta / n;
    m2 += delta * (m.position_mm - mean).transpose();
    c.radius_mm += (m.radius_mm - c.radius_mm) / n;
    if (m.descriptor) {
      has_descriptor = true;
      for (int k = 0; k < kDescriptorSize; ++k) descriptor[k] += (*m.descriptor)[k];
    }
    if (static_cast<int>(c.measured_positions_mm.size()) < options_.max_position_measurements)
      c.measured_positions_mm.push_back(m.position_mm.cast<float>());
  }
  c.position_mm = mean;
  c.position_covariance_mm2 = n > 1 ? Eigen::Matrix2d(m2 / (n - 1)) : Eigen::Matrix2d::Zero();
  c.observations = n;
  c.detector_observations = static_cast<int>(std::count_if(members.begin(), members.end(), [](const Member& m) { return m.by_detector; }));
  if (has_descriptor) {
    Normalise(descriptor);
    c.descriptor = descriptor;
    // The members' distances to their mean start the cell's match history (w_hist).
    for (const Member& m : members)
      if (m.descriptor)
        AddSample(c.matched_distances, c.matched_distance_mean, c.matched_distance_m2,
                  CosineDistance(c.descriptor, *m.descriptor));
  }
  c.first_observed_days = members.front().time_days;
  c.belief = filter_.InitialBelief(members.front().time_days);
  for (const Member& m : members) {
    if (m.probabilities && IsClassified(*m.probabilities)) {  // a view left unclassified is no observation
      filter_.Observe(c.belief, m.time_days, *m.probabilities);
      c.last_observed_class = Argmax(*m.probabilities);
    }
    c.last_observed_days = m.time_days;
    c.last_seen_scan = std::max(c.last_seen_scan, m.scan_id);
  }
  Summarise(c);
  return c;
}

void MapBuilder::Summarise(Cell& c) const {
  c.summary = filter_.Summarize(c.belief);
  c.class_probabilities = filter_.ClassProbabilities(c.belief);
}

void MapBuilder::MergeMeasurement(Cell& c, const TileCells& tile, std::size_t i, const Eigen::Vector2d& position_mm) {
  const int n = ++c.observations;
  if (tile.ByDetector(i)) ++c.detector_observations;
  const Eigen::Matrix2d m2_old = c.position_covariance_mm2 * std::max(0, n - 2);
  const Eigen::Vector2d delta = position_mm - c.position_mm;
  c.position_mm += delta / n;
  const Eigen::Matrix2d m2 = m2_old + delta * (position_mm - c.position_mm).transpose();
  c.position_covariance_mm2 = n > 1 ? Eigen::Matrix2d(m2 / (n - 1)) : Eigen::Matrix2d::Zero();
  c.radius_mm += (tile.radii_mm[i] - c.radius_mm) / n;
  if (!tile.descriptors.empty()) {
    const Descriptor& d = tile.descriptors[i];
    AddSample(c.matched_distances, c.matched_distance_mean, c.matched_distance_m2, CosineDistance(c.descriptor, d));
    const float keep = static_cast<float>(options_.descriptor_memory);
    for (int k = 0; k < kDescriptorSize; ++k) c.descriptor[k] = keep * c.descriptor[k] + (1 - keep) * d[k];
    Normalise(c.descriptor);
  }
  if (!tile.probabilities.empty() && IsClassified(tile.probabilities[i])) {  // a view left unclassified is no observation
    filter_.Observe(c.belief, tile.time_days, tile.probabilities[i]);
    c.last_observed_class = Argmax(tile.probabilities[i]);
  }
  Summarise(c);
  c.last_observed_days = tile.time_days;
  c.last_seen_scan = tile.key.scan;
  if (options_.max_position_measurements > 0) {
    if (static_cast<int>(c.measured_positions_mm.size()) >= options_.max_position_measurements)
      c.measured_positions_mm.erase(c.measured_positions_mm.begin());
    c.measured_positions_mm.push_back(position_mm.cast<float>());
  }
}

TileOutcome MapBuilder::AddTile(const TileCells& tile) {
  TileOutcome out;
  out.key = tile.key;
  out.position_mm = tile.odometry_position_mm;
  out.buffered = true;
  if (tile.radii_mm.size() != tile.size() || (!tile.descriptors.empty() && tile.descriptors.size() != tile.size()) ||
      (!tile.probabilities.empty() && tile.probabilities.size() != tile.size()) ||
      (!tile.by_detector.empty() && tile.by_detector.size() != tile.size()))
    throw std::invalid_argument(fmt::format("tile {}: {} detections but {} radii, {} descriptors, {} class vectors, {} sources",
                                            tile.key.ToString(), tile.size(), tile.radii_mm.size(),
                                            tile.descriptors.size(), tile.probabilities.size(), tile.by_detector.size()));
  if (initialised_) {
    if (update_registration_.criterion != RegistrationCriterion::kSpatial && tile.descriptors.empty() && tile.size() > 0)
      throw std::invalid_argument(fmt::format(
          "tile {}: criterion '{}' needs descriptors; connect the describe stage or use update_criterion: spatial",
          tile.key.ToString(), options_.update_criterion));
    scan_tiles_.push_back(tile);
    return out;
  }
  if (initial_scan_ids_.empty() || initial_scan_ids_.back() != tile.key.scan) {
    initial_scan_ids_.push_back(tile.key.scan);
    initial_scans_.emplace_back();
  }
  initial_scans_.back().push_back(tile);
  return out;
}

ScanOffset MapBuilder::VoteScanOffset(
    const std::vector<std::pair<const registration::CellIndex*, const TileCells*>>& pairs) const {
  ScanOffset result;
  if (!(options_.scan_offset_search_mm > 0)) return result;
  registration::OffsetVoteOptions o;
  o.search_radius_mm = options_.scan_offset_search_mm;
  registration::OffsetVotes votes(o);
  for (const auto& [fixed, tile] : pairs) votes.Add(*fixed, PointsOf(*tile, Eigen::Vector2d::Zero()));
  if (const auto peak = votes.Peak()) {
    result.estimated = true;
    result.shift_mm = peak->offset_mm;
    result.distinctness = peak->distinctness();
    result.votes = peak->total_votes;
  }
  return result;
}

ScanOffset MapBuilder::CorrelateScanOffset(const std::vector<const TileCells*>& tiles,
                                           const ReferenceTiles& references) const {
  ScanOffset result;
  if (!(options_.scan_offset_search_mm > 0)) return result;
  const registration::NccOptions ncc = ThumbnailNcc(options_.scan_offset_search_mm);
  registration::OffsetVoteOptions vote;
  vote.search_radius_mm = options_.scan_offset_search_mm * std::sqrt(2.0);  // the window's corners
  registration::OffsetVotes votes(vote);
  std::vector<std::pair<int, Eigen::Vector2d>> measured;
  for (const TileCells* t : tiles) {
    const auto ref = references.find(t->key.tile);
    if (t->thumbnail.empty() || ref == references.end() || ref->second.thumbnail.empty()) continue;
    const auto r = registration::RegisterTilesNcc(ThumbnailTile(ref->second.thumbnail, ref->second.position_mm),
                                                  ThumbnailTile(t->thumbnail, t->odometry_position_mm), ncc);
    if (!r.valid) continue;
    votes.AddShift(r.translation_mm);
    measured.emplace_back(t->key.tile, r.translation_mm);
  }
  if (const auto peak = votes.Peak()) {
    result.estimated = result.from_images = true;
    result.shift_mm = peak->offset_mm;
    result.distinctness = peak->distinctness();
    result.votes = peak->total_votes;
    for (const auto& [index, shift] : measured)
      if ((shift - peak->offset_mm).norm() < vote.alias_exclusion_mm) result.tile_shifts_mm[index] = shift;
  }
  return result;
}

std::map<int, Eigen::Vector2d> MapBuilder::AlignByImages(const std::vector<TileCells>& scan) const {
  std::map<int, Eigen::Vector2d> out;
  std::vector<const TileCells*> tiles;
  for (const TileCells& t : scan)
    if (!t.thumbnail.empty()) tiles.push_back(&t);
  if (tiles.empty() || !(options_.scan_offset_search_mm > 0)) return out;
  // Neighbours in one scan disagree by the tile noise only: search G_threshold around odometry.
  const registration::NccOptions ncc = ThumbnailNcc(options_.registration.g_threshold_mm);
  std::vector<Eigen::Vector2d> prior;
  for (const TileCells* t : tiles) prior.push_back(t->odometry_position_mm);
  std::vector<registration::TileOffset> offsets;
  for (std::size_t a = 0; a < tiles.size(); ++a)
    for (std::size_t b = a + 1; b < tiles.size(); ++b) {
      const Eigen::Vector2d gap = (prior[b] - prior[a]).cwiseAbs();
      const Eigen::Vector2d size = (tiles[a]->footprint_mm + tiles[b]->footprint_mm) / 2;
      if (gap.x() > size.x() / 2 || gap.y() > size.y() / 2) continue;  // less than half overlapping
      const auto r = registration::RegisterTilesNcc(ThumbnailTile(tiles[a]->thumbnail, prior[a]),
                                                    ThumbnailTile(tiles[b]->thumbnail, prior[b]), ncc);
      if (r.valid)
        offsets.push_back({static_cast<int>(a), static_cast<int>(b), prior[b] + r.translation_mm - prior[a], 1.0});
    }
  std::vector<Eigen::Vector2d> solved = registration::SolveTilePositions(prior, offsets, 0);
  // A pair that caught a lattice alias disagrees with the rest by about a cell: drop pairs off by
  // more than half a cell radius and solve again.
  std::vector<registration::TileOffset> kept;
  for (const auto& o : offsets)
    if ((solved[o.b] - solved[o.a] - o.offset_mm).norm() < 1.2) kept.push_back(o);
  if (kept.size() < offsets.size()) solved = registration::SolveTilePositions(prior, kept, 0);
  for (std::size_t a = 0; a < tiles.size(); ++a) out[tiles[a]->key.tile] = solved[a] - prior[a];
  return out;
}

void MapBuilder::KeepReferences(const std::vector<TileCells>& tiles, const std::vector<TileOutcome>& outcomes,
                                const Eigen::Vector2d& fallback_shift_mm) {
  std::map<MessageKey, Eigen::Vector2d> placed;
  for (const TileOutcome& o : outcomes)
    if (o.registered) placed[o.key] = o.position_mm;
  for (const TileCells& t : tiles) {
    if (t.thumbnail.empty()) continue;
    const auto p = placed.find(t.key);
    references_[t.key.tile] = {t.thumbnail, p != placed.end() ? p->second : t.odometry_position_mm + fallback_shift_mm};
  }
}

std::vector<TileOutcome> MapBuilder::MergeScan() {
  const std::vector<TileCells> tiles = std::move(scan_tiles_);
  scan_tiles_.clear();
  std::vector<const TileCells*> all;
  for (const TileCells& t : tiles) all.push_back(&t);
  last_scan_offset_ = CorrelateScanOffset(all, references_);
  if (!last_scan_offset_.estimated && !map_.cells.empty()) {
    const CellIndex index(PointsOfCells(map_.cells, AllIndices(map_.cells.size()), UpdateIsVisual()));
    std::vector<std::pair<const CellIndex*, const TileCells*>> pairs;
    for (const TileCells& t : tiles) pairs.emplace_back(&index, &t);
    last_scan_offset_ = VoteScanOffset(pairs);
  }
  std::vector<TileOutcome> outcomes;
  outcomes.reserve(tiles.size());
  for (const TileCells& t : tiles) outcomes.push_back(MergeTile(t, last_scan_offset_.ShiftOf(t.key.tile)));
  KeepReferences(tiles, outcomes, last_scan_offset_.shift_mm);  // the next scan correlates with these
  return outcomes;
}

bool MapBuilder::InitialIsVisual() const { return initial_registration_.criterion != RegistrationCriterion::kSpatial; }
bool MapBuilder::UpdateIsVisual() const { return update_registration_.criterion != RegistrationCriterion::kSpatial; }

Eigen::Vector2d MapBuilder::ReachOf(const TileCells& tile) const {
  const double margin = options_.registration.g_threshold_mm + options_.registration.weight_neighbourhood_mm;
  return tile.footprint_mm / 2 + Eigen::Vector2d::Constant(margin);
}

TileOutcome MapBuilder::MergeTile(const TileCells& tile, const Eigen::Vector2d& shift_mm) {
  TileOutcome out;
  out.key = tile.key;
  out.position_mm = tile.odometry_position_mm;
  if (tile.size() == 0) {
    ++diagnostics_.tiles_without_detections;
    out.no_detections = true;
    return out;
  }
  std::vector<std::size_t> reachable = CellsInBox(map_.cells, tile.odometry_position_mm + shift_mm, ReachOf(tile));
  if (reachable.empty()) return RejectTile(tile, std::move(out));
  out.registration = RegisterTileToMap(tile, shift_mm, CellIndex(PointsOfCells(map_.cells, reachable, UpdateIsVisual())));
  if (out.registration.rejected) return RejectTile(tile, std::move(out));
  out.registered = true;
  ++diagnostics_.tiles_registered;
  diagnostics_.detections_registered += static_cast<std::int64_t>(tile.size());
  out.position_mm = tile.odometry_position_mm + out.registration.translation_mm;
  CountViews(map_.cells, out.position_mm, tile.footprint_mm);  // before this tile's new cells
  MergeDetections(tile, &out);
  out.excluded = static_cast<int>(EraseOverlapping(map_.cells, CellsInBox(map_.cells, out.position_mm, ReachOf(tile))).size());
  return out;
}

TileOutcome MapBuilder::RejectTile(const TileCells& tile, TileOutcome out) {
  ++diagnostics_.tiles_rejected;
  diagnostics_.detections_rejected += static_cast<std::int64_t>(tile.size());
  out.rejected = true;
  return out;
}

Correspondences MapBuilder::RegisterTileToMap(const TileCells& tile, const Eigen::Vector2d& shift_mm,
                                              const CellIndex& reachable) const {
  auto options = update_registration_;
  options.seed = SeedFor(options_.registration.seed, tile.key);
  Correspondences r = registration::RegisterCells(reachable, PointsOf(tile, shift_mm), options);
  RefineTranslation(
      r, [&](std::int64_t c) { return map_.cells[c].position_mm; }, [&](int i) { return tile.centres_mm[i] + shift_mm; });
  r.translation_mm += shift_mm;  // from the tile's odometry, as Correspondences says
  r.moving = tile.key;
  r.fixed = MessageKey{-1, 0};
  return r;
}

void MapBuilder::MergeDetections(const TileCells& tile, TileOutcome* out) {
  // One detection per cell: when two detections take the same cell, the closer one wins and the
  // other becomes a new cell (which NMS then settles).
  const std::vector<int> cell_of_detection = FixedMatchOfEachMoving(out->registration, tile.size());
  const Eigen::Vector2d t = out->registration.translation_mm;
  for (std::size_t i = 0; i < tile.size(); ++i) {
    const Eigen::Vector2d p = tile.centres_mm[i] + t;
    if (cell_of_detection[i] >= 0) {
      MergeMeasurement(map_.cells[cell_of_detection[i]], tile, i, p);
      ++out->matched;
    } else {
      map_.cells.push_back(CellFromMembers({MemberOf(tile, i, p)}));
      map_.cells.back().views = 1;
      ++out->created;
    }
  }
  diagnostics_.detections_matched += out->matched;
  diagnostics_.cells_created += out->created;
}

void MapBuilder::CountViews(std::vector<Cell>& cells, const Eigen::Vector2d& position_mm,
                            const Eigen::Vector2d& footprint_mm) const {
  // In view: at least half a radius inside the footprint (the detectors report cells the
  // border cuts as partially occluded).
  const Eigen::Vector2d half = footprint_mm / 2;
  for (Cell& c : cells) {
    const Eigen::Vector2d d = (c.position_mm - position_mm).cwiseAbs();
    if (d.x() <= half.x() - c.radius_mm / 2 && d.y() <= half.y() - c.radius_mm / 2) ++c.views;
  }
}

// The detector's own finds confirm a cell at min_detection_rate; a cell that needs
// lattice.complete's proposals to get there must reach lattice_min_detection_rate with them.
bool MapBuilder::IsCell(const Cell& c) const {
  if (c.detector_observations >= options_.min_detection_rate * c.views) return true;
  const double rate = std::max(options_.min_detection_rate, options_.lattice_min_detection_rate);
  return c.observations >= rate * c.views;
}

void MapBuilder::RemoveUnconfirmed() {
  if (options_.confirm_views <= 0) return;
  std::vector<std::size_t> remove;
  for (std::size_t i = 0; i < map_.cells.size(); ++i) {
    Cell& c = map_.cells[i];
    // Judged after confirm_views views, or as many detections (a cell on the edge of every view
    // that sees it, counted as a view by none, is still a cell when it is detected that often);
    // with recheck_confirmed again after every scan.
    if (c.confirmed ? !options_.recheck_confirmed
                    : c.views < options_.confirm_views && c.observations < options_.confirm_views)
      continue;
    if (IsCell(c))
      c.confirmed = true;
    else
      remove.push_back(i);
  }
  diagnostics_.cells_unconfirmed += static_cast<std::int64_t>(remove.size());
  EraseIndices(map_.cells, std::move(remove));
}

// The initial map M_0 (docs/method.md §4.4): the initial scans' offsets, one small map per tile
// index from its images across those scans, the tile maps merged into one, NMS, views, ids.
void MapBuilder::BuildInitialMap(std::vector<TileOutcome>* outcomes) {
  TilesByIndex by_index;
  for (const auto& scan : initial_scans_)
    for (const TileCells& t : scan) by_index[t.key.tile].push_back(&t);
  const InitialScanOffsets offsets = EstimateInitialScanOffsets(by_index);
  std::vector<TileMap> tile_maps;
  for (const auto& [tile_index, tiles] : by_index) tile_maps.push_back(BuildTileMap(tile_index, tiles, offsets));
  std::vector<Cell> cells = MergeTileMaps(tile_maps, offsets.image_aligned, outcomes);
  EraseOverlapping(cells, AllIndices(cells.size()));
  CountInitialViews(cells, *outcomes);
  AdoptInitialCells(std::move(cells));
  for (const auto& scan : initial_scans_)
    if (!scan.empty()) KeepReferences(scan, *outcomes, offsets.by_scan.at(scan.front().key.scan).shift_mm);
  initialised_ = true;
  initial_scans_.clear();
  initial_scan_ids_.clear();
}

// Each initial scan's offset from the first one (the 2023 offsets differ by more than
// G_threshold). The first scan with tiles is the reference: its own tiles are placed by their
// images where there are images.
MapBuilder::InitialScanOffsets MapBuilder::EstimateInitialScanOffsets(const TilesByIndex& by_index) const {
  InitialScanOffsets result;
  std::optional<std::int64_t> reference_scan;  // the first scan with tiles
  ReferenceTiles first_images;
  for (const auto& scan : initial_scans_) {
    if (scan.empty()) continue;
    const std::int64_t id = scan.front().key.scan;
    ScanOffset& offset = result.by_scan[id];
    if (reference_scan) {
      offset = InitialScanOffset(scan, by_index, *reference_scan, first_images);
      continue;
    }
    reference_scan = id;
    offset.tile_shifts_mm = AlignByImages(scan);
    for (const TileCells& t : scan) {
      if (!t.thumbnail.empty()) first_images[t.key.tile] = {t.thumbnail, t.odometry_position_mm + offset.ShiftOf(t.key.tile)};
    }
    result.image_aligned = !offset.tile_shifts_mm.empty();
  }
  return result;
}

// A later initial scan's offset: its tiles' images correlated with the first scan's at the same
// index, or votes of its detections against the first scan's tile at the same index.
ScanOffset MapBuilder::InitialScanOffset(const std::vector<TileCells>& scan, const TilesByIndex& by_index,
                                         std::int64_t reference_scan, const ReferenceTiles& first_images) const {
  std::vector<const TileCells*> all;
  for (const TileCells& t : scan) all.push_back(&t);
  const ScanOffset by_images = CorrelateScanOffset(all, first_images);
  if (by_images.estimated) return by_images;
  std::vector<CellIndex> indices;
  indices.reserve(scan.size());  // no reallocation: `pairs` points into it
  std::vector<std::pair<const CellIndex*, const TileCells*>> pairs;
  for (const TileCells& t : scan) {
    const TileCells* reference = by_index.at(t.key.tile).front();
    if (reference->key.scan != reference_scan || reference->size() == 0) continue;
    indices.emplace_back(PointsOf(*reference, Eigen::Vector2d::Zero()));
    pairs.emplace_back(&indices.back(), &t);
  }
  return VoteScanOffset(pairs);
}

// One tile index's images of all initial scans, registered pairwise (each placed at its
// odometry plus its scan's offset) and their positions solved with the first image anchored;
// the re-projected detections clustered into cells.
MapBuilder::TileMap MapBuilder::BuildTileMap(int tile_index, const std::vector<const TileCells*>& tiles,
                                             const InitialScanOffsets& offsets) {
  const TilePlacement placement = PlaceTileImages(tile_index, tiles, offsets);
  TileMap tm;
  std::vector<Member> members;
  for (std::size_t a = 0; a < tiles.size(); ++a) {
    // Images not tied to the first one by any accepted pair keep no detections: their
    // odometry alone may be off by two cells.
    if (!placement.tied_to_first[a]) continue;
    const TileCells& t = *tiles[a];
    const Eigen::Vector2d moved = placement.positions_mm[a] - t.odometry_position_mm;
    tm.positions.emplace_back(t.key, placement.positions_mm[a]);
    for (std::size_t i = 0; i < t.size(); ++i) members.push_back(MemberOf(t, i, t.centres_mm[i] + moved));
  }
  for (std::vector<Member>& group : ClusterMembers(members)) {
    tm.cells.push_back(CellFromMembers(group));
    tm.members.push_back(std::move(group));
  }
  EraseIndices(tm.members, EraseOverlapping(tm.cells, AllIndices(tm.cells.size())));
  return tm;
}

MapBuilder::TilePlacement MapBuilder::PlaceTileImages(int tile_index, const std::vector<const TileCells*>& tiles,
                                                      const InitialScanOffsets& offsets) {
  const std::size_t k = tiles.size();
  std::vector<Eigen::Vector2d> shift(k), prior(k);
  for (std::size_t a = 0; a < k; ++a) {
    shift[a] = offsets.by_scan.at(tiles[a]->key.scan).ShiftOf(tile_index);
    prior[a] = tiles[a]->odometry_position_mm + shift[a];
  }
  std::vector<registration::TileOffset> pair_offsets;
  DisjointSets connected(k);
  for (std::size_t a = 0; a < k; ++a) {
    if (tiles[a]->size() == 0) continue;
    if (InitialIsVisual() && tiles[a]->descriptors.empty())
      throw std::invalid_argument(fmt::format("tile {}: initial_criterion '{}' needs descriptors",
                                              tiles[a]->key.ToString(), options_.initial_criterion));
    const CellIndex fixed(PointsOf(*tiles[a], shift[a]));
    for (std::size_t b = a + 1; b < k; ++b) {
      if (tiles[b]->size() == 0) continue;
      auto options = initial_registration_;
      options.seed = SeedFor(options_.registration.seed, tiles[b]->key, a + 1);
      Correspondences r = registration::RegisterCells(fixed, PointsOf(*tiles[b], shift[b]), options);
      RefineTranslation(
          r, [&](std::int64_t i) { return tiles[a]->centres_mm[i] + shift[a]; },
          [&](int i) { return tiles[b]->centres_mm[i] + shift[b]; });
      ++diagnostics_.initial_pairs;
      if (r.rejected || r.pairs.empty()) {
        ++diagnostics_.initial_pairs_rejected;
        continue;
      }
      pair_offsets.push_back({static_cast<int>(a), static_cast<int>(b), prior[b] + r.translation_mm - prior[a], 1.0});
      connected.Join(a, b);
    }
  }
  TilePlacement placement;
  placement.positions_mm = pair_offsets.empty() ? prior : registration::SolveTilePositions(prior, pair_offsets, 0);
  for (std::size_t a = 0; a < k; ++a) placement.tied_to_first.push_back(a == 0 || connected.Find(a) == connected.Find(0));
  return placement;
}

// Detections within cluster_distance_mm are one cell (single linkage on a k-d tree). The
// groups come in the order of their union-find roots.
std::vector<std::vector<MapBuilder::Member>> MapBuilder::ClusterMembers(const std::vector<Member>& members) const {
  std::vector<CellPoint> pts(members.size());
  for (std::size_t i = 0; i < members.size(); ++i) {
    pts[i].position_mm = members[i].position_mm;
    pts[i].id = static_cast<std::int64_t>(i);
  }
  const CellIndex member_index(std::move(pts));
  DisjointSets clusters(members.size());
  for (std::size_t i = 0; i < members.size(); ++i)
    for (int j : member_index.WithinRadius(members[i].position_mm, options_.cluster_distance_mm))
      clusters.Join(i, static_cast<std::size_t>(j));
  std::map<std::size_t, std::vector<Member>> grouped;
  for (std::size_t i = 0; i < members.size(); ++i) grouped[clusters.Find(i)].push_back(members[i]);
  std::vector<std::vector<Member>> groups;
  groups.reserve(grouped.size());
  for (auto& [root, group] : grouped) groups.push_back(std::move(group));
  return groups;
}

// The tile maps merged in turn: each is registered to the map built so far (which holds its
// already merged neighbours); corresponding cells pool their detections, the rest are added.
std::vector<Cell> MapBuilder::MergeTileMaps(std::vector<TileMap>& tile_maps, bool image_aligned,
                                            std::vector<TileOutcome>* outcomes) {
  std::vector<std::vector<Member>> merged_members;
  std::vector<Cell> merged;
  for (TileMap& tm : tile_maps) {
    Eigen::Vector2d t = Eigen::Vector2d::Zero();
    std::vector<int> match(tm.cells.size(), -1);
    if (!merged.empty() && !tm.cells.empty()) {
      const Correspondences r = RegisterTileMap(merged, tm, image_aligned);
      if (r.rejected) {
        if (!image_aligned) ++diagnostics_.initial_tile_maps_rejected;  // aligned: it just overlaps no cell
      } else {
        t = r.translation_mm;
        match = FixedMatchOfEachMoving(r, tm.cells.size());
      }
    }
    for (auto& [key, p] : tm.positions) {
      TileOutcome o;
      o.key = key;
      o.registered = true;
      o.position_mm = p + t;
      outcomes->push_back(o);
    }
    for (std::size_t c = 0; c < tm.cells.size(); ++c) {
      for (Member& m : tm.members[c]) m.position_mm += t;
      if (match[c] < 0) {
        merged_members.push_back(tm.members[c]);
        merged.push_back(CellFromMembers(tm.members[c]));
        continue;
      }
      auto& pool = merged_members[match[c]];
      pool.insert(pool.end(), tm.members[c].begin(), tm.members[c].end());
      const std::int64_t id = merged[match[c]].id;
      merged[match[c]] = CellFromMembers(pool);
      merged[match[c]].id = id;
    }
  }
  return merged;
}

Correspondences MapBuilder::RegisterTileMap(const std::vector<Cell>& merged, const TileMap& tm, bool image_aligned) const {
  const CellIndex index(PointsOfCells(merged, AllIndices(merged.size()), InitialIsVisual()));
  const std::vector<CellPoint> moving = PointsOfCells(tm.cells, AllIndices(tm.cells.size()), InitialIsVisual());
  if (image_aligned) {
    // The tile maps sit where their images put them: pair each cell with the nearest merged
    // one (CC+NN of docs/method.md §4.3); Algorithm 1 could only add the risk of a lattice alias.
    return registration::MatchNearestCells(index, moving, Eigen::Vector2d::Zero(), options_.cluster_distance_mm);
  }
  auto options = initial_registration_;
  options.seed = SeedFor(options_.registration.seed, tm.positions.empty() ? MessageKey{} : tm.positions.front().first);
  Correspondences r = registration::RegisterCells(index, moving, options);
  RefineTranslation(
      r, [&](std::int64_t c) { return merged[c].position_mm; }, [&](int c) { return tm.cells[c].position_mm; });
  return r;
}

// Views of M_0's cells: every initial tile at its registered position.
void MapBuilder::CountInitialViews(std::vector<Cell>& cells, const std::vector<TileOutcome>& outcomes) const {
  std::map<MessageKey, Eigen::Vector2d> placed;
  for (const TileOutcome& o : outcomes) placed[o.key] = o.position_mm;
  for (const auto& scan : initial_scans_)
    for (const TileCells& tile : scan) {
      const auto p = placed.find(tile.key);
      if (p != placed.end()) CountViews(cells, p->second, tile.footprint_mm);
    }
}

// M_0 becomes the map, with stable, dense ids in position order (top-left first).
void MapBuilder::AdoptInitialCells(std::vector<Cell> cells) {
  std::sort(cells.begin(), cells.end(), [](const Cell& a, const Cell& b) {
    return std::make_pair(a.position_mm.y(), a.position_mm.x()) < std::make_pair(b.position_mm.y(), b.position_mm.x());
  });
  for (std::size_t i = 0; i < cells.size(); ++i) cells[i].id = static_cast<std::int64_t>(i);
  map_.next_cell_id = static_cast<std::int64_t>(cells.size());
  map_.cells = std::move(cells);
  diagnostics_.cells_created += static_cast<std::int64_t>(map_.cells.size());
}

std::vector<TileOutcome> MapBuilder::EndScan(std::int64_t scan_id, double time_days) {
  std::vector<TileOutcome> outcomes;
  const bool building = !initialised_;
  if (building) {
    if (initial_scan_ids_.empty() || initial_scan_ids_.back() != scan_id) {  // a scan without tiles
      initial_scan_ids_.push_back(scan_id);
      initial_scans_.emplace_back();
    }
    if (static_cast<int>(initial_scans_.size()) < options_.initial_scans) return outcomes;
    BuildInitialMap(&outcomes);
  } else {
    outcomes = MergeScan();
  }
  RemoveUnconfirmed();
  // Every belief advances to the scan's time, so unobserved cells show the filter's prediction.
  for (Cell& c : map_.cells) {
    const int days = filter::CellFilter::PredictionDays(c.belief, time_days);
    if (days > 0) filter_.Predict(c.belief, days);
    Summarise(c);
  }
  map_.time_days = time_days;
  map_.last_scan_id = scan_id;
  map_.scans += building ? options_.initial_scans : 1;
  RefreshEdges();
  return outcomes;
}

void MapBuilder::RefreshEdges() {
  map_.edges.clear();
  if (map_.cells.size() < 2) return;
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const Cell& c : map_.cells) {
    x0 = std::min(x0, c.position_mm.x());
    y0 = std::min(y0, c.position_mm.y());
    x1 = std::max(x1, c.position_mm.x());
    y1 = std::max(y1, c.position_mm.y());
  }
  cv::Subdiv2D subdiv(cv::Rect(static_cast<int>(std::floor(x0)) - 10, static_cast<int>(std::floor(y0)) - 10,
                               static_cast<int>(std::ceil(x1 - x0)) + 21, static_cast<int>(std::ceil(y1 - y0)) + 21));
  // Edges come back as coordinates: the exact floats inserted identify the cells (coincident
  // cells share a vertex, the first keeps it).
  std::map<std::pair<float, float>, std::size_t> cell_at;
  for (std::size_t i = 0; i < map_.cells.size(); ++i) {
    const cv::Point2f p(static_cast<float>(map_.cells[i].position_mm.x()), static_cast<float>(map_.cells[i].position_mm.y()));
    if (cell_at.try_emplace({p.x, p.y}, i).second) subdiv.insert(p);
  }
  std::vector<cv::Vec4f> edges;
  subdiv.getEdgeList(edges);
  for (const cv::Vec4f& e : edges) {
    const auto ia = cell_at.find({e[0], e[1]}), ib = cell_at.find({e[2], e[3]});
    if (ia == cell_at.end() || ib == cell_at.end()) continue;  // an edge to the outer virtual vertices
    const Cell& ca = map_.cells[ia->second];
    const Cell& cb = map_.cells[ib->second];
    const double limit = options_.edge_max_diameters * (ca.radius_mm + cb.radius_mm);  // mean diameter x factor
    if ((ca.position_mm - cb.position_mm).norm() >= limit) continue;
    map_.edges.emplace_back(std::min(ca.id, cb.id), std::max(ca.id, cb.id));
  }
  std::sort(map_.edges.begin(), map_.edges.end());
  map_.edges.erase(std::unique(map_.edges.begin(), map_.edges.end()), map_.edges.end());
}

}  // namespace combmap::map

namespace combmap::map {

CombMap MapBuilder::Forecast(int days) const {
  CombMap forecast = map_;
  std::vector<Belief> beliefs;
  beliefs.reserve(forecast.cells.size());
  for (const Cell& c : forecast.cells) beliefs.push_back(c.belief);
  if (days > 0 && !beliefs.empty()) filter_.PredictBatch(beliefs, days);
  for (std::size_t i = 0; i < forecast.cells.size(); ++i) {
    forecast.cells[i].belief = std::move(beliefs[i]);
    Summarise(forecast.cells[i]);
  }
  forecast.time_days = map_.time_days + days;
  return forecast;
}

}  // namespace combmap::map

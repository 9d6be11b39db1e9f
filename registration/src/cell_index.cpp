#include "combmap/registration/cell_index.hpp"

#include <nanoflann.hpp>

#include <cmath>
#include <stdexcept>
#include <string>

namespace combmap::registration {

struct CellIndex::Tree {
  // nanoflann's dataset adaptor: the tree reads coordinates straight from the points.
  struct Adaptor {
    const std::vector<CellPoint>* points;
    std::size_t kdtree_get_point_count() const { return points->size(); }
    double kdtree_get_pt(std::size_t i, std::size_t dim) const { return (*points)[i].position_mm[static_cast<int>(dim)]; }
    template <class BBox> bool kdtree_get_bbox(BBox&) const { return false; }
  };
  using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor>, Adaptor, 2, int>;

  explicit Tree(std::vector<CellPoint> p)
      : points(std::move(p)), adaptor{&points}, kd(2, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10)) {
    if (!points.empty()) kd.buildIndex();
  }

  std::vector<CellPoint> points;
  Adaptor adaptor;
  KdTree kd;
};

CellIndex::CellIndex(std::vector<CellPoint> points) {
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].position_mm.allFinite()) {
      throw std::invalid_argument("CellIndex: point " + std::to_string(i) + " (id " + std::to_string(points[i].id) +
                                  ") has a non-finite position");
    }
  }
  tree_ = std::make_unique<Tree>(std::move(points));
}

CellIndex::~CellIndex() = default;
CellIndex::CellIndex(CellIndex&&) noexcept = default;
CellIndex& CellIndex::operator=(CellIndex&&) noexcept = default;

const std::vector<CellPoint>& CellIndex::points() const { return tree_->points; }

std::vector<int> CellIndex::WithinRadius(const Eigen::Vector2d& p_mm, double radius_mm) const {
  std::vector<int> out;
  if (tree_->points.empty() || !(radius_mm > 0)) return out;
  std::vector<std::pair<int, double>> hits;
  const double query[2] = {p_mm.x(), p_mm.y()};
  nanoflann::SearchParams params;
  params.sorted = true;
  // L2_Simple works on squared distances; nanoflann's radius is inclusive, ours is strict.
  tree_->kd.radiusSearch(query, radius_mm * radius_mm, hits, params);
  out.reserve(hits.size());
  for (const auto& [index, d2] : hits) {
    if (d2 < radius_mm * radius_mm) out.push_back(index);
  }
  return out;
}

int CellIndex::Nearest(const Eigen::Vector2d& p_mm, double max_distance_mm) const {
  if (tree_->points.empty()) return -1;
  int index = -1;
  double d2 = 0;
  const double query[2] = {p_mm.x(), p_mm.y()};
  nanoflann::KNNResultSet<double, int, std::size_t> result(1);
  result.init(&index, &d2);
  tree_->kd.findNeighbors(result, query, nanoflann::SearchParams());
  if (index < 0 || !(d2 < max_distance_mm * max_distance_mm)) return -1;
  return index;
}

}  // namespace combmap::registration

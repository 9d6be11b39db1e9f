#pragma once
// The cell lattice of one side of the hive: every cell with its stable id and geometry.

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace combmap::sim {

struct Cell {
  std::int64_t id = 0;               // side * 10^7 + comb * 10^6 + running number
  Eigen::Vector2d centre_mm{0, 0};   // hive frame of the side
  double radius_mm = 0;              // inner radius of the opening
  double orientation_rad = 0;        // direction of one hexagon corner
  bool drone = false;
  int comb_index = 0;                // which of the stacked combs
};

// An axis-aligned rectangle in the hive frame, millimetres.
struct Rect_mm {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool Contains(const Eigen::Vector2d& p) const { return p.x() >= x0 && p.x() < x1 && p.y() >= y0 && p.y() < y1; }
};

// The brood nest of one comb: an ellipse.
struct NestEllipse {
  Eigen::Vector2d centre_mm{0, 0};
  double semi_x_mm = 1, semi_y_mm = 1;
  // 0 at the centre, 1 on the ellipse.
  double Rho(const Eigen::Vector2d& p) const {
    const double dx = (p.x() - centre_mm.x()) / semi_x_mm, dy = (p.y() - centre_mm.y()) / semi_y_mm;
    return std::sqrt(dx * dx + dy * dy);
  }
};

class Comb {
 public:
  int side = 0;
  std::vector<Cell> cells;         // ordered by id
  std::vector<Rect_mm> frames;     // outer frame rectangle of each stacked comb
  std::vector<Rect_mm> interiors;  // wax area inside each frame (frame minus the wooden border)
  std::vector<NestEllipse> nests;  // brood nest of each stacked comb
  Rect_mm extent;                  // union of the frames

  // Index into `cells` of the cell with this id, or -1.
  int IndexOf(std::int64_t id) const;
  // Indices of cells whose centre lies in the rectangle grown by margin_mm.
  std::vector<int> CellsIn(const Rect_mm& r, double margin_mm) const;
  void BuildIndex();  // call after filling `cells`

 private:
  static constexpr double kBucket_mm = 10;
  int bx_ = 0, by_ = 0;
  std::vector<std::vector<int>> buckets_;
  std::unordered_map<std::int64_t, int> by_id_;
};

}  // namespace combmap::sim

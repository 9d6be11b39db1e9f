// Speed of cell registration (issue 5): one tile-to-map registration, 100 detections against a
// 4,000-cell map (goal < 20 ms), and descriptors for 100 cell crops (goal < 150 ms).
// Prints figures; run combmap_bench_register_cells [model.onnx].

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <vector>

#include "cell_descriptor_net.hpp"
#include "combmap/model_path.hpp"
#include "combmap/registration/cell_registration.hpp"
#include "combmap/sim/simulator.hpp"

using namespace combmap;
using namespace combmap::registration;

namespace {

template <class F>
double MedianMs(int runs, F&& f) {
  std::vector<double> ms;
  for (int i = 0; i < runs; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

Descriptor Unit(std::mt19937_64& rng, const Descriptor* base = nullptr, float noise = 0) {
  std::normal_distribution<float> n;
  Descriptor d;
  float s = 0;
  for (int i = 0; i < kDescriptorSize; ++i) s += (d[i] = (base ? (*base)[i] + noise * n(rng) / 8 : n(rng))) * d[i];
  for (float& x : d) x /= std::sqrt(s);
  return d;
}

}  // namespace

int main(int argc, char** argv) {
  std::mt19937_64 rng(1);
  // A 4,000-cell map: an 80 x 50 hexagonal lattice at 5.3 mm with histories of 5 matches.
  const double spacing = 5.3;
  std::vector<Descriptor> map_desc;
  map_desc.reserve(4000);
  std::vector<CellPoint> map_points;
  for (int r = 0; r < 50; ++r)
    for (int c = 0; c < 80; ++c) {
      map_desc.push_back(Unit(rng));
      CellPoint p;
      p.position_mm = {c * spacing + (r % 2) * spacing / 2, r * spacing * std::sqrt(3.0) / 2};
      p.id = r * 80 + c;
      for (int k = 0; k < 5; ++k) AddMatchedDistance(p, 0.1 + 0.02 * k);
      map_points.push_back(p);
    }
  for (std::size_t i = 0; i < map_points.size(); ++i) map_points[i].descriptor = &map_desc[i];
  // A tile: the 100 cells nearest a point, seen again (noisy descriptors), odometry off by 3 mm.
  const Eigen::Vector2d centre(200, 110), odometry_error(2.1, -2.1);
  std::vector<int> order(map_points.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return (map_points[a].position_mm - centre).norm() < (map_points[b].position_mm - centre).norm();
  });
  std::vector<Descriptor> tile_desc;
  std::vector<CellPoint> tile;
  for (int k = 0; k < 100; ++k) tile_desc.push_back(Unit(rng, &map_desc[order[k]], 0.5f));
  for (int k = 0; k < 100; ++k) {
    CellPoint p;
    p.position_mm = map_points[order[k]].position_mm + odometry_error;
    p.descriptor = &tile_desc[k];
    tile.push_back(p);
  }

  fmt::print("cell registration, 100 detections vs a {}-cell map (median of 50 runs):\n", map_points.size());
  const double build_ms = MedianMs(20, [&] { const CellIndex index(map_points); });
  fmt::print("  build the map's index (once per map state)  {:8.2f} ms\n", build_ms);
  const CellIndex index(map_points);
  for (auto criterion : {RegistrationCriterion::kSpatial, RegistrationCriterion::kVisual, RegistrationCriterion::kWeightedVisual}) {
    CellRegistrationOptions o;
    o.criterion = criterion;
    Correspondences c;
    const double ms = MedianMs(50, [&] { c = RegisterCells(index, tile, o); });
    fmt::print("  RegisterCells {:<16} {:8.2f} ms  (goal < 20 ms)  {} pairs, translation error {:.3f} mm\n",
               CriterionName(criterion), ms, c.pairs.size(), (c.translation_mm + odometry_error).norm());
  }

  // Descriptors for 100 crops of a simulated tile through the committed net.
  try {
    const auto model = ResolveModelPath(std::filesystem::current_path(), argc > 1 ? argv[1] : "cell_descriptor.onnx");
    const describe_cells::CellDescriptorNet net(model);
    sim::SimulatorOptions so;
    so.gantry.season_days = 1;
    const sim::HiveSimulator simulator(so);
    const Tile t = simulator.RenderTile(simulator.PlanScans().front(), 40);
    std::vector<Eigen::Vector2d> centres;
    for (const auto& c : t.ground_truth->cells) {  // any cell: the crop costs the same
      if (centres.size() < 100) centres.push_back(c.centre_px);
    }
    std::vector<Descriptor> d;
    net.Describe(t.image, centres, t.scale_mm_per_px);  // warm-up
    const double ms = MedianMs(10, [&] { d = net.Describe(t.image, centres, t.scale_mm_per_px); });
    fmt::print("descriptors for {} crops (crop + resize + net, batch 64, {})  {:8.2f} ms  (goal < 150 ms)\n",
               centres.size(), model.filename().string(), ms);
  } catch (const std::exception& e) {
    fmt::print("descriptors: skipped ({})\n", e.what());
  }
  return 0;
}

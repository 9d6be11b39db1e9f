// describe_cells.xresnet with the committed model (models/cell_descriptor.onnx) on simulated
// tiles: unit descriptors, the same cell on two days closer than its neighbours, clear errors.
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>

#include <cmath>
#include <fstream>

#include "cell_descriptor_net.hpp"
#include "combmap/sim/simulator.hpp"
#include "combmap/sim/small_world.hpp"
#include "combmap/testing/conformance.hpp"
#include "combmap/testing/true_detections.hpp"

using combmap::CellDescriptors;
using combmap::Detections;
using combmap::Packet;
using combmap::Tile;
using combmap::testing::StageRunner;
using combmap::testing::TrueDetections;

namespace {

combmap::sim::SimulatorOptions SmallWorld() { return combmap::sim::SmallWorld({170, 100, 250, 150}); }  // the brood nest: open cells

struct TwoDays {
  Tile a, b;  // one grid position of side 0, first and second scan of that side
  TwoDays() {
    const combmap::sim::HiveSimulator sim(SmallWorld());
    const auto plans = sim.PlanScans();
    std::vector<const combmap::sim::ScanPlan*> side0;
    for (const auto& p : plans)
      if (p.side == 0) side0.push_back(&p);
    REQUIRE(side0.size() >= 2);
    a = sim.RenderTile(*side0.front(), 1);
    b = sim.RenderTile(*side0.back(), 1);
  }
};

const TwoDays& Days() {
  static const TwoDays d;
  return d;
}

const CellDescriptors& DescribeWith(StageRunner& r, const Tile& t, const Detections& d, combmap::testing::Emitted& keep) {
  keep = r.Process(t.key(), {{"tile", Packet::Make(t)}, {"detections", Packet::Make(d)}});
  REQUIRE(keep.Get<CellDescriptors>("descriptors") != nullptr);
  return *keep.Get<CellDescriptors>("descriptors");
}

}  // namespace

TEST_CASE("describe_cells gives one unit-length descriptor per detection") {
  const Tile& t = Days().a;
  const auto d = TrueDetections(t);
  REQUIRE(d.cells.size() > 10);
  StageRunner r("describe_cells.xresnet", "{model: cell_descriptor.onnx, batch_size: 7}");
  combmap::testing::Emitted e;
  const auto& out = DescribeWith(r, t, d, e);
  CHECK(out.key == t.key());
  REQUIRE(out.descriptors.size() == d.cells.size());
  for (const auto& x : out.descriptors) {
    double s = 0;
    for (float v : x) s += v * v;
    CHECK(std::sqrt(s) == doctest::Approx(1.0).epsilon(1e-5));
  }
  // Batching does not change the result.
  StageRunner one("describe_cells.xresnet", "{batch_size: 64}");
  combmap::testing::Emitted e2;
  const auto& same = DescribeWith(one, t, d, e2);
  for (std::size_t i = 0; i < d.cells.size(); ++i)
    CHECK(combmap::CosineDistance(out.descriptors[i], same.descriptors[i]) == doctest::Approx(0).epsilon(1e-4));
}

TEST_CASE("describe_cells: a cell a scan later is closer to itself than to the other cells in view") {
  const TwoDays& w = Days();
  std::vector<std::int64_t> ida, idb;
  const auto da = TrueDetections(w.a, {}, &ida), db = TrueDetections(w.b, {}, &idb);
  StageRunner r("describe_cells.xresnet");
  combmap::testing::Emitted ea, eb;
  const auto& xa = DescribeWith(r, w.a, da, ea);
  const auto& xb = DescribeWith(r, w.b, db, eb);
  int triplets = 0, correct = 0;
  for (std::size_t i = 0; i < ida.size(); ++i) {
    int same = -1;
    for (std::size_t j = 0; j < idb.size(); ++j)
      if (idb[j] == ida[i]) same = static_cast<int>(j);
    if (same < 0) continue;
    const float dp = combmap::CosineDistance(xa.descriptors[i], xb.descriptors[same]);
    for (std::size_t j = 0; j < idb.size(); ++j) {
      if (static_cast<int>(j) == same) continue;
      ++triplets;
      correct += dp < combmap::CosineDistance(xa.descriptors[i], xb.descriptors[j]);
    }
  }
  REQUIRE(triplets > 100);
  MESSAGE("same-cell-closer share: ", static_cast<double>(correct) / triplets, " of ", triplets);
  CHECK(static_cast<double>(correct) / triplets > 0.9);
}

TEST_CASE("describe_cells names a missing model, a corrupt one and a missing sidecar") {
  CHECK_THROWS_WITH(StageRunner("describe_cells.xresnet", "{model: no_such_model.onnx}"), doctest::Contains("no_such_model.onnx"));
  combmap::testing::TempDir dir;
  const auto bad = dir.path() / "bad.onnx";
  std::ofstream(bad) << "not a model";
  CHECK_THROWS_WITH(combmap::describe_cells::CellDescriptorNet{bad}, doctest::Contains("bad.yaml"));
  std::ofstream(dir.path() / "bad.yaml")
      << "format: combmap_cell_descriptor_v1\ninput_size_px: 64\ncrop_mm: 15.9\nmean: 0.5\nstd: 0.25\nembedding: 64\n";
  CHECK_THROWS_WITH(combmap::describe_cells::CellDescriptorNet{bad}, doctest::Contains("is not an ONNX model"));
  std::ofstream(dir.path() / "bad.yaml")
      << "format: combmap_cell_descriptor_v1\ninput_size_px: 64\ncrop_mm: 15.9\nmean: 0.5\nembedding: 64\n";
  CHECK_THROWS_WITH(combmap::describe_cells::CellDescriptorNet{bad}, doctest::Contains("missing key 'std'"));
  // A sidecar of the old schema (no format, input_px) names what it lacks.
  std::ofstream(dir.path() / "bad.yaml") << "input_px: 64\ncrop_mm: 15.9\nmean: 0.5\nstd: 0.25\n";
  CHECK_THROWS_WITH(combmap::describe_cells::CellDescriptorNet{bad}, doctest::Contains("missing key 'format'"));
}

TEST_CASE("describe_cells.xresnet conforms to the stage contract") {
  combmap::testing::ConformanceSpec spec;
  spec.stage = "describe_cells.xresnet";
  spec.bad_params = {{"{batch_size: 0}", "batch_size"}, {"{crop_mm: -1}", "crop_mm"}};
  spec.make_inputs = [](std::uint64_t) {
    const Tile& t = Days().a;
    return std::vector<combmap::testing::InputSet>{
        {{"tile", {Packet::Make(t)}}, {"detections", {Packet::Make(TrueDetections(t))}}}};
  };
  spec.make_empty_input = [] {
    return combmap::testing::InputSet{{"tile", {Packet::Make(Tile{})}}, {"detections", {Packet::Make(Detections{})}}};
  };
  COMBMAP_CHECK_CONFORMANCE(spec);
}

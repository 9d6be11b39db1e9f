// Options structs: specs, strict loading, and Ceres-style messages naming field, value and bound.
#include <doctest/doctest.h>

#include "combmap/options_yaml.hpp"

namespace {
struct GateOptions {
  double radius_mm = 2.5;
  int iterations = 10;
  std::string criterion = "visual";
  std::vector<double> window_mm = {1.0, 2.0};
  template <class V> void VisitParams(V&& v) {
    v("radius_mm", radius_mm, combmap::Param().Unit("mm").Above(0).Max(10).Doc("gate radius"));
    v("iterations", iterations, combmap::Param().Min(1).Max(1000).Doc("iterations"));
    v("criterion", criterion, combmap::Param().OneOf({"spatial", "visual"}).Doc("criterion"));
    v("window_mm", window_mm, combmap::Param().Unit("mm").Min(0).Size(2).Doc("window"));
  }
};

std::string LoadErrors(const std::string& yaml, GateOptions* o = nullptr) {
  GateOptions local;
  combmap::Diagnostics d;
  combmap::LoadOptions(YAML::Load(yaml), "p.yaml", "node 'gate'", o ? o : &local, &d);
  return d.ToString();
}
}  // namespace

TEST_CASE("parameter specs carry type, default, unit, range and doc from the one field list") {
  const auto specs = combmap::ParamSpecsOf<GateOptions>();
  REQUIRE(specs.size() == 4);
  CHECK(specs[0].name == "radius_mm");
  CHECK(specs[0].type == combmap::ParamType::kDouble);
  CHECK(specs[0].default_yaml == "2.5");
  CHECK(specs[0].meta.unit() == "mm");
  CHECK(specs[0].meta.RangeText() == "(0, 10]");
  CHECK(specs[2].meta.RangeText() == "one of {spatial, visual}");
  CHECK(specs[3].default_yaml == "[1.0, 2.0]");
}

TEST_CASE("a value out of range is named with the value and the violated bound") {
  GateOptions o;
  o.radius_mm = 0;
  std::string error;
  CHECK_FALSE(combmap::ValidateOptions(o, &error));
  CHECK(error == "radius_mm = 0 is below the bound: must be > 0");
  o.radius_mm = 12;
  CHECK_FALSE(combmap::ValidateOptions(o, &error));
  CHECK(error == "radius_mm = 12 is above the bound: must be <= 10");
}

TEST_CASE("loading reports unknown keys, wrong types, bad choices and bad list sizes with line and column") {
  const auto errors = LoadErrors("radius_mm: 3\nradius: 4\niterations: 2.5\ncriterion: fancy\nwindow_mm: [1, 2, 3]\n");
  CHECK(errors.find("p.yaml:2:1: error: node 'gate': unknown parameter 'radius' (hint: did you mean 'radius_mm'?)") != std::string::npos);
  CHECK(errors.find("p.yaml:3:13: error: node 'gate': parameter 'iterations': expected an integer, got '2.5'") != std::string::npos);
  CHECK(errors.find("criterion = 'fancy' is not allowed: must be one of {spatial, visual}") != std::string::npos);
  CHECK(errors.find("window_mm has 3 elements: must have 2") != std::string::npos);
}

TEST_CASE("loading applies values and keeps defaults for the rest; dump shows effective values") {
  GateOptions o;
  CHECK(LoadErrors("{radius_mm: 1.5, criterion: spatial}", &o).empty());
  CHECK(o.radius_mm == 1.5);
  CHECK(o.iterations == 10);
  const auto dumped = combmap::DumpOptions(o);
  CHECK(dumped["criterion"].as<std::string>() == "spatial");
  CHECK(dumped["iterations"].as<int>() == 10);
}

// Defines a stage the 'testing' plugin defines too: loading both must fail, naming both files.
#include "combmap/plugin.hpp"

namespace {
class Duplicate final : public combmap::Stage {
 public:
  struct Options {
    template <class V> void VisitParams(V&&) {}
  };
  static constexpr combmap::Input<combmap::Tile> kIn{"tile", "unused"};
  static combmap::StageInfo Info() {
    return {.name = "testing.delay", .summary = "a second definition", .inputs = {kIn}};
  }
  Duplicate(const Options&, const combmap::StageContext&) {}
  void Process(const combmap::Inputs&, combmap::Outputs&) override {}
};
}  // namespace

COMBMAP_PLUGIN("duplicate_stage", "1.0", COMBMAP_STAGE(Duplicate));

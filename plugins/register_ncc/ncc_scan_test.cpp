// register_ncc.scan on simulated scans: pairs per grid neighbour, refined positions at the end
// of the scan against the simulator's true camera positions, and the stage contract.
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>

#include "combmap/registration/testing/image_scan_checks.hpp"

namespace checks = combmap::registration::testing;

TEST_CASE("register_ncc.scan registers each tile to its seen neighbours and refines the scan's positions") {
  checks::CheckRegistersNeighboursAndRefines("register_ncc.scan", "NCC");
}

TEST_CASE("register_ncc.scan without least squares chains each tile's best pair") {
  checks::CheckChainsWithoutLeastSquares("register_ncc.scan");
}

TEST_CASE("register_ncc.scan refuses a tile of the next scan before the end of the current one") {
  checks::CheckRefusesNextScanEarly("register_ncc.scan");
}

TEST_CASE("register_ncc.scan conforms") {
  checks::CheckConforms("register_ncc.scan", {{"{search_window_mm: 0}", "search_window_mm"},
                                  {"{working_scale: 2}", "working_scale"},
                                  {"{min_score: 3}", "min_score"}});
}

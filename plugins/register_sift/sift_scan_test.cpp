// register_sift.scan on simulated scans: pairs per grid neighbour, refined positions at the end
// of the scan against the simulator's true camera positions, and the stage contract.
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>

#include "combmap/registration/testing/image_scan_checks.hpp"

namespace checks = combmap::registration::testing;

TEST_CASE("register_sift.scan registers each tile to its seen neighbours and refines the scan's positions") {
  checks::CheckRegistersNeighboursAndRefines("register_sift.scan", "SIFT");
}

TEST_CASE("register_sift.scan without least squares chains each tile's best pair") {
  checks::CheckChainsWithoutLeastSquares("register_sift.scan");
}

TEST_CASE("register_sift.scan refuses a tile of the next scan before the end of the current one") {
  checks::CheckRefusesNextScanEarly("register_sift.scan");
}

TEST_CASE("register_sift.scan conforms") {
  checks::CheckConforms("register_sift.scan", {{"{search_window_mm: 0}", "search_window_mm"},
                     {"{max_scale_ratio: 0.5}", "max_scale_ratio"},
                     {"{vote_bin_mm: 0}", "vote_bin_mm"}});
}

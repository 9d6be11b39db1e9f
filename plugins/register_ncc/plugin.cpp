// Image registration by normalised cross-correlation.
#include "combmap/plugin.hpp"
#include "ncc_scan.hpp"

COMBMAP_PLUGIN("register_ncc", "1.0", COMBMAP_STAGE(combmap::register_ncc::NccScan));

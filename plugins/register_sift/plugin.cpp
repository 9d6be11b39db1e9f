// Image registration by SIFT keypoints and translation voting.
#include "combmap/plugin.hpp"
#include "sift_scan.hpp"

COMBMAP_PLUGIN("register_sift", "1.0", COMBMAP_STAGE(combmap::register_sift::SiftScan));

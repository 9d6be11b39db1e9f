// The CHT detector plugin.
#include "combmap/plugin.hpp"
#include "hough_detector.hpp"

COMBMAP_PLUGIN("detect_cht", "1.0", COMBMAP_STAGE(combmap::detect_cht::HoughDetector));

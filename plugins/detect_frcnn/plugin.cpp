// The Faster R-CNN detector plugin.
#include "combmap/plugin.hpp"
#include "frcnn_detector.hpp"

COMBMAP_PLUGIN("detect_frcnn", "1.0", COMBMAP_STAGE(combmap::detect_frcnn::FrcnnDetector));

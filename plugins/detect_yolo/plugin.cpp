// The YOLO detector plugin.
#include "combmap/plugin.hpp"
#include "yolo_detector.hpp"

COMBMAP_PLUGIN("detect_yolo", "1.0", COMBMAP_STAGE(combmap::detect_yolo::YoloDetector));

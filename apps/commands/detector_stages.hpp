#pragma once
// The user-facing detector names (`--detector`) and the stages that implement them.

#include <map>
#include <string>

namespace combmap::cli {

inline const std::map<std::string, std::string> kDetectorStages = {
    {"cht", "detect_cht.hough"}, {"yolo", "detect_yolo.onnx"}, {"frcnn", "detect_frcnn.onnx"}};

}  // namespace combmap::cli

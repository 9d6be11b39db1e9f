#pragma once
// The user-facing detector names (`--detector`, `--detections`) and the stages that implement
// them: the one table the detect, eval real and eval registration commands read.

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace combmap::cli {

inline const std::vector<std::pair<std::string, std::string>> kDetectorStages = {
    {"cht", "detect_cht.hough"}, {"yolo", "detect_yolo.onnx"}, {"frcnn", "detect_frcnn.onnx"}};

// The names, in the table's order (for CLI::IsMember).
inline std::vector<std::string> DetectorNames() {
  std::vector<std::string> names;
  for (const auto& [name, stage] : kDetectorStages) names.push_back(name);
  return names;
}

// "cht, yolo or frcnn", for help texts and errors.
inline std::string DetectorNamesText() {
  std::string text;
  for (std::size_t i = 0; i < kDetectorStages.size(); ++i)
    text += (i == 0 ? "" : i + 1 == kDetectorStages.size() ? " or " : ", ") + kDetectorStages[i].first;
  return text;
}

// The stage of a detector name; std::invalid_argument naming the names otherwise.
inline const std::string& DetectorStage(const std::string& detector) {
  for (const auto& [name, stage] : kDetectorStages)
    if (name == detector) return stage;
  throw std::invalid_argument("unknown detector '" + detector + "': use " + DetectorNamesText());
}

}  // namespace combmap::cli

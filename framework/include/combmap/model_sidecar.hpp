#pragma once
// The YAML sidecar every model file comes with (`<model stem>.yaml` beside the .onnx): how to feed
// the net and read its output. One schema family for every model: `format:` names the schema and
// its version (combmap_cell_classifier_v1, combmap_cell_descriptor_v1, combmap-frcnn-1,
// combmap_yolo_v1), and the other keys are the sidecar struct's VisitParams field list, loaded by
// the options machinery (types, bounds, unknown keys with a "did you mean", IsValid) with every
// key required, so that a sidecar never runs on a default it did not state.
//
//   struct ClassifierSidecar { std::string format; int input_size_px = 0; ... VisitParams ... };
//   const auto card = combmap::LoadModelSidecar<ClassifierSidecar>(SidecarPath(onnx), "classifier description",
//                                                                   "training/classifier/train.py");

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <stdexcept>
#include <string>

#include "combmap/diagnostics.hpp"
#include "combmap/options_yaml.hpp"

namespace combmap {

// The sidecar of a model file: the same path with extension .yaml.
inline std::filesystem::path SidecarPath(const std::filesystem::path& model) {
  auto p = model;
  return p.replace_extension(".yaml");
}

// Reads `file` into a Sidecar (a struct with VisitParams whose first field is `format`, bounded by
// Param().OneOf). `what` names it in errors ("classifier description"), `writer` says what writes
// it. std::runtime_error naming the file and, where one is at fault, the key and its line.
template <class Sidecar>
Sidecar LoadModelSidecar(const std::filesystem::path& file, const std::string& what, const std::string& writer) {
  if (!std::filesystem::exists(file))
    throw std::runtime_error(what + " " + file.string() + " not found (" + writer + " writes it next to the model)");
  YAML::Node root;
  try {
    root = YAML::LoadFile(file.string());
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(file.string() + ": not valid YAML: " + e.what());
  }
  Sidecar sidecar{};
  Diagnostics d;
  if (!root.IsMap()) {
    d.Error(LocationOf(root, file.string()), what + ": expected a map of key: value");
  } else {
    sidecar.VisitParams([&](const char* name, auto&, const Param&) {
      if (!root[name]) d.Error(LocationOf(root, file.string()), what + ": missing key '" + name + "'");
    });
  }
  if (d.empty()) LoadOptions(root, file.string(), what, &sidecar, &d);
  if (!d.empty()) throw std::runtime_error(d.ToString());
  return sidecar;
}

}  // namespace combmap

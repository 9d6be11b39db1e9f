#pragma once
// Feeds a single stage in a unit test, the way the runtime would, without a pipeline:
//
//   combmap::testing::StageRunner runner("detect_cht.hough", "min_distance_mm: 2.5");
//   auto out = runner.Process({0, 3}, {{"tile", combmap::Packet::Make(tile)}});
//   const auto* detections = out.Get<combmap::Detections>("detections");
//
// The stage is loaded from its plugin through the registry (the build's plugin directory plus
// any extra directories), so a test exercises the same .so a pipeline would; it is called
// through combmap::SingleStage, as the CLI's one-stage commands call theirs.

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "combmap/registry.hpp"
#include "combmap/single_stage.hpp"

namespace combmap::testing {

using combmap::Emitted;  // what a stage emitted for one call, by output port

class StageRunner {
 public:
  // Throws ValidationError for bad params and PluginError for load problems, as a run would.
  // `season_epoch_unix_s`: the StageContext's, as a pipeline's `season_epoch` would set it.
  explicit StageRunner(const std::string& stage, const std::string& params_yaml = "",
                       std::vector<std::filesystem::path> extra_plugin_dirs = {},
                       std::filesystem::path output_dir = {}, double season_epoch_unix_s = 0);
  ~StageRunner();

  const StageContract& contract() const { return stage_->contract(); }
  StageBase& stage() { return stage_->stage(); }
  MetricsRecorder& metrics() { return metrics_; }
  const std::filesystem::path& output_dir() const { return output_dir_; }

  // Transforms and sinks.
  Emitted Process(MessageKey key, const std::map<std::string, std::vector<Packet>>& inputs) {
    return stage_->Process(key, inputs);
  }
  Emitted Process(MessageKey key, const std::map<std::string, Packet>& inputs) { return stage_->Process(key, inputs); }
  Emitted EndOfScan(const ScanBoundary& boundary) { return stage_->EndOfScan(boundary); }
  Emitted EndOfStream() { return stage_->EndOfStream(); }
  // Sources: every item until the stream ends (or max_items).
  std::vector<Emitted> Drain(std::size_t max_items = 1000000) { return stage_->Drain(max_items); }
  void Close() { stage_->Close(); }

 private:
  std::unique_ptr<PluginRegistry> registry_;
  MetricsRecorder metrics_;
  std::filesystem::path output_dir_;
  bool own_output_dir_ = false;
  std::unique_ptr<SingleStage> stage_;
};

// A fresh empty directory under the system temp dir, removed by the destructor.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// The build's directory of test-only plugins (deliberately broken ones included).
std::filesystem::path TestPluginDir(const std::string& name);

}  // namespace combmap::testing

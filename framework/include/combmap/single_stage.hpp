#pragma once
// One stage made from its plugin and called outside a graph, the way the runtime calls it: its
// parameters checked as a pipeline's are, its packets passed by port name. `combmap detect`,
// `combmap register`, `combmap eval registration`, `combmap eval real` and the testkit's
// StageRunner all run a stage this way.
//
//   combmap::PluginRegistry registry;
//   combmap::MetricsRecorder metrics;
//   combmap::SingleStage detector(registry, "detect_cht.hough", params, {.node_id = "detect",
//                                 .output_dir = out, .pipeline_dir = fs::current_path(), .metrics = &metrics},
//                                 "detector cht");
//   const combmap::Emitted out = detector.Process(tile.key(), {{"tile", combmap::Packet::Make(tile)}});
//   const combmap::Detections& found = out.Require<combmap::Detections>("detections");  // lives as long as `out`

#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "combmap/metrics.hpp"
#include "combmap/registry.hpp"

namespace combmap {

// What a stage emitted for one call, by output port.
struct Emitted {
  MessageKey key;
  std::map<std::string, std::vector<Packet>> by_port;
  std::optional<ScanBoundary> boundary;  // sources: this item was the end of a scan

  template <class T>
  const T* Get(const std::string& port, std::size_t i = 0) const {
    auto it = by_port.find(port);
    return it == by_port.end() || it->second.size() <= i ? nullptr : it->second[i].template Get<T>();
  }
  // The first packet on the port; std::runtime_error naming the port when there is none.
  const Packet& First(const std::string& port) const {
    auto it = by_port.find(port);
    if (it == by_port.end() || it->second.empty())
      throw std::runtime_error("the stage emitted nothing on output port '" + port + "'");
    return it->second.front();
  }
  template <class T>
  const T& Require(const std::string& port) const {
    const T* p = First(port).template Get<T>();
    if (!p) throw std::runtime_error("output port '" + port + "' does not carry " + std::string(PortTypeName<T>::value));
    return *p;
  }
  std::size_t Count(const std::string& port) const {
    auto it = by_port.find(port);
    return it == by_port.end() ? 0 : it->second.size();
  }
};

class COMBMAP_API SingleStage {
 public:
  // `what` names the stage in errors ("detector yolo"). A context without metrics gets a recorder
  // of this object's own (metrics()). Throws PluginError(kNotFound) naming it,
  // the stage and the plugin path; ValidationError("invalid parameters for <what>") naming each
  // field at fault; PluginError(kFactoryThrew) when the stage cannot be set up.
  SingleStage(const PluginRegistry& registry, const std::string& stage_name, const std::vector<ParamSource>& params,
              const StageContext& context, const std::string& what);
  ~SingleStage();  // closes the stage if Close() was not called (errors then are dropped)
  SingleStage(const SingleStage&) = delete;
  SingleStage& operator=(const SingleStage&) = delete;

  const StageContract& contract() const { return *contract_; }
  StageBase& stage() { return *stage_; }
  const StageContext& context() const { return context_; }
  MetricsRecorder& metrics() { return *context_.metrics; }

  // Transforms and sinks. A port not named gets no packet; a name the stage lacks is an error.
  Emitted Process(MessageKey key, const std::map<std::string, std::vector<Packet>>& inputs);
  Emitted Process(MessageKey key, const std::map<std::string, Packet>& inputs);
  Emitted EndOfScan(const ScanBoundary& boundary);
  Emitted EndOfStream();
  // Sources: every item until the stream ends (or max_items).
  std::vector<Emitted> Drain(std::size_t max_items = 1000000);
  void Close();

 private:
  Stage& Transform();
  Emitted Collect(MessageKey key, Outputs& out) const;

  const StageContract* contract_ = nullptr;
  MetricsRecorder own_metrics_;
  StageContext context_;
  StageHandle stage_;
  bool closed_ = false;
};

}  // namespace combmap

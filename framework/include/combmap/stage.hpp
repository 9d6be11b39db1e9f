#pragma once
// The stage contract and the two kinds of stage a plugin implements.
//
// A stage declares, once and statically, its typed input and output ports and its options
// struct; the runtime derives `inspect`, YAML validation and the docs from that declaration:
//
//   class CellCounter final : public combmap::Stage {
//    public:
//     struct Options {
//       double min_score = 0.5;
//       template <class V> void VisitParams(V&& v) {
//         v("min_score", min_score, combmap::Param().Min(0).Max(1).Doc("detections below are ignored"));
//       }
//     };
//     static constexpr combmap::Input<combmap::Detections> kDetections{"detections", "cells of one tile"};
//     static constexpr combmap::Output<int> kCount{"count", "cells above min_score"};
//     static combmap::StageInfo Info() {
//       return {.name = "example.count", .summary = "counts detections",
//               .inputs = {kDetections}, .outputs = {kCount}};
//     }
//     CellCounter(const Options& options, const combmap::StageContext& context);
//     void Process(const combmap::Inputs& in, combmap::Outputs& out) override;
//   };
//
// Process is called once per message key with every input joined by key. A stage may emit
// 0..N packets per output port for each key. Stages marked scan_ordered (they keep state across
// tiles and scans: the map, the filter) see their keys in source order and run one at a time;
// the runtime guarantees it.

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "combmap/export.hpp"
#include "combmap/message_key.hpp"
#include "combmap/metrics.hpp"
#include "combmap/options.hpp"
#include "combmap/packet.hpp"
#include "combmap/port_types.hpp"
#include "combmap/stage_log.hpp"

namespace combmap {

struct PortSpec {
  std::string name;
  std::string type_name;
  std::string doc;
  bool optional = false;  // inputs only: Process runs even when this port brought nothing
};

template <class T>
struct Input {
  const char* name;
  const char* doc;
  bool optional = false;
  operator PortSpec() const { return {name, std::string(PortTypeName<T>::value), doc, optional}; }
};

template <class T>
struct Output {
  const char* name;
  const char* doc;
  operator PortSpec() const { return {name, std::string(PortTypeName<T>::value), doc, false}; }
};

enum class StageKind { kSource, kTransform, kSink };
const char* ToString(StageKind kind);

// What a stage class declares about itself (static Info()).
struct StageInfo {
  std::string name;          // "<plugin>.<what>", e.g. "detect_cht.hough"
  std::string summary;       // one line
  std::string yaml_example;  // a paste-ready pipeline node
  std::vector<PortSpec> inputs;
  std::vector<PortSpec> outputs;
  bool scan_ordered = false;
};

// The full contract: the declaration plus the parameters derived from the options struct.
struct StageContract {
  StageInfo info;
  StageKind kind = StageKind::kTransform;
  std::vector<ParamSpec> params;
  const PortSpec* FindInput(std::string_view name) const;
  const PortSpec* FindOutput(std::string_view name) const;
};

// What the runtime hands a stage when it is made.
struct StageContext {
  std::string node_id;
  std::filesystem::path output_dir;    // the run's output directory (exists)
  std::filesystem::path pipeline_dir;  // relative paths in params resolve against it
  MetricsRecorder* metrics = nullptr;  // never null in a run
  // The pipeline's `season_epoch` in Unix seconds: time_days 0. A stage that meets the Unix clock
  // (ROS stamps, the wall clock) or prints a time converts with it (season_time.hpp).
  double season_epoch_unix_s = 0;
  // Where Warn and Note go: the runtime gives each node its own, written between progress lines
  // and counted in run_summary.json. Null (a context made by hand): stderr.
  StageLog* log = nullptr;
  std::function<bool()> stop_requested = [] { return false; };

  // "warning: <node> (<stage>): <message>", counted for the node. Never print to stderr yourself.
  void Warn(const std::string& message) const;
  // "<node> (<stage>): <message>", not counted (what a stage connected to, where it writes).
  void Note(const std::string& message) const;

  std::filesystem::path Resolve(const std::filesystem::path& p) const {
    return p.is_absolute() || p.empty() ? p : pipeline_dir / p;
  }
};

// The packets that arrived for one key, by input port.
class COMBMAP_API Inputs {
 public:
  Inputs(const StageContract* contract, MessageKey key, std::vector<std::vector<Packet>> by_port);
  const MessageKey& key() const { return key_; }

  // The first packet on the port, or nullptr if the port brought nothing for this key.
  template <class T>
  const T* Get(const Input<T>& port) const {
    const auto& packets = PacketsOn(port.name);
    return packets.empty() ? nullptr : packets.front().template Get<T>();
  }
  template <class T>
  std::shared_ptr<const T> Share(const Input<T>& port) const {
    const auto& packets = PacketsOn(port.name);
    return packets.empty() ? nullptr : packets.front().template GetShared<T>();
  }
  template <class T>
  std::vector<const T*> All(const Input<T>& port) const {
    std::vector<const T*> out;
    for (const auto& p : PacketsOn(port.name)) out.push_back(p.template Get<T>());
    return out;
  }
  const std::vector<Packet>& PacketsOn(std::string_view port) const;

 private:
  const StageContract* contract_;
  MessageKey key_;
  std::vector<std::vector<Packet>> by_port_;
};

// Where a stage puts what it emits for the key being processed.
class COMBMAP_API Outputs {
 public:
  explicit Outputs(const StageContract* contract);
  template <class T>
  void Emit(const Output<T>& port, T value) {
    Add(port.name, Packet::Make<T>(std::move(value)));
  }
  template <class T>
  void Share(const Output<T>& port, std::shared_ptr<const T> value) {
    Add(port.name, Packet::Share<T>(std::move(value)));
  }
  void Add(std::string_view port, Packet packet);
  std::vector<std::vector<Packet>>& by_port() { return by_port_; }
  std::size_t count() const;
  void Clear();

 private:
  const StageContract* contract_;
  std::vector<std::vector<Packet>> by_port_;
};

// Base of everything a plugin makes. Close() is called exactly once after the run, whether it
// succeeded or failed: sinks flush and close their files there.
class COMBMAP_API StageBase {
 public:
  virtual ~StageBase();
  virtual void Close() {}
  // `combmap run --resume`: a stage that keeps state across scans and saves it (the map) says
  // after which scan its saved state ends (nullopt: nothing saved yet). The runtime continues
  // after the earliest such scan of all resumable stages, calls RestoreCheckpoint with it, and
  // drops the source's messages up to it. Stages that keep nothing across scans need neither.
  virtual bool Resumable() const { return false; }
  virtual std::optional<std::int64_t> CheckpointedScan() const { return std::nullopt; }
  virtual void RestoreCheckpoint(std::int64_t scan_id) { (void)scan_id; }
};

// A transform or sink stage.
class COMBMAP_API Stage : public StageBase {
 public:
  ~Stage() override;
  virtual void Process(const Inputs& in, Outputs& out) = 0;
  // After every tile of the scan has been processed by this stage. What it emits is keyed
  // {scan, MessageKey::kWholeScan} and reaches downstream stages' Process before their EndOfScan.
  virtual void EndOfScan(const ScanBoundary& scan, Outputs& out) { (void)scan; (void)out; }
  // After everything else. What it emits reaches downstream Process before their EndOfStream.
  virtual void EndOfStream(Outputs& out) { (void)out; }
};

// What a source emits per call of Next(): messages for one key, or the end of a scan.
class COMBMAP_API SourceOutputs : public Outputs {
 public:
  using Outputs::Outputs;
  void SetKey(MessageKey key) { key_ = key; }
  void EndScan(ScanBoundary boundary) { boundary_ = boundary; }
  const MessageKey& key() const { return key_; }
  const std::optional<ScanBoundary>& boundary() const { return boundary_; }
  void Reset() { Clear(); boundary_.reset(); }

 private:
  MessageKey key_;
  std::optional<ScanBoundary> boundary_;
};

// A source stage (a gantry, a recording, the simulator).
class COMBMAP_API Source : public StageBase {
 public:
  ~Source() override;
  // Emits either the messages of one key (SetKey + Emit) or one scan boundary (EndScan).
  // Returns false when the stream has ended (and emits nothing then).
  virtual bool Next(SourceOutputs& out) = 0;
  // Number of keys the source will emit, when known (for progress and ETA).
  virtual std::optional<std::int64_t> ExpectedMessages() const { return std::nullopt; }
  // Resuming (see StageBase::Resumable): everything up to and including this scan is already
  // in the saved state. A source that can skip it cheaply does; the runtime drops whatever of
  // it is still emitted. Called once, before the first Next().
  virtual void SkipThroughScan(std::int64_t scan_id) { (void)scan_id; }
};

}  // namespace combmap

#include "combmap/runtime.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <tbb/flow_graph.h>

#include <condition_variable>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <limits>
#include <thread>
#include <unistd.h>

#include "combmap/registry.hpp"

namespace combmap {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {
std::atomic<bool> g_stop_requested{false};
}  // namespace

void RequestStop() { g_stop_requested = true; }
bool StopRequested() { return g_stop_requested; }
void ClearStopRequest() { g_stop_requested = false; }

std::string RunError::ToString() const {
  return fmt::format("stage '{}' ({}) failed on {}: {}", node, stage, key, reason);
}

const NodeSummary* RunSummary::FindNode(const std::string& id) const {
  for (const auto& n : nodes) if (n.id == id) return &n;
  return nullptr;
}

namespace {

enum class Kind { kMessage, kEndOfScan, kEndOfStream };

// Counts source messages inside the graph; the last holder of a message's token gives its
// place in the limiter back.
struct InFlight {
  tbb::flow::limiter_node<struct Work>* limiter = nullptr;
  std::atomic<std::int64_t> current{0}, peak{0}, done{0};
  std::atomic<bool> armed{true};
};

struct Token {
  std::shared_ptr<InFlight> flight;
  bool is_message = false;
  // Made past the limiter, so every token holds one place in it and counts as in flight.
  ~Token() {
    --flight->current;
    if (is_message) ++flight->done;
    if (flight->armed) flight->limiter->decrementer().try_put(tbb::flow::continue_msg());
  }
};

// One key's packets on every port of a node, plus what the runtime needs to route it.
struct Work {
  std::uint64_t seq = 0;
  MessageKey key;
  Kind kind = Kind::kMessage;
  std::shared_ptr<const ScanBoundary> boundary;
  std::vector<std::vector<Packet>> by_port;
  std::shared_ptr<Token> token;
};

struct RunState {
  std::atomic<bool> failed{false};
  std::mutex error_mutex;
  std::optional<RunError> error;
  void Fail(RunError e) {
    std::lock_guard lock(error_mutex);
    if (!error) error = std::move(e);
    failed = true;
  }
};

class StageNode {
 public:
  struct Edge {
    StageNode* consumer;
    int port;
  };

  StageNode(tbb::flow::graph& g, std::string id, std::string variant, const StageContract& contract,
            StageHandle handle, int concurrency, RunState* run)
      : id_(std::move(id)), variant_(std::move(variant)), contract_(contract), handle_(std::move(handle)),
        stage_(dynamic_cast<Stage*>(handle_.get())), concurrency_(concurrency), run_(run) {
    worker_ = std::make_unique<tbb::flow::function_node<Work>>(
        g, static_cast<std::size_t>(concurrency), [this](Work w) { Execute(std::move(w)); });
  }

  const std::string& id() const { return id_; }
  const StageContract& contract() const { return contract_; }
  StageBase* base() { return handle_.get(); }
  void AddSuccessor(int output_port, StageNode* consumer, int input_port) {
    successors_.resize(contract_.info.outputs.size());
    successors_[output_port].push_back({consumer, input_port});
  }

  // A producer hands over its packets for one port of this node.
  void Receive(std::uint64_t seq, const Work& from, int port, std::vector<Packet> packets) {
    std::lock_guard lock(mutex_);
    auto [it, fresh] = pending_.try_emplace(seq);
    Pending& p = it->second;
    if (fresh) {
      p.work.seq = seq;
      p.work.key = from.key;
      p.work.kind = from.kind;
      p.work.boundary = from.boundary;
      p.work.token = from.token;
      p.work.by_port.resize(contract_.info.inputs.size());
    }
    p.work.by_port[port] = std::move(packets);
    ++p.received;
    Pump();
  }

  // Joined work for the first node after the source (it has a single producer: the source).
  void Forward(const Work& w, const std::vector<std::vector<Packet>>& by_port) {
    if (successors_.empty()) return;
    for (std::size_t p = 0; p < successors_.size(); ++p) {
      for (const auto& e : successors_[p]) e.consumer->Receive(w.seq, w, e.port, by_port[p]);
    }
  }

  void Clear() {
    std::lock_guard lock(mutex_);
    pending_.clear();
  }

  // An unconnected optional input: the gate does not wait for it.
  void MarkUnconnected() { ++unconnected_; }

  // The source's statistics: one call per message it emitted.
  void Count(const Work& w) {
    std::lock_guard lock(stats_mutex_);
    ++stats_.calls;
    for (const auto& v : w.by_port) stats_.packets_out += static_cast<std::int64_t>(v.size());
  }

  NodeSummary Summary(const std::string& stage_name) const {
    std::lock_guard lock(stats_mutex_);
    NodeSummary s = stats_;
    s.id = id_;
    s.stage = stage_name;
    s.variant = variant_;
    s.concurrency = concurrency_;
    return s;
  }

 private:
  struct Pending {
    Work work;
    std::size_t received = 0;
  };

  // Under mutex_: admits complete keys in source order; a scan boundary waits until every
  // earlier key has left the stage, and later keys wait for the boundary.
  void Pump() {
    while (!barrier_) {
      auto it = pending_.find(next_seq_);
      if (it == pending_.end() || it->second.received + unconnected_ < contract_.info.inputs.size()) return;
      const bool boundary = it->second.work.kind != Kind::kMessage;
      if (boundary && active_ > 0) return;
      Work w = std::move(it->second.work);
      pending_.erase(it);
      ++next_seq_;
      ++active_;
      barrier_ = boundary;
      worker_->try_put(std::move(w));
    }
  }

  bool RequiredInputsPresent(const Work& w) const {
    for (std::size_t i = 0; i < w.by_port.size(); ++i) {
      if (!contract_.info.inputs[i].optional && w.by_port[i].empty()) return false;
    }
    return true;
  }
  static bool AnyPackets(const Work& w) {
    for (const auto& v : w.by_port) if (!v.empty()) return true;
    return false;
  }

  void Execute(Work w) {
    Outputs out(&contract_);
    MessageKey out_key = w.key;
    if (!run_->failed) {
      const auto start = Clock::now();
      bool called = false, skipped = false;
      try {
        if (w.kind == Kind::kMessage) {
          if (RequiredInputsPresent(w)) {
            called = true;
            stage_->Process(Inputs(&contract_, w.key, std::move(w.by_port)), out);
          } else {
            skipped = true;
          }
        } else {
          out_key = w.key;
          if (AnyPackets(w) && RequiredInputsPresent(w)) {
            stage_->Process(Inputs(&contract_, w.key, std::move(w.by_port)), out);
          }
          called = true;
          if (w.kind == Kind::kEndOfScan) stage_->EndOfScan(*w.boundary, out);
          else stage_->EndOfStream(out);
        }
      } catch (const std::exception& e) {
        run_->Fail({id_, contract_.info.name, w.key.ToString(), e.what()});
      } catch (...) {
        run_->Fail({id_, contract_.info.name, w.key.ToString(), "unknown exception"});
      }
      const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
      std::lock_guard lock(stats_mutex_);
      stats_.calls += called;
      stats_.skipped += skipped;
      stats_.packets_out += static_cast<std::int64_t>(out.count());
      stats_.busy_seconds += seconds;
      stats_.max_call_seconds = std::max(stats_.max_call_seconds, seconds);
    }
    if (!run_->failed) {
      w.key = out_key;
      Forward(w, out.by_port());
    }
    w.token.reset();
    std::lock_guard lock(mutex_);
    --active_;
    if (w.kind != Kind::kMessage) barrier_ = false;
    Pump();
  }

  std::string id_, variant_;
  const StageContract& contract_;
  StageHandle handle_;
  Stage* stage_;  // null for the source
  int concurrency_;
  RunState* run_;
  std::unique_ptr<tbb::flow::function_node<Work>> worker_;
  std::vector<std::vector<Edge>> successors_;

  std::mutex mutex_;
  std::map<std::uint64_t, Pending> pending_;
  std::uint64_t next_seq_ = 0;
  int active_ = 0;
  bool barrier_ = false;
  std::size_t unconnected_ = 0;

  mutable std::mutex stats_mutex_;
  NodeSummary stats_;
};

class ProgressReporter {
 public:
  ProgressReporter(const RunOptions& options, std::optional<std::int64_t> expected, const InFlight& flight)
      : options_(options), expected_(expected), flight_(flight), start_(Clock::now()) {
    if (options_.quiet) return;
    out_ = options_.progress ? options_.progress : &std::cerr;
    tty_ = !options_.progress && isatty(STDERR_FILENO);
    thread_ = std::thread([this] { Loop(); });
  }
  ~ProgressReporter() {
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
    if (out_) Print(true);
  }

 private:
  void Loop() {
    std::unique_lock lock(mutex_);
    const auto interval = std::chrono::duration<double>(tty_ ? options_.progress_interval_s : std::max(5.0, options_.progress_interval_s));
    while (!cv_.wait_for(lock, interval, [this] { return stop_; })) Print(false);
  }
  void Print(bool final) {
    const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
    const auto done = flight_.done.load();
    const double rate = elapsed > 0 ? done / elapsed : 0;
    std::string line;
    if (expected_ && *expected_ > 0) {
      const double eta = rate > 0 ? (*expected_ - done) / rate : 0;
      line = fmt::format("tiles {}/{} ({:.0f}%), {:.2f}/s, elapsed {:.0f} s, ETA {:.0f} s", done, *expected_,
                         100.0 * done / *expected_, rate, elapsed, std::max(0.0, eta));
    } else {
      line = fmt::format("tiles {}, {:.2f}/s, elapsed {:.0f} s", done, rate, elapsed);
    }
    if (tty_) *out_ << "\r" << line << (final ? "\n" : "") << std::flush;
    else *out_ << line << "\n" << std::flush;
  }

  const RunOptions& options_;
  std::optional<std::int64_t> expected_;
  const InFlight& flight_;
  Clock::time_point start_;
  std::ostream* out_ = nullptr;
  bool tty_ = false;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace

void WriteRunSummaryJson(const RunSummary& s, const fs::path& file) {
  nlohmann::json j;
  j["status"] = s.status;
  j["wall_seconds"] = s.wall_seconds;
  j["messages_done"] = s.messages_done;
  j["peak_in_flight"] = s.peak_in_flight;
  if (s.resumed_after_scan) j["resumed_after_scan"] = *s.resumed_after_scan;
  if (s.error) {
    j["error"] = {{"node", s.error->node}, {"stage", s.error->stage}, {"key", s.error->key}, {"reason", s.error->reason}};
  }
  for (const auto& n : s.nodes) {
    nlohmann::json node{{"id", n.id},
                        {"stage", n.stage},
                        {"concurrency", n.concurrency},
                        {"calls", n.calls},
                        {"skipped", n.skipped},
                        {"packets_out", n.packets_out},
                        {"busy_seconds", n.busy_seconds},
                        {"max_call_seconds", n.max_call_seconds}};
    if (!n.variant.empty()) node["variant"] = n.variant;
    for (const auto& [name, m] : n.metrics) node["metrics"][name] = {{"value", m.value}, {"unit", m.unit}};
    j["nodes"].push_back(node);
  }
  const auto tmp = fs::path(file.string() + ".tmp");
  {
    std::ofstream out(tmp);
    out << j.dump(2) << "\n";
  }
  fs::rename(tmp, file);
}

RunSummary RunPipeline(const PipelineSpec& spec, const PluginRegistry& registry, const RunOptions& options) {
  {
    Diagnostics d;
    ValidatePipeline(spec, registry, &d);
    d.ThrowIfAny("pipeline " + spec.file.string() + " is not valid");
  }
  if (!options.output_dir.empty()) fs::create_directories(options.output_dir);
  if (options.write_files) {
    std::ofstream(options.output_dir / "effective_pipeline.yaml") << EffectivePipeline(spec, registry) << "\n";
  }

  const auto start = Clock::now();
  tbb::flow::graph graph;
  RunState run;
  auto flight = std::make_shared<InFlight>();

  // Build every stage first: a constructor that throws stops the run before anything starts.
  std::map<std::string, std::unique_ptr<MetricsRecorder>> metrics;
  std::map<std::string, std::unique_ptr<StageNode>> nodes;
  const std::vector<std::string> order = TopologicalOrder(spec);
  Source* source = nullptr;
  std::string source_id;
  for (const auto& id : order) {
    const NodeSpec& n = *spec.FindNode(id);
    const StageContract& contract = registry.ContractOf(n.stage);
    auto& recorder = metrics[id] = std::make_unique<MetricsRecorder>();
    StageContext ctx;
    ctx.node_id = id;
    ctx.output_dir = options.output_dir;
    ctx.pipeline_dir = spec.directory();
    ctx.metrics = recorder.get();
    ctx.stop_requested = [&run] { return run.failed.load() || StopRequested(); };
    auto handle = registry.Create(n.stage, n.params, ctx);
    if (contract.kind == StageKind::kSource) {
      source = dynamic_cast<Source*>(handle.get());
      source_id = id;
    }
    nodes[id] = std::make_unique<StageNode>(graph, id, n.variant, contract, std::move(handle), n.concurrency, &run);
  }
  for (const auto& n : spec.nodes) {
    StageNode* consumer = nodes.at(n.id).get();
    const auto& inputs = consumer->contract().info.inputs;
    for (std::size_t port = 0; port < inputs.size(); ++port) {
      auto it = n.inputs.find(inputs[port].name);
      if (it == n.inputs.end()) continue;
      StageNode* producer = nodes.at(it->second.node).get();
      const auto& outs = producer->contract().info.outputs;
      for (std::size_t o = 0; o < outs.size(); ++o) {
        if (outs[o].name == it->second.port) producer->AddSuccessor(static_cast<int>(o), consumer, static_cast<int>(port));
      }
    }
  }
  // An optional input left unconnected never brings a packet; the gate must not wait for it.
  for (const auto& n : spec.nodes) {
    const auto& inputs = nodes.at(n.id)->contract().info.inputs;
    for (std::size_t port = 0; port < inputs.size(); ++port) {
      if (!n.inputs.count(inputs[port].name)) nodes.at(n.id)->MarkUnconnected();
    }
  }

  // Resume: the earliest scan every resumable stage has saved; nothing is skipped unless all
  // of them have state to continue from.
  std::optional<std::int64_t> resume_after;
  if (options.resume) {
    bool all_saved = true;
    bool any_resumable = false;
    for (const auto& id : order) {
      StageBase* stage = nodes.at(id)->base();
      if (!stage->Resumable()) continue;
      any_resumable = true;
      const auto saved = stage->CheckpointedScan();
      if (!saved) {
        all_saved = false;
        break;
      }
      resume_after = resume_after ? std::min(*resume_after, *saved) : *saved;
    }
    if (!any_resumable || !all_saved) resume_after.reset();
    if (resume_after) {
      for (const auto& id : order) {
        StageBase* stage = nodes.at(id)->base();
        if (!stage->Resumable()) continue;
        try {
          stage->RestoreCheckpoint(*resume_after);
        } catch (const std::exception& e) {
          throw std::runtime_error(fmt::format("node '{}' cannot resume after scan {}: {}", id, *resume_after, e.what()));
        }
      }
    }
  }

  if (resume_after) source->SkipThroughScan(*resume_after);

  StageNode* src = nodes.at(source_id).get();
  const StageContract& source_contract = src->contract();
  std::uint64_t seq = 0;
  bool ended = false;
  ScanBoundary last_boundary;
  tbb::flow::input_node<Work> input(graph, [&](tbb::flow_control& fc) -> Work {
    Work w;
    if (ended || run.failed) {
      fc.stop();
      return w;
    }
    w.seq = seq++;
    SourceOutputs out(&source_contract);
    bool more = false;
    if (!StopRequested()) {
      try {
        more = source->Next(out);
        // Resuming: what the saved state already holds is not replayed.
        while (more && resume_after &&
               (out.boundary() ? out.boundary()->scan_id : out.key().scan) <= *resume_after && !StopRequested()) {
          out.Reset();
          more = source->Next(out);
        }
      } catch (const std::exception& e) {
        run.Fail({source_id, source_contract.info.name, "the message after " + out.key().ToString(), e.what()});
        fc.stop();
        return w;
      }
    }
    if (!more) {
      ended = true;
      w.kind = Kind::kEndOfStream;
      w.key = {std::numeric_limits<std::int64_t>::max(), MessageKey::kWholeScan};
      w.by_port.resize(source_contract.info.outputs.size());
    } else if (out.boundary()) {
      w.kind = Kind::kEndOfScan;
      w.boundary = std::make_shared<const ScanBoundary>(*out.boundary());
      w.key = {out.boundary()->scan_id, MessageKey::kWholeScan};
      w.by_port = std::move(out.by_port());
    } else {
      w.kind = Kind::kMessage;
      w.key = out.key();
      w.by_port = std::move(out.by_port());
    }
    return w;
  });
  tbb::flow::limiter_node<Work> limiter(graph, static_cast<std::size_t>(spec.max_in_flight));
  flight->limiter = &limiter;
  // The token is made here, past the limiter: input_node keeps a copy of the last item it
  // produced, so a token made inside it would hold its limiter place until the next item.
  tbb::flow::function_node<Work> fanout(graph, tbb::flow::serial, [&](Work w) {
    w.token = std::make_shared<Token>();
    w.token->flight = flight;
    w.token->is_message = w.kind == Kind::kMessage;
    const auto now = ++flight->current;
    auto peak = flight->peak.load();
    while (now > peak && !flight->peak.compare_exchange_weak(peak, now)) {}
    src->Count(w);
    src->Forward(w, w.by_port);
  });
  tbb::flow::make_edge(input, limiter);
  tbb::flow::make_edge(limiter, fanout);

  {
    ProgressReporter progress(options, source->ExpectedMessages(), *flight);
    input.activate();
    graph.wait_for_all();
  }
  // Whatever still waits in a gate (after a failure) is dropped without touching the limiter.
  flight->armed = false;
  for (auto& [id, node] : nodes) node->Clear();

  for (const auto& id : order) {
    try {
      nodes.at(id)->base()->Close();
    } catch (const std::exception& e) {
      run.Fail({id, nodes.at(id)->contract().info.name, "close", e.what()});
    }
  }

  RunSummary summary;
  summary.output_dir = options.output_dir;
  summary.resumed_after_scan = resume_after;
  summary.wall_seconds = std::chrono::duration<double>(Clock::now() - start).count();
  summary.messages_done = flight->done;
  summary.peak_in_flight = flight->peak;
  summary.error = run.error;
  summary.status = run.error ? "failed" : (StopRequested() ? "interrupted" : "ok");
  for (const auto& id : order) {
    const NodeSpec& n = *spec.FindNode(id);
    NodeSummary s = nodes.at(id)->Summary(n.stage);
    s.metrics = metrics.at(id)->Snapshot();
    summary.nodes.push_back(std::move(s));
  }
  if (options.write_files) WriteRunSummaryJson(summary, options.output_dir / "run_summary.json");
  return summary;
}

}  // namespace combmap

#include "combmap/runtime.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <tbb/flow_graph.h>

#include <condition_variable>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <mutex>
#include <limits>
#include <thread>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include "combmap/registry.hpp"
#include "combmap/resume.hpp"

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

// The run's profile (run_summary.json, `combmap profile`): CPU clocks of the calling thread and
// of the whole process.
double ThreadCpuSeconds() {
  timespec ts{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
double ProcessCpuSeconds() {
  rusage ru{};
  ::getrusage(RUSAGE_SELF, &ru);
  auto seconds = [](const timeval& t) { return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec); };
  return seconds(ru.ru_utime) + seconds(ru.ru_stime);
}

// CPU this thread has spent so far in timed sections that ended (stage calls and runtime
// sections). A section subtracts the sections that ran inside it, so that every CPU second is
// counted once: a try_put may run another node's body on the same thread, and a thread waiting
// in a stage's parallel loop may take another stage's task.
thread_local double t_accounted_cpu_seconds = 0;

// CPU time on this thread from construction to Take(), the sections inside it excluded.
class CpuSection {
 public:
  CpuSection() : cpu0_(ThreadCpuSeconds()), accounted0_(t_accounted_cpu_seconds) {}
  double Take() {
    const double total = ThreadCpuSeconds() - cpu0_;
    const double own = total - (t_accounted_cpu_seconds - accounted0_);
    t_accounted_cpu_seconds = accounted0_ + total;
    return own;
  }

 private:
  double cpu0_, accounted0_;
};
using RuntimeCpuTimer = CpuSection;  // the runtime's own code around stage calls

// Wall and CPU time of one call of a stage (or of the source's Next).
struct CallTime {
  double wall_seconds = 0;
  double cpu_seconds = 0;
};
template <class F>
CallTime TimeStageCall(F&& call) {
  const auto wall0 = Clock::now();
  CpuSection cpu;
  call();
  const double cpu_seconds = cpu.Take();
  return {std::chrono::duration<double>(Clock::now() - wall0).count(), cpu_seconds};
}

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
  Clock::time_point ready_at;  // when its last input arrived at the node (queue wait starts)
};

struct RunState {
  std::atomic<bool> failed{false};
  std::mutex error_mutex;
  std::optional<RunError> error;
  int max_failed_tiles = 0;
  std::int64_t tiles_failed = 0;
  std::vector<RunError> failed_tiles;  // the first kListedFailures
  static constexpr std::size_t kListedFailures = 100;
  std::function<void(const std::string&)> print_line;  // the run console's Line: never inside a progress line

  void Fail(RunError e) {
    std::lock_guard lock(error_mutex);
    if (!error) error = std::move(e);
    failed = true;
  }
  // A stage threw on one tile: skipped and counted while within max_failed_tiles (returns true),
  // else the run fails naming the limit.
  bool TileFailed(RunError e) {
    std::lock_guard lock(error_mutex);
    ++tiles_failed;
    if (tiles_failed > max_failed_tiles) {
      if (max_failed_tiles > 0) e.reason += fmt::format(" ({} tiles failed; the pipeline allows max_failed_tiles = {})", tiles_failed, max_failed_tiles);
      if (!error) error = std::move(e);
      failed = true;
      return false;
    }
    print_line(fmt::format("warning: {}; tile skipped ({} of at most {})", e.ToString(), tiles_failed, max_failed_tiles));
    if (failed_tiles.size() < kListedFailures) failed_tiles.push_back(std::move(e));
    return true;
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
    if (++p.received + unconnected_ >= contract_.info.inputs.size()) p.work.ready_at = Clock::now();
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
  // The source's time in Next, and the runtime's own around it (reader, fan-out).
  void AddSourceCall(const CallTime& t) {
    std::lock_guard lock(stats_mutex_);
    AddCallTime(t);
  }
  void AddRuntimeCpu(double seconds) {
    std::lock_guard lock(stats_mutex_);
    stats_.runtime_cpu_seconds += seconds;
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

  // One key, or a scan's end, or the end of the stream, through the stage.
  void Call(Work& w, Outputs& out, bool* called, bool* skipped) {
    if (w.kind == Kind::kMessage) {
      if (!RequiredInputsPresent(w)) {
        *skipped = true;
        return;
      }
      *called = true;
      stage_->Process(Inputs(&contract_, w.key, std::move(w.by_port)), out);
      return;
    }
    if (AnyPackets(w) && RequiredInputsPresent(w)) stage_->Process(Inputs(&contract_, w.key, std::move(w.by_port)), out);
    *called = true;
    if (w.kind == Kind::kEndOfScan) stage_->EndOfScan(*w.boundary, out);
    else stage_->EndOfStream(out);
  }

  // A throw on one tile skips the tile (within max_failed_tiles): the stages after this one see
  // nothing for its key. Any other throw ends the run. Returns whether the tile was skipped.
  bool OnFailure(const Work& w, const std::string& reason, Outputs* out) {
    RunError e{id_, contract_.info.name, w.key.ToString(), reason};
    if (w.kind == Kind::kMessage && run_->TileFailed(e)) {
      out->Clear();
      return true;
    }
    run_->Fail(std::move(e));
    return false;
  }

  // What one Execute did, for the node's statistics.
  struct Outcome {
    bool ran = false;  // the run had not failed: the stage was given the key
    bool called = false, skipped = false, failed_tile = false;
    double queue_wait_seconds = 0;
    CallTime time;
  };

  Outcome CallCatching(Work& w, Outputs& out) {
    Outcome o;
    o.ran = true;
    o.queue_wait_seconds = std::chrono::duration<double>(Clock::now() - w.ready_at).count();
    o.time = TimeStageCall([&] {
      try {
        Call(w, out, &o.called, &o.skipped);
      } catch (const std::exception& e) {
        o.failed_tile = OnFailure(w, e.what(), &out);
      } catch (...) {
        o.failed_tile = OnFailure(w, "unknown exception", &out);
      }
    });
    return o;
  }

  // Everything but the stage call is the runtime's own time: the node's gate, routing the
  // outputs to the next gates (copies of packet lists), the token and the limiter.
  void Execute(Work w) {
    RuntimeCpuTimer runtime_cpu;
    Outcome o;
    std::size_t packets_out = 0;
    {
      Outputs out(&contract_);
      if (!run_->failed) o = CallCatching(w, out);
      if (!run_->failed) Forward(w, out.by_port());
      packets_out = out.count();
      const Kind kind = w.kind;
      w = Work{};  // the token and this node's hold on the packets go before the next key is let in
      std::lock_guard lock(mutex_);
      --active_;
      if (kind != Kind::kMessage) barrier_ = false;
      Pump();
    }
    Record(o, packets_out, runtime_cpu.Take());
  }

  void Record(const Outcome& o, std::size_t packets_out, double runtime_cpu_seconds) {
    std::lock_guard lock(stats_mutex_);
    stats_.runtime_cpu_seconds += runtime_cpu_seconds;
    if (!o.ran) return;
    stats_.calls += o.called;
    stats_.skipped += o.skipped;
    stats_.failed += o.failed_tile;
    stats_.packets_out += static_cast<std::int64_t>(packets_out);
    stats_.queue_wait_seconds += o.queue_wait_seconds;
    stats_.max_queue_wait_seconds = std::max(stats_.max_queue_wait_seconds, o.queue_wait_seconds);
    AddCallTime(o.time);
  }
  // Under stats_mutex_.
  void AddCallTime(const CallTime& t) {
    stats_.busy_seconds += t.wall_seconds;
    stats_.cpu_seconds += t.cpu_seconds;
    stats_.max_call_seconds = std::max(stats_.max_call_seconds, t.wall_seconds);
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

// The run's text output (progress lines and the stages' warnings): one stream, one line at a
// time, so that a warning never lands inside a progress line.
class RunConsole {
 public:
  explicit RunConsole(const RunOptions& options)
      : out_(options.progress ? options.progress : &std::cerr), tty_(!options.progress && isatty(STDERR_FILENO)) {}
  bool tty() const { return tty_; }
  // A progress line: on a terminal it overwrites the previous one.
  void Progress(const std::string& line, bool final) {
    std::lock_guard lock(mutex_);
    if (tty_) *out_ << "\r" << line << (final ? "\n" : "") << std::flush;
    else *out_ << line << "\n" << std::flush;
  }
  // A line of its own: on a terminal the progress line is cleared first (the next one redraws it).
  void Line(const std::string& line) {
    std::lock_guard lock(mutex_);
    *out_ << (tty_ ? "\r\033[K" : "") << line << "\n" << std::flush;
  }

 private:
  std::ostream* out_;
  bool tty_;
  std::mutex mutex_;
};

class ProgressReporter {
 public:
  ProgressReporter(const RunOptions& options, RunConsole* console, std::optional<std::int64_t> expected,
                   const InFlight& flight)
      : options_(options), expected_(expected), flight_(flight), start_(Clock::now()) {
    if (options_.quiet) return;
    console_ = console;
    tty_ = console->tty();
    thread_ = std::thread([this] { Loop(); });
  }
  ~ProgressReporter() {
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
    if (console_) Print(true);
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
    console_->Progress(line, final);
  }

  const RunOptions& options_;
  std::optional<std::int64_t> expected_;
  const InFlight& flight_;
  Clock::time_point start_;
  RunConsole* console_ = nullptr;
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
  j["setup_seconds"] = s.setup_seconds;
  j["cpu_seconds"] = s.cpu_seconds;
  j["runtime_cpu_seconds"] = s.runtime_cpu_seconds;
  j["messages_done"] = s.messages_done;
  j["peak_in_flight"] = s.peak_in_flight;
  if (s.resumed_after_scan) j["resumed_after_scan"] = *s.resumed_after_scan;
  auto error_json = [](const RunError& e) {
    return nlohmann::json{{"node", e.node}, {"stage", e.stage}, {"key", e.key}, {"reason", e.reason}};
  };
  if (s.error) j["error"] = error_json(*s.error);
  j["tiles_failed"] = s.tiles_failed;
  j["failed_tiles"] = nlohmann::json::array();
  for (const auto& e : s.failed_tiles) j["failed_tiles"].push_back(error_json(e));
  for (const auto& n : s.nodes) {
    nlohmann::json node{{"id", n.id},
                        {"stage", n.stage},
                        {"concurrency", n.concurrency},
                        {"calls", n.calls},
                        {"skipped", n.skipped},
                        {"failed", n.failed},
                        {"packets_out", n.packets_out},
                        {"warnings", n.warnings},
                        {"busy_seconds", n.busy_seconds},
                        {"max_call_seconds", n.max_call_seconds},
                        {"cpu_seconds", n.cpu_seconds},
                        {"queue_wait_seconds", n.queue_wait_seconds},
                        {"max_queue_wait_seconds", n.max_queue_wait_seconds},
                        {"runtime_cpu_seconds", n.runtime_cpu_seconds}};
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

namespace {

// Every stage of the pipeline, built, with its node in the flow graph. Declared in this order so
// that the stages go before the metrics they write to.
struct StageGraph {
  std::map<std::string, std::unique_ptr<MetricsRecorder>> metrics;
  std::map<std::string, std::unique_ptr<StageLog>> logs;
  std::map<std::string, std::unique_ptr<StageNode>> nodes;
  std::vector<std::string> order;  // topological
  Source* source = nullptr;
  std::string source_id;
  StageNode& node(const std::string& id) const { return *nodes.at(id); }
};

void ThrowIfInvalid(const PipelineSpec& spec, const PluginRegistry& registry) {
  Diagnostics d;
  ValidatePipeline(spec, registry, &d);
  d.ThrowIfAny("pipeline " + spec.file.string() + " is not valid");
}

// The output folder exists and takes a file: checked before the first tile rather than found
// when the run's end writes its summary.
void CheckOutputWritable(const RunOptions& options) {
  if (options.output_dir.empty() || !options.write_files) return;
  const std::string dir = options.output_dir.string();
  auto refuse = [&](const std::string& why) {
    Diagnostics d;
    d.Error({"--out " + dir, 0, 0}, fmt::format("output directory '{}' {}", dir, why), "give --out a directory you can write");
    d.ThrowIfAny("cannot run");
  };
  std::error_code ec;
  fs::create_directories(options.output_dir, ec);
  if (ec) refuse("cannot be created: " + ec.message());
  const fs::path probe = options.output_dir / fmt::format(".combmap-write-test.{}", ::getpid());
  {
    std::ofstream out(probe);
    out << "x";
    out.close();
    if (!out) refuse("is not writable (a test file cannot be created in it)");
  }
  fs::remove(probe, ec);
}

// The pipeline a run is resumed with against the one it was started with
// (<out>/effective_pipeline.yaml), before anything is built or written: a difference that changes
// results is refused naming every key, unless forced. Returns whether they give the same results.
bool CheckSamePipeline(const PipelineSpec& spec, const PluginRegistry& registry, const RunOptions& options) {
  const fs::path saved_file = options.output_dir / "effective_pipeline.yaml";
  YAML::Node saved;
  try {
    saved = YAML::LoadFile(saved_file.string());
  } catch (const YAML::Exception& e) {
    if (!options.force)
      throw std::runtime_error(fmt::format("cannot resume: '{}' cannot be read ({}); --force resumes without comparing",
                                           saved_file.string(), e.what()));
    return false;
  }
  Diagnostics d;
  bool same = true;
  for (const auto& diff : ComparePipelines(saved, EffectivePipeline(spec, registry))) {
    const std::string text = fmt::format("{}: {} -> {}", diff.key, diff.saved, diff.now);
    if (!diff.changes_results) {
      std::cerr << "resuming with " << text << " (changes no result)\n";
      continue;
    }
    same = false;
    if (options.force) std::cerr << "warning: resuming with a changed pipeline (--force): " << text << "\n";
    else d.Error({saved_file.string(), 0, 0}, text + " (the run was started with the first)",
                 "resume with the pipeline the run was started with, or add --force to go on with this one");
  }
  d.ThrowIfAny(fmt::format("cannot resume the run in {}: its pipeline differs", options.output_dir.string()));
  return same;
}

// Resume: whether the run in the output folder ended normally with this same pipeline (then there
// is nothing to do). Throws when the pipeline differs (see CheckSamePipeline).
bool ResumeFindsFinishedRun(const PipelineSpec& spec, const PluginRegistry& registry, const RunOptions& options) {
  if (!options.resume || !options.write_files) return false;
  if (!fs::is_regular_file(options.output_dir / "effective_pipeline.yaml")) {
    std::cerr << fmt::format("nothing to resume in {}: starting from the beginning\n", options.output_dir.string());
    return false;
  }
  const bool same = CheckSamePipeline(spec, registry, options);
  std::ifstream in(options.output_dir / "run_summary.json");
  const auto summary = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  return same && summary.is_object() && summary.value("status", "") == "ok";
}

// A resume of a run that ended normally: nothing to do, nothing touched (not even its summary).
RunSummary AlreadyFinished(const RunOptions& options) {
  RunSummary summary;
  summary.status = "already_finished";
  summary.output_dir = options.output_dir;
  return summary;
}

// The effective pipeline in the output folder before the first tile (so it is there even if the
// run fails), written only once a resume is known to proceed: a refused one changes no byte.
void WriteEffectivePipeline(const PipelineSpec& spec, const PluginRegistry& registry, const RunOptions& options) {
  if (options.write_files) {
    std::ofstream(options.output_dir / "effective_pipeline.yaml") << EffectivePipeline(spec, registry) << "\n";
  }
}

// Builds every stage first: a constructor that throws stops the run before anything starts.
void BuildStages(const PipelineSpec& spec, const PluginRegistry& registry, const RunOptions& options,
                 RunConsole* console, tbb::flow::graph& graph, RunState* run, StageGraph* stages) {
  stages->order = TopologicalOrder(spec);
  for (const auto& id : stages->order) {
    const NodeSpec& n = *spec.FindNode(id);
    const StageContract& contract = registry.ContractOf(n.stage);
    auto& recorder = stages->metrics[id] = std::make_unique<MetricsRecorder>();
    StageContext ctx;
    ctx.node_id = id;
    ctx.output_dir = options.output_dir;
    ctx.pipeline_dir = spec.directory();
    ctx.metrics = recorder.get();
    ctx.season_epoch_unix_s = spec.season_epoch_unix_s;
    auto& log = stages->logs[id] =
        std::make_unique<StageLog>(id + " (" + n.stage + ")", [console](const std::string& line) { console->Line(line); });
    ctx.log = log.get();
    ctx.stop_requested = [run] { return run->failed.load() || StopRequested(); };
    auto handle = registry.Create(n.stage, n.params, ctx);
    if (contract.kind == StageKind::kSource) {
      stages->source = dynamic_cast<Source*>(handle.get());
      stages->source_id = id;
    }
    stages->nodes[id] = std::make_unique<StageNode>(graph, id, n.variant, contract, std::move(handle), n.concurrency, run);
  }
}

// Every input port to the output it names; an optional input left unconnected never brings a
// packet, so the gate must not wait for it.
void ConnectPorts(const PipelineSpec& spec, const StageGraph& stages) {
  for (const auto& n : spec.nodes) {
    StageNode& consumer = stages.node(n.id);
    const auto& inputs = consumer.contract().info.inputs;
    for (std::size_t port = 0; port < inputs.size(); ++port) {
      auto it = n.inputs.find(inputs[port].name);
      if (it == n.inputs.end()) {
        consumer.MarkUnconnected();
        continue;
      }
      StageNode& producer = stages.node(it->second.node);
      const auto& outs = producer.contract().info.outputs;
      for (std::size_t o = 0; o < outs.size(); ++o) {
        if (outs[o].name == it->second.port) producer.AddSuccessor(static_cast<int>(o), &consumer, static_cast<int>(port));
      }
    }
  }
}

// Resume: the earliest scan every resumable stage has saved; nothing is skipped unless all of
// them have state to continue from. Each resumable stage is restored to that scan.
std::optional<std::int64_t> RestoreCheckpoints(const StageGraph& stages) {
  std::optional<std::int64_t> resume_after;
  for (const auto& id : stages.order) {
    StageBase* stage = stages.node(id).base();
    if (!stage->Resumable()) continue;
    std::optional<std::int64_t> saved;
    try {
      saved = stage->CheckpointedScan();
    } catch (const std::exception& e) {
      throw std::runtime_error(fmt::format("node '{}' cannot resume: {}", id, e.what()));
    }
    if (!saved) return std::nullopt;
    resume_after = resume_after ? std::min(*resume_after, *saved) : *saved;
  }
  if (!resume_after) return std::nullopt;  // no resumable stage
  // Downstream first: a sink's restore only reads, and the map's, which trims the run's later
  // snapshots, comes last, when nothing can refuse the resume any more.
  for (auto it = stages.order.rbegin(); it != stages.order.rend(); ++it) {
    const std::string& id = *it;
    StageBase* stage = stages.node(id).base();
    if (!stage->Resumable()) continue;
    try {
      stage->RestoreCheckpoint(*resume_after);
    } catch (const std::exception& e) {
      throw std::runtime_error(fmt::format("node '{}' cannot resume after scan {}: {}", id, *resume_after, e.what()));
    }
  }
  return resume_after;
}

// The source's side of the graph: one Work per call, numbered in source order, until the
// source ends, fails or a stop is requested.
class SourceReader {
 public:
  SourceReader(const StageGraph& stages, std::optional<std::int64_t> resume_after, RunState* run)
      : source_(stages.source),
        source_id_(stages.source_id),
        node_(stages.node(stages.source_id)),
        contract_(stages.node(stages.source_id).contract()),
        resume_after_(resume_after),
        run_(run) {}

  Work Next(tbb::flow_control& fc) {
    RuntimeCpuTimer runtime_cpu;
    Work w = NextWork(fc);
    node_.AddRuntimeCpu(runtime_cpu.Take());
    return w;
  }

 private:
  Work NextWork(tbb::flow_control& fc) {
    Work w;
    if (ended_ || run_->failed) {
      fc.stop();
      return w;
    }
    w.seq = seq_++;
    SourceOutputs out(&contract_);
    bool more = false;
    if (!StopRequested()) {
      try {
        node_.AddSourceCall(TimeStageCall([&] { more = ReadPastResumePoint(out); }));
        if (more && !out.boundary()) KillIfTestKey(out.key().scan, out.key().tile);
      } catch (const std::exception& e) {
        run_->Fail({source_id_, contract_.info.name, "the message after " + out.key().ToString(), e.what()});
        fc.stop();
        return w;
      }
    }
    if (!more) {
      ended_ = true;
      w.kind = Kind::kEndOfStream;
      w.key = {std::numeric_limits<std::int64_t>::max(), MessageKey::kWholeScan};
      w.by_port.resize(contract_.info.outputs.size());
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
  }

  // Resuming: what the saved state already holds is not replayed.
  bool ReadPastResumePoint(SourceOutputs& out) {
    bool more = source_->Next(out);
    while (more && resume_after_ &&
           (out.boundary() ? out.boundary()->scan_id : out.key().scan) <= *resume_after_ && !StopRequested()) {
      out.Reset();
      more = source_->Next(out);
    }
    return more;
  }

  Source* source_;
  const std::string& source_id_;
  StageNode& node_;
  const StageContract& contract_;
  std::optional<std::int64_t> resume_after_;
  RunState* run_;
  std::uint64_t seq_ = 0;
  bool ended_ = false;
};

// Source -> limiter (max_in_flight) -> fan-out to the first stages; runs until the graph is idle.
void RunGraph(tbb::flow::graph& graph, const StageGraph& stages, int max_in_flight, const RunOptions& options,
              RunConsole* console, std::optional<std::int64_t> resume_after, RunState* run,
              const std::shared_ptr<InFlight>& flight) {
  SourceReader reader(stages, resume_after, run);
  tbb::flow::input_node<Work> input(graph, [&reader](tbb::flow_control& fc) { return reader.Next(fc); });
  tbb::flow::limiter_node<Work> limiter(graph, static_cast<std::size_t>(max_in_flight));
  flight->limiter = &limiter;
  StageNode& src = stages.node(stages.source_id);
  // The token is made here, past the limiter: input_node keeps a copy of the last item it
  // produced, so a token made inside it would hold its limiter place until the next item.
  tbb::flow::function_node<Work> fanout(graph, tbb::flow::serial, [&](Work w) {
    RuntimeCpuTimer runtime_cpu;
    w.token = std::make_shared<Token>();
    w.token->flight = flight;
    w.token->is_message = w.kind == Kind::kMessage;
    const auto now = ++flight->current;
    auto peak = flight->peak.load();
    while (now > peak && !flight->peak.compare_exchange_weak(peak, now)) {}
    src.Count(w);
    src.Forward(w, w.by_port);
    w = Work{};  // the packets' last holders are the gates now: their release counts here too
    src.AddRuntimeCpu(runtime_cpu.Take());
  });
  tbb::flow::make_edge(input, limiter);
  tbb::flow::make_edge(limiter, fanout);
  {
    ProgressReporter progress(options, console, stages.source->ExpectedMessages(), *flight);
    input.activate();
    graph.wait_for_all();
  }
  // Whatever still waits in a gate (after a failure) is dropped without touching the limiter.
  flight->armed = false;
  for (auto& [id, node] : stages.nodes) node->Clear();
}

// Every stage's Close() runs (sinks flush), whatever happened before.
void CloseStages(const StageGraph& stages, RunState* run) {
  for (const auto& id : stages.order) {
    try {
      stages.node(id).base()->Close();
    } catch (const std::exception& e) {
      run->Fail({id, stages.node(id).contract().info.name, "close", e.what()});
    }
  }
}

// When the run started and when its first tile could go: the profile's clocks.
struct RunClocks {
  Clock::time_point start = Clock::now();
  double start_cpu_seconds = ProcessCpuSeconds();
  double setup_seconds = 0;
  void SetupDone() { setup_seconds = std::chrono::duration<double>(Clock::now() - start).count(); }
};

RunSummary SummariseRun(const PipelineSpec& spec, const RunOptions& options, const StageGraph& stages,
                        const RunState& run, const InFlight& flight, const RunClocks& clocks,
                        std::optional<std::int64_t> resume_after) {
  RunSummary summary;
  summary.output_dir = options.output_dir;
  summary.resumed_after_scan = resume_after;
  summary.wall_seconds = std::chrono::duration<double>(Clock::now() - clocks.start).count();
  summary.setup_seconds = clocks.setup_seconds;
  summary.cpu_seconds = ProcessCpuSeconds() - clocks.start_cpu_seconds;
  summary.messages_done = flight.done;
  summary.peak_in_flight = flight.peak;
  summary.error = run.error;
  summary.tiles_failed = run.tiles_failed;
  summary.failed_tiles = run.failed_tiles;
  summary.status = run.error ? "failed" : (StopRequested() ? "interrupted" : "ok");
  for (const auto& id : stages.order) {
    NodeSummary s = stages.node(id).Summary(spec.FindNode(id)->stage);
    s.metrics = stages.metrics.at(id)->Snapshot();
    s.warnings = stages.logs.at(id)->warnings();
    summary.runtime_cpu_seconds += s.runtime_cpu_seconds;
    summary.nodes.push_back(std::move(s));
  }
  return summary;
}

// The pipeline's opencv_threads for the run (its stages are built and run inside it), OpenCV's
// previous setting restored after it: the setting is process-wide and a process may run several
// pipelines (combmap compare, tests).
class OpenCvThreads {
 public:
  explicit OpenCvThreads(int threads) : previous_(cv::getNumThreads()), set_(threads > 0) {
    if (set_) cv::setNumThreads(threads);
  }
  ~OpenCvThreads() {
    if (set_) cv::setNumThreads(previous_);
  }
  OpenCvThreads(const OpenCvThreads&) = delete;
  OpenCvThreads& operator=(const OpenCvThreads&) = delete;

 private:
  int previous_;
  bool set_;
};

}  // namespace

RunSummary RunPipeline(const PipelineSpec& spec, const PluginRegistry& registry, const RunOptions& options) {
  ThrowIfInvalid(spec, registry);
  CheckOutputWritable(options);
  if (ResumeFindsFinishedRun(spec, registry, options)) return AlreadyFinished(options);
  if (!options.output_dir.empty()) fs::create_directories(options.output_dir);
  const OpenCvThreads opencv_threads(spec.opencv_threads);
  RunClocks clocks;
  tbb::flow::graph graph;
  RunState run;
  run.max_failed_tiles = spec.max_failed_tiles;
  auto flight = std::make_shared<InFlight>();
  RunConsole console(options);
  run.print_line = [&console](const std::string& line) { console.Line(line); };
  StageGraph stages;
  BuildStages(spec, registry, options, &console, graph, &run, &stages);
  ConnectPorts(spec, stages);
  // Stages open nothing for writing before their first tile (docs/runtime.md, "Resume"): up to
  // here a refused resume has left the run as it was.
  const std::optional<std::int64_t> resume_after = options.resume ? RestoreCheckpoints(stages) : std::nullopt;
  WriteEffectivePipeline(spec, registry, options);
  if (resume_after) stages.source->SkipThroughScan(*resume_after);
  clocks.SetupDone();
  RunGraph(graph, stages, spec.max_in_flight, options, &console, resume_after, &run, flight);
  KillIfTestPoint("close");
  CloseStages(stages, &run);
  RunSummary summary = SummariseRun(spec, options, stages, run, *flight, clocks, resume_after);
  if (options.write_files) WriteRunSummaryJson(summary, options.output_dir / "run_summary.json");
  return summary;
}

}  // namespace combmap

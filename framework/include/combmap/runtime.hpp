#pragma once
// Runs a validated pipeline on a oneTBB flow graph.
//
// One flow-graph node per stage, with its concurrency from YAML (default 1). The source is an
// input_node followed by a limiter_node: at most max_in_flight source messages are inside the
// graph at once, so memory stays flat however long the input. In front of each stage a keyed
// gate joins the inputs of one message key (never by arrival order) and admits keys in source
// order; scan boundaries wait until every earlier key has left the stage, so EndOfScan and
// EndOfStream always follow that scan's tiles. The first exception stops the run; it is
// reported with stage id, message key and reason, and every stage is closed (sinks flush).

#include <atomic>
#include <chrono>
#include <filesystem>
#include <iosfwd>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "combmap/metrics.hpp"
#include "combmap/pipeline.hpp"
#include "combmap/registry.hpp"

namespace combmap {

struct RunOptions {
  std::filesystem::path output_dir = "out";
  bool quiet = false;        // no progress lines
  std::ostream* progress = nullptr;  // default std::cerr
  double progress_interval_s = 1.0;
  bool write_files = true;   // effective pipeline + run summary into output_dir
  // Continue an interrupted run in output_dir after the last scan every resumable stage saved
  // (StageBase::CheckpointedScan); starts from the beginning when nothing was saved.
  bool resume = false;
  // With resume: go on even when the pipeline differs from the run's in a key that changes results.
  bool force = false;
};

struct NodeSummary {
  std::string id;
  std::string stage;
  std::string variant;
  int concurrency = 1;
  std::int64_t calls = 0;    // Process/EndOfScan/EndOfStream calls
  std::int64_t skipped = 0;  // keys with a required input empty
  std::int64_t failed = 0;   // tiles whose Process threw, skipped (the pipeline's max_failed_tiles)
  std::int64_t packets_out = 0;
  std::int64_t warnings = 0;  // StageContext::Warn lines (printed on the run's console)
  double busy_seconds = 0;      // wall time inside the stage's calls (for the source: Next), summed over its copies
  double max_call_seconds = 0;
  double cpu_seconds = 0;       // CPU time of the calling thread inside those calls (CLOCK_THREAD_CPUTIME_ID)
  // From the moment a key's inputs were all there to the start of its call: the keyed gate's
  // source order, scan boundaries and waiting for a free copy of the stage or a thread.
  double queue_wait_seconds = 0;
  double max_queue_wait_seconds = 0;
  double runtime_cpu_seconds = 0;  // the runtime's own CPU for this node: gate, routing, packet copies, tokens
  std::map<std::string, Metric> metrics;
};

struct RunError {
  std::string node;
  std::string stage;
  std::string key;
  std::string reason;
  std::string ToString() const;  // "stage 'detect' (detect_cht.hough) failed on scan 3 tile 7: reason"
};

struct RunSummary {
  std::string status = "ok";  // ok | failed | interrupted | already_finished (a resume with nothing to do)
  std::int64_t tiles_failed = 0;        // tiles a stage threw on and that were skipped
  std::vector<RunError> failed_tiles;   // the first 100 of them
  std::optional<RunError> error;
  double wall_seconds = 0;
  double setup_seconds = 0;        // wall time to build the stages (models loaded) before the first tile
  double cpu_seconds = 0;          // the process's CPU time (user + system, every thread) during the run
  // The runtime's own CPU on the graph's threads (every node's runtime_cpu_seconds, the source's
  // fan-out and the limiter), stage calls excluded. What neither it nor a stage call holds
  // (cpu_seconds minus both) is the TBB scheduler between tasks, threads a stage starts, setup.
  double runtime_cpu_seconds = 0;
  std::int64_t messages_done = 0;  // source messages that left the graph
  std::int64_t peak_in_flight = 0;
  std::vector<NodeSummary> nodes;
  std::filesystem::path output_dir;
  std::optional<std::int64_t> resumed_after_scan;  // set when --resume found saved state
  const NodeSummary* FindNode(const std::string& id) const;
};

// Set by the CLI's SIGINT handler: the source stops, what is in flight finishes, sinks flush.
void RequestStop();
bool StopRequested();
void ClearStopRequest();

// Builds every stage (throws ValidationError / PluginError), runs to the end and returns what
// happened. Writes `effective_pipeline.yaml` and `run_summary.json` into output_dir unless told not to.
RunSummary RunPipeline(const PipelineSpec& spec, const PluginRegistry& registry, const RunOptions& options);

void WriteRunSummaryJson(const RunSummary& summary, const std::filesystem::path& file);

}  // namespace combmap

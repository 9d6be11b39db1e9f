#include "combmap/run_profile.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <thread>

namespace combmap {

double RunProfile::Share(double cpu_seconds, const RunSummary& summary) const {
  return summary.cpu_seconds > 0 ? 100.0 * cpu_seconds / summary.cpu_seconds : 0.0;
}

RunProfile ProfileOf(const RunSummary& summary) {
  RunProfile p;
  for (const auto& n : summary.nodes) p.stages_cpu_seconds += n.cpu_seconds;
  p.runtime_cpu_seconds = summary.runtime_cpu_seconds;
  p.unattributed_cpu_seconds = std::max(0.0, summary.cpu_seconds - p.stages_cpu_seconds - p.runtime_cpu_seconds);
  return p;
}

namespace {

constexpr const char* kRowFormat = "{:<14} {:<24} {:>6} {:>9} {:>9} {:>7} {:>11} {:>9}\n";

std::string NodeRow(const NodeSummary& n, const RunProfile& p, const RunSummary& s) {
  return fmt::format(kRowFormat, n.id, n.stage, n.calls, fmt::format("{:.2f}", n.busy_seconds),
                     fmt::format("{:.2f}", n.cpu_seconds), fmt::format("{:.1f}", p.Share(n.cpu_seconds, s)),
                     fmt::format("{:.2f}", n.queue_wait_seconds), fmt::format("{:.2f}", n.max_queue_wait_seconds));
}

std::string TotalRow(const std::string& what, double cpu_seconds, const RunProfile& p, const RunSummary& s) {
  return fmt::format("{:<39} {:>6} {:>9} {:>9} {:>7}\n", what, "", "", fmt::format("{:.2f}", cpu_seconds),
                     fmt::format("{:.1f}", p.Share(cpu_seconds, s)));
}

}  // namespace

std::string FormatRunProfile(const RunSummary& s) {
  const RunProfile p = ProfileOf(s);
  std::string out = fmt::format(
      "profile: {} source messages in {:.1f} s wall ({:.1f} s of it setup), process CPU {:.1f} s ({} threads available)\n",
      s.messages_done, s.wall_seconds, s.setup_seconds, s.cpu_seconds, std::thread::hardware_concurrency());
  out += fmt::format(kRowFormat, "node", "stage", "calls", "busy [s]", "CPU [s]", "CPU %", "queued [s]", "max [s]");
  for (const auto& n : s.nodes) out += NodeRow(n, p, s);
  out += TotalRow("stages", p.stages_cpu_seconds, p, s);
  out += TotalRow("runtime (gates, routing, copies, tokens)", p.runtime_cpu_seconds, p, s);
  out += TotalRow("rest (TBB scheduler, stage threads, setup)", p.unattributed_cpu_seconds, p, s);
  out += "CPU % is of the process's CPU time; busy is wall time in the stage's calls (summed over its copies);\n"
         "queued is the time keys waited, inputs complete, for their turn and a free copy of the stage.\n";
  return out;
}

}  // namespace combmap

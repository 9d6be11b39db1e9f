#include "combmap/resume.hpp"

#include <fmt/format.h>

#include <csignal>
#include <cstdlib>
#include <map>
#include <set>

namespace combmap {

namespace {

std::string Text(const YAML::Node& n) {
  if (!n) return "(absent)";
  YAML::Emitter e;
  e << YAML::Flow << n;
  return e.c_str();
}

void Compare(const std::string& key, const YAML::Node& a, const YAML::Node& b, bool changes_results,
             std::vector<PipelineDifference>* out) {
  const std::string ta = Text(a), tb = Text(b);
  if (ta != tb) out->push_back({key, ta, tb, changes_results});
}

std::map<std::string, YAML::Node> NodesById(const YAML::Node& pipeline) {
  std::map<std::string, YAML::Node> by_id;
  if (!pipeline["nodes"] || !pipeline["nodes"].IsSequence()) return by_id;
  for (const YAML::Node& n : pipeline["nodes"]) {
    if (n.IsMap() && n["id"] && n["id"].IsScalar()) by_id[n["id"].Scalar()] = n;
  }
  return by_id;
}

// Every key of either map, compared one by one under `prefix`.
void CompareMaps(const std::string& prefix, const YAML::Node& a, const YAML::Node& b, std::vector<PipelineDifference>* out) {
  std::set<std::string> keys;
  for (const YAML::Node& m : {a, b}) {
    if (!m || !m.IsMap()) continue;
    for (const auto& kv : m)
      if (kv.first.IsScalar()) keys.insert(kv.first.Scalar());
  }
  auto at = [](const YAML::Node& m, const std::string& k) { return m && m.IsMap() ? m[k] : YAML::Node(); };
  for (const auto& k : keys) Compare(prefix + k, at(a, k), at(b, k), true, out);
}

}  // namespace

std::vector<PipelineDifference> ComparePipelines(const YAML::Node& saved, const YAML::Node& now) {
  std::vector<PipelineDifference> out;
  // How fast and how parallel it runs: the runtime keeps results independent of these.
  for (const char* key : {"description", "plugin_path", "max_in_flight", "max_failed_tiles", "opencv_threads"})
    Compare(key, saved[key], now[key], false, &out);
  const auto a = NodesById(saved), b = NodesById(now);
  std::set<std::string> ids;
  for (const auto& [id, n] : a) ids.insert(id);
  for (const auto& [id, n] : b) ids.insert(id);
  for (const auto& id : ids) {
    const auto ia = a.find(id), ib = b.find(id);
    if (ia == a.end() || ib == b.end()) {
      out.push_back({"nodes." + id, ia == a.end() ? "(absent)" : "a node", ib == b.end() ? "(absent)" : "a node", true});
      continue;
    }
    Compare(id + ".stage", ia->second["stage"], ib->second["stage"], true, &out);
    CompareMaps(id + ".inputs.", ia->second["inputs"], ib->second["inputs"], &out);
    CompareMaps(id + ".", ia->second["params"], ib->second["params"], &out);
    Compare(id + ".concurrency", ia->second["concurrency"], ib->second["concurrency"], false, &out);
  }
  return out;
}

void KillIfTestPoint(const std::string& point) {
  static const char* at = std::getenv("COMBMAP_TEST_KILL_AT");
  if (at && point == at) std::raise(SIGKILL);
}

void KillIfTestKey(std::int64_t scan_id, std::int64_t tile) {
  static const bool armed = std::getenv("COMBMAP_TEST_KILL_AT") != nullptr;
  if (armed) KillIfTestPoint(fmt::format("{}.{}", scan_id, tile));
}

}  // namespace combmap

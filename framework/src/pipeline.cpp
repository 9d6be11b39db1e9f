#include "combmap/pipeline.hpp"

#include "combmap/season_time.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <fstream>
#include <functional>
#include <map>
#include <regex>
#include <set>
#include <sstream>

#include "combmap/options_yaml.hpp"
#include "combmap/yaml_checks.hpp"
#include "combmap/registry.hpp"

namespace combmap {

namespace fs = std::filesystem;

const NodeSpec* PipelineSpec::FindNode(const std::string& id) const {
  for (const auto& n : nodes) if (n.id == id) return &n;
  return nullptr;
}
NodeSpec* PipelineSpec::FindNode(const std::string& id) {
  for (auto& n : nodes) if (n.id == id) return &n;
  return nullptr;
}
fs::path PipelineSpec::directory() const { return file.empty() ? fs::current_path() : file.parent_path(); }

namespace {

std::vector<std::string> NodeIds(const PipelineSpec& spec) {
  std::vector<std::string> ids;
  for (const auto& n : spec.nodes) ids.push_back(n.id);
  return ids;
}

struct Parser {
  std::string file;
  Diagnostics* d;

  SourceLocation At(const YAML::Node& n) const { return LocationOf(n, file); }

  // Reports keys of `map` that are not in `allowed`.
  void CheckKeys(const YAML::Node& map, const std::vector<std::string>& allowed, const std::string& context) {
    for (const auto& kv : map) {
      const auto key = kv.first.Scalar();
      if (std::find(allowed.begin(), allowed.end(), key) != allowed.end()) continue;
      const auto guess = ClosestMatch(key, allowed);
      std::string known;
      for (const auto& a : allowed) known += (known.empty() ? "" : ", ") + a;
      d->Error(At(kv.first), fmt::format("{}: unknown key '{}'", context, key),
               guess.empty() ? "known keys: " + known : "did you mean '" + guess + "'?");
    }
  }

  bool ReadInt(const YAML::Node& n, const std::string& what, int lo, int hi, int* out) {
    std::string e = detail::ReadYamlValue(n, out);
    if (e.empty() && (*out < lo || *out > hi)) e = fmt::format("{} is out of range", *out);
    if (!e.empty()) {
      d->Error(At(n), fmt::format("{}: {}", what, e), fmt::format("allowed: [{}, {}]", lo, hi));
      return false;
    }
    return true;
  }

  std::string ReadString(const YAML::Node& n, const std::string& what) {
    std::string s;
    if (auto e = detail::ReadYamlValue(n, &s); !e.empty()) d->Error(At(n), what + ": " + e);
    return s;
  }

  void ParseNode(const YAML::Node& n, PipelineSpec* spec, std::set<std::string>* ids) {
    if (!n.IsMap()) {
      d->Error(At(n), "each entry of 'nodes' must be a map with 'id' and 'stage'");
      return;
    }
    NodeSpec node;
    node.where = At(n);
    CheckKeys(n, {"id", "stage", "params", "inputs", "concurrency"},
              n["id"] && n["id"].IsScalar() ? "node '" + n["id"].Scalar() + "'" : "node");
    if (!n["id"]) {
      d->Error(At(n), "node without 'id'", "every node needs a unique id");
    } else {
      node.id = ReadString(n["id"], "node id");
      static const std::regex kId("[A-Za-z_][A-Za-z0-9_]*");
      if (!node.id.empty() && !std::regex_match(node.id, kId)) {
        d->Error(At(n["id"]), fmt::format("node id '{}' is not a valid name", node.id),
                 "letters, digits and '_', not starting with a digit");
      } else if (!node.id.empty() && !ids->insert(node.id).second) {
        d->Error(At(n["id"]), fmt::format("duplicate node id '{}'", node.id), "node ids must be unique");
      }
    }
    const std::string ctx = "node '" + node.id + "'";
    if (!n["stage"]) {
      d->Error(At(n), ctx + ": no 'stage'", "see `combmap inspect` for the stages");
    } else {
      node.stage = ReadString(n["stage"], ctx + ": stage");
      node.stage_where = At(n["stage"]);
    }
    if (n["params"]) node.params.push_back({n["params"], file});
    if (const auto c = n["concurrency"]) {
      node.concurrency_where = At(c);
      ReadInt(c, ctx + ": concurrency", 1, 256, &node.concurrency);
    }
    if (const auto in = n["inputs"]) {
      if (!in.IsMap()) {
        d->Error(At(in), ctx + ": 'inputs' must be a map of port: node/port");
      } else {
        for (const auto& kv : in) {
          const auto port = kv.first.Scalar();
          const auto ref = ReadString(kv.second, fmt::format("{}: input '{}'", ctx, port));
          const auto slash = ref.find('/');
          if (slash == std::string::npos || slash == 0 || slash + 1 == ref.size()) {
            d->Error(At(kv.second), fmt::format("{}: input '{}' = '{}' is not of the form node/port", ctx, port, ref),
                     "e.g. 'gantry/tile'");
            continue;
          }
          node.inputs[port] = PortRef{ref.substr(0, slash), ref.substr(slash + 1), At(kv.second)};
          node.input_locations[port] = At(kv.first);
        }
      }
    }
    spec->nodes.push_back(std::move(node));
  }

  void ParseVariants(const YAML::Node& v, PipelineSpec* spec) {
    if (!v.IsMap()) {
      d->Error(At(v), "'variants' must be a map: node id -> {variant name -> {stage, params}}");
      return;
    }
    for (const auto& by_node : v) {
      const auto node_id = by_node.first.Scalar();
      if (!by_node.second.IsMap()) {
        d->Error(At(by_node.second), fmt::format("variants of node '{}' must be a map of name -> {{stage, params}}", node_id));
        continue;
      }
      for (const auto& kv : by_node.second) {
        VariantSpec var;
        var.node_id = node_id;
        var.name = kv.first.Scalar();
        var.where = At(kv.first);
        const auto ctx = fmt::format("variant '{}' of node '{}'", var.name, node_id);
        if (!kv.second.IsMap()) {
          d->Error(At(kv.second), ctx + " must be a map with 'stage' and 'params'");
          continue;
        }
        CheckKeys(kv.second, {"stage", "params", "concurrency"}, ctx);
        if (kv.second["stage"]) var.stage = ReadString(kv.second["stage"], ctx + ": stage");
        if (kv.second["params"]) var.params = kv.second["params"];
        if (kv.second["concurrency"]) ReadInt(kv.second["concurrency"], ctx + ": concurrency", 1, 256, &var.concurrency);
        spec->variants.push_back(std::move(var));
      }
    }
  }

  void ReadSeasonEpoch(const YAML::Node& e, PipelineSpec* spec) {
    try {
      if (!e.IsScalar()) throw std::invalid_argument("must be an ISO-8601 time, e.g. 2026-05-01T00:00:00Z");
      spec->season_epoch_unix_s = ParseSeasonEpoch(e.Scalar());
      spec->season_epoch = FormatIsoUtc(spec->season_epoch_unix_s);
    } catch (const std::invalid_argument& x) {
      d->Error(At(e), std::string("season_epoch: ") + x.what());
    }
  }

  PipelineSpec Parse(const YAML::Node& root, const fs::path& path) {
    PipelineSpec spec;
    spec.file = path;
    if (!root.IsMap()) {
      d->Error(At(root), "a pipeline is a YAML map with 'version' and 'nodes'");
      return spec;
    }
    CheckKeys(root, {"version", "description", "plugin_path", "max_in_flight", "max_failed_tiles", "opencv_threads", "season_epoch",
                     "nodes", "variants"},
              "pipeline");
    if (!root["version"]) {
      d->Error(At(root), "pipeline: no 'version'", fmt::format("add 'version: {}'", kPipelineVersion));
    } else if (ReadInt(root["version"], "version", 1, 1000, &spec.version) && spec.version != kPipelineVersion) {
      d->Error(At(root["version"]), fmt::format("pipeline version {} is not supported", spec.version),
               fmt::format("this combmap reads version {}", kPipelineVersion));
    }
    if (const auto pp = root["plugin_path"]) {
      std::vector<std::string> dirs;
      if (pp.IsScalar()) dirs.push_back(pp.Scalar());
      else if (auto e = detail::ReadYamlValue(pp, &dirs); !e.empty()) d->Error(At(pp), "plugin_path: " + e);
      for (const auto& dir : dirs) {
        fs::path p(dir);
        spec.plugin_path.push_back(p.is_absolute() ? p : spec.directory() / p);
      }
    }
    if (const auto m = root["max_in_flight"]) ReadInt(m, "max_in_flight", 1, 100000, &spec.max_in_flight);
    if (const auto e = root["season_epoch"]) ReadSeasonEpoch(e, &spec);
    if (const auto m = root["max_failed_tiles"]) ReadInt(m, "max_failed_tiles", 0, 1000000000, &spec.max_failed_tiles);
    if (const auto t = root["opencv_threads"]) ReadInt(t, "opencv_threads", 0, 1024, &spec.opencv_threads);
    std::set<std::string> ids;
    if (!root["nodes"]) {
      d->Error(At(root), "pipeline: no 'nodes'");
    } else if (!root["nodes"].IsSequence()) {
      d->Error(At(root["nodes"]), "'nodes' must be a list");
    } else {
      for (const auto& n : root["nodes"]) ParseNode(n, &spec, &ids);
    }
    if (const auto v = root["variants"]) ParseVariants(v, &spec);
    return spec;
  }
};

YAML::Node LoadYaml(const std::string& text, const std::string& label, Diagnostics* d, bool* ok) {
  try {
    *ok = true;
    YAML::Node root = YAML::Load(text);
    CheckDuplicateKeys(root, label, d);
    return root;
  } catch (const YAML::Exception& e) {
    *ok = false;
    d->Error({label, e.mark.line + 1, e.mark.column + 1}, "YAML syntax: " + e.msg);
    return {};
  }
}

}  // namespace

PipelineSpec ParsePipelineText(const std::string& yaml, const std::string& file_label, Diagnostics* diagnostics) {
  bool ok = false;
  auto root = LoadYaml(yaml, file_label, diagnostics, &ok);
  if (!ok) return {};
  Parser p{file_label, diagnostics};
  return p.Parse(root, file_label.empty() ? fs::path() : fs::absolute(file_label));
}

PipelineSpec ParsePipelineFile(const fs::path& file, Diagnostics* diagnostics) {
  std::ifstream in(file);
  if (!in) {
    diagnostics->Error({file.string(), 0, 0}, "cannot read pipeline file (does it exist?)");
    return {};
  }
  std::stringstream ss;
  ss << in.rdbuf();
  bool ok = false;
  auto root = LoadYaml(ss.str(), file.string(), diagnostics, &ok);
  if (!ok) return {};
  Parser p{file.string(), diagnostics};
  return p.Parse(root, fs::absolute(file));
}

void ApplyOverride(PipelineSpec* spec, const std::string& assignment, Diagnostics* diagnostics) {
  const std::string label = "--set " + assignment;
  const auto eq = assignment.find('=');
  const auto dot = assignment.find('.');
  if (eq == std::string::npos || dot == std::string::npos || dot > eq || dot == 0 || dot + 1 == eq) {
    diagnostics->Error({label, 0, 0}, "an override is node.param=value", "e.g. --set detect.min_distance_mm=2.5");
    return;
  }
  const auto node_id = assignment.substr(0, dot);
  const auto param = assignment.substr(dot + 1, eq - dot - 1);
  const auto value_text = assignment.substr(eq + 1);
  NodeSpec* node = spec->FindNode(node_id);
  if (!node) {
    const auto guess = ClosestMatch(node_id, NodeIds(*spec));
    diagnostics->Error({label, 0, 0}, fmt::format("no node '{}' in the pipeline", node_id),
                       guess.empty() ? "" : "did you mean '" + guess + "'?");
    return;
  }
  YAML::Node value;
  try {
    value = YAML::Load(value_text);
  } catch (const YAML::Exception& e) {
    diagnostics->Error({label, 0, 0}, "value is not valid YAML: " + e.msg);
    return;
  }
  YAML::Node params(YAML::NodeType::Map);
  params[param] = value;
  node->params.push_back({params, label});
}

std::vector<std::string> VariantNames(const PipelineSpec& spec) {
  std::vector<std::string> names;
  for (const auto& v : spec.variants) {
    if (std::find(names.begin(), names.end(), v.name) == names.end()) names.push_back(v.name);
  }
  return names;
}

void ApplyVariant(PipelineSpec* spec, const std::string& variant, Diagnostics* diagnostics) {
  bool found = false;
  for (const auto& v : spec->variants) {
    if (v.name != variant) continue;
    found = true;
    NodeSpec* node = spec->FindNode(v.node_id);
    if (!node) {
      diagnostics->Error(v.where, fmt::format("variant '{}' is for node '{}', which the pipeline does not have",
                                              v.name, v.node_id));
      continue;
    }
    if (node->written_stage.empty()) node->written_stage = node->stage;
    if (!v.stage.empty()) node->stage = v.stage;
    node->stage_where = v.where;
    node->params.clear();
    if (v.params) node->params.push_back({v.params, spec->file.string()});
    if (v.concurrency > 0) node->concurrency = v.concurrency;
    node->variant = v.name;
  }
  if (!found) {
    const auto names = VariantNames(*spec);
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
    diagnostics->Error({spec->file.string(), 0, 0}, fmt::format("the pipeline has no variant '{}'", variant),
                       names.empty() ? "it defines no variants" : "variants: " + list);
  }
}

namespace {

using ContractsByNode = std::map<std::string, const StageContract*>;

std::string DidYouMean(const std::string& guess) { return guess.empty() ? "" : "did you mean '" + guess + "'?"; }

// Every node's stage exists, its params fit the stage, and its concurrency is allowed. Returns
// the contracts of the nodes whose stage exists.
ContractsByNode CheckStages(const PipelineSpec& spec, const PluginRegistry& registry, Diagnostics* d) {
  ContractsByNode contracts;
  const auto stage_names = registry.StageNames();
  for (const auto& node : spec.nodes) {
    if (node.stage.empty()) continue;
    const auto* factory = registry.Find(node.stage);
    if (!factory) {
      const auto guess = ClosestMatch(node.stage, stage_names);
      d->Error(node.stage_where, fmt::format("node '{}': unknown stage '{}'", node.id, node.stage),
               (guess.empty() ? std::string() : DidYouMean(guess) + " ") +
                   "no plugin in the search path provides it (searched: " + registry.SearchPathText() +
                   "); add a plugin directory with COMBMAP_PLUGIN_PATH or the pipeline's plugin_path");
      continue;
    }
    const auto& contract = registry.ContractOf(node.stage);
    contracts[node.id] = &contract;
    factory->check_params(node.params, "node '" + node.id + "'", d);
    if (contract.info.scan_ordered && node.concurrency > 1) {
      d->Error(node.concurrency_where,
               fmt::format("node '{}': stage '{}' keeps state across scans and runs one message at a time; "
                           "concurrency {} is not possible",
                           node.id, node.stage, node.concurrency),
               "remove 'concurrency' or set it to 1");
    }
  }
  return contracts;
}

// Every variant names a node of the pipeline, a known stage, and params that fit that stage.
void CheckVariants(const PipelineSpec& spec, const PluginRegistry& registry, Diagnostics* d) {
  const auto stage_names = registry.StageNames();
  for (const auto& v : spec.variants) {
    if (!spec.FindNode(v.node_id)) {
      d->Error(v.where, fmt::format("variant '{}' is for node '{}', which the pipeline does not have", v.name, v.node_id));
    }
    if (!v.stage.empty() && !registry.Find(v.stage)) {
      d->Error(v.where, fmt::format("variant '{}' of node '{}': unknown stage '{}'", v.name, v.node_id, v.stage),
               DidYouMean(ClosestMatch(v.stage, stage_names)));
      continue;
    }
    if (v.stage.empty() && !v.params) continue;
    const auto* base = spec.FindNode(v.node_id);
    // A variant without a stage of its own applies to the stage as written, even when the
    // variant in use replaced it.
    const std::string stage =
        !v.stage.empty() ? v.stage : (base ? (base->written_stage.empty() ? base->stage : base->written_stage) : "");
    if (const auto* f = registry.Find(stage)) {
      std::vector<ParamSource> params;
      if (v.params) params.push_back({v.params, spec.file.string()});
      f->check_params(params, fmt::format("variant '{}' of node '{}'", v.name, v.node_id), d);
    }
  }
}

std::vector<std::string> PortNames(const std::vector<PortSpec>& ports) {
  std::vector<std::string> names;
  for (const auto& p : ports) names.push_back(p.name);
  return names;
}

// "its inputs: a, b" or "did you mean 'a'?" for a port name that is not there.
std::string PortHint(const std::string& name, const std::vector<PortSpec>& ports, const char* what) {
  const auto names = PortNames(ports);
  const auto guess = ClosestMatch(name, names);
  if (!guess.empty()) return DidYouMean(guess);
  if (names.empty()) return fmt::format("it has no {}", what);
  return fmt::format("its {}: {}", what, fmt::join(names, ", "));
}

// One input of `node`: the port exists, the producer and its output port exist, the types agree.
void CheckInput(const PipelineSpec& spec, const ContractsByNode& contracts, const NodeSpec& node,
                const StageContract& contract, const std::string& port, const PortRef& ref, Diagnostics* d) {
  const auto* in = contract.FindInput(port);
  if (!in) {
    const std::string hint = contract.info.inputs.empty() ? "it takes no inputs" : PortHint(port, contract.info.inputs, "inputs");
    d->Error(node.input_locations.at(port),
             fmt::format("node '{}': stage '{}' has no input port '{}'", node.id, node.stage, port), hint);
    return;
  }
  const NodeSpec* producer = spec.FindNode(ref.node);
  if (!producer) {
    d->Error(ref.where, fmt::format("node '{}': input '{}' names node '{}', which does not exist", node.id, port, ref.node),
             DidYouMean(ClosestMatch(ref.node, NodeIds(spec))));
    return;
  }
  const auto pit = contracts.find(ref.node);
  if (pit == contracts.end()) return;  // its unknown stage is reported already
  const auto* out = pit->second->FindOutput(ref.port);
  if (!out) {
    d->Error(ref.where,
             fmt::format("node '{}': input '{}' names port '{}' of node '{}', but stage '{}' has no such output", node.id,
                         port, ref.port, ref.node, producer->stage),
             PortHint(ref.port, pit->second->info.outputs, "outputs"));
    return;
  }
  if (out->type_name != in->type_name) {
    d->Error(ref.where,
             fmt::format("node '{}': input '{}' takes {}, but {}/{} produces {}", node.id, port, in->type_name, ref.node,
                         ref.port, out->type_name),
             "connect a port of type " + in->type_name);
  }
}

// Every node's inputs are connected to outputs of the right type, every required input has a
// producer, and the pipeline has exactly one source.
void CheckConnections(const PipelineSpec& spec, const ContractsByNode& contracts, Diagnostics* d) {
  int sources = 0;
  for (const auto& node : spec.nodes) {
    auto it = contracts.find(node.id);
    if (it == contracts.end()) continue;
    const auto& c = *it->second;
    if (c.kind == StageKind::kSource) ++sources;
    for (const auto& [port, ref] : node.inputs) CheckInput(spec, contracts, node, c, port, ref, d);
    for (const auto& p : c.info.inputs) {
      if (!p.optional && !node.inputs.count(p.name)) {
        d->Error(node.where, fmt::format("node '{}': input '{}' ({}) has no producer", node.id, p.name, p.type_name),
                 fmt::format("add 'inputs: {{{}: <node>/<port>}}'", p.name));
      }
    }
  }
  const std::string file = spec.file.string();
  if (sources == 0 && d->empty()) {
    d->Error({file, 0, 0}, "the pipeline has no source stage", "add a gantry.* node");
  } else if (sources > 1) {
    d->Error({file, 0, 0}, fmt::format("the pipeline has {} source stages; it takes exactly one", sources));
  }
}

// Cycles: depth-first search over consumer -> producer edges; each cycle is reported once, at
// the input that closes it.
class CycleCheck {
 public:
  CycleCheck(const PipelineSpec& spec, Diagnostics* d) : spec_(spec), d_(d) {}
  void Run() {
    for (const auto& n : spec_.nodes) {
      if (state_[n.id] == kNew) Visit(n);
    }
  }

 private:
  enum State { kNew = 0, kOnStack, kDone };
  // True when a cycle was found below `n` (the search stops there).
  bool Visit(const NodeSpec& n) {
    state_[n.id] = kOnStack;
    stack_.push_back(n.id);
    bool found = false;
    for (const auto& [port, ref] : n.inputs) {
      const NodeSpec* p = spec_.FindNode(ref.node);
      if (!p) continue;
      if (state_[p->id] == kOnStack) {
        Report(n, *p, ref);
        found = true;
      } else if (state_[p->id] == kNew) {
        found = Visit(*p);
      }
      if (found) break;
    }
    stack_.pop_back();
    state_[n.id] = kDone;
    return found;
  }
  void Report(const NodeSpec& n, const NodeSpec& p, const PortRef& ref) {
    std::string cycle = p.id;
    for (auto it = std::find(stack_.begin(), stack_.end(), p.id) + 1; it != stack_.end(); ++it) cycle += " <- " + *it;
    d_->Error(ref.where, fmt::format("node '{}': inputs form a cycle: {} <- {}", n.id, cycle, p.id),
              "a pipeline is a directed acyclic graph");
  }

  const PipelineSpec& spec_;
  Diagnostics* d_;
  std::map<std::string, State> state_;
  std::vector<std::string> stack_;
};

}  // namespace

void ValidatePipeline(const PipelineSpec& spec, const PluginRegistry& registry, Diagnostics* d) {
  const ContractsByNode contracts = CheckStages(spec, registry, d);
  CheckVariants(spec, registry, d);
  CheckConnections(spec, contracts, d);
  CycleCheck(spec, d).Run();
}

std::vector<std::string> TopologicalOrder(const PipelineSpec& spec) {
  std::vector<std::string> order;
  std::set<std::string> done;
  while (order.size() < spec.nodes.size()) {
    bool progressed = false;
    for (const auto& n : spec.nodes) {
      if (done.count(n.id)) continue;
      bool ready = true;
      for (const auto& [port, ref] : n.inputs) ready = ready && done.count(ref.node);
      if (ready) {
        order.push_back(n.id);
        done.insert(n.id);
        progressed = true;
      }
    }
    if (!progressed) throw std::logic_error("TopologicalOrder: the pipeline has a cycle");
  }
  return order;
}

YAML::Node EffectivePipeline(const PipelineSpec& spec, const PluginRegistry& registry) {
  YAML::Node root;
  root["version"] = spec.version;
  std::string description = "effective configuration of " + spec.file.string();
  for (const auto& n : spec.nodes) if (!n.variant.empty()) description += "; node " + n.id + " runs variant " + n.variant;
  root["description"] = description;
  for (const auto& p : spec.plugin_path) root["plugin_path"].push_back(p.string());
  root["max_in_flight"] = spec.max_in_flight;
  root["season_epoch"] = spec.season_epoch;
  root["max_failed_tiles"] = spec.max_failed_tiles;
  root["opencv_threads"] = spec.opencv_threads;
  for (const auto& n : spec.nodes) {
    YAML::Node node;
    node["id"] = n.id;
    node["stage"] = n.stage;
    node["params"] = registry.Get(n.stage).effective_params(n.params);
    for (const auto& [port, ref] : n.inputs) node["inputs"][port] = ref.node + "/" + ref.port;
    node["concurrency"] = n.concurrency;
    root["nodes"].push_back(node);
  }
  return root;
}

}  // namespace combmap

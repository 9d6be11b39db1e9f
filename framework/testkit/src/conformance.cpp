#include "combmap/testing/conformance.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>

#include <opencv2/core.hpp>

#include "combmap/plugin.hpp"
#include "combmap/port_types.hpp"
#include "test_search_path.hpp"

namespace combmap::testing {

namespace {

std::string Hash(const cv::Mat& m) {
  if (m.empty()) return "empty";
  cv::Mat c = m.isContinuous() ? m : m.clone();
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a over the pixels
  const auto* p = c.data;
  for (std::size_t i = 0; i < c.total() * c.elemSize(); ++i) h = (h ^ p[i]) * 1099511628211ull;
  return fmt::format("{}x{}x{}:{:016x}", c.cols, c.rows, c.type(), h);
}

bool IsBlank(const std::string& s) { return s.find_first_not_of(" \t\r") == std::string::npos; }

// The paste-ready YAML a stage's header opens with: in the leading comment of a header in `dir`,
// the indented lines around `stage: <name>`, without the comment marks and the common indent.
std::optional<std::string> HeaderExample(const std::filesystem::path& dir, const std::string& stage,
                                         std::filesystem::path* header) {
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    if (entry.path().extension() != ".hpp") continue;
    std::ifstream in(entry.path());
    std::vector<std::string> comment;
    for (std::string line; std::getline(in, line);) {
      if (line.rfind("#pragma", 0) == 0) continue;
      if (line.rfind("//", 0) != 0) break;
      comment.push_back(line.substr(2));
    }
    const auto indented = [&](std::size_t i) { return comment[i].rfind("  ", 0) == 0 && !IsBlank(comment[i]); };
    for (std::size_t i = 0; i < comment.size(); ++i) {
      const auto at = comment[i].find("stage: " + stage);
      if (at == std::string::npos || !indented(i)) continue;
      const auto rest = comment[i].substr(at + 7 + stage.size());
      const auto next = rest.find_first_not_of(" \t");
      if (next != std::string::npos && rest[next] != '#') continue;  // a stage whose name starts with this one
      std::size_t first = i, last = i;
      while (first > 0 && indented(first - 1)) --first;
      while (last + 1 < comment.size() && indented(last + 1)) ++last;
      std::size_t indent = std::string::npos;
      for (std::size_t k = first; k <= last; ++k) indent = std::min(indent, comment[k].find_first_not_of(' '));
      std::string yaml;
      for (std::size_t k = first; k <= last; ++k) yaml += comment[k].substr(indent) + "\n";
      *header = entry.path();
      return yaml;
    }
  }
  return std::nullopt;
}

// The same YAML content, whatever the style (flow or block) and comments.
bool SameYaml(const YAML::Node& a, const YAML::Node& b) {
  if (a.Type() != b.Type()) return false;
  switch (a.Type()) {
    case YAML::NodeType::Scalar: return a.Scalar() == b.Scalar();
    case YAML::NodeType::Sequence:
      if (a.size() != b.size()) return false;
      for (std::size_t i = 0; i < a.size(); ++i)
        if (!SameYaml(a[i], b[i])) return false;
      return true;
    case YAML::NodeType::Map:
      if (a.size() != b.size()) return false;
      for (const auto& kv : a) {
        const YAML::Node other = b[kv.first.Scalar()];
        if (!other || !SameYaml(kv.second, other)) return false;
      }
      return true;
    default: return true;
  }
}

YAML::Node FirstNode(const YAML::Node& example) { return example.IsSequence() && example.size() > 0 ? example[0] : example; }

std::string DetectionText(const Detection& d) {
  return fmt::format("({:.4f},{:.4f},{:.4f},{},{:.5f})", d.centre_px.x(), d.centre_px.y(), d.radius_px,
                     static_cast<int>(d.detection_class), d.score);
}

}  // namespace

std::string Fingerprint(const Packet& p) {
  if (const auto* t = p.Get<Tile>()) {
    return fmt::format("Tile[{} {} {:.6f} {} {} {} {:.4f},{:.4f} {} {}]", t->scan_id, t->side, t->time_days, t->tile_index,
                       t->grid_row, t->grid_col, t->camera_position_mm.x(), t->camera_position_mm.y(), t->scale_mm_per_px,
                       Hash(t->image));
  }
  if (const auto* d = p.Get<Detections>()) {
    std::string s = fmt::format("Detections[{} n={}", d->key.ToString(), d->cells.size());
    for (const auto& c : d->cells) s += DetectionText(c);
    return s + "]";
  }
  if (const auto* d = p.Get<CellDescriptors>()) {
    std::string s = fmt::format("CellDescriptors[{} n={}", d->key.ToString(), d->descriptors.size());
    for (const auto& descriptor : d->descriptors)
      for (float v : descriptor) s += fmt::format(",{:.5f}", v);
    return s + "]";
  }
  if (const auto* c = p.Get<CellClasses>()) {
    std::string s = fmt::format("CellClasses[{} n={}", c->key.ToString(), c->probabilities.size());
    for (const auto& probabilities : c->probabilities)
      for (float v : probabilities) s += fmt::format(",{:.5f}", v);
    return s + "]";
  }
  if (const auto* c = p.Get<Correspondences>()) {
    std::string s = fmt::format("Correspondences[{:.5f},{:.5f} {:.6f} {}", c->translation_mm.x(), c->translation_mm.y(),
                                c->criterion_value, c->rejected);
    for (const auto& pr : c->pairs) s += fmt::format(" {}-{}", pr.moving_index, pr.fixed_id);
    return s + "]";
  }
  if (const auto* m = p.Get<CombMap>()) {
    std::string s = fmt::format("CombMap[{} cells", m->cells.size());
    for (const auto& c : m->cells) s += fmt::format(" {}:{:.4f},{:.4f}", c.id, c.position_mm.x(), c.position_mm.y());
    return s + "]";
  }
  if (const auto* b = p.Get<ScanBoundary>()) return fmt::format("ScanBoundary[{} {}]", b->scan_id, b->tiles_emitted);
  return fmt::format("<{}>", p.type_name());
}

namespace {

std::string FingerprintAll(const std::vector<Emitted>& items) {
  std::string s;
  for (const auto& e : items) {
    s += e.key.ToString() + (e.boundary ? " end-of-scan" : "") + ":";
    for (const auto& [port, packets] : e.by_port) {
      s += " " + port + "=";
      for (const auto& p : packets) s += Fingerprint(p) + ";";
    }
    s += "\n";
  }
  return s;
}

std::vector<Emitted> RunOnce(const ConformanceSpec& spec, std::uint64_t seed) {
  StageRunner runner(spec.stage, spec.params_yaml, spec.extra_plugin_dirs);
  std::vector<Emitted> items;
  if (runner.contract().kind == StageKind::kSource) {
    items = runner.Drain(spec.max_source_items);
  } else if (spec.make_inputs) {
    const auto inputs = spec.make_inputs(seed);
    for (std::size_t i = 0; i < inputs.size(); ++i) items.push_back(runner.Process({0, static_cast<std::int32_t>(i)}, inputs[i]));
    items.push_back(runner.EndOfScan({0, 0, 0, static_cast<int>(inputs.size()), 0}));
    items.push_back(runner.EndOfStream());
  }
  runner.Close();
  return items;
}

}  // namespace

namespace {

// The one YAML example of a stage: Info().yaml_example is what `combmap inspect` prints, the
// header's leading comment is what a reader of the source sees first; they must be the same
// node, name the stage, connect only ports it has (every required one), and its params must
// pass the stage's own checks.
template <class Fail>
void CheckYamlExample(const StageContract& c, const ConformanceSpec& spec, const Fail& fail) {
  YAML::Node node;
  try {
    node = FirstNode(YAML::Load(c.info.yaml_example));
  } catch (const YAML::Exception& e) {
    fail(std::string("its YAML example is not valid YAML: ") + e.what());
    return;
  }
  if (!node.IsMap() || !node["stage"] || node["stage"].Scalar() != c.info.name) {
    fail("its YAML example does not name 'stage: " + c.info.name + "'");
    return;
  }
  const YAML::Node inputs = node["inputs"];
  if (inputs && inputs.IsMap()) {
    for (const auto& kv : inputs)
      if (!c.FindInput(kv.first.Scalar())) fail("its YAML example connects '" + kv.first.Scalar() + "', not one of its input ports");
  }
  for (const auto& port : c.info.inputs)
    if (!port.optional && !(inputs && inputs.IsMap() && inputs[port.name]))
      fail("its YAML example leaves the required input '" + port.name + "' unconnected");
  Diagnostics d;
  const PluginRegistry registry(TestSearchPath(spec.extra_plugin_dirs));
  registry.Get(c.info.name).check_params({{node["params"], "<yaml_example>"}}, "its YAML example", &d);
  if (!d.empty()) fail("the params of its YAML example are rejected: " + d.ToString());

  std::filesystem::path header;
  const auto from_header = HeaderExample(std::filesystem::current_path(), c.info.name, &header);
  if (!from_header) {
    fail("no header in " + std::filesystem::current_path().string() + " opens with its YAML example ('stage: " +
         c.info.name + "' in the leading comment)");
    return;
  }
  try {
    if (!SameYaml(FirstNode(YAML::Load(*from_header)), node))
      fail("the YAML example in " + header.filename().string() + " differs from Info().yaml_example:\n" + *from_header +
           "versus\n" + c.info.yaml_example);
  } catch (const YAML::Exception& e) {
    fail("the YAML example in " + header.filename().string() + " is not valid YAML: " + e.what());
  }
}

}  // namespace

std::vector<std::string> CheckConformance(const ConformanceSpec& spec) {
  std::vector<std::string> failures;
  auto fail = [&](std::string s) { failures.push_back(spec.stage + ": " + std::move(s)); };

  // The contract.
  std::unique_ptr<StageRunner> probe;
  try {
    probe = std::make_unique<StageRunner>(spec.stage, spec.params_yaml, spec.extra_plugin_dirs);
  } catch (const std::exception& e) {
    fail(std::string("cannot be built with the given params: ") + e.what());
    return failures;
  }
  const StageContract c = probe->contract();  // a copy: the probe goes before the last checks
  const auto dot = c.info.name.find('.');
  if (dot == std::string::npos || dot == 0) fail("its name is not of the form <plugin>.<what>");
  if (c.info.summary.empty()) fail("declares no summary");
  for (const auto& p : c.info.inputs) if (p.doc.empty()) fail("input '" + p.name + "' has no doc line");
  for (const auto& p : c.info.outputs) if (p.doc.empty()) fail("output '" + p.name + "' has no doc line");
  for (const auto& p : c.params) if (p.meta.doc().empty()) fail("parameter '" + p.name + "' has no doc line");
  if (c.kind == StageKind::kSource && !c.info.inputs.empty()) fail("is a source but declares inputs");
  CheckYamlExample(c, spec, fail);
  probe->Close();
  probe.reset();

  // Bad parameters are rejected by name.
  auto expect_rejected = [&](const std::string& params, const std::string& name) {
    try {
      StageRunner r(spec.stage, params, spec.extra_plugin_dirs);
      fail("accepted bad parameters '" + params + "'");
    } catch (const ValidationError& e) {
      if (std::string(e.what()).find(name) == std::string::npos) {
        fail("rejected '" + params + "' but the message does not name '" + name + "': " + e.what());
      }
    } catch (const std::exception& e) {
      fail("rejected '" + params + "' with the wrong kind of error: " + e.what());
    }
  };
  for (const auto& [params, name] : spec.bad_params) expect_rejected(params, name);
  expect_rejected("no_such_parameter_xyz: 1", "no_such_parameter_xyz");

  // Deterministic for a seed.
  try {
    const auto a = FingerprintAll(RunOnce(spec, 7));
    const auto b = FingerprintAll(RunOnce(spec, 7));
    if (a != b) fail("two runs with the same parameters and inputs differ");
    if (a.empty() && c.kind != StageKind::kSink) fail("emitted nothing in the determinism runs (give make_inputs)");
  } catch (const std::exception& e) {
    fail(std::string("threw during the determinism runs: ") + e.what());
  }

  // Survives empty input.
  if (c.kind != StageKind::kSource) {
    try {
      StageRunner r(spec.stage, spec.params_yaml, spec.extra_plugin_dirs);
      if (spec.make_empty_input) r.Process({0, 0}, spec.make_empty_input());
      r.EndOfScan({0, 0, 0, 0, 0});
      r.EndOfStream();
      r.Close();
    } catch (const std::exception& e) {
      fail(std::string("does not survive an empty stream: ") + e.what());
    }
  }
  return failures;
}

}  // namespace combmap::testing

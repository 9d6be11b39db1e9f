#include "combmap/testing/stage_runner.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <atomic>
#include <random>

namespace combmap::testing {

namespace fs = std::filesystem;

TempDir::TempDir() {
  static std::atomic<int> counter{0};
  path_ = fs::temp_directory_path() / fmt::format("combmap-test-{}-{}", ::getpid(), counter++);
  fs::remove_all(path_);
  fs::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

fs::path TestPluginDir(const std::string& name) { return fs::path(COMBMAP_TEST_PLUGIN_DIR) / name; }

StageRunner::StageRunner(const std::string& stage, const std::string& params_yaml,
                         std::vector<fs::path> extra_plugin_dirs, fs::path output_dir) {
  auto path = PluginRegistry::DefaultSearchPath();
  for (auto& d : extra_plugin_dirs) path.push_back(std::move(d));
  path.push_back(TestPluginDir("testing"));
  registry_ = std::make_unique<PluginRegistry>(std::move(path));
  contract_ = &registry_->ContractOf(stage);
  if (output_dir.empty()) {
    static std::atomic<int> counter{0};
    output_dir = fs::temp_directory_path() / fmt::format("combmap-runner-{}-{}", ::getpid(), counter++);
    own_output_dir_ = true;
  }
  output_dir_ = output_dir;
  fs::create_directories(output_dir_);
  StageContext ctx;
  ctx.node_id = "under_test";
  ctx.output_dir = output_dir_;
  ctx.pipeline_dir = fs::current_path();
  ctx.metrics = &metrics_;
  YAML::Node params = params_yaml.empty() ? YAML::Node() : YAML::Load(params_yaml);
  stage_ = registry_->Create(stage, {{params, "<test params>"}}, ctx);
}

StageRunner::~StageRunner() {
  if (!closed_) {
    try {
      Close();
    } catch (...) {
    }
  }
  stage_.reset();
  if (own_output_dir_) {
    std::error_code ec;
    fs::remove_all(output_dir_, ec);
  }
}

Emitted StageRunner::Collect(MessageKey key, Outputs& out) const {
  Emitted e;
  e.key = key;
  for (std::size_t i = 0; i < contract_->info.outputs.size(); ++i) {
    e.by_port[contract_->info.outputs[i].name] = std::move(out.by_port()[i]);
  }
  return e;
}

Emitted StageRunner::Process(MessageKey key, const std::map<std::string, std::vector<Packet>>& inputs) {
  auto* stage = dynamic_cast<Stage*>(stage_.get());
  if (!stage) throw std::logic_error(contract_->info.name + " is a source: use Drain()");
  std::vector<std::vector<Packet>> by_port(contract_->info.inputs.size());
  for (const auto& [port, packets] : inputs) {
    bool found = false;
    for (std::size_t i = 0; i < by_port.size(); ++i) {
      if (contract_->info.inputs[i].name == port) {
        by_port[i] = packets;
        found = true;
      }
    }
    if (!found) throw std::logic_error(fmt::format("{} has no input port '{}'", contract_->info.name, port));
  }
  Outputs out(contract_);
  stage->Process(Inputs(contract_, key, std::move(by_port)), out);
  return Collect(key, out);
}

Emitted StageRunner::Process(MessageKey key, const std::map<std::string, Packet>& inputs) {
  std::map<std::string, std::vector<Packet>> lists;
  for (const auto& [port, p] : inputs) lists[port] = {p};
  return Process(key, lists);
}

Emitted StageRunner::EndOfScan(const ScanBoundary& boundary) {
  auto* stage = dynamic_cast<Stage*>(stage_.get());
  if (!stage) throw std::logic_error(contract_->info.name + " is a source: use Drain()");
  Outputs out(contract_);
  stage->EndOfScan(boundary, out);
  return Collect({boundary.scan_id, MessageKey::kWholeScan}, out);
}

Emitted StageRunner::EndOfStream() {
  auto* stage = dynamic_cast<Stage*>(stage_.get());
  if (!stage) throw std::logic_error(contract_->info.name + " is a source: use Drain()");
  Outputs out(contract_);
  stage->EndOfStream(out);
  return Collect({std::numeric_limits<std::int64_t>::max(), MessageKey::kWholeScan}, out);
}

std::vector<Emitted> StageRunner::Drain(std::size_t max_items) {
  auto* source = dynamic_cast<Source*>(stage_.get());
  if (!source) throw std::logic_error(contract_->info.name + " is not a source: use Process()");
  std::vector<Emitted> items;
  SourceOutputs out(contract_);
  while (items.size() < max_items) {
    out.Reset();
    if (!source->Next(out)) break;
    Emitted e = Collect(out.boundary() ? MessageKey{out.boundary()->scan_id, MessageKey::kWholeScan} : out.key(), out);
    e.boundary = out.boundary();
    items.push_back(std::move(e));
  }
  return items;
}

void StageRunner::Close() {
  closed_ = true;
  stage_->Close();
}

}  // namespace combmap::testing

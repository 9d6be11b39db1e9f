#include "combmap/single_stage.hpp"

#include <fmt/format.h>

#include <limits>
#include <stdexcept>

namespace combmap {

SingleStage::SingleStage(const PluginRegistry& registry, const std::string& stage_name,
                         const std::vector<ParamSource>& params, const StageContext& context, const std::string& what)
    : context_(context) {
  if (!context_.metrics) context_.metrics = &own_metrics_;
  if (!registry.Find(stage_name)) {
    throw PluginError(PluginError::Kind::kNotFound,
                      fmt::format("{} (stage {}) is not built or not on the plugin path (searched: {}; add a directory "
                                  "with --plugin-path or COMBMAP_PLUGIN_PATH)",
                                  what, stage_name, registry.SearchPathText()));
  }
  Diagnostics d;
  registry.Get(stage_name).check_params(params, what, &d);
  d.ThrowIfAny("invalid parameters for " + what);
  contract_ = &registry.ContractOf(stage_name);
  stage_ = registry.Create(stage_name, params, context_);
}

SingleStage::~SingleStage() {
  if (closed_ || !stage_) return;
  try {
    stage_->Close();
  } catch (...) {  // a destructor must not throw; Close() reports the error to who asks
  }
}

Stage& SingleStage::Transform() {
  auto* stage = dynamic_cast<Stage*>(stage_.get());
  if (!stage) throw std::logic_error(contract_->info.name + " is a source: use Drain()");
  return *stage;
}

Emitted SingleStage::Collect(MessageKey key, Outputs& out) const {
  Emitted e;
  e.key = key;
  for (std::size_t i = 0; i < contract_->info.outputs.size(); ++i)
    e.by_port[contract_->info.outputs[i].name] = std::move(out.by_port()[i]);
  return e;
}

Emitted SingleStage::Process(MessageKey key, const std::map<std::string, std::vector<Packet>>& inputs) {
  Stage& stage = Transform();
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
  stage.Process(Inputs(contract_, key, std::move(by_port)), out);
  return Collect(key, out);
}

Emitted SingleStage::Process(MessageKey key, const std::map<std::string, Packet>& inputs) {
  std::map<std::string, std::vector<Packet>> lists;
  for (const auto& [port, p] : inputs) lists[port] = {p};
  return Process(key, lists);
}

Emitted SingleStage::EndOfScan(const ScanBoundary& boundary) {
  Stage& stage = Transform();
  Outputs out(contract_);
  stage.EndOfScan(boundary, out);
  return Collect({boundary.scan_id, MessageKey::kWholeScan}, out);
}

Emitted SingleStage::EndOfStream() {
  Stage& stage = Transform();
  Outputs out(contract_);
  stage.EndOfStream(out);
  return Collect({std::numeric_limits<std::int64_t>::max(), MessageKey::kWholeScan}, out);
}

std::vector<Emitted> SingleStage::Drain(std::size_t max_items) {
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

void SingleStage::Close() {
  closed_ = true;
  stage_->Close();
}

}  // namespace combmap

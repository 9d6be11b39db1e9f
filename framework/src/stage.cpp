#include "combmap/stage.hpp"

#include <iostream>
#include <stdexcept>

namespace combmap {

const char* ToString(StageKind kind) {
  switch (kind) {
    case StageKind::kSource: return "source";
    case StageKind::kTransform: return "transform";
    case StageKind::kSink: return "sink";
  }
  return "?";
}

const PortSpec* StageContract::FindInput(std::string_view name) const {
  for (const auto& p : info.inputs) if (p.name == name) return &p;
  return nullptr;
}
const PortSpec* StageContract::FindOutput(std::string_view name) const {
  for (const auto& p : info.outputs) if (p.name == name) return &p;
  return nullptr;
}

Inputs::Inputs(const StageContract* contract, MessageKey key, std::vector<std::vector<Packet>> by_port)
    : contract_(contract), key_(key), by_port_(std::move(by_port)) {}

const std::vector<Packet>& Inputs::PacketsOn(std::string_view port) const {
  const auto& ports = contract_->info.inputs;
  for (std::size_t i = 0; i < ports.size(); ++i) {
    if (ports[i].name == port) return by_port_[i];
  }
  throw std::logic_error("stage '" + contract_->info.name + "' has no input port '" + std::string(port) + "'");
}

Outputs::Outputs(const StageContract* contract) : contract_(contract), by_port_(contract->info.outputs.size()) {}

void Outputs::Add(std::string_view port, Packet packet) {
  const auto& ports = contract_->info.outputs;
  for (std::size_t i = 0; i < ports.size(); ++i) {
    if (ports[i].name == port) {
      by_port_[i].push_back(std::move(packet));
      return;
    }
  }
  throw std::logic_error("stage '" + contract_->info.name + "' has no output port '" + std::string(port) + "'");
}

std::size_t Outputs::count() const {
  std::size_t n = 0;
  for (const auto& v : by_port_) n += v.size();
  return n;
}

void Outputs::Clear() {
  for (auto& v : by_port_) v.clear();
}

StageBase::~StageBase() = default;
Stage::~Stage() = default;
Source::~Source() = default;

}  // namespace combmap

namespace combmap {

StageLog::StageLog(std::string who, Sink sink) : who_(std::move(who)), sink_(std::move(sink)) {}

void StageLog::Warn(const std::string& message) {
  ++warnings_;
  Write(who_.empty() ? "warning: " + message : "warning: " + who_ + ": " + message);
}

void StageLog::Note(const std::string& message) { Write(who_.empty() ? message : who_ + ": " + message); }

void StageLog::Write(const std::string& line) const {
  if (sink_) sink_(line);
  else std::cerr << line + "\n" << std::flush;
}

void StageContext::Warn(const std::string& message) const {
  if (log) log->Warn(message);
  else std::cerr << "warning: " + node_id + ": " + message + "\n" << std::flush;
}

void StageContext::Note(const std::string& message) const {
  if (log) log->Note(message);
  else std::cerr << node_id + ": " + message + "\n" << std::flush;
}

}  // namespace combmap

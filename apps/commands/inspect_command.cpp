// `combmap inspect [STAGE] [--json|--markdown]`: what gst-inspect does for GStreamer.

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <iostream>

#include "cli_common.hpp"
#include "combmap/plugin_info.hpp"

namespace combmap::cli {

namespace {

std::string PluginText(const PluginInfo& p) { return fmt::format("{} {} ({})", p.name, p.version, p.file.string()); }

nlohmann::json ContractJson(const StageContract& c, const PluginInfo& plugin) {
  nlohmann::json j{{"name", c.info.name},
                   {"summary", c.info.summary},
                   {"kind", ToString(c.kind)},
                   {"scan_ordered", c.info.scan_ordered},
                   {"plugin", plugin.file.string()},
                   {"plugin_name", plugin.name},
                   {"plugin_version", plugin.version},
                   {"plugin_abi_version", plugin.abi_version},
                   {"yaml_example", c.info.yaml_example}};
  j["inputs"] = nlohmann::json::array();
  j["outputs"] = nlohmann::json::array();
  j["params"] = nlohmann::json::array();
  for (const auto& p : c.info.inputs)
    j["inputs"].push_back({{"name", p.name}, {"type", p.type_name}, {"doc", p.doc}, {"optional", p.optional}});
  for (const auto& p : c.info.outputs) j["outputs"].push_back({{"name", p.name}, {"type", p.type_name}, {"doc", p.doc}});
  for (const auto& p : c.params) {
    nlohmann::json pj{{"name", p.name}, {"type", ToString(p.type)}, {"default", p.default_yaml}, {"doc", p.meta.doc()}};
    if (!p.meta.unit().empty()) pj["unit"] = p.meta.unit();
    if (p.meta.min()) pj["min"] = *p.meta.min();
    if (p.meta.max()) pj["max"] = *p.meta.max();
    if (p.meta.min_exclusive()) pj["min_exclusive"] = true;
    if (p.meta.max_exclusive()) pj["max_exclusive"] = true;
    if (!p.meta.allowed().empty()) pj["allowed"] = p.meta.allowed();
    j["params"].push_back(pj);
  }
  return j;
}

void PrintText(const StageContract& c, const PluginInfo& plugin) {
  std::cout << fmt::format("{} — {}\n  kind: {}{}\n  plugin: {}\n", c.info.name, c.info.summary, ToString(c.kind),
                           c.info.scan_ordered ? " (scan-ordered: sees messages in scan order, one at a time)" : "",
                           PluginText(plugin));
  auto ports = [](const char* title, const std::vector<PortSpec>& ps) {
    std::cout << "  " << title << ":" << (ps.empty() ? " none" : "") << "\n";
    for (const auto& p : ps)
      std::cout << fmt::format("    {:<16} {:<18} {}{}\n", p.name, p.type_name, p.doc, p.optional ? " (optional)" : "");
  };
  ports("inputs", c.info.inputs);
  ports("outputs", c.info.outputs);
  std::cout << "  parameters:" << (c.params.empty() ? " none" : "") << "\n";
  for (const auto& p : c.params) {
    std::cout << fmt::format("    {:<24} {:<8} default {}{}{}\n      {}\n", p.name, ToString(p.type), p.default_yaml,
                             p.meta.unit().empty() ? "" : " " + p.meta.unit(),
                             p.meta.RangeText().empty() ? "" : ", range " + p.meta.RangeText(), p.meta.doc());
  }
  if (!c.info.yaml_example.empty()) std::cout << "  example:\n" << c.info.yaml_example << "\n";
}

void PrintMarkdown(const StageContract& c) {
  std::cout << fmt::format("## `{}`\n\n{}\n\nKind: {}{}.\n\n", c.info.name, c.info.summary, ToString(c.kind),
                           c.info.scan_ordered ? ", scan-ordered" : "");
  auto ports = [](const char* title, const std::vector<PortSpec>& ps) {
    if (ps.empty()) return;
    std::cout << fmt::format("| {} | type | |\n|---|---|---|\n", title);
    for (const auto& p : ps) std::cout << fmt::format("| `{}` | {} | {}{} |\n", p.name, p.type_name, p.doc, p.optional ? " (optional)" : "");
    std::cout << "\n";
  };
  ports("input", c.info.inputs);
  ports("output", c.info.outputs);
  if (!c.params.empty()) {
    std::cout << "| parameter | type | default | unit | range | |\n|---|---|---|---|---|---|\n";
    for (const auto& p : c.params)
      std::cout << fmt::format("| `{}` | {} | `{}` | {} | {} | {} |\n", p.name, ToString(p.type), p.default_yaml, p.meta.unit(),
                               p.meta.RangeText(), p.meta.doc());
    std::cout << "\n";
  }
  if (!c.info.yaml_example.empty()) std::cout << "```yaml\n" << c.info.yaml_example << "\n```\n\n";
}

struct InspectArgs {
  std::string stage;
  bool json = false;
  bool markdown = false;
  std::vector<std::string> plugin_path;
};

}  // namespace

void AddInspectCommand(CLI::App& app, Command* run) {
  auto args = std::make_shared<InspectArgs>();
  auto* cmd = app.add_subcommand("inspect", "list stages, or show one stage's ports, parameters, defaults and ranges");
  cmd->add_option("stage", args->stage, "stage name (e.g. gantry.sim)");
  cmd->add_flag("--json", args->json, "machine-readable output");
  cmd->add_flag("--markdown", args->markdown, "the stage reference as Markdown (docs/stages.md)");
  AddPluginPathOption(cmd, &args->plugin_path);
  cmd->callback([run, args] {
    *run = [args] {
      PluginRegistry registry(SearchPath(args->plugin_path));
      std::vector<std::string> names = args->stage.empty() ? registry.StageNames() : std::vector<std::string>{args->stage};
      if (!args->stage.empty()) registry.Get(args->stage);  // a clear error for an unknown stage
      if (args->json) {
        nlohmann::json j = nlohmann::json::array();
        for (const auto& n : names) j.push_back(ContractJson(registry.ContractOf(n), PluginOf(registry, n)));
        std::cout << j.dump(2) << "\n";
      } else if (args->markdown) {
        std::cout << "# Stage reference\n\nGenerated by `combmap inspect --markdown` from each stage's declaration.\n\n";
        for (const auto& n : names) PrintMarkdown(registry.ContractOf(n));
      } else if (args->stage.empty()) {
        const auto plugins = PluginsOf(registry);
        std::cout << fmt::format("{} plugins (ABI version {}, plugin path: {})\n", plugins.size(), kPluginAbiVersion,
                                 registry.SearchPathText());
        for (const auto& p : plugins) std::cout << "  " << PluginText(p) << "\n";
        std::cout << fmt::format("{} stages\n", names.size());
        for (const auto& n : names) {
          const auto& c = registry.ContractOf(n);
          std::cout << fmt::format("  {:<24} {:<9} {}\n", n, ToString(c.kind), c.info.summary);
        }
      } else {
        PrintText(registry.ContractOf(args->stage), PluginOf(registry, args->stage));
      }
      return kExitOk;
    };
  });
}

}  // namespace combmap::cli

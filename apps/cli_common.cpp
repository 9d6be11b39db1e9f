#include "cli_common.hpp"

#include <fmt/format.h>

#include <csignal>
#include <iostream>

#include "combmap/season_time.hpp"
#include "combmap/yaml_checks.hpp"
#include "combmap/runtime.hpp"

namespace combmap::cli {

namespace fs = std::filesystem;

void PipelineArgs::AddTo(CLI::App* cmd, bool with_variant) {
  cmd->add_option("pipeline", file, "pipeline YAML file")->required();
  AddSetOption(cmd, &overrides, "override a parameter: node.param=value (repeatable)");
  if (with_variant) cmd->add_option("--variant", variant, "use the named variant of the pipeline's nodes");
  AddPluginPathOption(cmd, &plugin_path);
}

std::vector<fs::path> SearchPath(const std::vector<std::string>& extra_front, const std::vector<fs::path>& extra_back) {
  auto path = PluginRegistry::DefaultSearchPath();
  for (const auto& d : extra_front) path.emplace_back(d);
  for (const auto& d : extra_back) path.push_back(d);
  return path;
}

LoadedPipeline LoadPipeline(const PipelineArgs& args, const std::string& variant_override) {
  Diagnostics d;
  LoadedPipeline out;
  out.spec = ParsePipelineFile(args.file, &d);
  d.ThrowIfAny("pipeline " + args.file + " is not valid");
  const auto variant = variant_override.empty() ? args.variant : variant_override;
  if (!variant.empty() && variant != "base") ApplyVariant(&out.spec, variant, &d);
  for (const auto& o : args.overrides) ApplyOverride(&out.spec, o, &d);
  out.registry = std::make_unique<PluginRegistry>(SearchPath(args.plugin_path, out.spec.plugin_path));
  ValidatePipeline(out.spec, *out.registry, &d);
  d.ThrowIfAny("pipeline " + args.file + " is not valid");
  return out;
}

std::vector<ParamSource> CommandLineParams(const std::string& params_file, const std::vector<std::string>& overrides,
                                           const std::string& example, Diagnostics* d) {
  std::vector<ParamSource> sources;
  if (!params_file.empty()) {
    try {
      YAML::Node params = YAML::LoadFile(params_file);
      CheckDuplicateKeys(params, params_file, d);
      sources.push_back({params, params_file});
    } catch (const YAML::Exception& e) {
      d->Error({params_file, e.mark.line + 1, e.mark.column + 1}, "cannot read parameters: " + e.msg);
    }
  }
  for (const auto& o : overrides) {
    const auto eq = o.find('=');
    if (eq == std::string::npos || eq == 0) {
      d->Error({"--set " + o, 0, 0}, "a parameter is name=value", "e.g. --set " + example);
      continue;
    }
    YAML::Node m(YAML::NodeType::Map);
    try {
      m[o.substr(0, eq)] = YAML::Load(o.substr(eq + 1));
    } catch (const YAML::Exception& e) {
      d->Error({"--set " + o, 0, 0}, "cannot parse the value: " + e.msg);
      continue;
    }
    sources.push_back({m, "--set " + o});
  }
  return sources;
}

CLI::Option* AddSeasonEpochOption(CLI::App* cmd, std::string* epoch, const std::string& description) {
  const CLI::Validator season_epoch(
      [](std::string& text) {
        try {
          ParseSeasonEpoch(text);
          return std::string();
        } catch (const std::invalid_argument& e) {
          return std::string(e.what());
        }
      },
      "ISO-8601 UTC");
  return cmd->add_option("--epoch", *epoch, description)->check(season_epoch);
}

std::unique_ptr<SingleStage> MakeSingleStage(const PluginRegistry& registry, const std::string& stage_name,
                                             const std::string& what, const std::vector<std::string>& overrides,
                                             const std::string& example, const fs::path& output_dir,
                                             MetricsRecorder* metrics) {
  Diagnostics d;
  const auto params = CommandLineParams("", overrides, example, &d);
  d.ThrowIfAny("invalid parameters for " + what);
  StageContext context;
  context.node_id = what;
  context.output_dir = output_dir;
  context.pipeline_dir = fs::current_path();
  context.metrics = metrics;
  return std::make_unique<SingleStage>(registry, stage_name, params, context, what);
}

namespace {
void OnInterrupt(int) {
  RequestStop();
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
}
}  // namespace

void StopRunOnInterrupt() {
  std::signal(SIGINT, OnInterrupt);
  std::signal(SIGTERM, OnInterrupt);
}

int Guarded(const std::function<int()>& body) {
  try {
    return body();
  } catch (const ValidationError& e) {
    std::cerr << e.what();
    std::cerr << fmt::format("{} error{}\n", e.diagnostics().size(), e.diagnostics().size() == 1 ? "" : "s");
    return kExitInvalid;
  } catch (const PluginError& e) {
    std::cerr << "error: " << e.what() << "\n";
    // A stage whose constructor threw was loaded fine: what it was given is wrong.
    return e.kind() == PluginError::Kind::kFactoryThrew ? kExitStageSetup : kExitPlugin;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitRunFailed;
  }
}

}  // namespace combmap::cli

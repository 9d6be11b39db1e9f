#pragma once
// Pieces every `combmap` subcommand shares: loading a pipeline with its overrides and variant,
// the plugin registry for it, and turning errors into exit codes.

#include <CLI/CLI.hpp>

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "combmap/pipeline.hpp"
#include "combmap/registry.hpp"
#include "combmap/single_stage.hpp"

namespace combmap::cli {

// Exit codes of every subcommand.
inline constexpr int kExitOk = 0;
inline constexpr int kExitRunFailed = 1;
inline constexpr int kExitInvalid = 2;    // the pipeline, a parameter or an argument is wrong
inline constexpr int kExitPlugin = 3;     // a plugin could not be loaded
inline constexpr int kExitStageSetup = 4; // a stage could not be set up (its manifest, bag, model or file)
inline constexpr int kExitInterrupted = 130;

struct PipelineArgs {
  std::string file;
  std::vector<std::string> overrides;  // --set node.param=value
  std::string variant;                 // --variant NAME
  std::vector<std::string> plugin_path;  // --plugin-path DIR (before the pipeline's own)
  void AddTo(CLI::App* cmd, bool with_variant = true);
};

struct LoadedPipeline {
  PipelineSpec spec;
  std::unique_ptr<PluginRegistry> registry;
};

// Parses, applies overrides and the variant, loads plugins and validates. Throws
// ValidationError or PluginError.
LoadedPipeline LoadPipeline(const PipelineArgs& args, const std::string& variant_override = "");
// A repeatable `--set name=value`: one value per occurrence, so that positional arguments after
// it (`combmap detect --set a=b IMAGE...`) stay positional.
inline CLI::Option* AddSetOption(CLI::App* cmd, std::vector<std::string>* overrides, const std::string& help) {
  return cmd->add_option("--set", *overrides, help)->allow_extra_args(false);
}

// `--epoch TIME`: a season's epoch, ISO-8601 UTC; a bad one is refused naming the option
// (ParseSeasonEpoch's message: not ISO-8601, or out of range).
CLI::Option* AddSeasonEpochOption(CLI::App* cmd, std::string* epoch, const std::string& description);

// A repeatable `--plugin-path DIR`: one directory per occurrence (a stage name after it stays
// positional), and a directory that does not exist is an error naming it.
inline CLI::Option* AddPluginPathOption(CLI::App* cmd, std::vector<std::string>* dirs) {
  return cmd->add_option("--plugin-path", *dirs, "also search this directory for plugins (repeatable, one per flag)")
      ->allow_extra_args(false)
      ->check(CLI::ExistingDirectory);
}

std::vector<std::filesystem::path> SearchPath(const std::vector<std::string>& extra_front,
                                              const std::vector<std::filesystem::path>& extra_back = {});

// A command's parameter maps in the order they apply: the --params YAML file (if any), then each
// `--set name=value` (the value read as YAML). Malformed ones are reported in `diagnostics`.
std::vector<ParamSource> CommandLineParams(const std::string& params_file, const std::vector<std::string>& overrides,
                                           const std::string& example, Diagnostics* diagnostics);

// One stage from its plugin with a command's `--set name=value` parameters, to be called outside a
// graph (a pipeline's checks; errors name `what`). Output files go to output_dir; relative paths
// in the parameters resolve against the current directory. metrics null: the stage's own recorder.
std::unique_ptr<SingleStage> MakeSingleStage(const PluginRegistry& registry, const std::string& stage_name,
                                             const std::string& what, const std::vector<std::string>& overrides,
                                             const std::string& example, const std::filesystem::path& output_dir,
                                             MetricsRecorder* metrics = nullptr);

// From now on the first SIGINT (Ctrl-C) or SIGTERM (`kill`, systemd, container runtimes) asks a
// running pipeline to stop: what is in flight finishes and every sink flushes. A second one ends
// the process at once.
void StopRunOnInterrupt();

// Runs `body`, mapping combmap's exceptions to messages on stderr and exit codes.
int Guarded(const std::function<int()>& body);

// A subcommand registers itself on the app; `run` is set to what executes it.
using Command = std::function<int()>;
void AddRunCommands(CLI::App& app, Command* run);
void AddInspectCommand(CLI::App& app, Command* run);
void AddFilterCommands(CLI::App& app, Command* run);
void AddEvalCommands(CLI::App& app, Command* run);
void AddEvalRegistrationCommand(CLI::App& app, Command* run);  // needs AddEvalCommands first
void AddEvalClassificationCommand(CLI::App& app, Command* run);  // needs AddEvalCommands first
void AddDetectCommand(CLI::App& app, Command* run);
void AddRegisterCommand(CLI::App& app, Command* run);
void AddRecordingCommands(CLI::App& app, Command* run);
void AddDatasetCommands(CLI::App& app, Command* run);
void AddRenderCommand(CLI::App& app, Command* run);
void AddMapCommands(CLI::App& app, Command* run);
void AddBatchCommand(CLI::App& app, Command* run);

}  // namespace combmap::cli

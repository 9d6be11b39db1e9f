// `combmap run`, `combmap profile`, `combmap validate`, `combmap compare`.

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <iostream>
#include <map>
#include <set>

#include "cli_common.hpp"
#include "combmap/run_profile.hpp"
#include "combmap/runtime.hpp"

namespace combmap::cli {

namespace fs = std::filesystem;

namespace {

fs::path DefaultOutputDir(const std::string& pipeline_file) {
  return fs::path("out") / fs::path(pipeline_file).stem();
}

int ExitCodeOf(const RunSummary& s) {
  if (s.status == "already_finished") return kExitOk;
  if (s.status == "failed") return kExitRunFailed;
  if (s.status == "interrupted") return kExitInterrupted;
  return kExitOk;
}

void PrintOutcome(const RunSummary& s) {
  if (s.status == "already_finished") {
    std::cout << fmt::format("the run in {} already finished with this pipeline: nothing to resume, nothing changed\n",
                             s.output_dir.string());
    return;
  }
  if (s.error) {
    std::cerr << "error: " << s.error->ToString() << "\n";
    std::cerr << "everything written before the error is in " << s.output_dir.string() << "\n";
    return;
  }
  if (s.status == "interrupted") {
    std::cerr << fmt::format("interrupted after {} tiles; outputs flushed to {} (continue with --resume)\n",
                             s.messages_done, s.output_dir.string());
    return;
  }
  if (s.resumed_after_scan) std::cout << fmt::format("resumed after scan {}\n", *s.resumed_after_scan);
  std::cout << fmt::format("done: {} tiles in {:.1f} s; outputs in {}\n", s.messages_done, s.wall_seconds,
                           s.output_dir.string());
  for (const auto& entry : fs::directory_iterator(s.output_dir)) {
    if (entry.is_regular_file()) std::cout << "  " << entry.path().filename().string() << "\n";
  }
}

// A run that ended before its first tile (an invalid pipeline, a stage that cannot be set up, a
// refused resume) still leaves its summary, when the output directory can take it.
void WriteFailedRunSummary(const fs::path& dir, const std::string& reason, bool resume) {
  std::error_code ec;
  // A refused resume leaves the run it was to continue as it was.
  if (resume && fs::exists(dir / "effective_pipeline.yaml", ec)) return;
  fs::create_directories(dir, ec);
  if (ec) return;
  RunSummary s;
  s.status = "failed";
  s.error = RunError{"", "", "before the first tile", reason};
  try {
    WriteRunSummaryJson(s, dir / "run_summary.json");
  } catch (const std::exception&) {
  }
}

struct RunArgs {
  PipelineArgs pipeline;
  std::string out;
  bool quiet = false;
  bool resume = false;
  bool force = false;
};

// `combmap profile`: a run whose summary is printed as each stage's share of the CPU time and the
// runtime's (docs/performance.md); the table also goes to <out>/profile.txt.
int Profile(const RunArgs& args) {
  RunOptions options;
  options.output_dir = args.out.empty() ? DefaultOutputDir(args.pipeline.file) / "profile" : fs::path(args.out);
  options.quiet = args.quiet;
  auto loaded = LoadPipeline(args.pipeline);
  StopRunOnInterrupt();
  const auto summary = RunPipeline(loaded.spec, *loaded.registry, options);
  PrintOutcome(summary);
  if (summary.status != "ok") return ExitCodeOf(summary);
  const std::string table = FormatRunProfile(summary);
  std::cout << table;
  std::ofstream(options.output_dir / "profile.txt") << table;
  return kExitOk;
}

struct CompareArgs {
  PipelineArgs pipeline;
  std::vector<std::string> variants;
  std::string out;
  bool quiet = false;
};

int Compare(const CompareArgs& args) {
  const fs::path out_root = args.out.empty() ? DefaultOutputDir(args.pipeline.file) / "compare" : fs::path(args.out);
  std::vector<std::pair<std::string, RunSummary>> runs;
  // Validate every variant before running any: a typo in the last one should not cost a run.
  std::vector<LoadedPipeline> loaded;
  for (const auto& v : args.variants) loaded.push_back(LoadPipeline(args.pipeline, v));
  StopRunOnInterrupt();
  for (std::size_t i = 0; i < args.variants.size(); ++i) {
    RunOptions options;
    options.output_dir = out_root / args.variants[i];
    options.quiet = args.quiet;
    if (!args.quiet) std::cerr << "variant " << args.variants[i] << ":\n";
    runs.emplace_back(args.variants[i], RunPipeline(loaded[i].spec, *loaded[i].registry, options));
    if (runs.back().second.status != "ok") {
      PrintOutcome(runs.back().second);
      return ExitCodeOf(runs.back().second);
    }
  }
  // Rows: every metric any variant reported, plus each node's time; columns: the variants.
  std::map<std::string, std::map<std::string, std::string>> table;
  std::vector<std::string> rows;
  auto add = [&](const std::string& row, const std::string& variant, const std::string& value) {
    if (!table.count(row)) rows.push_back(row);
    table[row][variant] = value;
  };
  nlohmann::json json;
  for (const auto& [variant, s] : runs) {
    for (const auto& n : s.nodes) {
      for (const auto& [name, m] : n.metrics) {
        add(n.id + "." + name + (m.unit.empty() || m.unit == "count" ? "" : " [" + m.unit + "]"), variant,
            fmt::format("{:.4g}", m.value));
        json[variant][n.id][name] = m.value;
      }
    }
    for (const auto& n : s.nodes) {
      add(n.id + " busy [s]", variant, fmt::format("{:.3f}", n.busy_seconds));
      json[variant][n.id]["busy_seconds"] = n.busy_seconds;
    }
    add("wall [s]", variant, fmt::format("{:.2f}", s.wall_seconds));
  }
  std::size_t width = 6;
  for (const auto& r : rows) width = std::max(width, r.size());
  std::cout << fmt::format("{:<{}}", "metric", width);
  for (const auto& v : args.variants) std::cout << fmt::format("  {:>14}", v);
  std::cout << "\n";
  for (const auto& r : rows) {
    std::cout << fmt::format("{:<{}}", r, width);
    for (const auto& v : args.variants) {
      auto it = table[r].find(v);
      std::cout << fmt::format("  {:>14}", it == table[r].end() ? "-" : it->second);
    }
    std::cout << "\n";
  }
  fs::create_directories(out_root);
  std::ofstream(out_root / "compare.json") << json.dump(2) << "\n";
  std::cout << "side-by-side figures: " << (out_root / "compare.json").string() << "\n";
  return kExitOk;
}

// `validate --deep`: makes every transform and sink of the pipeline as a run would, so that each
// model file a node names is read and loaded (a missing or corrupt ONNX, sidecar or confusion
// matrix fails here, not an hour into a run). Sources are not opened: the camera or serial link
// of a live pipeline need not be attached where the pipeline is checked. Returns one line per
// node that cannot be made, naming the pipeline's line, the node, the stage and the cause.
std::vector<std::string> BuildStages(const LoadedPipeline& loaded, const std::string& variant) {
  const fs::path scratch = fs::temp_directory_path() / fmt::format("combmap-validate-{}", ::getpid());
  fs::create_directories(scratch);  // what a sink writes when it is made goes here, then away
  std::vector<std::string> errors;
  for (const NodeSpec& n : loaded.spec.nodes) {
    if (loaded.registry->ContractOf(n.stage).kind == StageKind::kSource) continue;
    MetricsRecorder recorder;
    StageContext ctx;
    ctx.node_id = n.id;
    ctx.output_dir = scratch;
    ctx.pipeline_dir = loaded.spec.directory();
    ctx.metrics = &recorder;
    ctx.season_epoch_unix_s = loaded.spec.season_epoch_unix_s;
    try {
      loaded.registry->Create(n.stage, n.params, ctx);
    } catch (const std::exception& e) {
      // The registry's error names the node, the stage and the plugin file.
      errors.push_back(fmt::format("{}: {}{}", n.stage_where.ToString(), e.what(),
                                   variant.empty() ? "" : " (variant " + variant + ")"));
    }
  }
  fs::remove_all(scratch);
  return errors;
}

struct ValidateArgs {
  PipelineArgs pipeline;
  bool deep = false;
};

int Validate(const ValidateArgs& args) {
  auto loaded = LoadPipeline(args.pipeline);
  const auto variants = VariantNames(loaded.spec);
  std::vector<std::string> errors;
  if (args.deep) errors = BuildStages(loaded, "");
  for (const auto& v : variants) {
    auto variant = LoadPipeline(args.pipeline, v);
    if (!args.deep) continue;
    for (auto& e : BuildStages(variant, v)) {
      if (std::find(errors.begin(), errors.end(), e) == errors.end()) errors.push_back(std::move(e));
    }
  }
  for (const auto& e : errors) std::cerr << "error: " << e << "\n";
  if (!errors.empty()) {
    std::cerr << fmt::format("{}: {} node(s) cannot be made (validate --deep)\n", args.pipeline.file, errors.size());
    return kExitInvalid;
  }
  std::cout << fmt::format("{}: valid ({} nodes, {} variants{})\n", args.pipeline.file, loaded.spec.nodes.size(),
                           variants.size(), args.deep ? "; every stage made, models loaded" : "");
  return kExitOk;
}

}  // namespace

void AddRunCommands(CLI::App& app, Command* run) {
  auto run_args = std::make_shared<RunArgs>();
  auto* run_cmd = app.add_subcommand("run", "run a pipeline");
  run_args->pipeline.AddTo(run_cmd);
  run_cmd->add_option("--out", run_args->out, "output directory (default out/<pipeline name>)");
  run_cmd->add_flag("--quiet,-q", run_args->quiet, "no progress lines");
  run_cmd->add_flag("--resume", run_args->resume,
                    "continue an interrupted run in --out after the last scan its map saved (docs/runtime.md, Resume)");
  run_cmd->add_flag("--force", run_args->force,
                    "with --resume: go on even when the pipeline differs from the run's in a key that changes results");
  run_cmd->callback([run, run_args] {
    *run = [run_args] {
      RunOptions options;
      options.output_dir = run_args->out.empty() ? DefaultOutputDir(run_args->pipeline.file) : fs::path(run_args->out);
      options.quiet = run_args->quiet;
      options.resume = run_args->resume;
      options.force = run_args->force;
      try {
        auto loaded = LoadPipeline(run_args->pipeline);
        StopRunOnInterrupt();
        const auto summary = RunPipeline(loaded.spec, *loaded.registry, options);
        PrintOutcome(summary);
        return ExitCodeOf(summary);
      } catch (const std::exception& e) {
        WriteFailedRunSummary(options.output_dir, e.what(), options.resume);
        throw;
      }
    };
  });

  auto profile_args = std::make_shared<RunArgs>();
  auto* profile_cmd = app.add_subcommand("profile", "run a pipeline and print each stage's share of the time and the runtime's");
  profile_args->pipeline.AddTo(profile_cmd);
  profile_cmd->add_option("--out", profile_args->out, "output directory (default out/<pipeline name>/profile)");
  profile_cmd->add_flag("--quiet,-q", profile_args->quiet, "no progress lines");
  profile_cmd->callback([run, profile_args] { *run = [profile_args] { return Profile(*profile_args); }; });

  auto validate_args = std::make_shared<ValidateArgs>();
  auto* validate_cmd = app.add_subcommand("validate", "check a pipeline without running it (every error at once)");
  validate_args->pipeline.AddTo(validate_cmd);
  validate_cmd->add_flag("--deep", validate_args->deep,
                         "also make every transform and sink (all variants), loading each model file a node names");
  validate_cmd->callback([run, validate_args] { *run = [validate_args] { return Validate(*validate_args); }; });

  auto compare_args = std::make_shared<CompareArgs>();
  auto* compare_cmd = app.add_subcommand("compare", "run variants of a pipeline on the same input; metrics side by side");
  compare_args->pipeline.AddTo(compare_cmd, /*with_variant=*/false);
  compare_cmd->add_option("--variants", compare_args->variants, "variant names, comma-separated ('base' = as written)")
      ->delimiter(',')
      ->required();
  compare_cmd->add_option("--out", compare_args->out, "output directory (default out/<pipeline name>/compare)");
  compare_cmd->add_flag("--quiet,-q", compare_args->quiet, "no progress lines");
  compare_cmd->callback([run, compare_args] { *run = [compare_args] { return Compare(*compare_args); }; });
}

}  // namespace combmap::cli

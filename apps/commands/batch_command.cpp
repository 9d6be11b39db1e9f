// `combmap batch SIDES.csv --pipeline P`: each comb side of the table is one independent
// `combmap run` — run here N at a time, or as a Slurm job array — resumable per side, with one
// merged summary of all sides (docs/batch.md).

#include <unistd.h>

#include <fmt/format.h>

#include <iostream>

#include "batch/batch_summary.hpp"
#include "batch/local_runner.hpp"
#include "batch/side_job.hpp"
#include "batch/side_table.hpp"
#include "batch/slurm_job.hpp"
#include "cli_common.hpp"

namespace combmap::cli {

namespace fs = std::filesystem;
using namespace combmap::batch;

namespace {

struct BatchArgs {
  std::string sides_file;
  std::string pipeline;
  std::string out;
  std::vector<std::string> overrides;
  std::vector<std::string> plugin_path;
  int jobs = 1;
  bool resume = false;
  bool slurm = false;
  bool submit = false;
  SlurmSettings slurm_settings;
  int task_index = -1;
  bool summary_only = false;
};

fs::path ThisExecutable() { return fs::read_symlink("/proc/self/exe"); }

BatchSettings SettingsOf(const BatchArgs& a) {
  BatchSettings s;
  s.combmap_exe = ThisExecutable();
  s.pipeline = fs::absolute(a.pipeline);
  s.output_dir = fs::absolute(a.out.empty() ? fs::path("out") / ("batch_" + fs::path(a.sides_file).stem().string())
                                            : fs::path(a.out));
  s.overrides = a.overrides;
  s.plugin_path = a.plugin_path;
  s.resume = a.resume;
  return s;
}

// Every side's pipeline (the shared one with the side's values) is validated before any side
// runs: a typo in the last row should not cost the first rows' runs.
void ValidateEverySide(const std::vector<CombSide>& sides, const BatchSettings& s) {
  for (const auto& side : sides) {
    PipelineArgs p;
    p.file = s.pipeline.string();
    p.overrides = s.overrides;
    p.overrides.insert(p.overrides.end(), side.overrides.begin(), side.overrides.end());
    p.plugin_path = s.plugin_path;
    try {
      LoadPipeline(p);
    } catch (const ValidationError& e) {
      throw ValidationError(fmt::format("side '{}' (side table line {}): {}", side.name, side.line, e.what()),
                            e.diagnostics());
    }
  }
}

// The `combmap batch` command line each Slurm task repeats, with absolute paths.
std::vector<std::string> TaskCommandLine(const BatchArgs& a, const BatchSettings& s) {
  std::vector<std::string> argv{s.combmap_exe.string(), "batch", fs::absolute(a.sides_file).string(),
                                "--pipeline", s.pipeline.string(), "--out", s.output_dir.string()};
  for (const auto& d : s.plugin_path) argv.insert(argv.end(), {"--plugin-path", fs::absolute(d).string()});
  for (const auto& o : s.overrides) argv.insert(argv.end(), {"--set", o});
  return argv;
}

int ExitCodeOf(const BatchTotals& totals) {
  if (BatchInterrupted()) return kExitInterrupted;
  return totals.not_ok == 0 ? kExitOk : kExitRunFailed;
}

int WriteSlurmJob(const BatchArgs& a, const BatchSettings& s, std::size_t side_count) {
  const auto scripts = WriteSlurmScripts(side_count, TaskCommandLine(a, s), s.output_dir, a.slurm_settings);
  std::cout << fmt::format("wrote {} ({} tasks) and {}\n", scripts.array_script.string(), side_count,
                           scripts.summary_script.string());
  if (a.submit) {
    SubmitSlurmScripts(scripts, std::cout);
  } else {
    std::cout << fmt::format("submit with: jid=$(sbatch --parsable {}) && sbatch --dependency=afterany:$jid {}\n",
                             scripts.array_script.string(), scripts.summary_script.string());
  }
  return kExitOk;
}

// One Slurm array task: the side at `index`, resumed if an earlier attempt left it unfinished.
int RunTask(const std::vector<SideJob>& jobs, int index) {
  if (index < 0 || index >= static_cast<int>(jobs.size())) {
    throw std::runtime_error(fmt::format("--task-index {} is outside the side table (0-{})", index, jobs.size() - 1));
  }
  const auto& job = jobs[index];
  if (job.progress == SideProgress::kDone) {
    std::cout << fmt::format("side {}: done in an earlier run; nothing to do\n", job.side.name);
    return kExitOk;
  }
  InstallBatchSignalHandlers();
  std::vector<SideJob> one{job};
  return RunSidesLocally(one, 1, std::cout).front().exit_code;
}

int RunLocally(const std::vector<CombSide>& sides, std::vector<SideJob> jobs, const BatchArgs& a,
               const BatchSettings& s) {
  for (const auto& j : jobs) {
    if (j.progress == SideProgress::kDone) std::cerr << fmt::format("side {}: done in an earlier run\n", j.side.name);
  }
  InstallBatchSignalHandlers();
  RunSidesLocally(jobs, a.jobs, std::cerr);
  if (BatchInterrupted()) std::cerr << "interrupted: continue the batch with --resume\n";
  return ExitCodeOf(WriteBatchSummary(PlanSideJobs(sides, s), s.output_dir, std::cout));
}

int Batch(const BatchArgs& a) {
  const auto settings = SettingsOf(a);
  const auto sides = ReadSideTable(a.sides_file);
  ValidateEverySide(sides, settings);
  const auto jobs = PlanSideJobs(sides, settings);
  if (a.summary_only) return ExitCodeOf(WriteBatchSummary(jobs, settings.output_dir, std::cout));
  if (a.task_index >= 0) return RunTask(jobs, a.task_index);
  RefuseExistingOutputs(jobs, a.resume);
  if (a.slurm) return WriteSlurmJob(a, settings, sides.size());
  return RunLocally(sides, jobs, a, settings);
}

}  // namespace

void AddBatchCommand(CLI::App& app, Command* run) {
  auto args = std::make_shared<BatchArgs>();
  auto* cmd = app.add_subcommand("batch", "run a pipeline on every comb side of a table (here N at a time, or as a Slurm job array)");
  cmd->add_option("sides", args->sides_file, "side table CSV: a column 'name', one column per node.param")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--pipeline,-p", args->pipeline, "pipeline YAML every side runs")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", args->out, "output directory: one folder per side, batch_summary.json (default out/batch_<table>)");
  AddSetOption(cmd, &args->overrides, "override a parameter for every side: node.param=value (repeatable)");
  AddPluginPathOption(cmd, &args->plugin_path);
  cmd->add_option("--jobs,-j", args->jobs, "sides run at once on this machine")->check(CLI::Range(1, 256));
  cmd->add_flag("--resume", args->resume, "skip sides that finished, resume the ones left unfinished");
  cmd->add_flag("--slurm", args->slurm, "write a Slurm job array (one task per side) and a summary job instead of running");
  cmd->add_flag("--submit", args->submit, "with --slurm: submit both with sbatch");
  cmd->add_option("--max-running-tasks", args->slurm_settings.max_running_tasks, "with --slurm: the array's %N throttle (0: none)")
      ->check(CLI::Range(0, 100000));
  cmd->add_option("--cpus-per-task", args->slurm_settings.cpus_per_task, "with --slurm: CPUs for each side")
      ->check(CLI::Range(1, 1024));
  cmd->add_option("--sbatch-option", args->slurm_settings.sbatch_options, "with --slurm: an extra #SBATCH line, e.g. --partition=long (repeatable)")
      ->allow_extra_args(false);
  cmd->add_option("--task-index", args->task_index, "run only the side at this row index (0-based; what each Slurm task runs)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--summary-only", args->summary_only, "only merge the sides' summaries into batch_summary.json/.csv");
  cmd->callback([run, args] {
    if (args->submit && !args->slurm) throw CLI::ValidationError("--submit", "goes with --slurm");
    *run = [args] { return Batch(*args); };
  });
}

}  // namespace combmap::cli

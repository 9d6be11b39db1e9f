#pragma once
// Helpers the framework tests share: a registry with the test plugins, fixture paths, and
// running the combmap CLI as a user would.

#include <cstdio>
#include <filesystem>
#include <string>

#include "combmap/pipeline.hpp"
#include "combmap/registry.hpp"
#include "combmap/testing/stage_runner.hpp"

namespace combmap::test {

inline std::filesystem::path Fixture(const std::string& name) { return std::filesystem::path(COMBMAP_FIXTURE_DIR) / name; }

inline PluginRegistry& TestRegistry() {
  static PluginRegistry registry({PluginRegistry::DefaultSearchPath().front(), testing::TestPluginDir("testing")});
  return registry;
}

inline PipelineSpec ParseValid(const std::string& yaml) {
  Diagnostics d;
  auto spec = ParsePipelineText(yaml, "test.yaml", &d);
  ValidatePipeline(spec, TestRegistry(), &d);
  if (!d.empty()) throw ValidationError(d.ToString(), d.items());
  return spec;
}

struct CommandResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

// `env`: variable assignments for the CLI's environment ("COMBMAP_TEST_KILL_AT=1.4").
inline CommandResult RunCli(const std::string& args, const std::string& env = "") {
  CommandResult r;
  const std::string cmd = (env.empty() ? "" : env + " ") + std::string(COMBMAP_CLI) + " " + args + " 2>&1";
  FILE* pipe = ::popen(cmd.c_str(), "r");
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, pipe)) > 0) r.output.append(buf, n);
  const int status = ::pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

}  // namespace combmap::test

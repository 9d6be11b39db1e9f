#include "combmap/testing/stage_runner.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <atomic>
#include <random>

#include "test_search_path.hpp"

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

std::vector<fs::path> TestSearchPath(std::vector<fs::path> extra_plugin_dirs) {
  auto path = PluginRegistry::DefaultSearchPath();
  for (auto& d : extra_plugin_dirs) path.push_back(std::move(d));
  path.push_back(TestPluginDir("testing"));
  return path;
}

StageRunner::StageRunner(const std::string& stage, const std::string& params_yaml,
                         std::vector<fs::path> extra_plugin_dirs, fs::path output_dir, double season_epoch_unix_s) {
  registry_ = std::make_unique<PluginRegistry>(TestSearchPath(std::move(extra_plugin_dirs)));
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
  ctx.season_epoch_unix_s = season_epoch_unix_s;
  YAML::Node params = params_yaml.empty() ? YAML::Node() : YAML::Load(params_yaml);
  stage_ = std::make_unique<SingleStage>(*registry_, stage, std::vector<ParamSource>{{params, "<test params>"}}, ctx,
                                         "the stage under test");
}

StageRunner::~StageRunner() {
  stage_.reset();  // closes the stage if the test did not
  if (own_output_dir_) {
    std::error_code ec;
    fs::remove_all(output_dir_, ec);
  }
}

}  // namespace combmap::testing

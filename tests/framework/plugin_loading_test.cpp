// Plugin load errors, each with its own clear message (deliberately broken plugins).
#include <doctest/doctest.h>
#include <fmt/format.h>

#include "combmap/plugin.hpp"

#include "combmap/plugin_info.hpp"
#include "test_util.hpp"

using combmap::PluginError;
using combmap::PluginRegistry;
using combmap::testing::TestPluginDir;

namespace {
PluginError::Kind LoadFails(std::vector<std::filesystem::path> path, std::string* message) {
  try {
    PluginRegistry r(std::move(path));
  } catch (const PluginError& e) {
    *message = e.what();
    return e.kind();
  }
  FAIL("the registry loaded a broken plugin");
  return PluginError::Kind::kNotFound;
}
}  // namespace

TEST_CASE("a plugin built for another ABI version is refused, naming both versions") {
  std::string msg;
  CHECK(LoadFails({TestPluginDir("bad_abi")}, &msg) == PluginError::Kind::kAbiMismatch);
  CHECK(msg.find("combmap_plugin_bad_abi.so") != std::string::npos);
  CHECK(msg.find(fmt::format("ABI version {}", combmap::kPluginAbiVersion + 41)) != std::string::npos);
  CHECK(msg.find(fmt::format("this combmap uses version {}", combmap::kPluginAbiVersion)) != std::string::npos);
}

TEST_CASE("a plugin of this ABI version built against other headers is refused by its layout fingerprint") {
  std::string msg;
  CHECK(LoadFails({TestPluginDir("bad_layout")}, &msg) == PluginError::Kind::kAbiMismatch);
  CHECK(msg.find("combmap_plugin_bad_layout.so") != std::string::npos);
  CHECK(msg.find("layout fingerprint") != std::string::npos);
  CHECK(msg.find(fmt::format("{:#x}", combmap::kPluginLayoutFingerprint)) != std::string::npos);
}

TEST_CASE("each loaded plugin reports its name, version, ABI version and stages") {
  PluginRegistry r({TestPluginDir("testing")});
  const auto plugins = combmap::PluginsOf(r);
  REQUIRE(plugins.size() == 1);
  CHECK(plugins[0].name == "testing");
  CHECK(plugins[0].version == "1.0");
  CHECK(plugins[0].abi_version == combmap::kPluginAbiVersion);
  CHECK(std::find(plugins[0].stages.begin(), plugins[0].stages.end(), "testing.delay") != plugins[0].stages.end());
  CHECK(combmap::PluginOf(r, "testing.delay").file == r.PluginFileOf("testing.delay"));
}

TEST_CASE("a shared object without a descriptor is not a combmap plugin") {
  std::string msg;
  CHECK(LoadFails({TestPluginDir("no_descriptor")}, &msg) == PluginError::Kind::kNotACombmapPlugin);
  CHECK(msg.find("combmap_plugin_no_descriptor.so is not a combmap plugin") != std::string::npos);
}

TEST_CASE("two plugins defining one stage is an error naming both files") {
  std::string msg;
  CHECK(LoadFails({TestPluginDir("testing"), TestPluginDir("duplicate_stage")}, &msg) == PluginError::Kind::kDuplicateStage);
  CHECK(msg.find("stage 'testing.delay' is defined by two plugins") != std::string::npos);
  CHECK(msg.find("combmap_plugin_testing.so") != std::string::npos);
  CHECK(msg.find("combmap_plugin_duplicate_stage.so") != std::string::npos);
}

TEST_CASE("a stage that is in no plugin lists the directories searched") {
  PluginRegistry r({TestPluginDir("testing"), "/no/such/dir"});
  try {
    r.Get("testing.dealy");
    FAIL("found a stage that does not exist");
  } catch (const PluginError& e) {
    CHECK(e.kind() == PluginError::Kind::kNotFound);
    const std::string msg = e.what();
    CHECK(msg.find("did you mean 'testing.delay'?") != std::string::npos);
    CHECK(msg.find("/no/such/dir (missing)") != std::string::npos);
    CHECK(msg.find(TestPluginDir("testing").string()) != std::string::npos);
  }
}

TEST_CASE("a throwing factory is reported with stage, node, plugin file and reason") {
  PluginRegistry r({TestPluginDir("testing")});
  combmap::MetricsRecorder m;
  combmap::StageContext ctx;
  ctx.node_id = "camera";
  ctx.metrics = &m;
  try {
    r.Create("testing.throwing_constructor", {}, ctx);
    FAIL("the constructor did not throw");
  } catch (const PluginError& e) {
    CHECK(e.kind() == PluginError::Kind::kFactoryThrew);
    const std::string msg = e.what();
    CHECK(msg.find("node 'camera': stage 'testing.throwing_constructor'") != std::string::npos);
    CHECK(msg.find("combmap_plugin_testing.so") != std::string::npos);
    CHECK(msg.find("cannot open the camera") != std::string::npos);
  }
}

TEST_CASE("a stage keeps its plugin loaded after the registry is gone") {
  combmap::StageHandle stage;
  combmap::MetricsRecorder m;
  combmap::StageContext ctx;
  ctx.node_id = "busy";
  ctx.metrics = &m;
  {
    PluginRegistry r({TestPluginDir("testing")});
    stage = r.Create("testing.busy", {{YAML::Load("{work_ms: 0}"), "t"}}, ctx);
  }
  // Calling into the stage would crash if its .so had been unloaded with the registry.
  auto* s = dynamic_cast<combmap::Stage*>(stage.get());
  REQUIRE(s != nullptr);
  PluginRegistry again({TestPluginDir("testing")});
  const auto& contract = again.ContractOf("testing.busy");
  combmap::Outputs out(&contract);
  combmap::Tile tile;
  s->Process(combmap::Inputs(&contract, {0, 0}, {{combmap::Packet::Make(tile)}}), out);
  CHECK(out.count() == 1);
}

// The plugin ABI version moves with the types that cross the plugin boundary (issue 17 point 4).
//
// A plugin and the runtime share the stage base classes (their virtual functions), the context,
// the descriptor and the vocabulary types. This test hashes the declarations in the headers that
// define them (comments and white space dropped) and compares the hash with the one recorded for
// the current kPluginAbiVersion. When it fails, a type a plugin sees may have changed: bump
// kPluginAbiVersion in framework/include/combmap/plugin.hpp and add a row for the new version with
// the hash the failure prints. Rows are never edited: each version has one set of declarations.
#include <doctest/doctest.h>
#include <fmt/format.h>

#include <cctype>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "combmap/plugin.hpp"

namespace {

struct RecordedAbi {
  std::uint32_t version;
  std::uint64_t declarations_hash;
};
// Version 1 was never recorded (it stayed 1 while StageBase, Source and Cell grew).
constexpr RecordedAbi kAbiHistory[] = {
    {2, 0x26d5d527e7c509aULL},
    {3, 0xa77ab350e08ba142ULL},
    {4, 0xf7db977cd3b6832fULL},
};

// The headers whose types a plugin shares with the runtime.
const char* const kBoundaryHeaders[] = {
    "plugin.hpp",      "stage.hpp",         "stage_log.hpp",       "packet.hpp",  "port_types.hpp",
    "message_key.hpp", "metrics.hpp",       "options.hpp",         "diagnostics.hpp", "tile.hpp",
    "detection.hpp",   "observation_class.hpp", "cell_observation.hpp", "correspondences.hpp", "map.hpp",
    "belief.hpp",      "scan.hpp",
};

// The text without comments and white space.
std::string Declarations(const std::string& text) {
  std::string out;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text.compare(i, 2, "//") == 0) {
      while (i < text.size() && text[i] != '\n') ++i;
    } else if (text.compare(i, 2, "/*") == 0) {
      const auto end = text.find("*/", i + 2);
      i = end == std::string::npos ? text.size() : end + 1;
    } else if (!std::isspace(static_cast<unsigned char>(text[i]))) {
      out += text[i];
    }
  }
  return out;
}

std::uint64_t Fnv1a(const std::string& s, std::uint64_t h) {
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ULL;
  return h;
}

std::uint64_t BoundaryDeclarationsHash() {
  const std::filesystem::path dir = std::filesystem::path(COMBMAP_SOURCE_DIR) / "framework/include/combmap";
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (const char* name : kBoundaryHeaders) {
    std::ifstream in(dir / name);
    REQUIRE_MESSAGE(in.good(), "cannot read " << (dir / name).string());
    std::stringstream text;
    text << in.rdbuf();
    h = Fnv1a(std::string(name) + ":" + Declarations(text.str()), h);
  }
  return h;
}

}  // namespace

TEST_CASE("the plugin ABI version is bumped whenever a header of the plugin boundary changes") {
  const RecordedAbi& current = kAbiHistory[std::size(kAbiHistory) - 1];
  REQUIRE_MESSAGE(current.version == combmap::kPluginAbiVersion,
                  "kPluginAbiVersion is " << combmap::kPluginAbiVersion << " but the last recorded version is "
                                          << current.version << ": add a row to kAbiHistory");
  const std::uint64_t hash = BoundaryDeclarationsHash();
  CHECK_MESSAGE(hash == current.declarations_hash,
                fmt::format("the plugin boundary's declarations changed since ABI version {} was recorded: bump "
                            "kPluginAbiVersion in framework/include/combmap/plugin.hpp and add {{{}, 0x{:x}ULL}} to "
                            "kAbiHistory in tests/framework/plugin_abi_test.cpp",
                            current.version, current.version + 1, hash));
}

TEST_CASE("every recorded ABI version has declarations of its own") {
  for (std::size_t i = 1; i < std::size(kAbiHistory); ++i) {
    CHECK(kAbiHistory[i].version > kAbiHistory[i - 1].version);
    CHECK(kAbiHistory[i].declarations_hash != kAbiHistory[i - 1].declarations_hash);
  }
}

TEST_CASE("the layout fingerprint the loader compares moves with the size of a boundary type") {
  struct Smaller {
    std::int64_t id;
  };
  struct Larger {
    std::int64_t id;
    double extra;
  };
  CHECK(combmap::detail::LayoutFingerprint<Smaller>() != combmap::detail::LayoutFingerprint<Larger>());
  CHECK(combmap::detail::LayoutFingerprint<Smaller, Larger>() != combmap::detail::LayoutFingerprint<Larger, Smaller>());
}

#pragma once
// How a plugin .so tells the runtime what it provides: one versioned descriptor, exported
// under a fixed name with Boost.DLL, listing a factory per stage. A plugin's source ends with
//
//   COMBMAP_PLUGIN("example", "1.0", COMBMAP_STAGE(combmap::example::SyntheticTiles),
//                  COMBMAP_STAGE(combmap::example::DarkSpots), COMBMAP_STAGE(combmap::example::CountCsv));
//
// The runtime checks abi_version before it reads anything else from the descriptor, then the
// layout fingerprint.

#include <boost/dll/alias.hpp>
#include <cstdint>
#include <iterator>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "combmap/diagnostics.hpp"
#include "combmap/map.hpp"
#include "combmap/options_yaml.hpp"
#include "combmap/stage.hpp"

namespace combmap {

// Bump whenever anything a plugin sees changes: the descriptor, the stage base classes and their
// virtual functions, StageContext, the vocabulary types. tests/framework/plugin_abi_test.cpp
// hashes the declarations of those headers and fails when they change while this stays.
// 2: StageBase/Source virtual functions, Cell fields, StageContext::log, the fingerprint.
// 3: StageContext::season_epoch_unix_s.
// 4: Detection::source, Cell::detector_observations.
inline constexpr std::uint32_t kPluginAbiVersion = 4;
inline constexpr const char* kPluginDescriptorSymbol = "combmap_plugin_descriptor";

// Parameters of a node, in the order they apply: the pipeline file's, then `--set` overrides.
struct ParamSource {
  YAML::Node params;
  std::string file;
};

struct StageFactory {
  StageContract (*contract)();
  // Reads the parameters as the stage would, reporting every problem; builds nothing.
  void (*check_params)(const std::vector<ParamSource>& sources, const std::string& context, Diagnostics* diagnostics);
  // The effective parameters (defaults filled in). Precondition: check_params found nothing.
  YAML::Node (*effective_params)(const std::vector<ParamSource>& sources);
  // Builds the stage; throws ValidationError for bad parameters, or whatever the constructor throws.
  std::unique_ptr<StageBase> (*create)(const std::vector<ParamSource>& sources, const StageContext& context);
};

struct PluginDescriptor {
  std::uint32_t abi_version;         // first, whatever else changes: the loader reads it before anything else
  std::uint64_t layout_fingerprint;  // kPluginLayoutFingerprint of the headers the plugin was built with
  const char* plugin_name;
  const char* plugin_version;
  std::size_t stage_count;
  const StageFactory* stages;
};

namespace detail {
constexpr std::uint64_t MixLayout(std::uint64_t h, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) h = (h ^ ((v >> (8 * i)) & 0xff)) * 0x100000001b3ULL;  // FNV-1a
  return h;
}
template <class... T>
constexpr std::uint64_t LayoutFingerprint() {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  ((h = MixLayout(MixLayout(h, sizeof(T)), alignof(T))), ...);
  return h;
}
}  // namespace detail

// The sizes and alignments of the types that cross the plugin boundary as the headers a build
// includes lay them out (the standard library's too). The compiler computes it, so a plugin built
// against other headers carries another value even where nobody bumped kPluginAbiVersion, and
// the loader refuses it. Sizes cannot see a virtual function added or two fields swapped: the
// version and its test cover those.
inline constexpr std::uint64_t kPluginLayoutFingerprint = detail::LayoutFingerprint<
    PluginDescriptor, StageFactory, ParamSource, StageInfo, StageContract, StageContext, StageLog, PortSpec, ParamSpec,
    Param, Inputs, Outputs, SourceOutputs, StageBase, Stage, Source, Packet, MessageKey, ScanBoundary, Metric,
    Diagnostic, SourceLocation, Tile, Detection, Detections, Descriptor, ClassProbabilities, CellDescriptors,
    CellClasses, Correspondence, Correspondences, Cell, CombMap>();

namespace detail {
template <class S>
typename S::Options LoadStageOptions(const std::vector<ParamSource>& sources, const std::string& context,
                                     Diagnostics* diagnostics) {
  typename S::Options options{};
  for (std::size_t i = 0; i < sources.size(); ++i) {
    // A key that a later source sets again is that source's to check: an override may fix it.
    YAML::Node params = sources[i].params;
    if (params && params.IsMap()) {
      bool overridden = false;
      YAML::Node kept(YAML::NodeType::Map);
      for (const auto& kv : params) {
        bool later = false;
        for (std::size_t j = i + 1; j < sources.size(); ++j) {
          later = later || (sources[j].params && sources[j].params.IsMap() && sources[j].params[kv.first.Scalar()]);
        }
        if (later) overridden = true;
        else kept[kv.first] = kv.second;
      }
      if (overridden) params = kept;
    }
    LoadOptions(params, sources[i].file, context, &options, diagnostics,
                /*check_cross_field=*/i + 1 == sources.size());
  }
  return options;
}
}  // namespace detail

template <class S>
StageFactory StageFactoryOf() {
  StageFactory f{};
  f.contract = [] {
    StageContract c;
    c.info = S::Info();
    c.params = ParamSpecsOf<typename S::Options>();
    if constexpr (std::is_base_of_v<Source, S>) {
      c.kind = StageKind::kSource;
    } else {
      static_assert(std::is_base_of_v<Stage, S>, "a stage derives from combmap::Stage or combmap::Source");
      c.kind = c.info.outputs.empty() ? StageKind::kSink : StageKind::kTransform;
    }
    return c;
  };
  f.check_params = [](const std::vector<ParamSource>& sources, const std::string& context, Diagnostics* d) {
    detail::LoadStageOptions<S>(sources, context, d);
  };
  f.effective_params = [](const std::vector<ParamSource>& sources) {
    Diagnostics ignored;
    return DumpOptions(detail::LoadStageOptions<S>(sources, "", &ignored));
  };
  f.create = [](const std::vector<ParamSource>& sources, const StageContext& context) -> std::unique_ptr<StageBase> {
    Diagnostics d;
    auto options = detail::LoadStageOptions<S>(sources, "node '" + context.node_id + "'", &d);
    d.ThrowIfAny("invalid parameters for stage '" + S::Info().name + "'");
    return std::make_unique<S>(options, context);
  };
  return f;
}

}  // namespace combmap

#define COMBMAP_STAGE(CLASS) ::combmap::StageFactoryOf<CLASS>()

#define COMBMAP_PLUGIN(NAME, VERSION, ...)                                                         \
  namespace {                                                                                      \
  const ::combmap::StageFactory combmap_plugin_stages_[] = {__VA_ARGS__};                          \
  const ::combmap::PluginDescriptor combmap_plugin_descriptor_impl_{                               \
      ::combmap::kPluginAbiVersion, ::combmap::kPluginLayoutFingerprint, NAME, VERSION,            \
      std::size(combmap_plugin_stages_), combmap_plugin_stages_};                                  \
  }                                                                                                \
  BOOST_DLL_ALIAS(combmap_plugin_descriptor_impl_, combmap_plugin_descriptor)

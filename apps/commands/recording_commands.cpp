// `combmap recording to-bag MANIFEST.csv OUT.bag`: converts a folder recording to a ROS 1 bag.
// The conversion is the pipeline gantry.folder -> gantry.record_rosbag, run here like any
// other, so the CLI links no ROS code (the bag code lives in the gantry plugin, C++17).

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <iostream>

#include "cli_common.hpp"
#include "combmap/csv.hpp"
#include "combmap/runtime.hpp"
#include "combmap/season_time.hpp"

namespace combmap::cli {

namespace fs = std::filesystem;

namespace {

struct ToBagArgs {
  std::string manifest;
  std::string bag;
  std::string image_topic;  // default: by --compressed, as image_transport names them
  std::string position_topic = "/hive_2/xy_0/xy_position";
  std::string scan_start_topic = "/combmap/scan_start";
  std::string position_units = "m";
  std::string compression = "none";
  bool compressed = false;
  bool strict = false;
  bool quiet = false;
  // The recording's season epoch (its pipeline's season_epoch): bag stamps are epoch + time_days.
  // Empty: the one the manifest's time_utc column implies, else the Unix epoch.
  std::string epoch;
  std::vector<std::string> plugin_path;
};

// The season epoch a manifest was recorded under: its first row's time_utc - time_days, to the
// whole second (time_utc is rounded to the millisecond; an epoch is a whole second). Empty when
// the manifest has no time_utc column (written before it had one, or by another tool).
std::string EpochOfManifest(const fs::path& manifest) {
  std::ifstream in(manifest);
  std::string line;
  std::vector<std::string> header, row;
  while (std::getline(in, line) && csv::Trim(line).empty()) {
  }
  csv::DropByteOrderMark(&line);
  if (!csv::SplitRecord(line, &header)) return "";
  while (std::getline(in, line) && csv::Trim(line).empty()) {
  }
  if (!in || !csv::SplitRecord(line, &row)) return "";
  const auto field = [&](const char* name) -> std::string {
    for (std::size_t i = 0; i < header.size() && i < row.size(); ++i) {
      if (csv::Trim(header[i]) == name) return csv::Trim(row[i]);
    }
    return "";
  };
  double time_days = 0;
  const std::string time_utc = field("time_utc");
  if (time_utc.empty() || !csv::ParseNumber(field("time_days"), &time_days)) return "";
  try {
    return FormatIsoUtc(std::round(ParseIsoUtc(time_utc) - time_days * 86400.0));
  } catch (const std::invalid_argument&) {
    return "";  // gantry.folder ignores time_utc too; the Unix epoch then
  }
}

int ToBag(const ToBagArgs& args) {
  const fs::path manifest = fs::absolute(args.manifest);
  std::string epoch = args.epoch.empty() ? EpochOfManifest(manifest) : args.epoch;
  if (epoch.empty()) epoch = "1970-01-01T00:00:00Z";
  const fs::path bag = fs::absolute(args.bag);
  const std::string image_topic = !args.image_topic.empty() ? args.image_topic
                                  : args.compressed         ? "/hive_2/xy_0/camera/image_mono/compressed"
                                                            : "/hive_2/xy_0/camera/image_mono";
  YAML::Node pipeline;
  pipeline["version"] = kPipelineVersion;
  pipeline["season_epoch"] = epoch;
  YAML::Node source;
  source["id"] = "recording";
  source["stage"] = "gantry.folder";
  source["params"]["manifest"] = manifest.string();
  source["params"]["strict"] = args.strict;
  YAML::Node sink;
  sink["id"] = "bag";
  sink["stage"] = "gantry.record_rosbag";
  sink["inputs"]["tile"] = "recording/tile";
  sink["params"]["bag"] = bag.string();
  sink["params"]["image_topic"] = image_topic;
  sink["params"]["position_topic"] = args.position_topic;
  sink["params"]["scan_start_topic"] = args.scan_start_topic;
  sink["params"]["position_units"] = args.position_units;
  sink["params"]["compressed"] = args.compressed;
  sink["params"]["compression"] = args.compression;
  pipeline["nodes"].push_back(source);
  pipeline["nodes"].push_back(sink);

  Diagnostics d;
  const PipelineSpec spec = ParsePipelineText(YAML::Dump(pipeline), "<recording to-bag>", &d);
  const PluginRegistry registry(SearchPath(args.plugin_path));
  ValidatePipeline(spec, registry, &d);
  d.ThrowIfAny("recording to-bag: invalid options");

  RunOptions options;
  options.output_dir = bag.parent_path();
  options.quiet = args.quiet;
  options.write_files = false;  // the output directory is the user's, not a run directory
  StopRunOnInterrupt();
  const RunSummary summary = RunPipeline(spec, registry, options);
  if (summary.error) {
    std::cerr << "error: " << summary.error->ToString() << "\n";
    return kExitRunFailed;
  }
  if (summary.status == "interrupted") {
    std::cerr << fmt::format("interrupted after {} tiles; {} holds them\n", summary.messages_done, bag.string());
    return kExitInterrupted;
  }
  double skipped = 0;
  if (const NodeSummary* n = summary.FindNode("recording")) {
    if (auto it = n->metrics.find("tiles_skipped"); it != n->metrics.end()) skipped = it->second.value;
  }
  std::cout << fmt::format("wrote {}: {} tiles ({} skipped)\n", bag.string(), summary.messages_done, skipped);
  std::cout << fmt::format(
      "read it back with (a bag has no pixel scale: add scale_mm_per_px, the manifest's column; with the\n"
      "pipeline's season_epoch: {}, gantry.rosbag gives back the manifest's time_days):\n"
      "  - id: gantry\n    stage: gantry.rosbag\n"
      "    params: {{bag: {}, image_topic: {}, position_topic: {}, position_units: {}, scan_start_topic: '{}'}}\n",
      spec.season_epoch, bag.string(), image_topic, args.position_topic, args.position_units, args.scan_start_topic);
  return kExitOk;
}

}  // namespace

void AddRecordingCommands(CLI::App& app, Command* run) {
  auto* recording = app.add_subcommand("recording", "convert recorded scans between formats");
  recording->require_subcommand(1);

  auto args = std::make_shared<ToBagArgs>();
  auto* to_bag = recording->add_subcommand(
      "to-bag", "convert a folder recording (manifest CSV + images) to a ROS 1 bag that gantry.rosbag reads");
  to_bag->add_option("manifest", args->manifest, "the recording's manifest CSV")->required()->check(CLI::ExistingFile);
  to_bag->add_option("bag", args->bag, "the bag to write (overwritten)")->required();
  to_bag->add_option("--image-topic", args->image_topic,
                     "image topic (default /hive_2/xy_0/camera/image_mono, with --compressed .../compressed)");
  to_bag->add_option("--position-topic", args->position_topic, "geometry_msgs/PoseStamped topic")
      ->capture_default_str();
  to_bag->add_option("--scan-start-topic", args->scan_start_topic,
                     "std_msgs/Header (seq = scan id) at each scan's first tile; '' for none")
      ->capture_default_str();
  to_bag->add_option("--position-units", args->position_units, "unit of the positions written")
      ->check(CLI::IsMember({"m", "mm"}))
      ->capture_default_str();
  to_bag->add_flag("--compressed", args->compressed,
                   "sensor_msgs/CompressedImage (PNG, lossless) instead of sensor_msgs/Image mono8");
  to_bag->add_option("--compression", args->compression, "bag chunk compression")
      ->check(CLI::IsMember({"none", "lz4", "bz2"}))
      ->capture_default_str();
  to_bag->add_flag("--strict", args->strict, "stop at the first unusable manifest row instead of skipping it");
  to_bag->add_flag("--quiet,-q", args->quiet, "no progress lines");
  AddSeasonEpochOption(to_bag, &args->epoch,
                       "the recording's season epoch, ISO-8601 UTC: bag stamps are epoch + time_days (default: what the "
                       "manifest's time_utc column implies, else 1970-01-01)");
  AddPluginPathOption(to_bag, &args->plugin_path);
  to_bag->callback([run, args] { *run = [args] { return ToBag(*args); }; });
}

}  // namespace combmap::cli

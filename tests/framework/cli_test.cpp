// The combmap CLI as a user runs it: validate, inspect, compare, and Ctrl-C.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "test_util.hpp"

using combmap::test::Fixture;
using combmap::test::RunCli;

namespace {
std::string TestPlugins() { return "--plugin-path " + combmap::testing::TestPluginDir("testing").string(); }
}  // namespace

TEST_CASE("combmap validate reports every error with file:line:column and exits 2") {
  const auto r = RunCli("validate " + Fixture("invalid/many_errors.yaml").string() + " " + TestPlugins());
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("many_errors.yaml:5:21: error:") != std::string::npos);
  CHECK(r.output.find("3 errors") != std::string::npos);
}

TEST_CASE("combmap inspect lists stages and shows a stage's ports and parameters") {
  const auto all = RunCli("inspect " + TestPlugins());
  CHECK(all.exit_code == 0);
  CHECK(all.output.find("testing.delay") != std::string::npos);
  CHECK(all.output.find("example.dark_spots") != std::string::npos);
  const auto one = RunCli("inspect example.dark_spots");
  CHECK(one.output.find("min_radius_mm") != std::string::npos);
  CHECK(one.output.find("(0, 50]") != std::string::npos);
  const auto json = RunCli("inspect example.dark_spots --json");
  CHECK(json.output.find("\"type\": \"Detections\"") != std::string::npos);
  const auto bad = RunCli("inspect example.dark_spot");
  CHECK(bad.exit_code == 3);
  CHECK(bad.output.find("did you mean 'example.dark_spots'?") != std::string::npos);
}

TEST_CASE("combmap inspect --plugin-path DIR STAGE shows that stage with its plugin's name and version") {
  const auto one = RunCli("inspect " + TestPlugins() + " testing.delay");
  CHECK(one.exit_code == 0);
  CHECK(one.output.find("testing.delay — ") == 0);
  CHECK(one.output.find("plugin: testing 1.0 (") != std::string::npos);
  CHECK(one.output.find("example.dark_spots") == std::string::npos);  // not the list of every stage
  const auto all = RunCli("inspect " + TestPlugins());
  CHECK(all.output.find("  testing 1.0 (") != std::string::npos);
  const auto json = RunCli("inspect " + TestPlugins() + " testing.delay --json");
  CHECK(json.output.find("\"plugin_name\": \"testing\"") != std::string::npos);
  CHECK(json.output.find("\"plugin_version\": \"1.0\"") != std::string::npos);
}

TEST_CASE("combmap inspect --plugin-path with a missing directory is an error naming it") {
  const auto r = RunCli("inspect --plugin-path /no/such/plugins testing.delay");
  CHECK(r.exit_code != 0);
  CHECK(r.output.find("/no/such/plugins") != std::string::npos);
}

TEST_CASE("combmap compare runs two variants on the same input and prints their metrics side by side") {
  combmap::testing::TempDir dir;
  const auto r = RunCli("compare " + Fixture("pipelines/compare_spots.yaml").string() +
                        " --variants strict,loose --quiet --out " + dir.path().string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const auto header = r.output.find("metric");
  REQUIRE(header != std::string::npos);
  CHECK(r.output.find("strict", header) != std::string::npos);
  CHECK(r.output.find("loose", header) != std::string::npos);
  CHECK(r.output.find("counts.cells ") != std::string::npos);
  CHECK(std::filesystem::exists(dir.path() / "compare.json"));
  CHECK(std::filesystem::exists(dir.path() / "strict" / "spot_counts.csv"));
  CHECK(std::filesystem::exists(dir.path() / "loose" / "spot_counts.csv"));
}

TEST_CASE("Ctrl-C finishes what is in flight, flushes and exits 130") {
  combmap::testing::TempDir dir;
  // The run raises SIGINT itself at tile 3.4: a signal sent after a sleep raced the start-up of a
  // loaded machine (it came before the handler and, in a background job, was ignored).
  const auto r = RunCli("run " + Fixture("pipelines/ctrl_c_run.yaml").string() + " " + TestPlugins() + " --quiet --out " +
                        dir.path().string());
  INFO(r.output);
  CHECK(r.exit_code == 130);
  std::ifstream keys(dir.path() / "keys.txt");
  std::string line, last;
  int n = 0;
  while (std::getline(keys, line)) {
    ++n;
    last = line;
  }
  CHECK(n > 10);
  CHECK(last == "end of stream");
  CHECK(std::filesystem::exists(dir.path() / "run_summary.json"));
}

TEST_CASE("SIGTERM is a first Ctrl-C: what is in flight finishes, sinks flush, the summary is written, exit 130") {
  combmap::testing::TempDir dir;
  const auto r = RunCli("run " + Fixture("pipelines/sigterm_run.yaml").string() + " " + TestPlugins() + " --quiet --out " +
                        dir.path().string());
  INFO(r.output);
  CHECK(r.exit_code == 130);
  std::ifstream keys(dir.path() / "keys.txt");
  std::string line, last;
  bool saw_tile_34 = false;
  while (std::getline(keys, line)) {
    saw_tile_34 = saw_tile_34 || line == "3 4";
    last = line;
  }
  CHECK(saw_tile_34);
  CHECK(last == "end of stream");
  std::ifstream summary(dir.path() / "run_summary.json");
  const std::string json((std::istreambuf_iterator<char>(summary)), std::istreambuf_iterator<char>());
  CHECK(json.find("\"status\": \"interrupted\"") != std::string::npos);
}

TEST_CASE("a stage that cannot be set up (here a missing manifest) exits 4, not the plugin-loading code 3") {
  combmap::testing::TempDir dir;
  const auto r = RunCli("run " + combmap::test::Fixture("pipelines/folder_missing_manifest.yaml").string() +
                        " --quiet --out " + dir.path().string());
  INFO(r.output);
  CHECK(r.exit_code == 4);
  CHECK(r.output.find("no_such_manifest.csv: cannot open the manifest") != std::string::npos);
}

TEST_CASE("combmap recording to-bag converts a folder recording and refuses a missing manifest") {
  combmap::testing::TempDir dir;
  // The fixture under a season_epoch: the manifest's time_utc counts from it.
  std::ifstream fixture(Fixture("pipelines/record_sim.yaml"));
  std::stringstream text;
  text << fixture.rdbuf();
  std::string pipeline = text.str();
  pipeline.replace(pipeline.find("version: 1\n"), 11, "version: 1\nseason_epoch: 2026-05-01T00:00:00Z\n");
  std::ofstream(dir.path() / "record_sim.yaml") << pipeline;
  const auto rec = RunCli("run " + (dir.path() / "record_sim.yaml").string() + " --quiet --out " + (dir.path() / "run").string());
  INFO(rec.output);
  REQUIRE(rec.exit_code == 0);
  const auto manifest = dir.path() / "run" / "recording" / "manifest.csv";
  REQUIRE(std::filesystem::exists(manifest));
  const auto bag = dir.path() / "scans.bag";
  const auto conv = RunCli("recording to-bag " + manifest.string() + " " + bag.string() + " --quiet");
  INFO(conv.output);
  CHECK(conv.exit_code == 0);
  // No --epoch: the epoch the manifest's time_utc implies, named for the pipeline that reads the bag.
  CHECK(conv.output.find("season_epoch: 2026-05-01T00:00:00.000Z") != std::string::npos);
  CHECK(std::filesystem::file_size(bag) > 1000);
  const auto missing = RunCli("recording to-bag " + (dir.path() / "nope.csv").string() + " " + bag.string());
  CHECK(missing.exit_code == 2);
  // --epoch: the stamps' epoch, named in the pipeline snippet it prints; a bad one is refused by name.
  const auto seasonal = RunCli("recording to-bag " + manifest.string() + " " + bag.string() + " --quiet --epoch 2026-06-01");
  CHECK(seasonal.exit_code == 0);
  CHECK(seasonal.output.find("season_epoch: 2026-06-01T00:00:00.000Z") != std::string::npos);
  const auto not_iso = RunCli("recording to-bag " + manifest.string() + " " + bag.string() + " --epoch 'May 2026'");
  CHECK(not_iso.exit_code == 2);
  CHECK(not_iso.output.find("--epoch") != std::string::npos);
  CHECK(not_iso.output.find("'May 2026' is not an ISO-8601 time") != std::string::npos);
  const auto too_early = RunCli("recording to-bag " + manifest.string() + " " + bag.string() + " --epoch 1960-01-01");
  CHECK(too_early.exit_code == 2);
  CHECK(too_early.output.find("--epoch") != std::string::npos);
  CHECK(too_early.output.find("'1960-01-01' is out of range") != std::string::npos);
}

TEST_CASE("combmap dataset export writes COCO detection sets and names a mistyped parameter") {
  combmap::testing::TempDir dir;
  const auto r = RunCli("dataset export --kind detection --out " + dir.path().string() +
                        " --set image_width_px=320 --set image_height_px=240 --set tile_overlap=0.2 --set days=1"
                        " --set max_tiles_per_scan=3");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  CHECK(std::filesystem::exists(dir.path() / "detection" / "annotations" / "train.json"));
  CHECK(std::filesystem::exists(dir.path() / "detection" / "README.md"));
  const auto bad = RunCli("dataset export --kind detection --out " + dir.path().string() + " --set image_widht_px=320");
  CHECK(bad.exit_code == 2);
  CHECK(bad.output.find("did you mean 'image_width_px'?") != std::string::npos);
}

TEST_CASE("docs/stages.md is what combmap inspect --markdown prints (regenerate it when a stage changes)") {
  const auto r = RunCli("inspect --markdown");
  REQUIRE(r.exit_code == 0);
  std::ifstream in(std::filesystem::path(COMBMAP_FIXTURE_DIR) / ".." / ".." / "docs" / "stages.md");
  std::stringstream doc;
  doc << in.rdbuf();
  CHECK_MESSAGE(doc.str() == r.output, "run: build/bin/combmap inspect --markdown > docs/stages.md");
}

TEST_CASE("every shipped pipeline validates, variants included") {
  const auto dir = std::filesystem::path(COMBMAP_FIXTURE_DIR) / ".." / ".." / "pipelines";
  int n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".yaml") continue;
    ++n;
    const auto r = RunCli("validate " + entry.path().string());
    INFO(entry.path().string() << "\n" << r.output);
    CHECK(r.exit_code == 0);
  }
  CHECK(n >= 5);
}

TEST_CASE("combmap validate --deep makes every stage of every shipped pipeline and variant, loading its models") {
  const auto dir = std::filesystem::path(COMBMAP_FIXTURE_DIR) / ".." / ".." / "pipelines";
  int n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".yaml") continue;
    ++n;
    const auto r = RunCli("validate --deep " + entry.path().string());
    INFO(entry.path().string() << "\n" << r.output);
    CHECK(r.exit_code == 0);
    CHECK(r.output.find("every stage made, models loaded") != std::string::npos);
  }
  CHECK(n >= 5);
}

TEST_CASE("combmap validate --deep names a missing or a corrupt model with its node; plain validate reads no model") {
  combmap::testing::TempDir dir;
  {
    std::ofstream(dir.path() / "corrupt.onnx") << "not an ONNX file at all\n";
    std::ofstream(dir.path() / "corrupt.yaml") << "version: 1\nnodes:\n"
                                                "  - {id: gantry, stage: gantry.sim, params: {max_scans: 1}}\n"
                                                "  - {id: detect, stage: detect_yolo.onnx, inputs: {tile: gantry/tile},\n"
                                                "     params: {model: corrupt.onnx}}\n";
    std::ofstream(dir.path() / "missing.yaml") << "version: 1\nnodes:\n"
                                                "  - {id: gantry, stage: gantry.sim, params: {max_scans: 1}}\n"
                                                "  - {id: classify, stage: classify.xresnet, inputs: {tile: gantry/tile,\n"
                                                "     detections: detect/detections}, params: {model: no_such_classifier.onnx}}\n"
                                                "  - {id: detect, stage: detect_cht.hough, inputs: {tile: gantry/tile}}\n";
  }
  const auto corrupt = (dir.path() / "corrupt.yaml").string();
  CHECK(RunCli("validate " + corrupt).exit_code == 0);  // parameters alone are fine
  const auto deep = RunCli("validate --deep " + corrupt);
  INFO(deep.output);
  CHECK(deep.exit_code == 2);
  CHECK(deep.output.find("node 'detect': stage 'detect_yolo.onnx'") != std::string::npos);
  CHECK(deep.output.find((dir.path() / "corrupt.onnx").string()) != std::string::npos);
  CHECK(deep.output.find("corrupt.yaml:4") != std::string::npos);  // the line of the node's stage

  const auto missing = RunCli("validate --deep " + (dir.path() / "missing.yaml").string());
  INFO(missing.output);
  CHECK(missing.exit_code == 2);
  CHECK(missing.output.find("node 'classify': stage 'classify.xresnet'") != std::string::npos);
  CHECK(missing.output.find("no_such_classifier.onnx") != std::string::npos);
  CHECK(missing.output.find("1 node(s) cannot be made") != std::string::npos);
}

TEST_CASE("combmap register finds the shift between two crops of one texture and refuses a missing image") {
  // Two 400 x 300 crops of one smoothed random texture, the second 57 px right and 23 px down;
  // the prior is off by (+8, -5) px, inside the default 1.3 mm window at 67 um/px.
  combmap::testing::TempDir dir;
  std::vector<unsigned char> texture(700 * 400);
  unsigned state = 12345;
  for (auto& v : texture) v = static_cast<unsigned char>((state = state * 1103515245u + 12345u) >> 24);
  auto write_crop = [&](const std::filesystem::path& file, int x0, int y0) {
    std::ofstream out(file, std::ios::binary);
    out << "P5\n400 300\n255\n";
    for (int y = y0; y < y0 + 300; ++y)
      for (int x = x0; x < x0 + 400; ++x) {
        // A 3 x 3 box blur keeps the correlation peak a few pixels wide, like a real image.
        int sum = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) sum += texture[(y + dy) * 700 + x + dx];
        out.put(static_cast<char>(sum / 9));
      }
  };
  write_crop(dir.path() / "a.pgm", 10, 10);
  write_crop(dir.path() / "b.pgm", 67, 33);
  const double s = 0.067;
  const auto r = RunCli("register " + (dir.path() / "a.pgm").string() + " " + (dir.path() / "b.pgm").string() +
                        " --method ncc --scale 67 --prior " + std::to_string((57 + 8) * s) + "," + std::to_string((23 - 5) * s) +
                        " --overlay " + (dir.path() / "aligned.png").string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const auto number_after = [&](const std::string& key, int index) {
    auto at = r.output.find("\"" + key + "\"");
    REQUIRE(at != std::string::npos);
    at = r.output.find('[', at);
    for (int i = 0; i < index; ++i) at = r.output.find(',', at + 1);
    return std::stod(r.output.substr(at + 1));
  };
  CHECK(number_after("translation_px", 0) == doctest::Approx(-8).epsilon(0.05));
  CHECK(number_after("translation_px", 1) == doctest::Approx(5).epsilon(0.05));
  CHECK(r.output.find("\"rejected\": false") != std::string::npos);
  CHECK(std::filesystem::exists(dir.path() / "aligned.png"));
  const auto missing = RunCli("register " + (dir.path() / "nope.png").string() + " " + (dir.path() / "b.pgm").string() +
                              " --scale 67 --prior 1,2");
  CHECK(missing.exit_code == 2);
  CHECK(missing.output.find("nope.png: cannot read the image") != std::string::npos);
}

TEST_CASE("combmap eval classification prints Tab. 5 with the filter's ceiling and writes its matrices and the noise sweep") {
  combmap::testing::TempDir dir;
  const std::string data = (dir.path() / "data").string(), out = (dir.path() / "eval").string();
  const auto exported = RunCli("dataset export --kind classification --out " + data +
                               " --seed 3 --set days=3 --set season_days=3 --set scans_per_day=1"
                               " --set scan_region_side0_mm=[180,100,200,115] --set views_per_scan=1");
  INFO(exported.output);
  REQUIRE(exported.exit_code == 0);
  const auto r = RunCli("eval classification --dataset " + data + " --split test --repeats 1 --out " + out);
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  for (const char* row : {"XResNet-18 ", "XResNet-18 + TF", "true class + TF", "noise sweep"})
    CHECK(r.output.find(row) != std::string::npos);
  namespace fs = std::filesystem;
  for (const char* f : {"confusion_matrix.csv", "confusion_matrix_filtered.csv", "noise_sweep.png", "summary.json"})
    CHECK(fs::exists(fs::path(out) / f));
  // One sweep row per p in 0, 0.05, ..., 0.7; every observation in the confusion matrix once (a
  // class absent from the split gets a single count on its diagonal: a valid sensor-model row).
  std::ifstream sweep(fs::path(out) / "noise_sweep.csv");
  int sweep_rows = -1;
  for (std::string line; std::getline(sweep, line);) ++sweep_rows;
  CHECK(sweep_rows == 15);
  std::ifstream cm(fs::path(out) / "confusion_matrix.csv");
  std::string line;
  std::getline(cm, line);
  long total = 0;
  int absent_classes = 0;
  while (std::getline(cm, line)) {
    std::stringstream ss(line);
    std::string cell;
    std::getline(ss, cell, ',');  // the true class
    const std::string cls = cell;
    long row = 0;
    while (std::getline(ss, cell, ',')) row += std::stol(cell);
    // The per-class table prints n for each class: "<class>   0 " marks one absent from the split.
    if (r.output.find("\n" + cls + std::string(14 - cls.size(), ' ') + "      0 ") != std::string::npos) {
      CHECK(row == 1);
      ++absent_classes;
    } else {
      total += row;
    }
  }
  CHECK(absent_classes == 3);  // this tiny export has no pollen, nectar or honey in its test split
  const auto n = std::stol(r.output.substr(0, r.output.find(" observations of")));
  CHECK(n > 20);
  CHECK(total == n);
  std::stringstream summary;
  summary << std::ifstream(fs::path(out) / "summary.json").rdbuf();
  CHECK(summary.str().find("\"truth_filter\"") != std::string::npos);

  // filter_errors.csv lists exactly the observations off the diagonal of each ceiling matrix.
  const auto off_diagonal = [&](const std::string& file) {
    std::ifstream in(fs::path(out) / file);
    std::string row_line;
    std::getline(in, row_line);
    long wrong = 0;
    for (int k = 0; std::getline(in, row_line); ++k) {
      std::stringstream ss(row_line);
      std::string cell;
      std::getline(ss, cell, ',');
      for (int j = 0; std::getline(ss, cell, ','); ++j)
        if (j != k) wrong += std::stol(cell);
    }
    return wrong;
  };
  std::map<std::string, long> listed;
  std::ifstream errors(fs::path(out) / "filter_errors.csv");
  std::getline(errors, line);
  CHECK(line.rfind("model,input,sequence_id,time_days,class,answer", 0) == 0);
  while (std::getline(errors, line)) ++listed[line.substr(0, line.find(',', line.find(',') + 1))];
  for (const char* model : {"thesis", "variable"})
    CHECK(listed[std::string(model) + ",truth"] == off_diagonal(std::string("confusion_matrix_ceiling_") + model + ".csv"));

  const auto bad = RunCli("eval classification --dataset " + data + " --split nope --out " + out);
  CHECK(bad.exit_code != 0);
  CHECK(bad.output.find("nope") != std::string::npos);
}

TEST_CASE("combmap run of a pipeline without nodes fails at validation and still writes run_summary.json") {
  combmap::testing::TempDir dir;
  const auto pipeline = dir.path() / "empty.yaml";
  std::ofstream(pipeline) << "version: 1\nnodes: []\n";
  const auto r = RunCli("run " + pipeline.string() + " --quiet --out " + (dir.path() / "out").string());
  INFO(r.output);
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("no source stage") != std::string::npos);
  std::ifstream summary(dir.path() / "out" / "run_summary.json");
  const std::string json((std::istreambuf_iterator<char>(summary)), std::istreambuf_iterator<char>());
  CHECK(json.find("\"status\": \"failed\"") != std::string::npos);
  CHECK(json.find("no source stage") != std::string::npos);
}

TEST_CASE("an --out that cannot be written is refused before the first tile, exit 2") {
  const auto r = RunCli("run " + Fixture("pipelines/long_run.yaml").string() + " " + TestPlugins() + " --quiet --out /proc/self");
  INFO(r.output);
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("output directory '/proc/self' is not writable") != std::string::npos);
}

TEST_CASE("combmap detect on several images reports a damaged or absurd one and detects the others") {
  combmap::testing::TempDir dir;
  const auto rec = RunCli("run " + Fixture("pipelines/record_sim.yaml").string() + " --quiet --out " + dir.path().string());
  REQUIRE(rec.exit_code == 0);
  const auto tiles = dir.path() / "recording" / "scan_000000";
  const std::string good_a = (tiles / "tile_0000.png").string(), good_b = (tiles / "tile_0001.png").string();
  const cv::Mat image = cv::imread(good_a, cv::IMREAD_GRAYSCALE);
  REQUIRE_FALSE(image.empty());
  std::vector<std::uint8_t> jpeg;
  cv::imencode(".jpg", image, jpeg);
  const auto truncated = dir.path() / "truncated.jpg";
  std::ofstream(truncated, std::ios::binary).write(reinterpret_cast<const char*>(jpeg.data()),
                                                   static_cast<std::streamsize>(jpeg.size() / 2));
  const auto tiny = dir.path() / "tiny.png";
  cv::imwrite(tiny.string(), cv::Mat(1, 1, CV_8UC1, cv::Scalar(128)));
  const auto out = dir.path() / "detections";
  const auto r = RunCli("detect --scale 67 --out " + out.string() + " " + good_a + " " + truncated.string() + " " +
                        tiny.string() + " " + good_b);
  INFO(r.output);
  CHECK(r.exit_code == 1);
  CHECK(r.output.find(truncated.string() + ": cannot be decoded: damaged JPEG: Premature end of JPEG file; skipped") !=
        std::string::npos);
  CHECK(r.output.find(tiny.string() + ": the image is 1 x 1 px") != std::string::npos);
  CHECK(r.output.find(good_b + ": ") != std::string::npos);  // the image after the bad ones was detected
  const auto images = nlohmann::json::parse(std::ifstream(out / "images.json"));
  CHECK(images.size() == 2);
}

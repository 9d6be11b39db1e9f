// `combmap register`: register one pair of tiles, for users debugging their own data. Prints the
// result as JSON (translation in mm and px, criterion value, rejected or not, and for the cell
// methods the correspondences); `--overlay` draws the pair aligned in false colour.

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <iostream>
#include <map>
#include <optional>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cli_common.hpp"
#include "detector_stages.hpp"
#include "combmap/options_yaml.hpp"
#include "combmap/registration/cell_registration.hpp"
#include "combmap/registration/image_registration.hpp"

namespace combmap::cli {

namespace fs = std::filesystem;

namespace {

struct RegisterArgs {
  std::string fixed, moving;
  std::string method = "ncc";
  std::vector<double> prior_mm;
  double scale_um_per_px = 0;
  std::string overlay;
  std::vector<std::string> overrides;         // the method's parameters
  std::vector<std::string> detect_overrides;  // the CHT detector's (cell methods)
  std::string model = "cell_descriptor.onnx";
  std::vector<std::string> plugin_path;
};

// An empty image when the file is missing or not an image (the caller reports it).
Tile ReadTile(const std::string& file, int index, double scale_mm_per_px, const Eigen::Vector2d& position_mm) {
  Tile t;
  t.tile_index = index;
  t.scale_mm_per_px = scale_mm_per_px;
  t.camera_position_mm = position_mm;
  if (fs::is_regular_file(file)) t.image = cv::imread(file, cv::IMREAD_GRAYSCALE);
  return t;
}

template <class Options>
Options MethodOptions(const std::vector<std::string>& overrides, const std::string& method, const std::string& example) {
  Diagnostics d;
  const auto sources = CommandLineParams("", overrides, example, &d);
  Options options;
  for (std::size_t i = 0; i < sources.size(); ++i) {
    LoadOptions(sources[i].params, sources[i].file, "method " + method, &options, &d, i + 1 == sources.size());
  }
  d.ThrowIfAny("invalid parameters for --method " + method);
  return options;
}

std::vector<registration::CellPoint> CellPoints(const Tile& tile, const Detections& d, const std::vector<Descriptor>* descriptors) {
  std::vector<registration::CellPoint> points;
  for (std::size_t i = 0; i < d.cells.size(); ++i) {
    registration::CellPoint p;
    p.position_mm = tile.PixelToHive_mm(d.cells[i].centre_px);
    p.id = static_cast<std::int64_t>(i);
    if (descriptors) p.descriptor = &(*descriptors)[i];
    points.push_back(p);
  }
  return points;
}

// Fixed in magenta, moving in green at its registered place: where they agree the overlap is grey.
void WriteOverlay(const std::string& file, const Tile& fixed, const Tile& moving, const Eigen::Vector2d& offset_px,
                  const Correspondences* cells, const Detections* fixed_cells, const Detections* moving_cells) {
  cv::Mat b = moving.image;
  if (std::abs(moving.scale_mm_per_px - fixed.scale_mm_per_px) > 1e-12) {
    const double f = moving.scale_mm_per_px / fixed.scale_mm_per_px;
    cv::resize(moving.image, b, cv::Size(), f, f, cv::INTER_AREA);
  }
  const double x0 = std::min(0.0, offset_px.x()), y0 = std::min(0.0, offset_px.y());
  const double x1 = std::max<double>(fixed.image.cols, offset_px.x() + b.cols);
  const double y1 = std::max<double>(fixed.image.rows, offset_px.y() + b.rows);
  const cv::Size size(static_cast<int>(std::ceil(x1 - x0)), static_cast<int>(std::ceil(y1 - y0)));
  auto place = [&](const cv::Mat& img, double dx, double dy) {
    cv::Mat out;
    const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, dx - x0, 0, 1, dy - y0);
    cv::warpAffine(img, out, m, size, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
    return out;
  };
  const cv::Mat a_on = place(fixed.image, 0, 0), b_on = place(b, offset_px.x(), offset_px.y());
  cv::Mat overlay;
  cv::merge(std::vector<cv::Mat>{a_on, b_on, a_on}, overlay);  // BGR: magenta = fixed, green = moving
  if (cells && fixed_cells && moving_cells) {
    const double f = moving.scale_mm_per_px / fixed.scale_mm_per_px;
    for (const auto& p : cells->pairs) {
      const auto& fc = fixed_cells->cells.at(static_cast<std::size_t>(p.fixed_id));
      const auto& mc = moving_cells->cells.at(static_cast<std::size_t>(p.moving_index));
      const cv::Point2d a(fc.centre_px.x() - x0, fc.centre_px.y() - y0);
      const cv::Point2d m(mc.centre_px.x() * f + offset_px.x() - x0, mc.centre_px.y() * f + offset_px.y() - y0);
      cv::circle(overlay, a, cvRound(fc.radius_px), cv::Scalar(255, 255, 0), 2, cv::LINE_AA);
      cv::line(overlay, a, m, cv::Scalar(0, 0, 255), 2, cv::LINE_AA);
    }
  }
  if (!cv::imwrite(file, overlay)) throw std::runtime_error(file + ": cannot write the overlay");
}

int Register(const RegisterArgs& args) {
  if (args.prior_mm.size() != 2) throw std::invalid_argument("--prior takes DX_MM,DY_MM (the moving image's position minus the fixed one's)");
  const double scale = args.scale_um_per_px / 1000.0;
  const Tile fixed = ReadTile(args.fixed, 0, scale, {0, 0});
  const Tile moving = ReadTile(args.moving, 1, scale, {args.prior_mm[0], args.prior_mm[1]});
  for (const auto* t : {&fixed, &moving}) {
    if (t->image.empty()) {
      std::cerr << "error: " << (t == &fixed ? args.fixed : args.moving) << ": cannot read the image (missing, or not an image)\n";
      return kExitInvalid;
    }
  }

  nlohmann::json out;
  out["method"] = args.method;
  out["fixed"] = args.fixed;
  out["moving"] = args.moving;
  out["scale_um_per_px"] = args.scale_um_per_px;
  out["prior_mm"] = args.prior_mm;

  Correspondences result;
  std::optional<Detections> fixed_cells, moving_cells;
  if (args.method == "ncc" || args.method == "sift") {
    registration::ImageRegistrationResult r;
    if (args.method == "ncc") {
      r = registration::RegisterTilesNcc(fixed, moving,
                                         MethodOptions<registration::NccOptions>(args.overrides, "ncc", "search_window_mm=2"));
    } else {
      r = registration::RegisterTilesSift(fixed, moving,
                                          MethodOptions<registration::SiftOptions>(args.overrides, "sift", "search_window_mm=2"));
    }
    result = registration::ToCorrespondences(fixed, moving, r);
    out["at_window_edge"] = r.at_window_edge;
  } else {
    auto options = MethodOptions<registration::CellRegistrationOptions>(args.overrides, args.method, "g_threshold_mm=4.1");
    options.criterion = args.method == "cells-spatial" ? RegistrationCriterion::kSpatial : RegistrationCriterion::kVisual;
    PluginRegistry registry(SearchPath(args.plugin_path));
    const auto detector = MakeSingleStage(registry, DetectorStage("cht"), "CHT detector", args.detect_overrides,
                                          "name=value", fs::current_path());
    fixed_cells = detector->Process(fixed.key(), {{"tile", Packet::Make(fixed)}}).Require<Detections>("detections");
    moving_cells = detector->Process(moving.key(), {{"tile", Packet::Make(moving)}}).Require<Detections>("detections");
    std::optional<CellDescriptors> fixed_d, moving_d;
    if (options.criterion == RegistrationCriterion::kVisual) {
      const auto describer = MakeSingleStage(registry, "describe_cells.xresnet", "cell descriptor net",
                                             {"model=" + args.model}, "name=value", fs::current_path());
      fixed_d = describer
                    ->Process(fixed.key(), {{"tile", Packet::Make(fixed)}, {"detections", Packet::Make(*fixed_cells)}})
                    .Require<CellDescriptors>("descriptors");
      moving_d = describer
                     ->Process(moving.key(), {{"tile", Packet::Make(moving)}, {"detections", Packet::Make(*moving_cells)}})
                     .Require<CellDescriptors>("descriptors");
    }
    const registration::CellIndex index(CellPoints(fixed, *fixed_cells, fixed_d ? &fixed_d->descriptors : nullptr));
    result = registration::RegisterCells(index, CellPoints(moving, *moving_cells, moving_d ? &moving_d->descriptors : nullptr),
                                         options);
    result.moving = moving.key();
    result.fixed = fixed.key();
    out["detections"] = {{"fixed", fixed_cells->cells.size()}, {"moving", moving_cells->cells.size()}};
  }

  const Eigen::Vector2d prior(args.prior_mm[0], args.prior_mm[1]);
  const Eigen::Vector2d offset_mm = prior + result.translation_mm;
  out["translation_mm"] = {result.translation_mm.x(), result.translation_mm.y()};
  out["translation_px"] = {result.translation_mm.x() / scale, result.translation_mm.y() / scale};
  out["offset_mm"] = {offset_mm.x(), offset_mm.y()};
  out["offset_px"] = {offset_mm.x() / scale, offset_mm.y() / scale};
  const char* criterion = result.criterion == RegistrationCriterion::kImage ? "image"
                                                                            : registration::CriterionName(result.criterion);
  out["criterion"] = criterion;
  out["criterion_value"] = result.criterion_value;
  out["rejected"] = result.rejected;
  if (fixed_cells) {
    nlohmann::json pairs = nlohmann::json::array();
    for (const auto& p : result.pairs) {
      const auto& m = moving_cells->cells.at(static_cast<std::size_t>(p.moving_index));
      const auto& f = fixed_cells->cells.at(static_cast<std::size_t>(p.fixed_id));
      pairs.push_back({{"moving", p.moving_index}, {"fixed", p.fixed_id},
                       {"moving_px", {m.centre_px.x(), m.centre_px.y()}}, {"fixed_px", {f.centre_px.x(), f.centre_px.y()}},
                       {"distance_mm", p.distance_mm}, {"cosine_distance", p.cosine_distance}});
    }
    out["correspondences"] = pairs;
  }
  if (!args.overlay.empty()) {
    // Moving pixel u lies on fixed pixel u + offset / scale (+ the difference of the image centres).
    const Eigen::Vector2d half_fixed(fixed.image.cols * 0.5, fixed.image.rows * 0.5);
    const Eigen::Vector2d half_moving(moving.image.cols * 0.5, moving.image.rows * 0.5);
    WriteOverlay(args.overlay, fixed, moving, offset_mm / scale + half_fixed - half_moving,
                 fixed_cells ? &result : nullptr, fixed_cells ? &*fixed_cells : nullptr,
                 moving_cells ? &*moving_cells : nullptr);
    out["overlay"] = args.overlay;
  }
  std::cout << out.dump(2) << "\n";
  return kExitOk;
}

}  // namespace

void AddRegisterCommand(CLI::App& app, Command* run) {
  auto args = std::make_shared<RegisterArgs>();
  auto* cmd = app.add_subcommand("register", "register one pair of overlapping tiles (JSON result, optional overlay)");
  cmd->add_option("fixed", args->fixed, "the fixed image")->required();
  cmd->add_option("moving", args->moving, "the moving image")->required();
  cmd->add_option("--method", args->method, "ncc, sift, cells-spatial or cells-visual")
      ->check(CLI::IsMember({"ncc", "sift", "cells-spatial", "cells-visual"}));
  cmd->add_option("--prior", args->prior_mm, "DX_MM,DY_MM: odometry position of the moving image minus the fixed one's")
      ->required()
      ->delimiter(',')
      ->expected(2);
  cmd->add_option("--scale", args->scale_um_per_px, "pixel size of both images on the comb, um/px (e.g. 67)")
      ->required()
      ->check(CLI::Range(1.0, 1000.0));
  cmd->add_option("--overlay", args->overlay, "write the pair aligned to this picture (fixed magenta, moving green)");
  AddSetOption(cmd, &args->overrides, "a parameter of the method: name=value (repeatable; see docs/registration.md)");
  cmd->add_option("--detect-set", args->detect_overrides, "cell methods: a CHT detector parameter, name=value (repeatable)");
  cmd->add_option("--model", args->model, "cells-visual: the descriptor net (ONNX with its .yaml sidecar)");
  AddPluginPathOption(cmd, &args->plugin_path);
  cmd->callback([run, args] { *run = [args] { return Register(*args); }; });
}

}  // namespace combmap::cli

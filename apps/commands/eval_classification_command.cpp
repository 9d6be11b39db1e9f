// `combmap eval classification`: the classifier alone and with the temporal filter on the cell
// sequences of a classification export (thesis Tab. 5), for both transition models (variable and
// thesis) with each one's ceiling (the filter told the true class), the confusion matrix the
// filter's sensor model reads, the noise sweep of Fig. 19 for both as CSV and PNG, and the fit of
// the sensor model's noise on the split.

#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "combmap/classifier/cell_classifier.hpp"
#include "cli_common.hpp"
#include "combmap/eval/classification_metrics.hpp"
#include "combmap/eval/plot.hpp"
#include "combmap/filter/cell_filter.hpp"
#include "combmap/filter/confusion_matrix.hpp"
#include "combmap/model_path.hpp"
#include "filter_args.hpp"

namespace combmap::cli {

namespace fs = std::filesystem;

namespace {

struct Observation {
  std::string file;
  std::int64_t sequence = 0;
  double time_days = 0;
  ObservationClass truth = ObservationClass::kOther;
  ClassProbabilities probabilities{};
  ObservationClass predicted = ObservationClass::kOther;
};

// labels.csv of one split, in file order (grouped by sequence, sorted by time within it).
std::vector<Observation> ReadLabels(const fs::path& dir, const std::string& split) {
  const fs::path path = dir / split / "labels.csv";
  std::ifstream in(path);
  if (!in) throw std::runtime_error(fmt::format("cannot read {} (expected the classification/ folder of `combmap dataset export`)", path.string()));
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error(path.string() + ": empty file");
  const auto header = SplitCsv(line);
  const auto column = [&](const char* name) {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return i;
    throw std::runtime_error(fmt::format("{}:1: no column '{}'", path.string(), name));
  };
  const auto c_file = column("file"), c_seq = column("sequence_id"), c_time = column("time_days"), c_class = column("class");
  std::vector<Observation> rows;
  for (int line_no = 2; std::getline(in, line); ++line_no) {
    if (line.empty()) continue;
    const auto f = SplitCsv(line);
    if (f.size() != header.size())
      throw std::runtime_error(fmt::format("{}:{}: {} columns, expected {}", path.string(), line_no, f.size(), header.size()));
    Observation o;
    o.file = f[c_file];
    try {
      o.sequence = std::stoll(f[c_seq]);
      o.time_days = std::stod(f[c_time]);
    } catch (const std::exception&) {
      throw std::runtime_error(fmt::format("{}:{}: sequence_id '{}' or time_days '{}' is not a number", path.string(), line_no,
                                           f[c_seq], f[c_time]));
    }
    const auto c = ParseObservationClass(f[c_class]);
    if (!c) throw std::runtime_error(fmt::format("{}:{}: unknown class '{}'", path.string(), line_no, f[c_class]));
    o.truth = *c;
    rows.push_back(std::move(o));
  }
  if (rows.empty()) throw std::runtime_error(path.string() + ": no observations");
  return rows;
}

ObservationClass Argmax(const ClassProbabilities& p) {
  return static_cast<ObservationClass>(std::max_element(p.begin(), p.end()) - p.begin());
}

// Runs the filter along each sequence; the class after each update is that observation's answer.
// `measured(i)` is what the filter is told at observation i.
template <class Measure>
std::vector<ObservationClass> FilteredClasses(const filter::CellFilter& f, const std::vector<Observation>& rows, Measure measured) {
  std::vector<ObservationClass> answers(rows.size());
  Belief b;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (i == 0 || rows[i].sequence != rows[i - 1].sequence) b = f.InitialBelief(rows[i].time_days);
    measured(i, b);
    answers[i] = f.Summarize(b).predicted_class;
  }
  return answers;
}

eval::ClassConfusion ConfusionOf(const std::vector<Observation>& rows, const std::vector<ObservationClass>& answers) {
  eval::ClassConfusion cm = eval::ClassConfusion::Zero();
  for (std::size_t i = 0; i < rows.size(); ++i) eval::AddPrediction(cm, rows[i].truth, answers[i]);
  return cm;
}

template <class Measure>
eval::ClassConfusion FilterSequences(const filter::CellFilter& f, const std::vector<Observation>& rows, Measure measured) {
  return ConfusionOf(rows, FilteredClasses(f, rows, measured));
}

filter::ConfusionMatrix ToFilterMatrix(const eval::ClassConfusion& cm) {
  filter::ConfusionMatrix m;
  m.values = cm;
  for (int k = 0; k < kNumObservationClasses; ++k)
    if (m.values.row(k).sum() == 0) m.values(k, k) = 1;  // a class absent from the split: no evidence, count as right
  return m;
}

double MeanOf(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / v.size();
}
double StdOf(const std::vector<double>& v) {
  const double m = MeanOf(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return v.size() < 2 ? 0 : std::sqrt(s / (v.size() - 1));
}

struct Args {
  std::string dataset, split = "test", model = "cell_classifier.onnx", confusion, out;
  int batch_size = 50, repeats = 5;  // 50: as the classify stage
  std::uint64_t seed = 1;
  FilterArgs filter;
};

// The classifier's answer for every crop of the split, in batches; the net's confusion matrix.
eval::ClassConfusion ClassifyAll(const fs::path& dir, const fs::path& model, int batch_size, std::vector<Observation>& rows) {
  classifier::CellClassifier net(model);
  std::vector<cv::Mat> crops;
  crops.reserve(rows.size());
  for (const auto& r : rows) {
    cv::Mat img = cv::imread((dir / r.file).string(), cv::IMREAD_GRAYSCALE);
    if (img.empty()) throw std::runtime_error(fmt::format("cannot read crop {}", (dir / r.file).string()));
    crops.push_back(std::move(img));
  }
  const auto probs = net.Classify(crops, batch_size);
  eval::ClassConfusion net_cm = eval::ClassConfusion::Zero();
  for (std::size_t i = 0; i < rows.size(); ++i) {
    rows[i].probabilities = probs[i];
    rows[i].predicted = Argmax(probs[i]);
    eval::AddPrediction(net_cm, rows[i].truth, rows[i].predicted);
  }
  return net_cm;
}

// The filter's parameters; its sensor model is --confusion, else the matrix shipped beside the model.
filter::FilterOptions LoadFilterOptions(const Args& a, const fs::path& model) {
  filter::FilterOptions options = a.filter.Load();
  fs::path confusion = a.confusion;
  if (confusion.empty() && options.confusion_matrix_path.empty()) {
    const fs::path beside = model.parent_path() / (model.stem().string() + "_confusion.csv");
    if (fs::exists(beside)) confusion = beside;
  }
  if (!confusion.empty()) options.confusion_matrix_path = confusion.string();
  if (options.confusion_matrix_path.empty())
    std::cerr << "warning: no confusion matrix (--confusion): the filter assumes a perfect classifier\n";
  return options;
}

struct SweepPoint {
  double p = 0;
  double net_p = 0, net_r = 0, tf_p = 0, tf_r = 0;              // means over the repeats
  double net_p_std = 0, net_r_std = 0, tf_p_std = 0, tf_r_std = 0;
};

struct NoiseFitPoint {
  double sensor_noise = 0, macro_precision = 0, macro_recall = 0;
};

// One transition model's rows of the report: Tab. 5 with its ceiling, the sweep, the noise fit.
struct FilterReport {
  std::string model;  // "variable" or "thesis"
  filter::FilterOptions tab5;  // no deployment noise (thesis Sec. 6.2.2)
  eval::ClassConfusion filtered = eval::ClassConfusion::Zero(), ceiling = eval::ClassConfusion::Zero();
  std::vector<ObservationClass> filtered_answers, ceiling_answers;  // per observation, for filter_errors.csv
  std::vector<SweepPoint> sweep;
  std::vector<NoiseFitPoint> noise_fit;
  std::size_t best_fit = 0;
};

// Tab. 5: the net's softmax through the filter, and the ceiling: the same filter told the true
// class at every observation. Where the data's colony differs from the filter's transition model
// (stage lengths, storage rates), even perfect observations are overruled.
void ScoreTab5(FilterReport& report, const std::vector<Observation>& rows) {
  const filter::CellFilter tf(report.tab5);
  report.filtered_answers =
      FilteredClasses(tf, rows, [&](std::size_t i, Belief& b) { tf.Observe(b, rows[i].time_days, rows[i].probabilities); });
  report.ceiling_answers = FilteredClasses(tf, rows, [&](std::size_t i, Belief& b) { tf.Observe(b, rows[i].time_days, rows[i].truth); });
  report.filtered = ConfusionOf(rows, report.filtered_answers);
  report.ceiling = ConfusionOf(rows, report.ceiling_answers);
}

// Fig. 19: each prediction replaced by a uniform class with probability p; the filter's
// deployment noise set to p; one-hot measurements of the noisy argmax; `repeats` seeds (the same
// noisy predictions for every model).
SweepPoint SweepAt(const filter::FilterOptions& options, double p, int step, const std::vector<Observation>& rows, const Args& a) {
  filter::FilterOptions o = options;
  o.deployment_noise = p;
  o.measurement = "one_hot";
  const filter::CellFilter f(o);
  std::vector<double> v_np, v_nr, v_fp, v_fr;
  for (int r = 0; r < a.repeats; ++r) {
    std::mt19937_64 rng(a.seed * 1000003ULL + static_cast<std::uint64_t>(step) * 101 + r);
    std::vector<ObservationClass> noisy(rows.size());
    eval::ClassConfusion cm = eval::ClassConfusion::Zero();
    for (std::size_t i = 0; i < rows.size(); ++i) {
      noisy[i] = eval::WithUniformNoise(rows[i].predicted, p, rng);
      eval::AddPrediction(cm, rows[i].truth, noisy[i]);
    }
    const auto fcm = FilterSequences(f, rows, [&](std::size_t i, Belief& b) { f.Observe(b, rows[i].time_days, noisy[i]); });
    const auto s = eval::Score(cm), t = eval::Score(fcm);
    v_np.push_back(s.macro_precision), v_nr.push_back(s.macro_recall);
    v_fp.push_back(t.macro_precision), v_fr.push_back(t.macro_recall);
  }
  return {p, MeanOf(v_np), MeanOf(v_nr), MeanOf(v_fp), MeanOf(v_fr), StdOf(v_np), StdOf(v_nr), StdOf(v_fp), StdOf(v_fr)};
}

void Sweep(FilterReport& report, const filter::FilterOptions& options, const std::vector<Observation>& rows, const Args& a) {
  for (int step = 0; step <= 14; ++step) report.sweep.push_back(SweepAt(options, 0.05 * step, step, rows, a));
}

// The sensor model's noise as a fitted choice: net + filter (Tab. 5 setting) for each candidate
// sensor_noise on this split (run on --split val to choose, docs/filter.md). The choice is the
// largest noise whose mean of macro P and R is within kNoiseFitTolerance points of the best: a
// split shows only the classifier errors it happens to hold, and a larger noise keeps the filter
// from trusting an observation the split never contradicted.
constexpr double kNoiseFitTolerance = 0.1;

void FitSensorNoise(FilterReport& report, const std::vector<Observation>& rows) {
  double best = -1;
  for (double noise : {0.0, 0.005, 0.01, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3}) {
    filter::FilterOptions o = report.tab5;
    o.sensor_noise = noise;
    const filter::CellFilter tf(o);
    const auto s = eval::Score(
        FilterSequences(tf, rows, [&](std::size_t i, Belief& b) { tf.Observe(b, rows[i].time_days, rows[i].probabilities); }));
    report.noise_fit.push_back({noise, s.macro_precision, s.macro_recall});
    best = std::max(best, (s.macro_precision + s.macro_recall) / 2);
  }
  for (std::size_t i = 0; i < report.noise_fit.size(); ++i) {
    const NoiseFitPoint& f = report.noise_fit[i];
    if ((f.macro_precision + f.macro_recall) / 2 >= best - kNoiseFitTolerance) report.best_fit = i;
  }
}

FilterReport ReportFor(const std::string& model, const filter::FilterOptions& options, const std::vector<Observation>& rows,
                       const Args& a) {
  FilterReport report;
  report.model = model;
  filter::FilterOptions o = options;
  o.model = model;
  report.tab5 = o;
  report.tab5.deployment_noise = 0;
  ScoreTab5(report, rows);
  Sweep(report, o, rows, a);
  FitSensorNoise(report, rows);
  return report;
}

void PrintTab5(const eval::ClassConfusion& net_cm, const std::vector<FilterReport>& reports) {
  const auto net_s = eval::Score(net_cm);
  std::cout << fmt::format("{:<30} {:>13} {:>10}\n", "Method", "Precision [%]", "Recall [%]");
  std::cout << fmt::format("{:<30} {:>13.1f} {:>10.1f}\n", "XResNet-18", net_s.macro_precision, net_s.macro_recall);
  for (const FilterReport& r : reports) {
    const auto tf = eval::Score(r.filtered), ceiling = eval::Score(r.ceiling);
    std::cout << fmt::format("{:<30} {:>13.1f} {:>10.1f}\n", "XResNet-18 + TF (" + r.model + ")", tf.macro_precision, tf.macro_recall);
    std::cout << fmt::format("{:<30} {:>13.1f} {:>10.1f}   (ceiling: the filter told the true class)\n",
                             "true class + TF (" + r.model + ")", ceiling.macro_precision, ceiling.macro_recall);
  }
  std::cout << fmt::format("\n{:<14} {:>6} {:>7} {:>7}", "class", "n", "net P", "net R");
  for (const FilterReport& r : reports) std::cout << fmt::format(" {:>10} {:>10}", r.model + " P", r.model + " R");
  for (const FilterReport& r : reports) std::cout << fmt::format(" {:>15}", "ceiling " + r.model + " R");
  std::cout << "\n";
  for (int k = 0; k < kNumObservationClasses; ++k) {
    std::cout << fmt::format("{:<14} {:>6} {:>7.1f} {:>7.1f}", kObservationClassNames[k], net_cm.row(k).sum(), net_s.precision[k],
                             net_s.recall[k]);
    for (const FilterReport& r : reports) {
      const auto tf = eval::Score(r.filtered);
      std::cout << fmt::format(" {:>10.1f} {:>10.1f}", tf.precision[k], tf.recall[k]);
    }
    for (const FilterReport& r : reports) std::cout << fmt::format(" {:>15.1f}", eval::Score(r.ceiling).recall[k]);
    std::cout << "\n";
  }
}

void WriteSweep(const fs::path& out, const std::vector<FilterReport>& reports, int repeats) {
  std::ofstream csv(out / "noise_sweep.csv");
  csv << "p_noise,net_macro_precision,net_macro_recall,net_macro_precision_std,net_macro_recall_std";
  for (const FilterReport& r : reports)
    csv << fmt::format(",{0}_macro_precision,{0}_macro_recall,{0}_macro_precision_std,{0}_macro_recall_std", r.model);
  csv << ",repeats\n";
  std::cout << fmt::format("\nnoise sweep ({} repeats): p_noise, net P / R", repeats);
  for (const FilterReport& r : reports) std::cout << ", net + TF (" << r.model << ") P / R";
  std::cout << "\n";
  for (std::size_t i = 0; i < reports.front().sweep.size(); ++i) {
    const SweepPoint& n = reports.front().sweep[i];
    csv << fmt::format("{:.2f},{:.3f},{:.3f},{:.3f},{:.3f}", n.p, n.net_p, n.net_r, n.net_p_std, n.net_r_std);
    std::cout << fmt::format("  {:.2f}  {:5.1f} / {:5.1f}", n.p, n.net_p, n.net_r);
    for (const FilterReport& r : reports) {
      const SweepPoint& s = r.sweep[i];
      csv << fmt::format(",{:.3f},{:.3f},{:.3f},{:.3f}", s.tf_p, s.tf_r, s.tf_p_std, s.tf_r_std);
      std::cout << fmt::format("   {:5.1f} / {:5.1f}", s.tf_p, s.tf_r);
    }
    csv << "," << repeats << "\n";
    std::cout << "\n";
  }
  if (!csv) throw std::runtime_error("cannot write " + (out / "noise_sweep.csv").string());
}

void PlotSweep(const fs::path& out, const std::vector<FilterReport>& reports) {
  eval::LinePlot plot;
  plot.title = "Classification with simulated prediction noise (Fig. 19)";
  plot.x_label = "p_noise (share of predictions replaced by a uniform class)";
  plot.y_label = "macro precision / recall [%]";
  plot.x_min = 0, plot.x_max = 0.7, plot.y_min = 0, plot.y_max = 100;
  const auto column = [&](const std::vector<SweepPoint>& sweep, double SweepPoint::*field) {
    std::vector<double> v;
    for (const SweepPoint& s : sweep) v.push_back(s.*field);
    return v;
  };
  const auto& net = reports.front().sweep;
  const auto ps = column(net, &SweepPoint::p);
  plot.series.push_back({.label = "XResNet-18 precision", .x = ps, .y = column(net, &SweepPoint::net_p),
                         .y_std = column(net, &SweepPoint::net_p_std), .colour = cv::Scalar(0, 94, 213)});
  plot.series.push_back({.label = "XResNet-18 recall", .x = ps, .y = column(net, &SweepPoint::net_r),
                         .y_std = column(net, &SweepPoint::net_r_std), .colour = cv::Scalar(0, 94, 213), .dashed = true});
  const cv::Scalar colours[] = {cv::Scalar(178, 114, 0), cv::Scalar(115, 158, 0)};
  for (std::size_t m = 0; m < reports.size(); ++m) {
    const auto& s = reports[m].sweep;
    const std::string name = "XResNet-18 + TF (" + reports[m].model + ")";
    plot.series.push_back({.label = name + " precision", .x = ps, .y = column(s, &SweepPoint::tf_p),
                           .y_std = column(s, &SweepPoint::tf_p_std), .colour = colours[m % 2]});
    plot.series.push_back({.label = name + " recall", .x = ps, .y = column(s, &SweepPoint::tf_r),
                           .y_std = column(s, &SweepPoint::tf_r_std), .colour = colours[m % 2], .dashed = true});
  }
  eval::WritePlotPng(out / "noise_sweep.png", plot);
}

// Every observation a filter row gets wrong, with the sequence's previous observation: where the
// filter's model of the colony overrules what it is told (e.g. a first egg after empty days).
void WriteFilterErrors(const fs::path& out, const std::vector<FilterReport>& reports, const std::vector<Observation>& rows) {
  const fs::path path = out / "filter_errors.csv";
  std::ofstream csv(path);
  csv << "model,input,sequence_id,time_days,class,answer,net_answer,previous_class,previous_time_days,file\n";
  const auto write_wrong = [&](const std::string& model, const char* input, const std::vector<ObservationClass>& answers) {
    for (std::size_t i = 0; i < rows.size(); ++i) {
      if (answers[i] == rows[i].truth) continue;
      const bool has_previous = i > 0 && rows[i - 1].sequence == rows[i].sequence;
      csv << fmt::format("{},{},{},{:.3f},{},{},{},{},{},{}\n", model, input, rows[i].sequence, rows[i].time_days,
                         ToString(rows[i].truth), ToString(answers[i]), ToString(rows[i].predicted),
                         has_previous ? std::string(ToString(rows[i - 1].truth)) : "",
                         has_previous ? fmt::format("{:.3f}", rows[i - 1].time_days) : "", rows[i].file);
    }
  };
  for (const FilterReport& r : reports) {
    write_wrong(r.model, "net", r.filtered_answers);
    write_wrong(r.model, "truth", r.ceiling_answers);
  }
  if (!csv) throw std::runtime_error("cannot write " + path.string());
}

void WriteNoiseFit(const fs::path& out, const std::vector<FilterReport>& reports, const std::string& split) {
  std::ofstream csv(out / "sensor_noise_fit.csv");
  csv << "model,sensor_noise,macro_precision,macro_recall\n";
  std::cout << fmt::format("\nsensor_noise fit on the {} split (net + TF, no deployment noise): sensor_noise, macro P / R\n", split);
  for (const FilterReport& r : reports) {
    for (std::size_t i = 0; i < r.noise_fit.size(); ++i) {
      const NoiseFitPoint& f = r.noise_fit[i];
      csv << fmt::format("{},{},{:.3f},{:.3f}\n", r.model, f.sensor_noise, f.macro_precision, f.macro_recall);
      std::cout << fmt::format("  {:<9} {:<6} {:5.1f} / {:5.1f}{}\n", r.model, f.sensor_noise, f.macro_precision, f.macro_recall,
                               i == r.best_fit ? "   <- chosen (largest within 0.1 of the best mean)" : "");
    }
  }
}

nlohmann::json ScoresJson(const eval::ClassConfusion& cm) {
  const auto s = eval::Score(cm);
  return {{"macro_precision", s.macro_precision}, {"macro_recall", s.macro_recall}, {"accuracy", s.accuracy}};
}

void WriteSummary(const fs::path& out, const Args& a, const fs::path& dir, const fs::path& model, std::size_t observations,
                  std::size_t sequences, const eval::ClassConfusion& net_cm, const std::vector<FilterReport>& reports) {
  nlohmann::json j;
  j["dataset"] = dir.string();
  j["split"] = a.split;
  j["model"] = model.string();
  j["observations"] = observations;
  j["sequences"] = sequences;
  j["confusion_matrix_path"] = reports.front().tab5.confusion_matrix_path;
  j["net"] = ScoresJson(net_cm);
  // The configured filter model first: net_filter / truth_filter are its rows.
  j["filter_model"] = reports.front().model;
  j["net_filter"] = ScoresJson(reports.front().filtered);
  j["truth_filter"] = ScoresJson(reports.front().ceiling);
  for (const FilterReport& r : reports) {
    j["filters"][r.model] = {{"net_filter", ScoresJson(r.filtered)},
                             {"truth_filter", ScoresJson(r.ceiling)},
                             {"sensor_noise", r.tab5.sensor_noise},
                             {"chosen_sensor_noise_on_split", r.noise_fit[r.best_fit].sensor_noise}};
  }
  std::ofstream(out / "summary.json") << j.dump(1) << "\n";
}

std::size_t CountSequences(const std::vector<Observation>& rows) {
  std::size_t sequences = rows.empty() ? 0 : 1;
  for (std::size_t i = 1; i < rows.size(); ++i) sequences += rows[i].sequence != rows[i - 1].sequence;
  return sequences;
}

int EvalClassification(const Args& a) {
  fs::path dir = a.dataset;
  if (!fs::exists(dir / a.split) && fs::exists(dir / "classification" / a.split)) dir /= "classification";
  auto rows = ReadLabels(dir, a.split);
  const fs::path model = ResolveModelPath(fs::current_path(), a.model);
  const eval::ClassConfusion net_cm = ClassifyAll(dir, model, a.batch_size, rows);
  const filter::FilterOptions options = LoadFilterOptions(a, model);

  // Both transition models, the configured one first.
  std::vector<FilterReport> reports;
  for (const std::string& m : {options.model, std::string(options.model == "thesis" ? "variable" : "thesis")})
    reports.push_back(ReportFor(m, options, rows, a));

  const auto& tab5 = reports.front().tab5;
  std::cout << fmt::format("{} observations of {} sequences ({} split of {}); model {}; filter measurement {}, "
                           "sensor_noise {}, confusion {}\n\n",
                           rows.size(), CountSequences(rows), a.split, dir.string(), model.string(), tab5.measurement,
                           tab5.sensor_noise, tab5.confusion_matrix_path.empty() ? "identity" : tab5.confusion_matrix_path);
  PrintTab5(net_cm, reports);

  fs::create_directories(a.out);
  const fs::path out = a.out;
  filter::WriteConfusionMatrixCsv((out / "confusion_matrix.csv").string(), ToFilterMatrix(net_cm));
  filter::WriteConfusionMatrixCsv((out / "confusion_matrix_filtered.csv").string(), ToFilterMatrix(reports.front().filtered));
  for (const FilterReport& r : reports) {
    filter::WriteConfusionMatrixCsv((out / ("confusion_matrix_filtered_" + r.model + ".csv")).string(), ToFilterMatrix(r.filtered));
    filter::WriteConfusionMatrixCsv((out / ("confusion_matrix_ceiling_" + r.model + ".csv")).string(), ToFilterMatrix(r.ceiling));
  }
  WriteSweep(out, reports, a.repeats);
  PlotSweep(out, reports);
  WriteNoiseFit(out, reports, a.split);
  WriteFilterErrors(out, reports, rows);
  WriteSummary(out, a, dir, model, rows.size(), CountSequences(rows), net_cm, reports);
  std::cout << fmt::format("\nwrote {0}/confusion_matrix.csv, {0}/confusion_matrix_filtered[_<model>].csv, {0}/confusion_matrix_ceiling_<model>.csv, {0}/noise_sweep.csv, "
                           "{0}/noise_sweep.png, {0}/sensor_noise_fit.csv, {0}/filter_errors.csv, {0}/summary.json\n",
                           out.string());
  return kExitOk;
}

}  // namespace

void AddEvalClassificationCommand(CLI::App& app, Command* run) {
  CLI::App* eval = app.get_subcommand("eval");
  auto a = std::make_shared<Args>();
  auto* cmd = eval->add_subcommand("classification",
                                   "cell classifier alone and with the temporal filter (Tab. 5), confusion matrix, noise sweep (Fig. 19)");
  cmd->add_option("--dataset", a->dataset, "classification/ folder of `combmap dataset export --kind classification`")->required();
  cmd->add_option("--split", a->split, "split to evaluate (train, val, test)")->capture_default_str();
  cmd->add_option("--model", a->model, "ONNX classifier with its .yaml sidecar (relative: $COMBMAP_MODEL_PATH, models/)")
      ->capture_default_str();
  cmd->add_option("--confusion", a->confusion,
                  "confusion-matrix CSV for the filter's sensor model (default: <model>_confusion.csv beside the model)");
  cmd->add_option("--batch-size", a->batch_size, "crops per forward pass")->check(CLI::Range(1, 4096))->capture_default_str();
  cmd->add_option("--repeats", a->repeats, "noise-sweep repetitions per p (different seeds)")->check(CLI::Range(1, 1000))->capture_default_str();
  cmd->add_option("--seed", a->seed, "seed of the simulated prediction noise")->capture_default_str();
  cmd->add_option("--out", a->out, "output directory")->required();
  a->filter.AddTo(cmd);
  cmd->callback([run, a] { *run = [a] { return EvalClassification(*a); }; });
}

}  // namespace combmap::cli

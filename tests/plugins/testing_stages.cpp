// Stages that exist to test the runtime: a counting source, a stage with seeded random delays
// that can throw on a chosen key, a CPU-bound stage, a scan-ordered recorder and a two-input
// join checker. Built into the test-plugin directory only, never onto the default path.

#include <fmt/format.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <fstream>
#include <mutex>
#include <random>
#include <thread>

#include <opencv2/core/utility.hpp>

#include "combmap/plugin.hpp"

namespace combmap::testing_stages {

// Emits `scans` scans of `tiles` tiles each, with an end of scan after each.
class CounterSource final : public Source {
 public:
  struct Options {
    int scans = 2;
    int tiles = 5;
    int image_px = 0;  // side of a square image per tile; 0 = no image
    template <class V> void VisitParams(V&& v) {
      v("scans", scans, Param().Min(0).Max(100000).Doc("number of scans"));
      v("tiles", tiles, Param().Min(0).Max(100000).Doc("tiles per scan"));
      v("image_px", image_px, Param().Unit("px").Min(0).Max(4096).Doc("side of each tile's image; 0 = none"));
    }
  };
  static constexpr Output<Tile> kTile{"tile", "a numbered tile"};
  static StageInfo Info() {
    return {.name = "testing.counter_source",
            .summary = "emits numbered tiles, scan by scan",
            .yaml_example = "id: source\nstage: testing.counter_source\nparams: {scans: 2, tiles: 5}",
            .outputs = {kTile}};
  }
  CounterSource(const Options& o, const StageContext&) : o_(o) {}
  bool Next(SourceOutputs& out) override {
    if (scan_ >= o_.scans) return false;
    if (tile_ == o_.tiles) {
      out.EndScan({scan_, 0, static_cast<double>(scan_), o_.tiles, 0});
      ++scan_;
      tile_ = 0;
      return true;
    }
    Tile t;
    t.scan_id = scan_;
    t.tile_index = tile_;
    t.time_days = static_cast<double>(scan_);
    if (o_.image_px > 0) t.image = cv::Mat(o_.image_px, o_.image_px, CV_8UC1, cv::Scalar(tile_ % 256));
    out.SetKey(t.key());
    out.Emit(kTile, std::move(t));
    ++tile_;
    return true;
  }
  std::optional<std::int64_t> ExpectedMessages() const override {
    return static_cast<std::int64_t>(o_.scans) * o_.tiles;
  }

 private:
  Options o_;
  std::int64_t scan_ = 0;
  int tile_ = 0;
};

// Passes tiles through after a seeded random sleep; throws on one key if asked.
class Delay final : public Stage {
 public:
  struct Options {
    double min_ms = 0;
    double max_ms = 0;
    int seed = 1;
    int throw_scan = -1;
    int throw_tile = -1;
    template <class V> void VisitParams(V&& v) {
      v("min_ms", min_ms, Param().Unit("ms").Min(0).Max(10000).Doc("shortest delay"));
      v("max_ms", max_ms, Param().Unit("ms").Min(0).Max(10000).Doc("longest delay"));
      v("seed", seed, Param().Doc("seed of the delays"));
      v("throw_scan", throw_scan, Param().Min(-1).Doc("scan of the key to throw on (-1: never)"));
      v("throw_tile", throw_tile, Param().Min(-1).Doc("tile of the key to throw on"));
    }
    bool IsValid(std::string* error) const {
      if (max_ms < min_ms) {
        *error = fmt::format("max_ms = {} must be >= min_ms = {}", max_ms, min_ms);
        return false;
      }
      return true;
    }
  };
  static constexpr Input<Tile> kIn{"tile", "any tile"};
  static constexpr Output<Tile> kOut{"tile", "the same tile"};
  static StageInfo Info() {
    return {.name = "testing.delay",
            .summary = "passes tiles through after a random delay",
            .yaml_example = "id: delay\nstage: testing.delay\ninputs: {tile: source/tile}\nparams: {max_ms: 5}",
            .inputs = {kIn},
            .outputs = {kOut}};
  }
  Delay(const Options& o, const StageContext&) : o_(o), rng_(o.seed) {}
  void Process(const Inputs& in, Outputs& out) override {
    double ms;
    {
      std::lock_guard lock(mutex_);
      ms = std::uniform_real_distribution<double>(o_.min_ms, o_.max_ms)(rng_);
    }
    std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(ms));
    if (in.key().scan == o_.throw_scan && in.key().tile == o_.throw_tile) {
      throw std::runtime_error("deliberate failure for the test");
    }
    out.Share(kOut, in.Share(kIn));
  }

 private:
  Options o_;
  std::mutex mutex_;
  std::mt19937 rng_;
};

// Burns CPU for a fixed time per message (throughput benchmarks).
class Busy final : public Stage {
 public:
  struct Options {
    double work_ms = 10;
    template <class V> void VisitParams(V&& v) {
      v("work_ms", work_ms, Param().Unit("ms").Min(0).Max(10000).Doc("CPU time per message"));
    }
  };
  static constexpr Input<Tile> kIn{"tile", "any tile"};
  static constexpr Output<Tile> kOut{"tile", "the same tile"};
  static StageInfo Info() {
    return {.name = "testing.busy",
            .summary = "spins the CPU for a fixed time per message",
            .yaml_example = "id: busy\nstage: testing.busy\ninputs: {tile: source/tile}\nparams: {work_ms: 10}",
            .inputs = {kIn},
            .outputs = {kOut}};
  }
  Busy(const Options& o, const StageContext&) : o_(o) {}
  void Process(const Inputs& in, Outputs& out) override {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double, std::milli>(o_.work_ms);
    volatile double x = 0;
    while (std::chrono::steady_clock::now() < until) {
      for (int i = 0; i < 100; ++i) x = x + 1e-9 * i;
    }
    out.Share(kOut, in.Share(kIn));
  }

 private:
  Options o_;
};

// Scan-ordered sink: records the keys and boundaries it sees, in order, into keys.txt, and counts
// any key that arrives out of source order.
class OrderRecorder final : public Stage {
 public:
  struct Options {
    double sleep_ms = 0;
    template <class V> void VisitParams(V&& v) {
      v("sleep_ms", sleep_ms, Param().Unit("ms").Min(0).Max(10000).Doc("time spent per message (a slow sink)"));
    }
  };
  static constexpr Input<Tile> kIn{"tile", "tiles to record"};
  static StageInfo Info() {
    return {.name = "testing.order_recorder",
            .summary = "records the order of keys it is given",
            .yaml_example = "id: record\nstage: testing.order_recorder\ninputs: {tile: delay/tile}",
            .inputs = {kIn},
            .scan_ordered = true};
  }
  OrderRecorder(const Options& o, const StageContext& ctx)
      : o_(o), ctx_(ctx), file_(ctx.output_dir / "keys.txt") {}
  void Process(const Inputs& in, Outputs&) override {
    if (o_.sleep_ms > 0) std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(o_.sleep_ms));
    const auto k = in.key();
    if (k < last_) ctx_.metrics->Add("out_of_order", 1);
    last_ = k;
    ctx_.metrics->Add("messages", 1);
    ctx_.metrics->Add("packets", static_cast<double>(in.All(kIn).size()));
    file_ << k.scan << " " << k.tile << "\n";
    file_.flush();
  }
  void EndOfScan(const ScanBoundary& b, Outputs&) override {
    if (last_.scan != b.scan_id) ctx_.metrics->Add("boundary_misplaced", 1);
    file_ << b.scan_id << " end\n";
    ctx_.metrics->Add("scans", 1);
  }
  void EndOfStream(Outputs&) override { file_ << "end of stream\n"; }
  void Close() override { file_.close(); }

 private:
  Options o_;
  StageContext ctx_;
  std::ofstream file_;
  MessageKey last_{-1, -1};
};

// Emits `copies` packets per input tile (0..N): the runtime must carry any number downstream.
class Fanout final : public Stage {
 public:
  struct Options {
    int copies = 2;
    int drop_every = 0;  // emit nothing for every n-th tile (0: never)
    template <class V> void VisitParams(V&& v) {
      v("copies", copies, Param().Min(0).Max(1000).Doc("packets emitted per input"));
      v("drop_every", drop_every, Param().Min(0).Doc("emit nothing for tiles whose index is a multiple of this"));
    }
  };
  static constexpr Input<Tile> kIn{"tile", "any tile"};
  static constexpr Output<Tile> kOut{"tile", "copies of the tile"};
  static StageInfo Info() {
    return {.name = "testing.fanout",
            .summary = "emits N copies of each tile, or none",
            .yaml_example = "id: fan\nstage: testing.fanout\ninputs: {tile: source/tile}\nparams: {copies: 2}",
            .inputs = {kIn},
            .outputs = {kOut}};
  }
  Fanout(const Options& o, const StageContext&) : o_(o) {}
  void Process(const Inputs& in, Outputs& out) override {
    if (o_.drop_every > 0 && in.key().tile % o_.drop_every == 0) return;
    for (int i = 0; i < o_.copies; ++i) out.Share(kOut, in.Share(kIn));
  }

 private:
  Options o_;
};

// Two inputs joined by key: counts joins whose packets come from different keys.
class JoinCheck final : public Stage {
 public:
  struct Options {
    template <class V> void VisitParams(V&&) {}
  };
  static constexpr Input<Tile> kA{"a", "first tile stream"};
  static constexpr Input<Tile> kB{"b", "second tile stream"};
  static StageInfo Info() {
    return {.name = "testing.join_check",
            .summary = "checks that joined inputs share their key",
            .yaml_example = "id: join\nstage: testing.join_check\ninputs: {a: x/tile, b: y/tile}",
            .inputs = {kA, kB}};
  }
  JoinCheck(const Options&, const StageContext& ctx) : ctx_(ctx) {}
  void Process(const Inputs& in, Outputs&) override {
    const auto* a = in.Get(kA);
    const auto* b = in.Get(kB);
    ctx_.metrics->Add("joins", 1);
    if (a->key() != in.key() || b->key() != in.key()) ctx_.metrics->Add("mismatched", 1);
  }

 private:
  StageContext ctx_;
};

// Passes tiles through and sends its own process a signal when it is given one key: a
// deterministic Ctrl-C, SIGTERM or SIGKILL at a chosen point of a run (nothing depends on timing).
class RaiseSignal final : public Stage {
 public:
  struct Options {
    int scan = 0;
    int tile = 0;
    std::string signal = "TERM";
    template <class V> void VisitParams(V&& v) {
      v("scan", scan, Param().Min(0).Doc("scan of the key"));
      v("tile", tile, Param().Min(0).Doc("tile of the key"));
      v("signal", signal, Param().OneOf({"INT", "TERM", "KILL"}).Doc("the signal to raise"));
    }
  };
  static constexpr Input<Tile> kIn{"tile", "any tile"};
  static constexpr Output<Tile> kOut{"tile", "the same tile"};
  static StageInfo Info() {
    return {.name = "testing.raise_signal",
            .summary = "raises a signal in its own process at one key",
            .yaml_example = "id: term\nstage: testing.raise_signal\ninputs: {tile: source/tile}\nparams: {scan: 2, tile: 3}",
            .inputs = {kIn},
            .outputs = {kOut}};
  }
  RaiseSignal(const Options& o, const StageContext&) : o_(o) {}
  void Process(const Inputs& in, Outputs& out) override {
    if (in.key().scan == o_.scan && in.key().tile == o_.tile && !raised_.exchange(true)) {
      ::raise(o_.signal == "INT" ? SIGINT : o_.signal == "TERM" ? SIGTERM : SIGKILL);
    }
    out.Share(kOut, in.Share(kIn));
  }

 private:
  Options o_;
  std::atomic<bool> raised_{false};
};

// Warns once for every tile whose index is a multiple of `every` (through the context's log).
class Warn final : public Stage {
 public:
  struct Options {
    int every = 2;
    template <class V> void VisitParams(V&& v) { v("every", every, Param().Min(1).Doc("warn on tiles every-th tile")); }
  };
  static constexpr Input<Tile> kIn{"tile", "any tile"};
  static constexpr Output<Tile> kOut{"tile", "the same tile"};
  static StageInfo Info() {
    return {.name = "testing.warn",
            .summary = "warns on every every-th tile",
            .yaml_example = "id: warn\nstage: testing.warn\ninputs: {tile: source/tile}\nparams: {every: 2}",
            .inputs = {kIn},
            .outputs = {kOut}};
  }
  Warn(const Options& o, const StageContext& context) : o_(o), context_(context) {}
  void Process(const Inputs& in, Outputs& out) override {
    if (in.key().tile % o_.every == 0) context_.Warn(fmt::format("tile {} of scan {}", in.key().tile, in.key().scan));
    out.Share(kOut, in.Share(kIn));
  }

 private:
  Options o_;
  StageContext context_;
};

// Reports the OpenCV thread count its constructor and its calls see (the pipeline's opencv_threads).
class OpenCvThreadsProbe final : public Stage {
 public:
  struct Options {
    template <class V> void VisitParams(V&&) {}
  };
  static constexpr Input<Tile> kIn{"tile", "any tile"};
  static StageInfo Info() {
    return {.name = "testing.opencv_threads",
            .summary = "reports cv::getNumThreads() when built and in each call (metrics)",
            .yaml_example = "id: probe\nstage: testing.opencv_threads\ninputs: {tile: source/tile}",
            .inputs = {kIn}};
  }
  OpenCvThreadsProbe(const Options&, const StageContext& context) : context_(context) {
    context_.metrics->Set("threads_when_built", cv::getNumThreads(), "count", "cv::getNumThreads() in the constructor");
  }
  void Process(const Inputs&, Outputs&) override {
    const int n = cv::getNumThreads();
    std::lock_guard lock(mutex_);
    least_ = std::min(least_, n);
    most_ = std::max(most_, n);
    context_.metrics->Set("least_threads_in_calls", least_, "count", "fewest cv::getNumThreads() seen in a call");
    context_.metrics->Set("most_threads_in_calls", most_, "count", "most cv::getNumThreads() seen in a call");
  }

 private:
  StageContext context_;
  std::mutex mutex_;
  int least_ = 1 << 30, most_ = 0;
};

// A stage whose constructor throws.
class ThrowingConstructor final : public Stage {
 public:
  struct Options {
    template <class V> void VisitParams(V&&) {}
  };
  static constexpr Input<Tile> kIn{"tile", "unused"};
  static StageInfo Info() {
    return {.name = "testing.throwing_constructor",
            .summary = "fails when made",
            .yaml_example = "id: bad\nstage: testing.throwing_constructor\ninputs: {tile: source/tile}",
            .inputs = {kIn}};
  }
  ThrowingConstructor(const Options&, const StageContext&) { throw std::runtime_error("cannot open the camera"); }
  void Process(const Inputs&, Outputs&) override {}
};

}  // namespace combmap::testing_stages

COMBMAP_PLUGIN("testing", "1.0", COMBMAP_STAGE(combmap::testing_stages::CounterSource),
               COMBMAP_STAGE(combmap::testing_stages::Delay), COMBMAP_STAGE(combmap::testing_stages::Busy), COMBMAP_STAGE(combmap::testing_stages::Fanout),
               COMBMAP_STAGE(combmap::testing_stages::OrderRecorder), COMBMAP_STAGE(combmap::testing_stages::JoinCheck),
               COMBMAP_STAGE(combmap::testing_stages::ThrowingConstructor), COMBMAP_STAGE(combmap::testing_stages::RaiseSignal),
               COMBMAP_STAGE(combmap::testing_stages::Warn), COMBMAP_STAGE(combmap::testing_stages::OpenCvThreadsProbe));

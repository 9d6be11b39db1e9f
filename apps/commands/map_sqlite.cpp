#include "commands/map_sqlite.hpp"

#include <fmt/format.h>
#include <sqlite3.h>
#include <unistd.h>

#include <memory>
#include <stdexcept>
#include <string>

#include "combmap/map_io.hpp"
#include "combmap/season_time.hpp"

namespace combmap::cli {

namespace {

namespace fs = std::filesystem;

constexpr const char* kSchema = R"sql(
CREATE TABLE map_info (key TEXT PRIMARY KEY, value);
CREATE TABLE classes (class_index INTEGER PRIMARY KEY, class TEXT NOT NULL);
CREATE TABLE scans (
  scan_id INTEGER PRIMARY KEY, scans_merged INTEGER, time_days REAL, time_utc TEXT,
  cells INTEGER, confirmed_cells INTEGER, snapshot TEXT);
CREATE TABLE cells (
  cell_id INTEGER PRIMARY KEY, x_mm REAL, y_mm REAL, cov_xx_mm2 REAL, cov_xy_mm2 REAL, cov_yy_mm2 REAL,
  radius_mm REAL, class TEXT, confidence REAL, entropy_nats REAL,
  first_observed_days REAL, first_observed_utc TEXT, last_observed_days REAL, last_observed_utc TEXT,
  last_seen_scan INTEGER, last_observed_class TEXT, observations INTEGER, views INTEGER, confirmed INTEGER);
CREATE TABLE observations (
  cell_id INTEGER, scan_id INTEGER, time_days REAL, time_utc TEXT, observed_class TEXT,
  x_mm REAL, y_mm REAL, observations_so_far INTEGER, PRIMARY KEY (cell_id, scan_id));
CREATE TABLE beliefs (
  cell_id INTEGER, scan_id INTEGER, class TEXT, probability REAL, PRIMARY KEY (cell_id, scan_id, class));
CREATE TABLE belief_states (cell_id INTEGER, state TEXT, probability REAL, PRIMARY KEY (cell_id, state));
CREATE TABLE edges (cell_a INTEGER, cell_b INTEGER, PRIMARY KEY (cell_a, cell_b));
)sql";

struct DbCloser {
  void operator()(sqlite3* db) const { sqlite3_close(db); }
};
struct StatementFinalizer {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};

class Database {
 public:
  explicit Database(const fs::path& file) : file_(file) {
    sqlite3* db = nullptr;
    const int rc = sqlite3_open(file.c_str(), &db);
    db_.reset(db);
    if (rc != SQLITE_OK) Fail("open");
  }
  void Exec(const char* sql) {
    if (sqlite3_exec(db_.get(), sql, nullptr, nullptr, nullptr) != SQLITE_OK) Fail(sql);
  }
  // A prepared INSERT: Row(values...) binds and steps once.
  class Insert {
   public:
    Insert(Database* db, const std::string& sql) : db_(db) {
      sqlite3_stmt* s = nullptr;
      if (sqlite3_prepare_v2(db->db_.get(), sql.c_str(), -1, &s, nullptr) != SQLITE_OK) db->Fail(sql);
      stmt_.reset(s);
    }
    template <class... V>
    void Row(const V&... values) {
      int i = 0;
      (Bind(++i, values), ...);
      if (sqlite3_step(stmt_.get()) != SQLITE_DONE) db_->Fail("insert");
      sqlite3_reset(stmt_.get());
    }

   private:
    void Bind(int i, double v) { sqlite3_bind_double(stmt_.get(), i, v); }
    void Bind(int i, float v) { sqlite3_bind_double(stmt_.get(), i, v); }
    void Bind(int i, std::int64_t v) { sqlite3_bind_int64(stmt_.get(), i, v); }
    void Bind(int i, int v) { sqlite3_bind_int64(stmt_.get(), i, v); }
    void Bind(int i, bool v) { sqlite3_bind_int64(stmt_.get(), i, v ? 1 : 0); }
    void Bind(int i, const std::string& v) { sqlite3_bind_text(stmt_.get(), i, v.c_str(), -1, SQLITE_TRANSIENT); }
    void Bind(int i, std::string_view v) {
      sqlite3_bind_text(stmt_.get(), i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    }
    Database* db_;
    std::unique_ptr<sqlite3_stmt, StatementFinalizer> stmt_;
  };
  Insert Prepare(const std::string& sql) { return Insert(this, sql); }
  void Close() {
    if (sqlite3_close(db_.release()) != SQLITE_OK) throw std::runtime_error(fmt::format("{}: cannot close the database", file_.string()));
  }

 private:
  [[noreturn]] void Fail(const std::string& what) {
    throw std::runtime_error(fmt::format("{}: sqlite: {} ({})", file_.string(), sqlite3_errmsg(db_.get()), what.substr(0, 60)));
  }
  fs::path file_;
  std::unique_ptr<sqlite3, DbCloser> db_;
};

void WriteInfo(Database& db, const MapSnapshotFile& current, double epoch_unix_s) {
  auto info = db.Prepare("INSERT INTO map_info VALUES (?, ?)");
  const CombMap& m = current.map;
  info.Row(std::string("source"), current.file.string());
  info.Row(std::string("map_format_version"), kMapFileVersion);
  info.Row(std::string("side"), m.side);
  info.Row(std::string("time_days"), m.time_days);
  info.Row(std::string("time_utc"), SeasonTimeUtc(m.time_days, epoch_unix_s));
  info.Row(std::string("season_epoch_utc"), FormatIsoUtc(epoch_unix_s));
  info.Row(std::string("scans_merged"), m.scans);
  info.Row(std::string("last_scan_id"), m.last_scan_id);
  auto classes = db.Prepare("INSERT INTO classes VALUES (?, ?)");
  for (int k = 0; k < kNumObservationClasses; ++k) classes.Row(k, kObservationClassNames[k]);
}

void WriteCells(Database& db, const CombMap& m, double epoch_unix_s) {
  auto cells = db.Prepare("INSERT INTO cells VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
  auto states = db.Prepare("INSERT INTO belief_states VALUES (?, ?, ?)");
  for (const Cell& c : m.cells) {
    const auto& cov = c.position_covariance_mm2;
    cells.Row(c.id, c.position_mm.x(), c.position_mm.y(), cov(0, 0), cov(0, 1), cov(1, 1), c.radius_mm,
              ToString(c.summary.predicted_class), c.summary.confidence, c.summary.entropy_nats, c.first_observed_days,
              SeasonTimeUtc(c.first_observed_days, epoch_unix_s), c.last_observed_days,
              SeasonTimeUtc(c.last_observed_days, epoch_unix_s), c.last_seen_scan, ToString(c.last_observed_class),
              c.observations, c.views, c.confirmed);
    for (int s = 0; s < c.belief.state_probabilities.size() && s < static_cast<int>(m.state_names.size()); ++s) {
      states.Row(c.id, m.state_names[s], c.belief.state_probabilities[s]);
    }
  }
  auto edges = db.Prepare("INSERT INTO edges VALUES (?, ?)");
  for (const auto& [a, b] : m.edges) edges.Row(a, b);
}

// Per snapshot: the scan, the cells that scan detected (their last_seen_scan is that scan), and
// every cell's belief per class after it.
void WriteHistory(Database& db, const std::vector<MapSnapshotFile>& history, double epoch_unix_s) {
  auto scans = db.Prepare("INSERT INTO scans VALUES (?, ?, ?, ?, ?, ?, ?)");
  auto observations = db.Prepare("INSERT INTO observations VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
  auto beliefs = db.Prepare("INSERT INTO beliefs VALUES (?, ?, ?, ?)");
  for (const auto& [file, m] : history) {
    std::int64_t confirmed = 0;
    for (const Cell& c : m.cells) {
      confirmed += c.confirmed;
      if (c.last_seen_scan == m.last_scan_id) {
        observations.Row(c.id, m.last_scan_id, c.last_observed_days, SeasonTimeUtc(c.last_observed_days, epoch_unix_s),
                         ToString(c.last_observed_class), c.position_mm.x(), c.position_mm.y(), c.observations);
      }
      for (int k = 0; k < kNumObservationClasses; ++k) beliefs.Row(c.id, m.last_scan_id, kObservationClassNames[k], c.class_probabilities[k]);
    }
    scans.Row(m.last_scan_id, m.scans, m.time_days, SeasonTimeUtc(m.time_days, epoch_unix_s),
              static_cast<std::int64_t>(m.cells.size()), confirmed, file.filename().string());
  }
}

}  // namespace

void WriteMapSqlite(const fs::path& out, const std::vector<MapSnapshotFile>& history, const MapSnapshotFile& current,
                    double epoch_unix_s) {
  const fs::path tmp = out.string() + ".tmp." + std::to_string(::getpid());
  fs::remove(tmp);
  try {
    Database db(tmp);
    db.Exec("PRAGMA journal_mode = OFF; PRAGMA synchronous = OFF; BEGIN");
    db.Exec(kSchema);
    WriteInfo(db, current, epoch_unix_s);
    WriteCells(db, current.map, epoch_unix_s);
    WriteHistory(db, history, epoch_unix_s);
    db.Exec("CREATE INDEX observations_by_scan ON observations (scan_id); CREATE INDEX beliefs_by_scan ON beliefs (scan_id, class); COMMIT");
    db.Close();
  } catch (...) {
    fs::remove(tmp);  // an existing export at `out` stays as it was
    throw;
  }
  std::error_code ec;
  fs::rename(tmp, out, ec);
  if (ec) throw std::runtime_error(fmt::format("cannot write '{}': {}", out.string(), ec.message()));
}

}  // namespace combmap::cli

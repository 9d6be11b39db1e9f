// Map snapshot files. Layout (little-endian, docs/map-format.md): header, map fields, state
// names, cells, edges, end marker. Every count is checked against the bytes left so a truncated
// or foreign file fails with the field it stopped at, never with a crash.
#include "combmap/map_io.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <regex>

namespace combmap {
namespace {

constexpr char kMagic[8] = {'C', 'O', 'M', 'B', 'M', 'A', 'P', '\0'};
constexpr char kEndMarker[4] = {'E', 'N', 'D', '.'};

class Writer {
 public:
  template <class T>
  void Put(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const char*>(&value);
    bytes_.append(p, sizeof(T));
  }
  void PutBytes(const void* data, std::size_t n) { bytes_.append(static_cast<const char*>(data), n); }
  void PutString(const std::string& s) {
    Put<std::uint32_t>(static_cast<std::uint32_t>(s.size()));
    PutBytes(s.data(), s.size());
  }
  const std::string& bytes() const { return bytes_; }

 private:
  std::string bytes_;
};

class Reader {
 public:
  Reader(const std::string& bytes, const std::filesystem::path& path) : bytes_(bytes), path_(path) {}
  template <class T>
  T Get(const char* field) {
    T value;
    Need(sizeof(T), field);
    std::memcpy(&value, bytes_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return value;
  }
  void GetBytes(void* out, std::size_t n, const char* field) {
    Need(n, field);
    std::memcpy(out, bytes_.data() + pos_, n);
    pos_ += n;
  }
  std::string GetString(const char* field) {
    const auto n = Get<std::uint32_t>(field);
    std::string s(n, '\0');
    GetBytes(s.data(), n, field);
    return s;
  }
  // A count of items of at least `item_bytes` each: must fit in what is left.
  std::uint64_t GetCount(const char* field, std::size_t item_bytes) {
    const auto n = Get<std::uint64_t>(field);
    if (item_bytes > 0 && n > (bytes_.size() - pos_) / item_bytes)
      Fail(fmt::format("{} = {} does not fit in the {} bytes left", field, n, bytes_.size() - pos_));
    return n;
  }
  [[noreturn]] void Fail(const std::string& what) const {
    throw MapFileError(fmt::format("map file '{}': {} (at byte {})", path_.string(), what, pos_));
  }

 private:
  void Need(std::size_t n, const char* field) const {
    if (bytes_.size() - pos_ < n) Fail(fmt::format("truncated while reading {}", field));
  }
  const std::string& bytes_;
  std::filesystem::path path_;
  std::size_t pos_ = 0;
};

void WriteCell(Writer& w, const Cell& c) {
  w.Put<std::int64_t>(c.id);
  w.Put<double>(c.position_mm.x());
  w.Put<double>(c.position_mm.y());
  for (int i = 0; i < 4; ++i) w.Put<double>(c.position_covariance_mm2.data()[i]);
  w.Put<double>(c.radius_mm);
  w.PutBytes(c.descriptor.data(), sizeof(float) * kDescriptorSize);
  w.Put<std::uint32_t>(static_cast<std::uint32_t>(c.belief.state_probabilities.size()));
  w.PutBytes(c.belief.state_probabilities.data(), sizeof(float) * c.belief.state_probabilities.size());
  w.Put<double>(c.belief.last_predicted_days);
  w.Put<std::uint8_t>(static_cast<std::uint8_t>(c.summary.predicted_class));
  w.Put<float>(c.summary.confidence);
  w.Put<float>(c.summary.entropy_nats);
  w.PutBytes(c.class_probabilities.data(), sizeof(float) * kNumObservationClasses);
  w.Put<double>(c.first_observed_days);
  w.Put<double>(c.last_observed_days);
  w.Put<std::int64_t>(c.last_seen_scan);
  w.Put<std::uint8_t>(static_cast<std::uint8_t>(c.last_observed_class));
  w.Put<std::int32_t>(c.observations);
  w.Put<std::int32_t>(c.views);
  w.Put<std::uint8_t>(c.confirmed ? 1 : 0);
  w.Put<std::int32_t>(c.matched_distances);
  w.Put<double>(c.matched_distance_mean);
  w.Put<double>(c.matched_distance_m2);
  w.Put<std::uint64_t>(c.measured_positions_mm.size());
  w.PutBytes(c.measured_positions_mm.data(), sizeof(float) * 2 * c.measured_positions_mm.size());
}

ObservationClass ClassFrom(Reader& r, const char* field) {
  const auto v = r.Get<std::uint8_t>(field);
  if (v >= kNumObservationClasses) r.Fail(fmt::format("{} = {} is not an observation class", field, v));
  return static_cast<ObservationClass>(v);
}

Cell ReadCell(Reader& r) {
  Cell c;
  c.id = r.Get<std::int64_t>("cell id");
  c.position_mm.x() = r.Get<double>("cell x_mm");
  c.position_mm.y() = r.Get<double>("cell y_mm");
  for (int i = 0; i < 4; ++i) c.position_covariance_mm2.data()[i] = r.Get<double>("cell covariance");
  c.radius_mm = r.Get<double>("cell radius_mm");
  r.GetBytes(c.descriptor.data(), sizeof(float) * kDescriptorSize, "cell descriptor");
  const auto n = r.Get<std::uint32_t>("belief size");
  c.belief.state_probabilities.resize(n);
  r.GetBytes(c.belief.state_probabilities.data(), sizeof(float) * n, "belief");
  c.belief.last_predicted_days = r.Get<double>("belief time");
  c.summary.predicted_class = ClassFrom(r, "predicted class");
  c.summary.confidence = r.Get<float>("confidence");
  c.summary.entropy_nats = r.Get<float>("entropy");
  r.GetBytes(c.class_probabilities.data(), sizeof(float) * kNumObservationClasses, "class probabilities");
  c.first_observed_days = r.Get<double>("first observed");
  c.last_observed_days = r.Get<double>("last observed");
  c.last_seen_scan = r.Get<std::int64_t>("last seen scan");
  c.last_observed_class = ClassFrom(r, "last observed class");
  c.observations = r.Get<std::int32_t>("observations");
  c.views = r.Get<std::int32_t>("views");
  c.confirmed = r.Get<std::uint8_t>("confirmed") != 0;
  c.matched_distances = r.Get<std::int32_t>("matched distances");
  c.matched_distance_mean = r.Get<double>("matched distance mean");
  c.matched_distance_m2 = r.Get<double>("matched distance m2");
  const auto m = r.GetCount("measured positions", 2 * sizeof(float));
  c.measured_positions_mm.resize(m);
  r.GetBytes(c.measured_positions_mm.data(), sizeof(float) * 2 * m, "measured positions");
  return c;
}

[[noreturn]] void FailIo(const std::filesystem::path& path, const char* what) {
  throw MapFileError(fmt::format("map file '{}': {}: {}", path.string(), what, std::strerror(errno)));
}

void WriteAllAndSync(const std::filesystem::path& path, const std::string& bytes) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) FailIo(path, "cannot create");
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      ::close(fd);
      FailIo(path, "write failed");
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) {
    ::close(fd);
    FailIo(path, "fsync failed");
  }
  if (::close(fd) != 0) FailIo(path, "close failed");
}

void SyncDirectory(const std::filesystem::path& dir) {
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;  // best effort: some file systems do not allow opening directories
  ::fsync(fd);
  ::close(fd);
}

// time_days of a snapshot from its fixed-offset header, without reading the cells.
std::optional<double> SnapshotTime(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  char head[28];
  if (!in.read(head, sizeof head) || std::memcmp(head, kMagic, sizeof kMagic) != 0) return std::nullopt;
  double t;
  std::memcpy(&t, head + 20, sizeof t);
  return t;
}

}  // namespace

void WriteMapFile(const std::filesystem::path& path, const CombMap& map) {
  namespace fs = std::filesystem;
  Writer w;
  w.PutBytes(kMagic, sizeof kMagic);
  w.Put<std::uint32_t>(kMapFileVersion);
  w.Put<std::uint32_t>(0);  // reserved
  w.Put<std::int32_t>(map.side);
  w.Put<double>(map.time_days);
  w.Put<std::int64_t>(map.scans);
  w.Put<std::int64_t>(map.last_scan_id);
  w.Put<std::int64_t>(map.next_cell_id);
  w.Put<std::uint64_t>(map.state_names.size());
  for (const auto& s : map.state_names) w.PutString(s);
  w.Put<std::uint64_t>(map.cells.size());
  for (const auto& c : map.cells) WriteCell(w, c);
  w.Put<std::uint64_t>(map.edges.size());
  for (const auto& [a, b] : map.edges) {
    w.Put<std::int64_t>(a);
    w.Put<std::int64_t>(b);
  }
  w.PutBytes(kEndMarker, sizeof kEndMarker);

  WriteFileAtomically(path, w.bytes());
}

void WriteFileAtomically(const std::filesystem::path& path, const std::string& bytes) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
  if (ec) throw MapFileError(fmt::format("'{}': cannot create its directory: {}", path.string(), ec.message()));
  fs::path tmp = path;
  tmp += fmt::format(".tmp.{}", ::getpid());
  try {
    WriteAllAndSync(tmp, bytes);
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    fs::remove(tmp, ec);
    errno = err;
    FailIo(path, "rename failed");
  }
  SyncDirectory(path.parent_path());
}

CombMap ReadMapFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw MapFileError(fmt::format("map file '{}': cannot open", path.string()));
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Reader r(bytes, path);
  char magic[sizeof kMagic];
  if (bytes.size() < sizeof kMagic) r.Fail("not a combmap map file (too short)");
  r.GetBytes(magic, sizeof magic, "magic");
  if (std::memcmp(magic, kMagic, sizeof kMagic) != 0) r.Fail("not a combmap map file (bad magic)");
  const auto version = r.Get<std::uint32_t>("version");
  if (version != kMapFileVersion)
    r.Fail(fmt::format("format version {} is not supported (this build reads version {})", version, kMapFileVersion));
  r.Get<std::uint32_t>("reserved");
  CombMap map;
  map.side = r.Get<std::int32_t>("side");
  map.time_days = r.Get<double>("time_days");
  map.scans = r.Get<std::int64_t>("scans");
  map.last_scan_id = r.Get<std::int64_t>("last_scan_id");
  map.next_cell_id = r.Get<std::int64_t>("next_cell_id");
  const auto states = r.GetCount("state count", sizeof(std::uint32_t));
  map.state_names.reserve(states);
  for (std::uint64_t i = 0; i < states; ++i) map.state_names.push_back(r.GetString("state name"));
  const auto cells = r.GetCount("cell count", 8);
  map.cells.reserve(cells);
  for (std::uint64_t i = 0; i < cells; ++i) map.cells.push_back(ReadCell(r));
  const auto edges = r.GetCount("edge count", 16);
  map.edges.reserve(edges);
  for (std::uint64_t i = 0; i < edges; ++i) {
    const auto a = r.Get<std::int64_t>("edge");
    const auto b = r.Get<std::int64_t>("edge");
    map.edges.emplace_back(a, b);
  }
  char end[sizeof kEndMarker];
  r.GetBytes(end, sizeof end, "end marker");
  if (std::memcmp(end, kEndMarker, sizeof kEndMarker) != 0) r.Fail("bad end marker (file corrupt)");
  return map;
}

std::filesystem::path FindMapSnapshot(const std::filesystem::path& path, std::optional<double> at_days) {
  namespace fs = std::filesystem;
  if (fs::is_regular_file(path) && !at_days) return path;
  const fs::path dir = fs::is_directory(path) ? path : path.parent_path();
  if (!fs::is_directory(dir)) throw MapFileError(fmt::format("map '{}': no such file or directory", path.string()));
  if (!at_days) {
    if (fs::is_regular_file(dir / "latest.cmap")) return dir / "latest.cmap";
  }
  static const std::regex kSnapshot(R"(scan_\d+\.cmap)");
  std::vector<fs::path> snapshots;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && std::regex_match(e.path().filename().string(), kSnapshot)) snapshots.push_back(e.path());
  std::sort(snapshots.begin(), snapshots.end());
  std::optional<fs::path> best;
  std::optional<double> earliest;
  for (const auto& s : snapshots) {
    const auto t = SnapshotTime(s);
    if (!t) continue;
    if (!earliest) earliest = *t;
    if (!at_days || *t <= *at_days + 1e-9) best = s;
  }
  if (!best) {
    if (snapshots.empty()) throw MapFileError(fmt::format("map history '{}': no scan_*.cmap snapshots", dir.string()));
    throw MapFileError(fmt::format("map history '{}': no map at or before day {} (the first is at day {})", dir.string(),
                                   *at_days, earliest.value_or(0)));
  }
  return *best;
}

}  // namespace combmap

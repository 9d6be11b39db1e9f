// Map snapshot files. Layout (little-endian, docs/map-format.md): a header with its CRC-32, then
// the state names, the cells and the edges, each a length-prefixed section with its CRC-32, then
// an end marker. Every count is checked against the bytes left and every position, probability
// and time must be finite, so a truncated, corrupted or foreign file fails naming the field and
// the byte offset, never with a crash or a map of NaNs.
#include "combmap/map_io.hpp"

#include "combmap/byte_io.hpp"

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

void WriteCell(ByteWriter& w, const Cell& c) {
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
  w.Put<std::int32_t>(c.detector_observations);
  w.Put<std::int32_t>(c.views);
  w.Put<std::uint8_t>(c.confirmed ? 1 : 0);
  w.Put<std::int32_t>(c.matched_distances);
  w.Put<double>(c.matched_distance_mean);
  w.Put<double>(c.matched_distance_m2);
  w.Put<std::uint64_t>(c.measured_positions_mm.size());
  w.PutBytes(c.measured_positions_mm.data(), sizeof(float) * 2 * c.measured_positions_mm.size());
}

ObservationClass ClassFrom(ByteReader& r, const char* field) {
  const auto v = r.Get<std::uint8_t>(field);
  if (v >= kNumObservationClasses) r.Fail(fmt::format("{} = {} is not an observation class", field, v));
  return static_cast<ObservationClass>(v);
}

template <class T>
void GetFiniteArray(ByteReader& r, T* out, std::size_t n, const char* field) {
  for (std::size_t i = 0; i < n; ++i) out[i] = r.GetFinite<T>(field);
}

Cell ReadCell(ByteReader& r) {
  Cell c;
  c.id = r.Get<std::int64_t>("cell id");
  c.position_mm.x() = r.GetFinite<double>("cell x_mm");
  c.position_mm.y() = r.GetFinite<double>("cell y_mm");
  GetFiniteArray(r, c.position_covariance_mm2.data(), 4, "cell covariance");
  c.radius_mm = r.GetFinite<double>("cell radius_mm");
  GetFiniteArray(r, c.descriptor.data(), kDescriptorSize, "cell descriptor");
  const auto n = r.Get<std::uint32_t>("belief size");
  if (n > r.left() / sizeof(float)) r.Fail(fmt::format("belief size = {} does not fit in the {} bytes left", n, r.left()));
  c.belief.state_probabilities.resize(n);
  GetFiniteArray(r, c.belief.state_probabilities.data(), n, "belief");
  c.belief.last_predicted_days = r.GetFinite<double>("belief time");
  c.summary.predicted_class = ClassFrom(r, "predicted class");
  c.summary.confidence = r.GetFinite<float>("confidence");
  c.summary.entropy_nats = r.GetFinite<float>("entropy");
  GetFiniteArray(r, c.class_probabilities.data(), kNumObservationClasses, "class probabilities");
  c.first_observed_days = r.GetFinite<double>("first observed");
  c.last_observed_days = r.GetFinite<double>("last observed");
  c.last_seen_scan = r.Get<std::int64_t>("last seen scan");
  c.last_observed_class = ClassFrom(r, "last observed class");
  c.observations = r.Get<std::int32_t>("observations");
  c.detector_observations = r.Get<std::int32_t>("detector observations");
  if (c.detector_observations < 0 || c.detector_observations > c.observations)
    r.Fail(fmt::format("detector observations = {} is not within 0..observations ({})", c.detector_observations, c.observations));
  c.views = r.Get<std::int32_t>("views");
  c.confirmed = r.Get<std::uint8_t>("confirmed") != 0;
  c.matched_distances = r.Get<std::int32_t>("matched distances");
  c.matched_distance_mean = r.GetFinite<double>("matched distance mean");
  c.matched_distance_m2 = r.GetFinite<double>("matched distance m2");
  const auto m = r.GetCount("measured positions", 2 * sizeof(float));
  c.measured_positions_mm.resize(m);
  for (auto& p : c.measured_positions_mm) GetFiniteArray(r, p.data(), 2, "measured positions");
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

std::string MapFileBytes(const CombMap& map) {
  ByteWriter w;
  w.PutBytes(kMagic, sizeof kMagic);
  w.Put<std::uint32_t>(kMapFileVersion);
  w.Put<std::uint32_t>(0);  // reserved
  w.Put<std::int32_t>(map.side);
  w.Put<double>(map.time_days);
  w.Put<std::int64_t>(map.scans);
  w.Put<std::int64_t>(map.last_scan_id);
  w.Put<std::int64_t>(map.next_cell_id);
  w.Put<std::uint32_t>(Crc32(w.bytes().data(), w.size()));
  ByteWriter states;
  states.Put<std::uint64_t>(map.state_names.size());
  for (const auto& s : map.state_names) states.PutString(s);
  w.PutSection(states.bytes());
  ByteWriter cells;
  cells.Put<std::uint64_t>(map.cells.size());
  for (const auto& c : map.cells) WriteCell(cells, c);
  w.PutSection(cells.bytes());
  ByteWriter edges;
  edges.Put<std::uint64_t>(map.edges.size());
  for (const auto& [a, b] : map.edges) {
    edges.Put<std::int64_t>(a);
    edges.Put<std::int64_t>(b);
  }
  w.PutSection(edges.bytes());
  w.PutBytes(kEndMarker, sizeof kEndMarker);
  return std::move(w.bytes());
}

void WriteMapFile(const std::filesystem::path& path, const CombMap& map) { WriteFileAtomically(path, MapFileBytes(map)); }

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
  return ParseMapFile(bytes, fmt::format("map file '{}'", path.string()));
}

CombMap ParseMapFile(const std::string& bytes, const std::string& label) try {
  ByteReader r(bytes, label);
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
  map.time_days = r.GetFinite<double>("time_days");
  map.scans = r.Get<std::int64_t>("scans");
  map.last_scan_id = r.Get<std::int64_t>("last_scan_id");
  map.next_cell_id = r.Get<std::int64_t>("next_cell_id");
  const std::size_t header_bytes = r.pos();
  const auto stored = r.Get<std::uint32_t>("header CRC-32");
  if (stored != Crc32(bytes.data(), header_bytes))
    r.FailAt(header_bytes, fmt::format("header (bytes 0 to {}): CRC-32 {:08x}, the bytes give {:08x}: the file is corrupt",
                                       header_bytes, stored, Crc32(bytes.data(), header_bytes)));
  ByteReader states = r.GetSection("state names");
  const auto n_states = states.GetCount("state count", sizeof(std::uint32_t));
  map.state_names.reserve(n_states);
  for (std::uint64_t i = 0; i < n_states; ++i) map.state_names.push_back(states.GetString("state name"));
  ByteReader cells = r.GetSection("cells");
  const auto n_cells = cells.GetCount("cell count", 8);
  map.cells.reserve(n_cells);
  for (std::uint64_t i = 0; i < n_cells; ++i) map.cells.push_back(ReadCell(cells));
  ByteReader edges = r.GetSection("edges");
  const auto n_edges = edges.GetCount("edge count", 16);
  map.edges.reserve(n_edges);
  for (std::uint64_t i = 0; i < n_edges; ++i) {
    const auto a = edges.Get<std::int64_t>("edge");
    const auto b = edges.Get<std::int64_t>("edge");
    map.edges.emplace_back(a, b);
  }
  for (const ByteReader* section : {&states, &cells, &edges}) {
    if (!section->at_end()) section->Fail(fmt::format("{} bytes after the section's last item", section->left()));
  }
  char end[sizeof kEndMarker];
  r.GetBytes(end, sizeof end, "end marker");
  if (std::memcmp(end, kEndMarker, sizeof kEndMarker) != 0) r.Fail("bad end marker (file corrupt)");
  return map;
} catch (const ByteError& e) {
  throw MapFileError(e.what());
}

std::filesystem::path FindMapSnapshot(const std::filesystem::path& path, std::optional<double> at_days) {
  namespace fs = std::filesystem;
  if (fs::is_regular_file(path) && !at_days) return path;
  // A snapshot named that is not there is an error, never the history's latest map instead.
  const fs::path dir = fs::is_directory(path) ? path : path.parent_path();
  if (!fs::is_directory(dir)) throw MapFileError(fmt::format("map '{}': no such file or directory", path.string()));
  static const std::regex kSnapshot(R"(scan_\d+\.cmap)");
  std::vector<fs::path> snapshots;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && std::regex_match(e.path().filename().string(), kSnapshot)) snapshots.push_back(e.path());
  std::sort(snapshots.begin(), snapshots.end());
  if (!fs::is_directory(path) && !fs::exists(path)) {
    throw MapFileError(fmt::format("map file '{}' does not exist ({})", path.string(),
                                   snapshots.empty() ? fmt::format("'{}' holds no scan_*.cmap snapshots", dir.string())
                                                     : fmt::format("'{}' holds {} snapshots, {} to {}", dir.string(),
                                                                   snapshots.size(), snapshots.front().filename().string(),
                                                                   snapshots.back().filename().string())));
  }
  if (!at_days) {
    if (fs::is_regular_file(dir / "latest.cmap")) return dir / "latest.cmap";
  }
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

#include "combmap/scan_journal.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include <zlib.h>

namespace combmap {

namespace fs = std::filesystem;

ScanJournal::ScanJournal(const StageContext& context) : dir_(context.output_dir / "resume" / context.node_id) {}

fs::path ScanJournal::PathOf(std::int64_t scan_id, const std::string& name) const {
  return dir_ / fmt::format("scan_{:06d}.{}", scan_id, name);
}

namespace {

void WriteFileAtomically(const fs::path& file, const std::string& bytes) {
  const fs::path tmp = fs::path(file).concat(".tmp");
  {
    std::ofstream out(tmp, std::ios::binary);
    out << bytes;
    out.close();
    if (!out) throw std::runtime_error(fmt::format("cannot write '{}'", tmp.string()));
  }
  fs::rename(tmp, file);
}

// gzip (zcat reads it): the saved maps are copies of the map's snapshots, and shrink ~6x at level 1.
std::string Gzip(const std::string& bytes) {
  z_stream z{};
  if (deflateInit2(&z, 1, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK) throw std::runtime_error("zlib: deflateInit2 failed");
  std::string out(deflateBound(&z, static_cast<uLong>(bytes.size())), '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(bytes.data()));
  z.avail_in = static_cast<uInt>(bytes.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  const int status = deflate(&z, Z_FINISH);
  out.resize(z.total_out);
  deflateEnd(&z);
  if (status != Z_STREAM_END) throw std::runtime_error("zlib: deflate did not finish");
  return out;
}

std::string Gunzip(const std::string& bytes, const fs::path& file) {
  z_stream z{};
  if (inflateInit2(&z, 15 + 16) != Z_OK) throw std::runtime_error("zlib: inflateInit2 failed");
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(bytes.data()));
  z.avail_in = static_cast<uInt>(bytes.size());
  std::string out;
  char buffer[1 << 16];
  int status = Z_OK;
  while (status == Z_OK) {
    z.next_out = reinterpret_cast<Bytef*>(buffer);
    z.avail_out = sizeof buffer;
    status = inflate(&z, Z_NO_FLUSH);
    out.append(buffer, sizeof buffer - z.avail_out);
  }
  inflateEnd(&z);
  if (status != Z_STREAM_END)
    throw std::runtime_error(fmt::format("'{}' is not a whole gzip stream (zlib: {})", file.string(), z.msg ? z.msg : "truncated"));
  return out;
}

}  // namespace

void ScanJournal::Write(std::int64_t scan_id, const std::string& name, const std::string& bytes) const {
  fs::create_directories(dir_);
  WriteFileAtomically(PathOf(scan_id, name + ".gz"), Gzip(bytes));
}

void ScanJournal::MarkDone(std::int64_t scan_id) const {
  fs::create_directories(dir_);
  WriteFileAtomically(PathOf(scan_id, "done"), "");
}

std::vector<std::int64_t> ScanJournal::SavedScans() const {
  std::vector<std::int64_t> scans;
  std::error_code ec;
  if (!fs::is_directory(dir_, ec)) return scans;
  for (const auto& e : fs::directory_iterator(dir_)) {
    long long id = 0;
    char rest[8] = {};
    const std::string name = e.path().filename().string();
    if (std::sscanf(name.c_str(), "scan_%lld.%7s", &id, rest) == 2 && std::string(rest) == "done" &&
        name == PathOf(id, "done").filename().string())
      scans.push_back(id);
  }
  std::sort(scans.begin(), scans.end());
  return scans;
}

void ScanJournal::RemoveScans(const std::function<bool(std::int64_t)>& which) const {
  std::error_code ec;
  if (!fs::is_directory(dir_, ec)) return;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir_)) {
    long long id = 0;
    if (std::sscanf(e.path().filename().string().c_str(), "scan_%lld.", &id) == 1 && which(id)) files.push_back(e.path());
  }
  // The done markers first: a scan half removed is not saved.
  std::stable_partition(files.begin(), files.end(), [](const fs::path& f) { return f.extension() == ".done"; });
  for (const auto& f : files) fs::remove(f);
}

void ScanJournal::RemoveAfter(std::int64_t scan_id) const {
  RemoveScans([scan_id](std::int64_t id) { return id > scan_id; });
}

void ScanJournal::RemoveAllBut(std::int64_t scan_id) const {
  RemoveScans([scan_id](std::int64_t id) { return id != scan_id; });
}

std::optional<std::string> ScanJournal::Read(std::int64_t scan_id, const std::string& name) const {
  const fs::path file = PathOf(scan_id, name + ".gz");
  std::error_code ec;
  if (!fs::exists(file, ec)) return std::nullopt;
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(fmt::format("cannot read '{}'", file.string()));
  return Gunzip(std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()), file);
}

}  // namespace combmap

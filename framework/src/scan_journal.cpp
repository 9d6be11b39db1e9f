#include "combmap/scan_journal.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <stdexcept>

namespace combmap {

namespace fs = std::filesystem;

ScanJournal::ScanJournal(const StageContext& context) : dir_(context.output_dir / "resume" / context.node_id) {}

fs::path ScanJournal::PathOf(std::int64_t scan_id, const std::string& name) const {
  return dir_ / fmt::format("scan_{:06d}.{}", scan_id, name);
}

void ScanJournal::Write(std::int64_t scan_id, const std::string& name, const std::string& bytes) const {
  fs::create_directories(dir_);
  const fs::path file = PathOf(scan_id, name);
  const fs::path tmp = fs::path(file).concat(".tmp");
  {
    std::ofstream out(tmp, std::ios::binary);
    out << bytes;
    out.close();
    if (!out) throw std::runtime_error(fmt::format("cannot write '{}'", tmp.string()));
  }
  fs::rename(tmp, file);
}

void ScanJournal::MarkDone(std::int64_t scan_id) const { Write(scan_id, "done", ""); }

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
  const fs::path file = PathOf(scan_id, name);
  std::error_code ec;
  if (!fs::exists(file, ec)) return std::nullopt;
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(fmt::format("cannot read '{}'", file.string()));
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

}  // namespace combmap

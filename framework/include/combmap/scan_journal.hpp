#pragma once
// What a sink received, scan by scan, kept so that `combmap run --resume` can replay it
// (docs/runtime.md, "Resume"): a sink whose output depends on every scan so far (a score table,
// a bag of markers) restores by feeding itself its saved inputs again instead of starting over.
//
// Files live in <output>/resume/<node id>/scan_<n>.<name>.gz (gzip), each written atomically; a scan
// counts as saved once its "done" marker is there, written after the rest. An uninterrupted
// run writes the same files, so a resumed run's output folder equals it.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "combmap/export.hpp"
#include "combmap/stage.hpp"

namespace combmap {

class COMBMAP_API ScanJournal {
 public:
  explicit ScanJournal(const StageContext& context);

  // One named part of what `scan_id` brought (written atomically; nothing is opened before).
  void Write(std::int64_t scan_id, const std::string& name, const std::string& bytes) const;
  // After every part of the scan: the scan is saved.
  void MarkDone(std::int64_t scan_id) const;

  // The saved scans, in order (empty: nothing saved).
  std::vector<std::int64_t> SavedScans() const;
  // Forgets the scans after `scan_id` (those of an interrupted run that a resume does again).
  void RemoveAfter(std::int64_t scan_id) const;
  // Forgets every scan but `scan_id` (a sink that needs only its latest).
  void RemoveAllBut(std::int64_t scan_id) const;
  // Where a part goes, uncompressed, for writers that take a path (write it before MarkDone).
  std::filesystem::path PathOf(std::int64_t scan_id, const std::string& name) const;
  // A saved part; nullopt when the scan brought none. Throws naming the file when it cannot be read.
  std::optional<std::string> Read(std::int64_t scan_id, const std::string& name) const;

  const std::filesystem::path& dir() const { return dir_; }

 private:
  void RemoveScans(const std::function<bool(std::int64_t)>& which) const;
  std::filesystem::path dir_;
};

}  // namespace combmap

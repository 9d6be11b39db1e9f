// Fuzz target: any bytes as a .cmap map file. A bad file is refused with MapFileError naming the
// offset; nothing may crash, read out of bounds, allocate what the bytes cannot back, or load.
// With COMBMAP_FUZZ_WRITE_SEEDS=DIR it first writes valid map files there (run_fuzzer.sh does),
// so the fuzzer starts past the magic and the CRCs.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>

#include "combmap/map_io.hpp"

namespace {
combmap::CombMap SeedMap(int cells) {
  combmap::CombMap m;
  m.side = 1;
  m.time_days = 2.5;
  m.scans = 3;
  m.last_scan_id = 4;
  m.next_cell_id = cells;
  m.state_names = {"egg", "empty"};
  for (int i = 0; i < cells; ++i) {
    combmap::Cell c;
    c.id = i;
    c.position_mm = {5.37 * i, 1.0};
    c.belief.state_probabilities = Eigen::VectorXf::Constant(2, 0.5f);
    c.measured_positions_mm = {{1.f, 2.f}};
    m.cells.push_back(c);
    if (i > 0) m.edges.emplace_back(i - 1, i);
  }
  return m;
}
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  if (const char* dir = std::getenv("COMBMAP_FUZZ_WRITE_SEEDS")) {
    for (int cells : {0, 1, 3}) {
      std::ofstream(std::string(dir) + "/seed_" + std::to_string(cells) + ".cmap", std::ios::binary)
          << combmap::MapFileBytes(SeedMap(cells));
    }
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    (void)combmap::ParseMapFile(std::string(reinterpret_cast<const char*>(data), size), "fuzz.cmap");
  } catch (const combmap::MapFileError&) {
  }
  return 0;
}

// Fuzz target: any bytes as a recording's manifest.csv. A manifest without its header is refused
// with std::runtime_error (documented); every other problem is a per-line error, never a crash.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <stdexcept>

#include "combmap/recording/manifest.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    for (const auto& line : combmap::recording::ReadManifest(in, "fuzz.csv")) {
      if (line.row) (void)combmap::recording::ManifestRowLine(*line.row, 0);  // time_utc of any time_days
    }
  } catch (const std::runtime_error&) {
  }
  return 0;
}

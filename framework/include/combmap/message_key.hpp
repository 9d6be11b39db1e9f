#pragma once
// Every message in a pipeline is keyed by the scan and tile it comes from; the runtime joins a
// stage's inputs by this key, never by arrival order.

#include <compare>
#include <cstdint>
#include <functional>
#include <string>

namespace combmap {

struct MessageKey {
  // A key whose tile is kWholeScan carries what a stage emits for a whole scan (at its end).
  static constexpr std::int32_t kWholeScan = -1;

  std::int64_t scan = 0;
  std::int32_t tile = 0;

  auto operator<=>(const MessageKey&) const = default;
  bool IsWholeScan() const { return tile == kWholeScan; }
  std::string ToString() const;  // "scan 3 tile 17" or "scan 3 (end of scan)"
};

struct MessageKeyHash {
  std::size_t operator()(const MessageKey& k) const noexcept {
    return std::hash<std::int64_t>{}(k.scan * 1000003 + k.tile);
  }
};

}  // namespace combmap

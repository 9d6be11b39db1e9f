#include "xy_table_protocol.hpp"

#include <fmt/format.h>

#include <bit>
#include <initializer_list>

namespace combmap::gantry::xy_table {
namespace {

// Byte order is fixed by the firmware, not by the host: assemble it explicitly.
void PutFloat(std::vector<std::uint8_t>& out, float v) {
  const auto u = std::bit_cast<std::uint32_t>(v);
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(u >> (8 * i)));
}

float GetFloat(std::span<const std::uint8_t> b, std::size_t at) {
  std::uint32_t u = 0;
  for (int i = 0; i < 4; ++i) u |= static_cast<std::uint32_t>(b[at + i]) << (8 * i);
  return std::bit_cast<float>(u);
}

std::vector<std::uint8_t> Frame(std::uint8_t type, std::initializer_list<float> fields) {
  std::vector<std::uint8_t> out = {kHeader0, kHeader1, type};
  for (float f : fields) PutFloat(out, f);
  out.push_back(Checksum(std::span(out).subspan(kHeaderSize)));
  return out;
}

// Payload bytes of a command type; 0 for an unknown type.
std::size_t PayloadSize(std::uint8_t type) {
  switch (type) {
    case kTypeMove: return 16;
    case kTypeSetPosition: return 8;
    case kTypeMoveAccel: return 24;
    default: return 0;
  }
}

// Checks header, length and checksum of a frame of `payload` bytes starting at bytes[0].
DecodeStatus CheckFrame(std::span<const std::uint8_t> bytes, std::size_t payload) {
  if (bytes.size() < kHeaderSize + payload + 1) return DecodeStatus::kShort;
  const auto body = bytes.subspan(kHeaderSize, payload);
  return Checksum(body) == bytes[kHeaderSize + payload] ? DecodeStatus::kOk : DecodeStatus::kBadChecksum;
}

}  // namespace

std::uint8_t Checksum(std::span<const std::uint8_t> payload) {
  unsigned sum = 0;
  for (auto b : payload) sum += b;
  return static_cast<std::uint8_t>(sum & 0xFF);
}

std::vector<std::uint8_t> Encode(const Command& command) {
  struct Visitor {
    std::vector<std::uint8_t> operator()(const Move& m) const {
      return Frame(kTypeMove, {m.x_mm, m.vx_mm_s, m.y_mm, m.vy_mm_s});
    }
    std::vector<std::uint8_t> operator()(const SetPosition& s) const { return Frame(kTypeSetPosition, {s.x_mm, s.y_mm}); }
    std::vector<std::uint8_t> operator()(const MoveAccel& m) const {
      return Frame(kTypeMoveAccel, {m.x_mm, m.vx_mm_s, m.ax_mm_s2, m.y_mm, m.vy_mm_s, m.ay_mm_s2});
    }
  };
  return std::visit(Visitor{}, command);
}

std::vector<std::uint8_t> EncodeReply(const Position& position) {
  return Frame(kTypeReply, {position.x_mm, position.y_mm});
}

std::string Describe(const Command& command) {
  struct Visitor {
    std::string operator()(const Move& m) const {
      return fmt::format("move to ({:.3f}, {:.3f}) mm at ({:.1f}, {:.1f}) mm/s", m.x_mm, m.y_mm, m.vx_mm_s, m.vy_mm_s);
    }
    std::string operator()(const SetPosition& s) const {
      return fmt::format("set position ({:.3f}, {:.3f}) mm", s.x_mm, s.y_mm);
    }
    std::string operator()(const MoveAccel& m) const {
      return fmt::format("move to ({:.3f}, {:.3f}) mm at ({:.1f}, {:.1f}) mm/s, ({:.1f}, {:.1f}) mm/s^2", m.x_mm, m.y_mm,
                         m.vx_mm_s, m.vy_mm_s, m.ax_mm_s2, m.ay_mm_s2);
    }
  };
  return std::visit(Visitor{}, command);
}

const char* ToString(DecodeStatus status) {
  switch (status) {
    case DecodeStatus::kOk: return "ok";
    case DecodeStatus::kShort: return "short frame";
    case DecodeStatus::kBadHeader: return "bad header";
    case DecodeStatus::kBadChecksum: return "bad checksum";
  }
  return "?";
}

DecodeStatus DecodeReply(std::span<const std::uint8_t> bytes, Position* position) {
  // A header is judged on the bytes present, so that garbage is reported as such, not as short.
  const std::uint8_t expected[kHeaderSize] = {kHeader0, kHeader1, kTypeReply};
  for (std::size_t i = 0; i < kHeaderSize && i < bytes.size(); ++i) {
    if (bytes[i] != expected[i]) return DecodeStatus::kBadHeader;
  }
  const auto status = CheckFrame(bytes, kReplySize - kHeaderSize - 1);
  if (status == DecodeStatus::kOk) *position = {GetFloat(bytes, 3), GetFloat(bytes, 7)};
  return status;
}

DecodeStatus DecodeCommand(std::span<const std::uint8_t> bytes, Command* command, std::size_t* frame_size) {
  if (!bytes.empty() && bytes[0] != kHeader0) return DecodeStatus::kBadHeader;
  if (bytes.size() >= 2 && bytes[1] != kHeader1) return DecodeStatus::kBadHeader;
  if (bytes.size() < kHeaderSize) return DecodeStatus::kShort;
  const std::size_t payload = PayloadSize(bytes[2]);
  if (payload == 0) return DecodeStatus::kBadHeader;
  *frame_size = kHeaderSize + payload + 1;
  const auto status = CheckFrame(bytes, payload);
  if (status != DecodeStatus::kOk) return status;
  auto f = [&](int i) { return GetFloat(bytes, kHeaderSize + 4 * i); };
  switch (bytes[2]) {
    case kTypeMove: *command = Move{f(0), f(1), f(2), f(3)}; break;
    case kTypeSetPosition: *command = SetPosition{f(0), f(1)}; break;
    default: *command = MoveAccel{f(0), f(1), f(2), f(3), f(4), f(5)}; break;
  }
  return DecodeStatus::kOk;
}

std::size_t FindFrameStart(std::span<const std::uint8_t> bytes) {
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    if (bytes[i] != kHeader0) continue;
    if (i + 1 == bytes.size() || bytes[i + 1] == kHeader1) return i;
  }
  return bytes.size();
}

}  // namespace combmap::gantry::xy_table

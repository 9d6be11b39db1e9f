#pragma once
// Little-endian binary records: what map files (docs/map-format.md) and the runtime's resume
// state (docs/runtime.md, "Resume") are made of. Every read is checked against the bytes left and
// names the field and the byte offset it stopped at, so a truncated or foreign file fails with a
// message, never with a crash or an allocation the file's size cannot back.

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "combmap/export.hpp"

namespace combmap {

// The bytes are the host's, copied as they are: these formats are little-endian because every
// platform combmap builds on is. A big-endian build stops here rather than write other files.
static_assert(std::endian::native == std::endian::little, "combmap's binary files are little-endian");

// zlib's CRC-32 (the one of gzip and PNG) of `n` bytes.
COMBMAP_API std::uint32_t Crc32(const void* data, std::size_t n);

class COMBMAP_API ByteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class ByteWriter {
 public:
  template <class T>
  void Put(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    PutBytes(&value, sizeof(T));
  }
  void PutBytes(const void* data, std::size_t n) {
    if (n > 0) bytes_.append(static_cast<const char*>(data), n);
  }
  void PutString(const std::string& s) {
    Put<std::uint32_t>(static_cast<std::uint32_t>(s.size()));
    PutBytes(s.data(), s.size());
  }
  // A length-prefixed block: u64 byte count, the bytes, their CRC-32.
  void PutSection(const std::string& payload) {
    Put<std::uint64_t>(payload.size());
    PutBytes(payload.data(), payload.size());
    Put<std::uint32_t>(Crc32(payload.data(), payload.size()));
  }
  std::size_t size() const { return bytes_.size(); }
  const std::string& bytes() const { return bytes_; }
  std::string& bytes() { return bytes_; }

 private:
  std::string bytes_;
};

// Reads `bytes` from `begin` to `end`; offsets in messages are of the whole buffer, so a reader
// of one section still names the byte of the file. `label` starts every message ("map file 'x'").
class ByteReader {
 public:
  ByteReader(const std::string& bytes, std::string label, std::size_t begin = 0, std::size_t end = std::string::npos)
      : bytes_(bytes), label_(std::move(label)), pos_(begin), end_(std::min(end, bytes.size())) {}

  template <class T>
  T Get(const char* field) {
    static_assert(std::is_trivially_copyable_v<T>);
    T value;
    GetBytes(&value, sizeof(T), field);
    return value;
  }
  // A float or double that must be finite (positions, probabilities, times).
  template <class T>
  T GetFinite(const char* field) {
    const std::size_t at = pos_;
    const T value = Get<T>(field);
    if (!std::isfinite(value)) FailAt(at, std::string(field) + " = " + std::to_string(value) + " is not finite");
    return value;
  }
  void GetBytes(void* out, std::size_t n, const char* field) {
    Need(n, field);
    if (n > 0) std::memcpy(out, bytes_.data() + pos_, n);  // an empty vector's data() may be null
    pos_ += n;
  }
  std::string GetString(const char* field) {
    const auto n = Get<std::uint32_t>(field);
    Need(n, field);
    std::string s(bytes_.data() + pos_, n);
    pos_ += n;
    return s;
  }
  // A count of items of at least `item_bytes` each: must fit in what is left.
  std::uint64_t GetCount(const char* field, std::size_t item_bytes) {
    const std::size_t at = pos_;
    const auto n = Get<std::uint64_t>(field);
    if (item_bytes > 0 && n > left() / item_bytes)
      FailAt(at, std::string(field) + " = " + std::to_string(n) + " does not fit in the " + std::to_string(left()) +
                     " bytes left");
    return n;
  }
  // A block written by ByteWriter::PutSection: checks its length and CRC-32 and returns a reader
  // of its bytes; this reader moves past it.
  ByteReader GetSection(const char* name) {
    const std::size_t at = pos_;
    const auto n = Get<std::uint64_t>(name);
    if (n > left())
      FailAt(at, std::string("truncated while reading ") + name + ": the section holds " + std::to_string(n) +
                     " bytes, " + std::to_string(left()) + " are left");
    const std::size_t begin = pos_;
    pos_ += n;
    const auto stored = Get<std::uint32_t>(name);
    const auto computed = Crc32(bytes_.data() + begin, n);
    if (stored != computed) {
      char text[160];
      std::snprintf(text, sizeof text, "%s (bytes %zu to %zu): CRC-32 %08x, the bytes give %08x: the file is corrupt", name,
                    begin, begin + n, stored, computed);
      FailAt(at, text);
    }
    return ByteReader(bytes_, label_, begin, begin + n);
  }
  std::size_t pos() const { return pos_; }
  std::size_t left() const { return end_ - pos_; }
  bool at_end() const { return pos_ == end_; }
  [[noreturn]] void Fail(const std::string& what) const { FailAt(pos_, what); }
  [[noreturn]] void FailAt(std::size_t at, const std::string& what) const {
    throw ByteError(label_ + ": " + what + " (at byte " + std::to_string(at) + ")");
  }

 private:
  void Need(std::size_t n, const char* field) const {
    if (left() < n) Fail(std::string("truncated while reading ") + field);
  }
  const std::string& bytes_;
  std::string label_;
  std::size_t pos_;
  std::size_t end_;
};

}  // namespace combmap

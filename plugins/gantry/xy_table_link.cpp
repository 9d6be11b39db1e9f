#include "xy_table_link.hpp"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <fmt/format.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>

namespace combmap::gantry::xy_table {
namespace {

using Clock = std::chrono::steady_clock;

std::string Errno() { return std::strerror(errno); }

}  // namespace

Link::Link(std::string device, LinkOptions options) : device_(std::move(device)), options_(options) {
  // O_NOCTTY: the table must never become the controlling terminal of the pipeline process.
  fd_ = ::open(device_.c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (fd_ < 0) throw std::runtime_error(fmt::format("XY table: cannot open serial device '{}': {}", device_, Errno()));
  termios tio{};
  if (::tcgetattr(fd_, &tio) != 0) {
    const std::string why = Errno();
    ::close(fd_);
    throw std::runtime_error(fmt::format("XY table: '{}' is not a serial device: {}", device_, why));
  }
  // Raw bytes (no echo, no line editing, no CR/LF mapping), 8N1, no flow control; reads are
  // driven by poll(), so VMIN/VTIME only make read() return what is there.
  ::cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~(CSTOPB | PARENB | CRTSCTS);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  ::cfsetispeed(&tio, B115200);
  ::cfsetospeed(&tio, B115200);
  if (::tcsetattr(fd_, TCSANOW, &tio) != 0) {
    const std::string why = Errno();
    ::close(fd_);
    throw std::runtime_error(fmt::format("XY table: cannot set 115200 8N1 raw on '{}': {}", device_, why));
  }
  ::tcflush(fd_, TCIOFLUSH);
}

Link::~Link() {
  if (fd_ >= 0) ::close(fd_);
}

std::string Link::TryOnce(const std::vector<std::uint8_t>& frame, Position* position) {
  // A late or partial reply to an earlier try must not be taken for this one's.
  ::tcflush(fd_, TCIFLUSH);
  std::size_t written = 0;
  while (written < frame.size()) {
    const ssize_t n = ::write(fd_, frame.data() + written, frame.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return "write failed: " + Errno();
    written += static_cast<std::size_t>(n);
  }
  const auto deadline = Clock::now() + std::chrono::duration<double>(options_.timeout_s);
  std::vector<std::uint8_t> buffer;
  std::string last_problem;
  while (true) {
    // Drop bytes before the first possible header: line noise or the tail of an old reply.
    const std::size_t start = FindFrameStart(buffer);
    buffer.erase(buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(start));
    if (buffer.size() >= kReplySize) {
      const auto status = DecodeReply(std::span(buffer).first(kReplySize), position);
      if (status == DecodeStatus::kOk) return {};
      if (status == DecodeStatus::kBadChecksum) return "reply with a bad checksum";
      // A header of another frame type: skip its first byte and look again.
      buffer.erase(buffer.begin());
      last_problem = "garbled reply";
      continue;
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left <= 0) {
      if (!last_problem.empty()) return last_problem;
      return buffer.empty() ? fmt::format("no reply within {} s", options_.timeout_s)
                            : fmt::format("short reply ({} of {} bytes) within {} s", buffer.size(), kReplySize,
                                          options_.timeout_s);
    }
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(left));
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) return "poll failed: " + Errno();
    if (r == 0) continue;
    if (p.revents & (POLLERR | POLLHUP | POLLNVAL)) {
      // A hung-up device keeps reporting POLLHUP: wait out the try instead of spinning.
      ::poll(nullptr, 0, static_cast<int>(left));
      return "device hung up";
    }
    std::uint8_t chunk[64];
    const ssize_t n = ::read(fd_, chunk, sizeof chunk);
    if (n < 0 && (errno == EINTR || errno == EAGAIN)) continue;
    if (n < 0) return "read failed: " + Errno();
    buffer.insert(buffer.end(), chunk, chunk + n);
  }
}

Position Link::Send(const Command& command) {
  const auto frame = Encode(command);
  const int tries = options_.retries + 1;
  std::string problem;
  for (int i = 0; i < tries; ++i) {
    Position position;
    problem = TryOnce(frame, &position);
    if (problem.empty()) return position;
    ++failed_tries_;
  }
  throw std::runtime_error(fmt::format("XY table on '{}' does not answer: {} failed after {} tries (last: {})", device_,
                                       Describe(command), tries, problem));
}

}  // namespace combmap::gantry::xy_table

#pragma once
// The serial link to the XY table: a tty opened raw at 115200 8N1; each command is sent and its
// 12-byte position reply read back under a timeout, with retries, since a USB-serial adapter
// drops and garbles bytes now and then. A link that stays silent through every try is dead:
// Send throws std::runtime_error naming the device, the command and the number of tries.

#include <string>

#include "xy_table_protocol.hpp"

namespace combmap::gantry::xy_table {

struct LinkOptions {
  double timeout_s = 0.5;  // per try: from the end of the write to the last reply byte
  int retries = 3;         // further tries after the first
};

class Link {
 public:
  // Throws std::runtime_error naming the device when it cannot be opened or configured.
  Link(std::string device, LinkOptions options);
  ~Link();
  Link(const Link&) = delete;
  Link& operator=(const Link&) = delete;

  // Sends the command and returns the position the table answered with.
  Position Send(const Command& command);

  const std::string& device() const { return device_; }
  // Tries that failed (timeout, short or garbled reply) and were retried, over the link's life.
  int failed_tries() const { return failed_tries_; }

 private:
  // One try: empty on success, else why it failed.
  std::string TryOnce(const std::vector<std::uint8_t>& frame, Position* position);

  std::string device_;
  LinkOptions options_;
  int fd_ = -1;
  int failed_tries_ = 0;
};

}  // namespace combmap::gantry::xy_table

#pragma once
// Test support for tests that start servers: a free TCP port, a program looked up on PATH, a child
// process stopped by its pid, and a private roscore on a free port (ROS tests of the viewer and
// the gantry). Header-only; the ROS master helper takes the probe that says the master answers.

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "combmap/testing/stage_runner.hpp"

extern char** environ;

namespace combmap::testing {

// A TCP port nobody listens on (bound and released again).
inline int UnusedPort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  close(fd);
  return ntohs(a.sin_port);
}

// Whether `program` (a path, or a name on PATH) can be run.
inline bool OnPath(const std::string& program) {
  if (program.find('/') != std::string::npos) return access(program.c_str(), X_OK) == 0;
  std::stringstream path(std::getenv("PATH") ? std::getenv("PATH") : "");
  for (std::string dir; std::getline(path, dir, ':');) {
    if (!dir.empty() && access((std::filesystem::path(dir) / program).c_str(), X_OK) == 0) return true;
  }
  return false;
}

// A child process, stopped by its pid (SIGTERM, then SIGKILL) when it goes out of scope.
class Child {
 public:
  Child(std::vector<std::string> argv, const std::map<std::string, std::string>& env, const std::filesystem::path& log) : name_(argv[0]) {
    std::map<std::string, std::string> all;
    for (char** e = environ; *e; ++e) {
      const std::string kv = *e;
      const auto eq = kv.find('=');
      if (eq != std::string::npos) all[kv.substr(0, eq)] = kv.substr(eq + 1);
    }
    for (const auto& [k, v] : env) all[k] = v;
    std::vector<std::string> env_text;
    for (const auto& [k, v] : all) env_text.push_back(k + "=" + v);
    std::vector<char*> envp, args;
    for (auto& s : env_text) envp.push_back(s.data());
    envp.push_back(nullptr);
    for (auto& s : argv) args.push_back(s.data());
    args.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    const int rc = posix_spawnp(&pid_, args[0], &actions, nullptr, args.data(), envp.data());
    posix_spawn_file_actions_destroy(&actions);
    if (rc != 0) throw std::runtime_error("cannot start " + name_ + ": " + std::strerror(rc));
  }
  ~Child() { Stop(); }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  bool Running() {
    if (pid_ <= 0) return false;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) pid_ = -1;
    return pid_ > 0;
  }
  void Stop() {
    if (!Running()) return;
    kill(pid_, SIGTERM);
    for (int i = 0; i < 100; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      if (!Running()) return;
    }
    kill(pid_, SIGKILL);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
  }

 private:
  std::string name_;
  pid_t pid_ = -1;
};

// One roscore for this process (roscpp cannot switch masters), on a free port, logging into a
// temporary ROS_HOME; `why_not` says why there is none. `reachable` is the probe that says a
// master answers (MasterReachable of the ROS library under test).
struct RosMaster {
  using Probe = std::function<bool(const std::string& uri, double timeout_s, std::string* why)>;
  TempDir home;
  std::string uri;
  std::unique_ptr<Child> roscore;
  std::map<std::string, std::string> env;
  std::string why_not;

  explicit RosMaster(const Probe& reachable) {
    using namespace std::chrono_literals;
    if (!OnPath("roscore")) {
      why_not = "roscore is not installed (python3-roslaunch)";
      return;
    }
    const int port = UnusedPort();
    uri = "http://127.0.0.1:" + std::to_string(port);
    env = {{"ROS_MASTER_URI", uri}, {"ROS_HOME", home.path().string()}, {"ROS_IP", "127.0.0.1"}};
    roscore = std::make_unique<Child>(std::vector<std::string>{"roscore", "-p", std::to_string(port)}, env,
                                      home.path() / "roscore.log");
    std::string why;
    for (int i = 0; i < 300 && !reachable(uri, 0.2, &why); ++i) std::this_thread::sleep_for(50ms);
    if (!reachable(uri, 1, &why)) why_not = "roscore did not come up at " + uri + ": " + why;
  }
};

}  // namespace combmap::testing

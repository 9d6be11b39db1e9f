// C++17: the ROS 1 headers do not compile as C++20.
#include "ros_node.hpp"

#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <ros/master.h>
#include <ros/network.h>
#include <ros/ros.h>
#include <xmlrpcpp/XmlRpcClient.h>
#include <xmlrpcpp/XmlRpcValue.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <future>
#include <mutex>
#include <stdexcept>
#include <thread>

namespace combmap::ros1 {

namespace {

// A TCP connection to host:port within timeout_s (the XML-RPC client itself would block for the
// kernel's connect timeout on an unreachable host).
bool TcpReachable(const std::string& host, std::uint32_t port, double timeout_s, std::string* why) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  if (const int rc = getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &found); rc != 0) {
    *why = "cannot resolve host '" + host + "': " + gai_strerror(rc);
    return false;
  }
  bool ok = false;
  std::string last = "no address";
  for (addrinfo* a = found; a && !ok; a = a->ai_next) {
    const int fd = socket(a->ai_family, a->ai_socktype | SOCK_NONBLOCK, a->ai_protocol);
    if (fd < 0) continue;
    if (connect(fd, a->ai_addr, a->ai_addrlen) == 0) {
      ok = true;
    } else if (errno == EINPROGRESS) {
      pollfd p{fd, POLLOUT, 0};
      if (poll(&p, 1, static_cast<int>(timeout_s * 1000)) == 1) {
        int err = 0;
        socklen_t len = sizeof err;
        getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
        ok = err == 0;
        if (!ok) last = std::strerror(err);
      } else {
        last = "no answer within " + std::to_string(timeout_s) + " s";
      }
    } else {
      last = std::strerror(errno);
    }
    close(fd);
  }
  freeaddrinfo(found);
  if (!ok) *why = "cannot connect to " + host + ":" + std::to_string(port) + " (" + last + ")";
  return ok;
}

}  // namespace

std::string MasterUri(const std::string& uri) {
  if (!uri.empty()) return uri;
  if (const char* env = std::getenv("ROS_MASTER_URI"); env && *env) return env;
  return "http://localhost:11311";
}

bool MasterReachable(const std::string& uri, double timeout_s, std::string* why) {
  std::string host;
  std::uint32_t port = 0;
  if (!ros::network::splitURI(uri, host, port)) {
    *why = "'" + uri + "' is not a master URI (http://HOST:PORT)";
    return false;
  }
  if (!TcpReachable(host, port, timeout_s, why)) return false;
  // Something listens; a master answers getPid. The client blocks, so it runs on its own thread.
  auto answer = std::async(std::launch::async, [host, port] {
    XmlRpc::XmlRpcClient client(host.c_str(), static_cast<int>(port), "/");
    XmlRpc::XmlRpcValue args, result;
    args[0] = "/combmap_probe";
    const bool ok = client.execute("getPid", args, result) && !client.isFault() && result.getType() == XmlRpc::XmlRpcValue::TypeArray &&
                    result.size() >= 1 && static_cast<int>(result[0]) == 1;
    client.close();
    return ok;
  });
  if (answer.wait_for(std::chrono::duration<double>(timeout_s)) != std::future_status::ready) {
    *why = "something listens at " + uri + " but gives no XML-RPC answer within " + std::to_string(timeout_s) + " s";
    // The probe thread ends when its connection does; std::async's future would block here.
    std::thread([a = std::move(answer)]() mutable { a.wait(); }).detach();
    return false;
  }
  if (!answer.get()) {
    *why = "the server at " + uri + " is not a ROS master (getPid failed)";
    return false;
  }
  return true;
}

void EnsureNode(const std::string& uri, const std::string& node_name) {
  static std::mutex node_mutex;
  std::lock_guard lock(node_mutex);
  std::string why;
  if (!MasterReachable(uri, 2.0, &why)) throw std::runtime_error("no ROS master at " + uri + ": " + why);
  if (ros::isInitialized()) {
    if (ros::master::getURI() != uri) {
      throw std::runtime_error("this process's ROS node already talks to the master at " + ros::master::getURI() +
                               "; roscpp cannot also connect to " + uri);
    }
    return;
  }
  ros::M_string remappings{{"__master", uri}};
  std::string host;
  std::uint32_t port = 0;
  // On a machine whose hostname does not resolve, subscribers could not reach us: with a local
  // master, advertise the loopback address unless the user chose one.
  if (ros::network::splitURI(uri, host, port) && (host == "localhost" || host.rfind("127.", 0) == 0) &&
      !std::getenv("ROS_IP") && !std::getenv("ROS_HOSTNAME")) {
    remappings["__ip"] = "127.0.0.1";
  }
  ros::init(remappings, node_name, ros::init_options::NoSigintHandler | ros::init_options::AnonymousName);
  ros::start();
}


}  // namespace combmap::ros1

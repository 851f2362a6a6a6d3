#pragma once
// What kitt-console's process tests share: an HTTP GET (CivetWeb's client), the console as a
// child process on the private namespace's udpm bus, LWR_STATUS messages to feed it, and
// deadline-based waiting (the bus is handled while waiting; no sleeps).

#include <civetweb.h>
#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <functional>
#include <string>
#include <vector>

#include "kitt/harness/child.hpp"
#include "kitt/harness/netns.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::test {

struct HttpReply {
  int status = -1;   ///< HTTP status, -1 when the connection failed
  std::string body;  ///< the body, or CivetWeb's error text
};

/// GET http://127.0.0.1:PORT/PATH (HTTP/1.0, the whole body).
inline HttpReply httpGet(int port, const std::string& path) {
  mg_init_library(0);
  char error[256] = {0};
  mg_connection* conn = mg_download("127.0.0.1", port, 0, error, sizeof(error),
                                    "GET %s HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n", path.c_str());
  HttpReply reply;
  if (conn == nullptr) {
    reply.body = error;
    return reply;
  }
  const mg_response_info* info = mg_get_response_info(conn);
  reply.status = info != nullptr ? info->status_code : -1;
  char buf[4096];
  int n = 0;
  while ((n = mg_read(conn, buf, sizeof(buf))) > 0) reply.body.append(buf, static_cast<size_t>(n));
  mg_close_connection(conn);
  return reply;
}

/// GET /api/state as JSON (null when the console does not answer or the body is no JSON).
inline nlohmann::json apiState(int port) {
  const HttpReply r = httpGet(port, "/api/state");
  if (r.status != 200) return nullptr;
  return nlohmann::json::parse(r.body, nullptr, false);
}

/// A valid 7-joint LWR_STATUS at @p utime with joint positions @p q (rad).
inline kitt::lwr_status_t lwrStatus(int64_t utime, const std::vector<double>& q) {
  kitt::lwr_status_t m;
  m.utime = utime;
  m.num_joints = static_cast<int32_t>(q.size());
  m.joint_position_measured = q;
  for (auto* v : {&m.joint_velocity_estimated, &m.joint_position_commanded,
                  &m.joint_position_ipo, &m.joint_torque_measured, &m.joint_torque_commanded,
                  &m.joint_torque_external}) {
    v->assign(q.size(), 0.0);
  }
  return m;
}

/// Calls @p step (publish, poll) until it returns true or @p timeout_s passes; between steps the
/// bus is handled for up to 20 ms (that is the wait). True when @p step succeeded.
inline bool pollUntil(lcm::LCM& lcm, double timeout_s, const std::function<bool()>& step) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    if (step()) return true;
    lcm.handleTimeout(20);
  }
  return step();
}

/// kitt-console in this process's (private) network namespace on @p url, port @p port.
class ConsoleProcess {
 public:
  ConsoleProcess(const std::string& url, int port, const std::string& log_name)
      : port_(port) {
    child_.start("kitt-console",
                 {binDir() + "/kitt-console", "--lcm-url", url, "--port", std::to_string(port)},
                 std::string(::testing::TempDir()) + "/" + log_name);
  }
  /// Waits until GET /api/state answers (deadline @p timeout_s).
  bool waitReady(lcm::LCM& lcm, double timeout_s) {
    return pollUntil(lcm, timeout_s, [&] { return !apiState(port_).is_null(); });
  }
  int port() const { return port_; }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_) + "/"; }
  kitt::harness::Child& child() { return child_; }

 private:
  int port_;
  kitt::harness::Child child_;
};

}  // namespace kitt::test

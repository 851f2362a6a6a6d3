#pragma once
/// @file
/// A small IPv4 UDP socket for both sides of FRI: bind, poll with a timeout, receive with the
/// source address and the true datagram length, send to an address. Non-blocking.
///
/// RT-safe: receive/send/wait yes (system calls only, no allocation); construction no.

#include <netinet/in.h>

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

namespace kitt::fri {

/// An IPv4 address and port.
struct Endpoint {
  sockaddr_in addr{};

  /// Parse "HOST:PORT" (HOST a dotted IPv4 address or "localhost").
  /// @throws core::ConfigError naming the text and what is wrong.
  static Endpoint parse(const std::string& host_port);
  static Endpoint make(const std::string& host, uint16_t port);
  uint16_t port() const;
  std::string toString() const;
};

class UdpSocket {
 public:
  /// Bind to @p address (dotted IPv4, "0.0.0.0" for any) and @p port (0: ephemeral).
  /// @throws core::ConfigError naming the address, port and the system error.
  UdpSocket(const std::string& address, uint16_t port);
  ~UdpSocket();
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;

  int fd() const { return fd_; }
  /// The bound port (useful after binding port 0).
  uint16_t localPort() const;

  /// Wait until a datagram is readable or @p timeout_ms passed (0: poll). True if readable.
  bool wait(int timeout_ms) const;
  /// Same with a timeout in microseconds (ppoll).
  bool waitMicros(int64_t timeout_us) const;

  /// Read one datagram if any: returns its true length (which may exceed buffer.size(); then
  /// only buffer.size() bytes were stored), or -1 when none is waiting.
  long receive(std::span<uint8_t> buffer, Endpoint& from) const;

  /// Send one datagram; false on failure (counted by the caller).
  bool send(std::span<const uint8_t> data, const Endpoint& to) const;

 private:
  int fd_ = -1;
};

}  // namespace kitt::fri

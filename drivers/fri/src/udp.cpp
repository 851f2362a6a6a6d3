#include "kitt/fri/udp.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <poll.h>
#include <time.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "kitt/core/check.hpp"

namespace kitt::fri {

namespace {

[[noreturn]] void fail(const std::string& what) { throw core::ConfigError("kitt-fri: " + what); }

}  // namespace

Endpoint Endpoint::make(const std::string& host, uint16_t port) {
  Endpoint e;
  e.addr.sin_family = AF_INET;
  e.addr.sin_port = htons(port);
  const std::string h = host == "localhost" ? "127.0.0.1" : host;
  if (inet_pton(AF_INET, h.c_str(), &e.addr.sin_addr) != 1) {
    fail("address '" + host + "' is not a dotted IPv4 address (e.g. 127.0.0.1)");
  }
  return e;
}

Endpoint Endpoint::parse(const std::string& host_port) {
  const auto colon = host_port.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == host_port.size()) {
    fail("endpoint '" + host_port + "' is not HOST:PORT");
  }
  const std::string port_text = host_port.substr(colon + 1);
  char* end = nullptr;
  const long port = std::strtol(port_text.c_str(), &end, 10);
  if (end == port_text.c_str() || *end != '\0' || port < 1 || port > 65535) {
    fail("port '" + port_text + "' of '" + host_port + "' is not in 1..65535");
  }
  return make(host_port.substr(0, colon), static_cast<uint16_t>(port));
}

uint16_t Endpoint::port() const { return ntohs(addr.sin_port); }

std::string Endpoint::toString() const {
  char text[INET_ADDRSTRLEN] = {};
  inet_ntop(AF_INET, &addr.sin_addr, text, sizeof(text));
  return std::string(text) + ":" + std::to_string(port());
}

UdpSocket::UdpSocket(const std::string& address, uint16_t port) {
  const Endpoint local = Endpoint::make(address, port);
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) fail(std::string("socket(): ") + std::strerror(errno));
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&local.addr), sizeof(local.addr)) != 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    fail("cannot bind UDP " + address + ":" + std::to_string(port) + ": " + std::strerror(err));
  }
}

UdpSocket::~UdpSocket() {
  if (fd_ >= 0) ::close(fd_);
}

uint16_t UdpSocket::localPort() const {
  sockaddr_in a{};
  socklen_t len = sizeof(a);
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
  return ntohs(a.sin_port);
}

bool UdpSocket::wait(int timeout_ms) const {
  pollfd p{fd_, POLLIN, 0};
  return ::poll(&p, 1, timeout_ms) > 0 && (p.revents & POLLIN) != 0;
}

bool UdpSocket::waitMicros(int64_t timeout_us) const {
  pollfd p{fd_, POLLIN, 0};
  const int64_t us = timeout_us < 0 ? 0 : timeout_us;
  timespec ts{static_cast<time_t>(us / 1'000'000), static_cast<long>((us % 1'000'000) * 1000)};
  return ::ppoll(&p, 1, &ts, nullptr) > 0 && (p.revents & POLLIN) != 0;
}

long UdpSocket::receive(std::span<uint8_t> buffer, Endpoint& from) const {
  socklen_t len = sizeof(from.addr);
  // MSG_TRUNC makes recvfrom return the real length of an oversized datagram.
  const ssize_t n = ::recvfrom(fd_, buffer.data(), buffer.size(), MSG_TRUNC,
                               reinterpret_cast<sockaddr*>(&from.addr), &len);
  return n < 0 ? -1 : static_cast<long>(n);
}

bool UdpSocket::send(std::span<const uint8_t> data, const Endpoint& to) const {
  const ssize_t n = ::sendto(fd_, data.data(), data.size(), 0,
                             reinterpret_cast<const sockaddr*>(&to.addr), sizeof(to.addr));
  return n == static_cast<ssize_t>(data.size());
}

}  // namespace kitt::fri

#include "kitt/harness/bus_relay.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <lcm/lcm-cpp.hpp>

#include <cerrno>
#include <cstring>
#include <list>
#include <map>
#include <regex>
#include <stdexcept>
#include <utility>
#include <vector>

#include "kitt/codec/codec.hpp"
#include "kitt/core/channels.hpp"

namespace kitt::harness {

namespace {

// lcm_tcpq.c: the greeting words, the protocol version and the message types.
constexpr uint32_t kMagicServer = 0x287617fa;
constexpr uint32_t kMagicClient = 0x287617fb;
constexpr uint32_t kProtocolVersion = 0x0100;
constexpr uint32_t kPublish = 1;
constexpr uint32_t kSubscribe = 2;
constexpr uint32_t kUnsubscribe = 3;
// Larger channel names or payloads end the connection (LCM's own limit for a message is lower).
constexpr uint32_t kMaxChannel = 1024;
constexpr uint32_t kMaxPayload = 64u << 20;

[[noreturn]] void fail(const std::string& what) {
  throw std::runtime_error("bus relay: " + what + ": " + std::strerror(errno));
}

void putU32(std::string& s, uint32_t v) {
  const uint32_t n = htonl(v);
  s.append(reinterpret_cast<const char*>(&n), 4);
}

uint32_t getU32(const std::string& s, size_t at) {
  uint32_t n = 0;
  std::memcpy(&n, s.data() + at, 4);
  return ntohl(n);
}

struct Client {
  int fd = -1;
  bool greeted = false;
  bool closed = false;
  std::string in;
  std::string out;
  size_t out_pos = 0;
  // LCM subscribes with a regular expression matched against the whole channel name.
  std::vector<std::pair<std::string, std::regex>> subscriptions;
  // The answer of wants() per channel name, until the subscriptions change (a regex match per
  // message and client was most of the relay's user time).
  std::map<std::string, bool, std::less<>> wanted;

  bool wants(const std::string& channel) {
    const auto it = wanted.find(channel);
    if (it != wanted.end()) return it->second;
    bool yes = false;
    for (const auto& [text, re] : subscriptions) {
      if (std::regex_match(channel, re)) {
        yes = true;
        break;
      }
    }
    wanted.emplace(channel, yes);
    return yes;
  }
  size_t pending() const { return out.size() - out_pos; }
};

}  // namespace

BusRelay::BusRelay() {
  listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0) fail("socket");
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) fail("bind");
  if (::listen(listen_fd_, 64) != 0) fail("listen");
  socklen_t len = sizeof addr;
  if (::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len) != 0) fail("getsockname");
  port_ = ntohs(addr.sin_port);
  url_ = "tcpq://127.0.0.1:" + std::to_string(port_);
  if (::pipe2(wake_, O_CLOEXEC | O_NONBLOCK) != 0) fail("pipe2");
  thread_ = std::thread(&BusRelay::run, this);
}

BusRelay::~BusRelay() {
  stop_ = true;
  const char b = 1;
  [[maybe_unused]] const ssize_t n = ::write(wake_[1], &b, 1);
  if (thread_.joinable()) thread_.join();
  for (int fd : {listen_fd_, wake_[0], wake_[1]}) {
    if (fd >= 0) ::close(fd);
  }
  stopRecording();
}

void BusRelay::startRecording(const std::string& path) {
  stopRecording();
  auto log = std::make_unique<lcm::LogFile>(path, "w");
  if (!log->good()) {
    throw std::runtime_error("bus relay: cannot write the log " + path + ": " +
                             std::strerror(errno));
  }
  std::lock_guard<std::mutex> lock(mutex_);
  log_ = std::move(log);
  recorded_ = {};
  robot_utime_ = 0;
}

RecordingCounters BusRelay::stopRecording() {
  std::lock_guard<std::mutex> lock(mutex_);
  const RecordingCounters c = recorded_;
  if (log_ != nullptr) {
    std::fflush(log_->getFilePtr());
    log_.reset();
  }
  return c;
}

int64_t BusRelay::published(const std::string& channel) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = published_.find(channel);
  return it == published_.end() ? 0 : it->second;
}

void BusRelay::run() {
  std::list<Client> clients;
  std::vector<pollfd> fds;
  std::vector<Client*> polled;
  auto relay = [&](const std::string& channel, const char* data, uint32_t size) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++published_[channel];
      if (log_ != nullptr) {
        if (channel == channels::kLwrStatus) {
          int64_t t = 0;
          if (codec::statusUtime(data, size, t)) {
            robot_utime_ = t;
          }
        }
        lcm::LogEvent ev;
        ev.eventnum = recorded_.events;
        ev.timestamp = robot_utime_;
        ev.channel = channel;
        ev.datalen = static_cast<int32_t>(size);
        ev.data = const_cast<char*>(data);
        if (log_->writeEvent(&ev) != 0) {
          ++recorded_.write_errors;
        } else {
          ++recorded_.events;
          recorded_.bytes += size;
        }
      }
    }
    for (Client& c : clients) {
      if (c.closed || !c.wants(channel)) continue;
      putU32(c.out, kPublish);
      putU32(c.out, static_cast<uint32_t>(channel.size()));
      c.out += channel;
      putU32(c.out, size);
      c.out.append(data, size);
    }
  };
  // Parses every complete frame of c.in; false when the client breaks the protocol.
  auto parse = [&](Client& c) {
    size_t at = 0;
    while (true) {
      const size_t left = c.in.size() - at;
      if (!c.greeted) {
        if (left < 8) break;
        if (getU32(c.in, at) != kMagicClient) return false;
        at += 8;  // magic, version
        c.greeted = true;
        putU32(c.out, kMagicServer);
        putU32(c.out, kProtocolVersion);
        continue;
      }
      if (left < 8) break;
      const uint32_t type = getU32(c.in, at);
      const uint32_t channel_len = getU32(c.in, at + 4);
      if (channel_len > kMaxChannel) return false;
      if (left < 8 + channel_len) break;
      const std::string channel = c.in.substr(at + 8, channel_len);
      if (type == kSubscribe || type == kUnsubscribe) {
        c.wanted.clear();
        if (type == kSubscribe) {
          c.subscriptions.emplace_back(channel, std::regex(channel));
        } else {
          for (auto it = c.subscriptions.begin(); it != c.subscriptions.end(); ++it) {
            if (it->first == channel) {
              c.subscriptions.erase(it);
              break;
            }
          }
        }
        at += 8 + channel_len;
        continue;
      }
      if (type != kPublish) return false;
      if (left < 12 + channel_len) break;
      const uint32_t size = getU32(c.in, at + 8 + channel_len);
      if (size > kMaxPayload) return false;
      if (left < 12 + channel_len + size) break;
      relay(channel, c.in.data() + at + 12 + channel_len, size);
      at += 12 + channel_len + size;
    }
    c.in.erase(0, at);
    return true;
  };

  char buf[65536];
  while (!stop_) {
    fds.clear();
    polled.clear();
    fds.push_back({listen_fd_, POLLIN, 0});
    fds.push_back({wake_[0], POLLIN, 0});
    int64_t backlog = 0;
    for (Client& c : clients) {
      backlog += static_cast<int64_t>(c.pending());
      fds.push_back({c.fd, static_cast<short>(POLLIN | (c.pending() > 0 ? POLLOUT : 0)), 0});
      polled.push_back(&c);
    }
    backlog_ = backlog;
    clients_ = static_cast<int>(clients.size());
    if (::poll(fds.data(), fds.size(), -1) < 0) {
      if (errno == EINTR) continue;
      return;
    }
    if ((fds[0].revents & POLLIN) != 0) {
      const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd >= 0) {
        const int one = 1;
        ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
        clients.emplace_back();
        clients.back().fd = fd;
      }
    }
    for (size_t i = 0; i < polled.size(); ++i) {
      Client& c = *polled[i];
      const short ev = fds[i + 2].revents;
      if ((ev & (POLLIN | POLLHUP | POLLERR)) != 0) {
        while (true) {
          const ssize_t n = ::recv(c.fd, buf, sizeof buf, 0);
          if (n > 0) {
            c.in.append(buf, static_cast<size_t>(n));
            // A short read took all there was: the next poll() says when there is more (else
            // every wake-up costs one more recv() that only answers EAGAIN).
            if (static_cast<size_t>(n) < sizeof buf) break;
            continue;
          }
          if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) c.closed = true;
          break;
        }
        if (!parse(c)) c.closed = true;
        // lcm_tcpq.c writes a message in five send() calls; on a socket with Nagle's algorithm
        // on (lcm-spy, lcm-logger, any client but kitt's) each call after the first waits for
        // the ACK of the bytes before it. When a read ends inside a message, an ACK at once
        // (TCP_QUICKACK, which the kernel clears again, so after such a read) instead of the
        // delayed one (~40 ms) keeps a lockstep loop at its speed. kitt's processes send each
        // message as one segment (bus::OneSegment), so their reads end on a message's end and
        // cost no setsockopt().
        if (!c.closed && !c.in.empty()) {
          const int one = 1;
          ::setsockopt(c.fd, IPPROTO_TCP, TCP_QUICKACK, &one, sizeof one);
        }
      }
    }
    // Write what each client can take now; the rest waits for POLLOUT.
    for (Client& c : clients) {
      while (!c.closed && c.pending() > 0) {
        const ssize_t n = ::send(c.fd, c.out.data() + c.out_pos, c.pending(), MSG_NOSIGNAL);
        if (n > 0) {
          c.out_pos += static_cast<size_t>(n);
          continue;
        }
        if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) break;
        c.closed = true;
      }
      if (c.pending() == 0 || c.out_pos > (1u << 20)) {
        c.out.erase(0, c.out_pos);
        c.out_pos = 0;
      }
    }
    for (auto it = clients.begin(); it != clients.end();) {
      if (it->closed) {
        ::close(it->fd);
        it = clients.erase(it);
      } else {
        ++it;
      }
    }
  }
  for (Client& c : clients) ::close(c.fd);
}

}  // namespace kitt::harness

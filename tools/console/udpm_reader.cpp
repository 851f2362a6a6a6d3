#include "udpm_reader.hpp"

#include <arpa/inet.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>

#include "kitt/core/check.hpp"

namespace kitt::console {

namespace {

constexpr uint32_t kMagicShort = 0x4c433032;  // "LC02"
constexpr uint32_t kMagicLong = 0x4c433033;   // "LC03"
constexpr size_t kShortHeader = 8;            // magic, sequence number
constexpr size_t kLongHeader = 20;            // + size, offset, fragment number, fragments
constexpr size_t kMaxChannel = 63;            // LCM_MAX_CHANNEL_NAME_LENGTH
constexpr size_t kDatagramBytes = 65536;
constexpr int kWantedReceiveBuffer = 8 << 20;

uint32_t getU32(const uint8_t* p) {
  return (static_cast<uint32_t>(p[0]) << 24) | (static_cast<uint32_t>(p[1]) << 16) |
         (static_cast<uint32_t>(p[2]) << 8) | static_cast<uint32_t>(p[3]);
}
uint16_t getU16(const uint8_t* p) {
  return static_cast<uint16_t>((p[0] << 8) | p[1]);
}

// The NUL-terminated channel at @p p (at most @p left bytes); false when it has no NUL within
// kMaxChannel + 1 bytes or is empty.
bool channelAt(const uint8_t* p, size_t left, std::string& out) {
  const size_t limit = std::min(left, kMaxChannel + 1);
  const void* nul = std::memchr(p, 0, limit);
  if (nul == nullptr) return false;
  const size_t n = static_cast<size_t>(static_cast<const uint8_t*>(nul) - p);
  if (n == 0) return false;
  out.assign(reinterpret_cast<const char*>(p), n);
  return true;
}

}  // namespace

bool parseUdpmUrl(const std::string& url_in, UdpmUrl& out) {
  std::string url = url_in;
  if (url.empty()) {
    const char* env = std::getenv("LCM_DEFAULT_URL");
    url = (env != nullptr && env[0] != '\0') ? env : "udpm://239.255.76.67:7667?ttl=0";
  }
  const std::string scheme = "udpm://";
  if (url.rfind(scheme, 0) != 0) return false;
  UdpmUrl u;
  const std::string rest = url.substr(scheme.size());
  const size_t q = rest.find('?');
  const std::string address = rest.substr(0, q);
  const size_t colon = address.find(':');
  if (!address.empty()) u.group = address.substr(0, colon);
  in_addr a{};
  if (::inet_pton(AF_INET, u.group.c_str(), &a) != 1 || !IN_MULTICAST(ntohl(a.s_addr))) {
    throw core::ConfigError("kitt-console: the bus URL '" + url + "' has group '" + u.group +
                            "': expected an IPv4 multicast address (224.0.0.0/4)");
  }
  if (colon != std::string::npos) {
    const std::string port = address.substr(colon + 1);
    char* end = nullptr;
    const long p = std::strtol(port.c_str(), &end, 10);
    if (port.empty() || *end != '\0' || p < 1 || p > 65535) {
      throw core::ConfigError("kitt-console: the bus URL '" + url + "' has port '" + port +
                              "': expected 1..65535");
    }
    u.port = static_cast<uint16_t>(p);
  }
  if (q != std::string::npos) {
    const std::string query = rest.substr(q + 1);
    size_t at = 0;
    while (at <= query.size()) {
      const size_t amp = std::min(query.find('&', at), query.size());
      const std::string kv = query.substr(at, amp - at);
      const size_t eq = kv.find('=');
      if (eq != std::string::npos && kv.substr(0, eq) == "recv_buf_size") {
        const std::string v = kv.substr(eq + 1);
        char* end = nullptr;
        const long n = std::strtol(v.c_str(), &end, 0);
        if (v.empty() || *end != '\0' || n < 0 || n > (1L << 30)) {
          throw core::ConfigError("kitt-console: the bus URL '" + url +
                                  "' has recv_buf_size '" + v + "': expected 0..2^30 bytes");
        }
        u.recv_buf_size = static_cast<int>(n);
      }
      at = amp + 1;
    }
  }
  out = u;
  return true;
}

void UdpmAssembler::feed(uint64_t sender, const uint8_t* d, size_t size, const Sink& sink) {
  ++feeds_;
  ++counters_.datagrams;
  if (size < kShortHeader) {
    ++counters_.malformed;
    return;
  }
  const uint32_t magic = getU32(d);
  if (magic == kMagicShort) {
    if (!channelAt(d + kShortHeader, size - kShortHeader, channel_)) {
      ++counters_.malformed;
      return;
    }
    const size_t at = kShortHeader + channel_.size() + 1;
    ++counters_.messages;
    sink(channel_, d + at, size - at);
    return;
  }
  if (magic == kMagicLong) {
    feedFragment(sender, d, size, sink);
    return;
  }
  ++counters_.malformed;
}

void UdpmAssembler::feedFragment(uint64_t sender, const uint8_t* d, size_t size,
                                 const Sink& sink) {
  if (size < kLongHeader) {
    ++counters_.malformed;
    return;
  }
  const uint32_t seqno = getU32(d + 4);
  const uint32_t msg_size = getU32(d + 8);
  const uint32_t offset = getU32(d + 12);
  const uint16_t number = getU16(d + 16);
  const uint16_t count = getU16(d + 18);
  if (msg_size == 0 || msg_size > kMaxMessageBytes || count == 0 || number >= count) {
    ++counters_.malformed;
    return;
  }
  auto it = partial_.find(sender);
  if (it != partial_.end() && (it->second.seqno != seqno || it->second.data.size() != msg_size)) {
    // The sender went on to another message: the one in progress will not complete.
    ++counters_.incomplete;
    partial_.erase(it);
    it = partial_.end();
  }
  const uint8_t* payload = d + kLongHeader;
  size_t length = size - kLongHeader;
  if (it == partial_.end()) {
    // Only fragment 0 names the channel; a message whose fragment 0 was lost cannot start.
    if (number != 0) {
      ++counters_.incomplete;
      return;
    }
    std::string channel;
    if (!channelAt(payload, length, channel)) {
      ++counters_.malformed;
      return;
    }
    if (partial_.size() >= kMaxSenders) {
      auto oldest = std::min_element(partial_.begin(), partial_.end(), [](const auto& a,
                                                                          const auto& b) {
        return a.second.age < b.second.age;
      });
      ++counters_.incomplete;
      partial_.erase(oldest);
    }
    Partial p;
    p.seqno = seqno;
    p.channel = std::move(channel);
    p.data.assign(msg_size, 0);
    p.got.assign(count, false);
    p.missing = count;
    p.age = feeds_;
    it = partial_.emplace(sender, std::move(p)).first;
  }
  Partial& p = it->second;
  if (number == 0) {
    payload += p.channel.size() + 1;
    length -= p.channel.size() + 1;
  }
  if (count != p.got.size() || offset > msg_size || length > msg_size - offset) {
    ++counters_.malformed;
    ++counters_.incomplete;
    partial_.erase(it);
    return;
  }
  if (p.got[number]) return;  // a duplicate
  p.got[number] = true;
  std::memcpy(p.data.data() + offset, payload, length);
  if (--p.missing > 0) return;
  ++counters_.messages;
  const Partial done = std::move(p);
  partial_.erase(it);
  sink(done.channel, done.data.data(), done.data.size());
}

UdpmReceiver::UdpmReceiver(const UdpmUrl& url) {
  const std::string where = url.group + ":" + std::to_string(url.port);
  auto fail = [&](const std::string& what) {
    const std::string reason = std::strerror(errno);
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    throw core::ConfigError("kitt-console: cannot read the bus udpm://" + where + ": " + what +
                            ": " + reason);
  };
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd_ < 0) fail("socket()");
  const int one = 1;
  if (::setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) != 0) fail("SO_REUSEADDR");
  if (::setsockopt(fd_, SOL_SOCKET, SO_REUSEPORT, &one, sizeof one) != 0) fail("SO_REUSEPORT");
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_ANY);
  addr.sin_port = htons(url.port);
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) fail("bind()");
  ip_mreq mreq{};
  ::inet_pton(AF_INET, url.group.c_str(), &mreq.imr_multiaddr);
  mreq.imr_interface.s_addr = htonl(INADDR_ANY);
  if (::setsockopt(fd_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &mreq, sizeof mreq) != 0) {
    fail("joining the group (IP_ADD_MEMBERSHIP; is there a multicast route?)");
  }
  const int wanted = std::max(kWantedReceiveBuffer, url.recv_buf_size);
  if (::setsockopt(fd_, SOL_SOCKET, SO_RCVBUFFORCE, &wanted, sizeof wanted) != 0) {
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &wanted, sizeof wanted);
  }
  socklen_t len = sizeof rcvbuf_;
  ::getsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf_, &len);
  ::setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one);
  buffers_.resize(static_cast<size_t>(kBatch) * kDatagramBytes);
  controls_.resize(static_cast<size_t>(kBatch) * CMSG_SPACE(sizeof(uint32_t)));
}

UdpmReceiver::~UdpmReceiver() {
  if (fd_ >= 0) ::close(fd_);
}

bool UdpmReceiver::wait(int timeout_ms) const {
  pollfd p{fd_, POLLIN, 0};
  return ::poll(&p, 1, timeout_ms) > 0 && (p.revents & POLLIN) != 0;
}

int UdpmReceiver::drain(UdpmAssembler& assembler, const UdpmAssembler::Sink& sink) {
  mmsghdr msgs[kBatch];
  iovec iov[kBatch];
  sockaddr_in from[kBatch];
  const size_t control_bytes = CMSG_SPACE(sizeof(uint32_t));
  int total = 0;
  while (true) {
    for (int i = 0; i < kBatch; ++i) {
      const size_t k = static_cast<size_t>(i);
      iov[i].iov_base = buffers_.data() + k * kDatagramBytes;
      iov[i].iov_len = kDatagramBytes;
      msgs[i] = {};
      msgs[i].msg_hdr.msg_iov = &iov[i];
      msgs[i].msg_hdr.msg_iovlen = 1;
      msgs[i].msg_hdr.msg_name = &from[i];
      msgs[i].msg_hdr.msg_namelen = sizeof from[i];
      msgs[i].msg_hdr.msg_control = controls_.data() + k * control_bytes;
      msgs[i].msg_hdr.msg_controllen = control_bytes;
    }
    const int n = ::recvmmsg(fd_, msgs, kBatch, MSG_DONTWAIT, nullptr);
    if (n <= 0) break;
    for (int i = 0; i < n; ++i) {
      const msghdr& h = msgs[i].msg_hdr;
      for (cmsghdr* c = CMSG_FIRSTHDR(&h); c != nullptr; c = CMSG_NXTHDR(const_cast<msghdr*>(&h), c)) {
        if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
          uint32_t dropped = 0;
          std::memcpy(&dropped, CMSG_DATA(c), sizeof dropped);
          assembler.setKernelDropped(static_cast<int64_t>(dropped));
        }
      }
      if ((h.msg_flags & MSG_TRUNC) != 0) {
        // Larger than a UDP datagram can be: not LCM's.
        assembler.feed(0, nullptr, 0, sink);
        continue;
      }
      const uint64_t sender = (static_cast<uint64_t>(ntohl(from[i].sin_addr.s_addr)) << 16) |
                              ntohs(from[i].sin_port);
      assembler.feed(sender, static_cast<const uint8_t*>(iov[i].iov_base), msgs[i].msg_len,
                     sink);
    }
    total += n;
    if (n < kBatch) break;
  }
  return total;
}

}  // namespace kitt::console

#pragma once
/// @file
/// The LCM udpm:// bus read in batches, for kitt-console.
///
/// Why: LCM 1.3.1's udpm provider wakes its receive thread for every datagram of the multicast
/// group (whatever the process subscribes to: it drops a message only after reading it) and
/// then wakes the handling thread through a pipe. kitt's bus carries three 1 kHz channels, so a
/// monitor on LCM pays ~3000 wake-ups a second: 3–5 % of a core for that alone
/// (bench/README.md, bench_console), more than the console's whole budget. The console shows
/// the latest state at 60 Hz, so it reads the group itself: a few times per frame it takes
/// everything the socket holds with one recvmmsg() per 64 datagrams and hands each complete
/// message to its inbox. It still publishes (operator commands) through LCM, and on any other
/// provider (tcpq://, memq://, file://) it subscribes through LCM as before.
///
/// The wire format is LCM 1.3.1's (lcm/udpm_util.h, lcm/lcm_udpm.c), all integers big-endian:
/// - a short message, one datagram: magic "LC02" (0x4c433032), u32 sequence number, the
///   channel (at most 63 bytes, NUL-terminated), the payload;
/// - a fragmented message: datagrams of magic "LC03" (0x4c433033), u32 sequence number, u32
///   message size, u32 fragment offset (into the payload), u16 fragment number, u16 fragments
///   in the message; fragment 0 carries the NUL-terminated channel before its payload bytes.
///   A message is complete when every fragment of one sender's sequence number has arrived; a
///   datagram of another sequence number from that sender ends the one in progress (counted as
///   incomplete, as LCM drops it).
/// Anything else (unknown magic, a channel without its NUL or longer than 63 bytes, a fragment
/// outside its message, more than kMaxMessageBytes) is counted as malformed and dropped.
///
/// Not real-time: a monitor's input, off the control path.

#include <netinet/in.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace kitt::console {

/// A udpm:// bus address.
struct UdpmUrl {
  std::string group = "239.255.76.67";  ///< IPv4 multicast group
  uint16_t port = 7667;                 ///< UDP port
  int recv_buf_size = 0;                ///< the URL's recv_buf_size (bytes; 0 = not given)
};

/// Parses @p url; "" means $LCM_DEFAULT_URL, or LCM's default udpm://239.255.76.67:7667?ttl=0
/// when that is unset, as LCM does.
/// @return false when the provider is not udpm (the caller then uses LCM's own subscription).
/// @throws core::ConfigError naming the URL when a udpm URL's group, port or recv_buf_size does
///         not parse (LCM would not open it either).
bool parseUdpmUrl(const std::string& url, UdpmUrl& out);

/// Counters since start (monotonic).
struct UdpmCounters {
  int64_t datagrams = 0;           ///< datagrams read
  int64_t messages = 0;            ///< complete messages handed on
  int64_t malformed = 0;           ///< datagrams dropped as malformed (see the file comment)
  int64_t incomplete = 0;          ///< fragmented messages dropped with fragments missing
  int64_t kernel_dropped = 0;      ///< datagrams the kernel dropped (socket buffer full)
};

/// Reassembles LCM datagrams into messages. Pure: no sockets, no clock.
class UdpmAssembler {
 public:
  /// Called once per complete message, with its channel and payload (valid during the call).
  using Sink = std::function<void(const std::string& channel, const uint8_t* data, size_t size)>;
  /// Largest message reassembled (bytes): LCM's own fragment store holds 16 MB in all.
  static constexpr uint32_t kMaxMessageBytes = 1u << 24;
  /// Senders with a fragmented message in progress at most; a new one past this ends the
  /// oldest (counted as incomplete).
  static constexpr size_t kMaxSenders = 64;

  /// One datagram of @p size bytes from @p sender (any key unique per sending socket, e.g. the
  /// IPv4 address and port).
  void feed(uint64_t sender, const uint8_t* datagram, size_t size, const Sink& sink);

  /// Whether a fragmented message is in progress (more of it is on its way).
  bool pending() const { return !partial_.empty(); }
  const UdpmCounters& counters() const { return counters_; }
  /// The kernel's count of dropped datagrams (SO_RXQ_OVFL), cumulative.
  void setKernelDropped(int64_t n) { counters_.kernel_dropped = n; }

 private:
  struct Partial {
    uint32_t seqno = 0;
    std::string channel;
    std::vector<uint8_t> data;
    std::vector<bool> got;
    uint32_t missing = 0;
    uint64_t age = 0;  // feed count at its start, to end the oldest first
  };
  void feedFragment(uint64_t sender, const uint8_t* d, size_t size, const Sink& sink);

  std::map<uint64_t, Partial> partial_;
  UdpmCounters counters_;
  uint64_t feeds_ = 0;
  std::string channel_;  // a short message's channel (kept to reuse its storage)
};

/// The group's socket: bound to the port on every interface and joined to the group, as LCM
/// binds its own (SO_REUSEADDR + SO_REUSEPORT, so kitt's other processes on this host share
/// the port), with a receive buffer of at least 8 MB where the process may force it
/// (SO_RCVBUFFORCE, root) else what net.core.rmem_max allows, and SO_RXQ_OVFL for the kernel's
/// drop count.
class UdpmReceiver {
 public:
  /// @throws core::ConfigError naming the group and port when the socket cannot be set up.
  explicit UdpmReceiver(const UdpmUrl& url);
  ~UdpmReceiver();
  UdpmReceiver(const UdpmReceiver&) = delete;
  UdpmReceiver& operator=(const UdpmReceiver&) = delete;

  /// Waits up to @p timeout_ms for a datagram. @return true when one is queued.
  bool wait(int timeout_ms) const;
  /// Reads every datagram queued now into @p assembler. @return the datagrams read.
  int drain(UdpmAssembler& assembler, const UdpmAssembler::Sink& sink);
  /// The socket's receive buffer (bytes, as the kernel reports it).
  int receiveBufferBytes() const { return rcvbuf_; }

 private:
  static constexpr int kBatch = 64;
  int fd_ = -1;
  int rcvbuf_ = 0;
  std::vector<uint8_t> buffers_;   // kBatch datagrams of 64 KiB
  std::vector<uint8_t> controls_;  // kBatch control buffers (SO_RXQ_OVFL)
};

}  // namespace kitt::console

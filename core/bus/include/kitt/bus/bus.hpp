#pragma once
/// @file
/// Opening the LCM bus the same way in every kitt process.
///
/// LCM 1.3.1's tcpq client (lcm_tcpq.c) writes each message in five send() calls (type, channel
/// length, channel, payload length, payload) on a TCP socket left with Nagle's algorithm on: the
/// first four bytes leave at once, the rest waits in the kernel for the hub's ACK of them. A hub
/// that delays its ACKs (Linux's default, up to 40 ms) then holds every message that long. kitt's
/// relay acknowledges at once (TCP_QUICKACK), so there the difference is small (batch session:
/// 696k -> 684k context switches, wall time within the noise of a loaded machine); with
/// TCP_NODELAY a kitt process does not depend on how the hub acknowledges. udpm://, memq:// and
/// file:// are left as LCM opens them.
///
/// RT-safe: no (setup only).

#include <memory>
#include <string>

#include <lcm/lcm-cpp.hpp>

namespace kitt::bus {

/// Opens the bus at @p url (an LCM 1.3.1 URL; empty = LCM's default, udpm). For tcpq:// URLs
/// the connection to the hub gets TCP_NODELAY (see the file comment). If LCM reconnects after
/// losing the hub it opens a new socket without it: slower, still correct.
/// @throws core::ConfigError "<who>: cannot open the LCM bus '<url>'" when LCM cannot open it.
std::unique_ptr<lcm::LCM> open(const std::string& url, const std::string& who);

/// TCP_NODELAY on @p lcm's socket when @p url is a tcpq:// URL and the socket is connected.
/// @return true when set; false for other providers or an unconnected tcpq client.
bool setNoDelay(lcm::LCM& lcm, const std::string& url);

}  // namespace kitt::bus

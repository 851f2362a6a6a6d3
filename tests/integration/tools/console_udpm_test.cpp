// kitt-console's batched udpm reader (tools/console/udpm_reader.hpp): the datagram assembler on
// hand-made datagrams (LCM 1.3.1's wire format), and the socket against real LCM publishers in a
// private network namespace (root): every message LCM sends, short and fragmented, arrives
// byte for byte, in order, including while the reader rests between batches.
#include <gtest/gtest.h>
#include <unistd.h>

#include <lcm/lcm-cpp.hpp>

#include <chrono>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "kitt/core/check.hpp"
#include "kitt/harness/netns.hpp"
#include "udpm_reader.hpp"

namespace {

using kitt::console::UdpmAssembler;
using kitt::console::UdpmReceiver;
using kitt::console::UdpmUrl;

struct Got {
  std::string channel;
  std::vector<uint8_t> data;
};

void putU32(std::vector<uint8_t>& v, uint32_t x) {
  for (int s = 24; s >= 0; s -= 8) v.push_back(static_cast<uint8_t>(x >> s));
}
void putU16(std::vector<uint8_t>& v, uint16_t x) {
  v.push_back(static_cast<uint8_t>(x >> 8));
  v.push_back(static_cast<uint8_t>(x));
}

std::vector<uint8_t> shortDatagram(uint32_t seq, const std::string& channel,
                                   const std::vector<uint8_t>& payload) {
  std::vector<uint8_t> d;
  putU32(d, 0x4c433032);
  putU32(d, seq);
  d.insert(d.end(), channel.begin(), channel.end());
  d.push_back(0);
  d.insert(d.end(), payload.begin(), payload.end());
  return d;
}

// Fragments of @p payload as LCM sends them: fragment 0 starts with the channel.
std::vector<std::vector<uint8_t>> fragments(uint32_t seq, const std::string& channel,
                                            const std::vector<uint8_t>& payload, size_t per) {
  const size_t first = per - channel.size() - 1;
  const size_t count = 1 + (payload.size() > first ? (payload.size() - first + per - 1) / per : 0);
  std::vector<std::vector<uint8_t>> out;
  size_t offset = 0;
  for (size_t k = 0; k < count; ++k) {
    std::vector<uint8_t> d;
    putU32(d, 0x4c433033);
    putU32(d, seq);
    putU32(d, static_cast<uint32_t>(payload.size()));
    putU32(d, static_cast<uint32_t>(offset));
    putU16(d, static_cast<uint16_t>(k));
    putU16(d, static_cast<uint16_t>(count));
    size_t n = per;
    if (k == 0) {
      d.insert(d.end(), channel.begin(), channel.end());
      d.push_back(0);
      n = first;
    }
    n = std::min(n, payload.size() - offset);
    d.insert(d.end(), payload.begin() + static_cast<long>(offset),
             payload.begin() + static_cast<long>(offset + n));
    offset += n;
    out.push_back(d);
  }
  return out;
}

std::vector<uint8_t> pattern(size_t n, uint8_t seed) {
  std::vector<uint8_t> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = static_cast<uint8_t>(seed + 31 * i + (i >> 8));
  return v;
}

class Assembler : public ::testing::Test {
 protected:
  void feed(uint64_t sender, const std::vector<uint8_t>& d) {
    a_.feed(sender, d.data(), d.size(), [this](const std::string& c, const uint8_t* p, size_t n) {
      got_.push_back({c, std::vector<uint8_t>(p, p + n)});
    });
  }
  UdpmAssembler a_;
  std::vector<Got> got_;
};

TEST_F(Assembler, ShortMessageIsHandedOnWithItsChannel) {
  const std::vector<uint8_t> payload = pattern(200, 3);
  feed(1, shortDatagram(7, "LWR_STATUS", payload));
  ASSERT_EQ(got_.size(), 1u);
  EXPECT_EQ(got_[0].channel, "LWR_STATUS");
  EXPECT_EQ(got_[0].data, payload);
  EXPECT_EQ(a_.counters().messages, 1);
  EXPECT_EQ(a_.counters().malformed, 0);
}

TEST_F(Assembler, FragmentsInAnyOrderGiveTheMessageOnce) {
  const std::vector<uint8_t> payload = pattern(10000, 9);
  auto f = fragments(42, "DEMONSTRATION", payload, 1400);
  ASSERT_GE(f.size(), 7u);
  std::swap(f[1], f[5]);
  feed(3, f[0]);
  feed(3, f[0]);  // a duplicate is ignored
  for (size_t k = 1; k + 1 < f.size(); ++k) feed(3, f[k]);
  EXPECT_TRUE(a_.pending());
  EXPECT_TRUE(got_.empty());
  feed(3, f.back());
  ASSERT_EQ(got_.size(), 1u);
  EXPECT_EQ(got_[0].channel, "DEMONSTRATION");
  EXPECT_EQ(got_[0].data, payload);
  EXPECT_FALSE(a_.pending());
  EXPECT_EQ(a_.counters().incomplete, 0);
}

TEST_F(Assembler, TwoSendersInterleavedAreKeptApart) {
  const std::vector<uint8_t> p1 = pattern(5000, 1), p2 = pattern(6000, 2);
  const auto f1 = fragments(1, "PRIMITIVE", p1, 1400), f2 = fragments(1, "DEMONSTRATION", p2, 1400);
  for (size_t k = 0; k < std::max(f1.size(), f2.size()); ++k) {
    if (k < f1.size()) feed(10, f1[k]);
    if (k < f2.size()) feed(11, f2[k]);
  }
  ASSERT_EQ(got_.size(), 2u);
  EXPECT_EQ(got_[0].data, p1);
  EXPECT_EQ(got_[1].data, p2);
}

TEST_F(Assembler, ALostFragmentIsCountedWhenTheSenderGoesOn) {
  const std::vector<uint8_t> payload = pattern(8000, 4);
  const auto f = fragments(5, "DEMONSTRATION", payload, 1400);
  for (size_t k = 0; k + 1 < f.size(); ++k) feed(2, f[k]);  // the last one never comes
  feed(2, shortDatagram(6, "LWR_STATUS", pattern(10, 0)));
  const auto g = fragments(7, "DEMONSTRATION", payload, 1400);
  for (const auto& d : g) feed(2, d);
  ASSERT_EQ(got_.size(), 2u);
  EXPECT_EQ(got_[0].channel, "LWR_STATUS");
  EXPECT_EQ(got_[1].data, payload);
  EXPECT_EQ(a_.counters().incomplete, 1);
  // A message whose fragment 0 was lost cannot start: counted, nothing handed on.
  feed(2, fragments(8, "DEMONSTRATION", payload, 1400)[2]);
  EXPECT_EQ(a_.counters().incomplete, 2);
  EXPECT_EQ(got_.size(), 2u);
}

TEST_F(Assembler, MalformedDatagramsAreCountedAndDropped) {
  feed(1, {0x4c, 0x43});                                      // shorter than a header
  feed(1, {0x12, 0x34, 0x56, 0x78, 0, 0, 0, 1, 'A', 0, 1});   // unknown magic
  std::vector<uint8_t> no_nul = shortDatagram(1, std::string(70, 'C'), {1, 2});
  feed(1, no_nul);                                            // channel longer than 63
  feed(1, shortDatagram(1, "", {1, 2}));                      // empty channel
  auto f = fragments(9, "X", pattern(3000, 0), 1400);
  f[1][18] = 0;                                               // fragment number >= count
  f[1][19] = 1;
  feed(4, f[0]);
  feed(4, f[1]);
  std::vector<uint8_t> big;
  putU32(big, 0x4c433033);
  putU32(big, 1);
  putU32(big, UdpmAssembler::kMaxMessageBytes + 1);  // larger than reassembled
  putU32(big, 0);
  putU16(big, 0);
  putU16(big, 2);
  big.push_back('X');
  big.push_back(0);
  feed(5, big);
  EXPECT_TRUE(got_.empty());
  EXPECT_EQ(a_.counters().malformed, 6);
  EXPECT_EQ(a_.counters().datagrams, 7);
}

TEST(UdpmUrl, ParsesLcmsForms) {
  UdpmUrl u;
  ASSERT_TRUE(kitt::console::parseUdpmUrl("udpm://239.255.76.68:7670?ttl=1&recv_buf_size=4096", u));
  EXPECT_EQ(u.group, "239.255.76.68");
  EXPECT_EQ(u.port, 7670);
  EXPECT_EQ(u.recv_buf_size, 4096);
  EXPECT_FALSE(kitt::console::parseUdpmUrl("tcpq://127.0.0.1:7700", u));
  EXPECT_FALSE(kitt::console::parseUdpmUrl("memq://", u));
  EXPECT_THROW(kitt::console::parseUdpmUrl("udpm://10.0.0.1:7667", u), kitt::core::ConfigError);
  EXPECT_THROW(kitt::console::parseUdpmUrl("udpm://239.255.76.67:0", u), kitt::core::ConfigError);
  EXPECT_THROW(kitt::console::parseUdpmUrl("udpm://239.255.76.67:7667?recv_buf_size=x", u),
               kitt::core::ConfigError);
  ::setenv("LCM_DEFAULT_URL", "udpm://239.255.76.69:7671", 1);
  ASSERT_TRUE(kitt::console::parseUdpmUrl("", u));
  EXPECT_EQ(u.group, "239.255.76.69");
  EXPECT_EQ(u.port, 7671);
  ::unsetenv("LCM_DEFAULT_URL");
  ASSERT_TRUE(kitt::console::parseUdpmUrl("", u));
  EXPECT_EQ(u.group, "239.255.76.67");
  EXPECT_EQ(u.port, 7667);
}

// Real LCM publishers on loopback multicast: short messages at 1 kHz-like bursts and
// fragmented ones (LCM splits above 64 KB), read in batches with rests in between as the
// console does.
TEST(UdpmReceiverOnLoopback, EveryMessageLcmSendsArrivesInOrder) {
  ASSERT_EQ(::geteuid(), 0) << "needs root for a private network namespace";
  std::string why;
  ASSERT_TRUE(kitt::harness::enterPrivateNetwork(&why)) << why;
  const std::string url = "udpm://239.255.76.67:7667?ttl=0";
  UdpmUrl u;
  ASSERT_TRUE(kitt::console::parseUdpmUrl(url, u));
  UdpmReceiver receiver(u);
  EXPECT_GE(receiver.receiveBufferBytes(), 8 << 20) << "root may force the buffer";
  lcm::LCM publisher(url);
  ASSERT_TRUE(publisher.good());

  std::vector<Got> sent;
  for (int i = 0; i < 300; ++i) {
    const bool large = i % 50 == 25;
    Got g{large ? "DEMONSTRATION" : (i % 3 == 0 ? "LWR_STATUS" : "TTC_STATUS"),
          pattern(large ? 700000 : 300 + static_cast<size_t>(i), static_cast<uint8_t>(i))};
    sent.push_back(g);
  }
  UdpmAssembler assembler;
  std::vector<Got> got;
  const UdpmAssembler::Sink sink = [&](const std::string& c, const uint8_t* p, size_t n) {
    got.push_back({c, std::vector<uint8_t>(p, p + n)});
  };
  for (size_t i = 0; i < sent.size(); ++i) {
    ASSERT_EQ(publisher.publish(sent[i].channel, sent[i].data.data(),
                                static_cast<unsigned>(sent[i].data.size())),
              0);
    // The console's rhythm: a batch every 8 ms, here every 20 messages.
    if (i % 20 == 19) receiver.drain(assembler, sink);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (got.size() < sent.size() && std::chrono::steady_clock::now() < deadline) {
    if (receiver.wait(100)) receiver.drain(assembler, sink);
  }
  ASSERT_EQ(got.size(), sent.size()) << "incomplete " << assembler.counters().incomplete
                                     << ", kernel dropped " << assembler.counters().kernel_dropped;
  for (size_t i = 0; i < sent.size(); ++i) {
    EXPECT_EQ(got[i].channel, sent[i].channel) << i;
    EXPECT_TRUE(got[i].data == sent[i].data) << i;
  }
  EXPECT_EQ(assembler.counters().malformed, 0);
  EXPECT_EQ(assembler.counters().incomplete, 0);
  EXPECT_EQ(assembler.counters().kernel_dropped, 0);
  // Each datagram read once: 294 short messages and 6 of 11 fragments (LCM's 65,487 bytes each).
  EXPECT_EQ(assembler.counters().datagrams, 294 + 6 * 11);
}

}  // namespace

#pragma once
/// @file
/// FriNode: the I/O edge of kitt-fri. One thread polls the FRI UDP socket and the LCM fd
/// (the drake-iiwa-driver pattern): each measurement datagram is decoded, stepped and answered
/// at once to its source address, and only then published; LCM commands are admitted between
/// datagrams, never between receive and send.
///
/// Real-time contract:
/// 1. Clock owner: the KRC. One step per measurement datagram (1..100 ms).
/// 2. Budget: receive -> send well below the cycle (bench_fri measures it); LCM publishing
///    comes after the send.
/// 3. First cycle: a new session (velocity 0, clock offset from this sample, start guard armed).
/// 4. Overrun: the KRC sees a late answer and lowers the quality; the driver counts nothing
///    extra (the KRC's statistics on LWR_FRI_STATE show it) and answers the next datagram.
/// 5. Staleness: see driver.hpp (start guard, echo check, command age, hold).
/// 6. Forbidden in the loop: allocation (messages are encoded into preallocated buffers),
///    locks, printing, throwing. An LCM handler never throws.
/// 7. RT setup (mlockall, SCHED_FIFO) is done by main (--realtime).

#include <lcm/lcm-cpp.hpp>

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "kitt/core/channels.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/fri/driver.hpp"
#include "kitt/fri/sign_check.hpp"
#include "kitt/fri/udp.hpp"
#include "kitt/lwr_command_t.hpp"
#include "kitt/lwr_fri_state_t.hpp"
#include "kitt/lwr_impedance_command_t.hpp"
#include "kitt/lwr_status_t.hpp"

namespace kitt::fri {

struct NodeConfig {
  std::string bind_address = "0.0.0.0";  ///< address of the FRI socket
  uint16_t port = kDefaultPort;          ///< FRI port (0: ephemeral, for tests)
  double fri_state_rate = 50.0;          ///< Hz of LWR_FRI_STATE (also sent on changes)
  std::string wrench_frame = "TASKFRAME";  ///< name of $STIFFNESS.TASKFRAME for the wrench
  kitt::channels::ArmChannels channels;  ///< the arm's channels (kitt/core/channels.hpp)
  /// The guided external-torque sign check before the first command mode (sign_check.hpp);
  /// needs @ref model (the chain of the driver's limits), which must outlive the node.
  SignCheckParams sign_check;
  const core::KinematicModel* model = nullptr;
  /// The host clock of the driver (µs; the time base of the published utime and of the link
  /// timeout). Empty: hostTimeMicros(). A test that steps the KRC emulator in lockstep gives a
  /// simulated clock that advances one FRI cycle per datagram, so that the controller's time
  /// does not depend on how the test process is scheduled. Set before construction; calling it
  /// must not allocate (RT contract 6).
  std::function<int64_t()> host_clock;

  /// @throws core::ConfigError naming the field.
  void validate() const;
};

/// Host wall clock, µs (CLOCK_REALTIME): the time base of the published utime.
int64_t hostTimeMicros();

class FriNode {
 public:
  /// Binds the FRI socket and subscribes LWR_COMMAND and LWR_IMPEDANCE_COMMAND on @p lcm.
  /// @throws core::ConfigError on invalid parameters or when the socket cannot be bound.
  FriNode(lcm::LCM& lcm, const DriverParams& params, const NodeConfig& config);
  ~FriNode();
  FriNode(const FriNode&) = delete;
  FriNode& operator=(const FriNode&) = delete;

  /// Wait up to @p timeout_ms for a datagram or an LCM message, then process every datagram
  /// waiting and drain LCM. Returns the number of datagrams processed. RT-safe: yes.
  int spinOnce(int timeout_ms);

  /// Spin until @p stop is set; then ask the KRL side to leave command mode and keep answering
  /// until it reports monitor mode (or @p shutdown_timeout seconds pass).
  void run(const std::atomic<bool>& stop, double shutdown_timeout = 2.0);

  const DriverState& state() const { return state_; }
  const SignCheckState& signCheck() const { return sign_state_; }
  uint16_t port() const { return socket_.localPort(); }
  /// Source of the last valid measurement datagram (where answers go).
  const Endpoint& krcEndpoint() const { return krc_; }

 private:
  void onCommand(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void onImpedance(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void processDatagram(long length, const Endpoint& from, int64_t host_us);
  void publishStatus();
  void publishFriState(const MsrData& msr, int64_t utime);
  void drainLcm();

  lcm::LCM& lcm_;
  DriverParams params_;
  NodeConfig config_;
  UdpSocket socket_;
  lcm::Subscription* subscription_ = nullptr;
  lcm::Subscription* impedance_subscription_ = nullptr;

  DriverState state_;
  DriverOutput output_;
  MsrData msr_{};
  Endpoint krc_{};
  uint16_t send_seq_ = 0;
  std::array<uint8_t, 2048> rx_{};
  std::array<uint8_t, kCmdSize> tx_{};

  kitt::lwr_command_t command_msg_;
  core::JointCommand command_;
  kitt::lwr_impedance_command_t impedance_msg_;
  ImpedanceCommand impedance_;
  kitt::lwr_status_t status_msg_;
  kitt::lwr_fri_state_t fri_state_msg_;
  std::vector<uint8_t> publish_buffer_;

  std::unique_ptr<core::KinematicData> sign_data_;
  core::Jacobian6 sign_J_;
  core::JointVector sign_q_;
  core::JointVector sign_tau_;
  SignCheckState sign_state_;

  int64_t answered_since_fri_state_ = 0;
  double answer_time_max_ = 0.0;
  State last_published_state_ = State::kInvalid;
  Quality last_published_quality_ = Quality::kInvalid;
  HoldReason last_published_reason_ = HoldReason::kNone;
};

}  // namespace kitt::fri

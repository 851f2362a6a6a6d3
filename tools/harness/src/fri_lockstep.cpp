#include "kitt/harness/fri_lockstep.hpp"

#include <string>

namespace kitt::harness {

FriLockstep::FriLockstep(lcm::LCM& lcm, fri::Plant& plant, const FriLockstepConfig& config)
    : simulated_clock_(config.simulated_clock), host_us_(fri::hostTimeMicros()) {
  fri::NodeConfig nc;
  nc.bind_address = "127.0.0.1";
  nc.port = 0;
  if (simulated_clock_) nc.host_clock = [this] { return host_us_; };
  nc.sign_check = config.sign_check;
  nc.model = config.model;
  node_ = std::make_unique<fri::FriNode>(lcm, config.params, nc);
  fri::EmulatorConfig ec;
  ec.remote = "127.0.0.1:" + std::to_string(node_->port());
  ec.lockstep = true;
  ec.faults = config.faults;
  krc_ = std::make_unique<fri::KrcEmulator>(ec, plant);
}

void FriLockstep::cycle() {
  if (before_cycle) before_cycle();
  if (simulated_clock_) host_us_ += 1000;
  krc_->tick();
  const bool expect = krc_->answerExpected();
  node_->spinOnce(expect ? 500 : 1);
  krc_->awaitAnswer(expect ? 500 : 1);
  if (after_cycle) after_cycle();
}

}  // namespace kitt::harness

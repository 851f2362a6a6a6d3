#include "kitt/bus/bus.hpp"
#include "logger.hpp"

#include <cstdio>

#include "kitt/codec/codec.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/core/check.hpp"

namespace kitt::tools {

using core::ConfigError;

std::string Logger::withReceiveBuffer(const std::string& url) {
  if (url.rfind("udpm://", 0) != 0 || url.find("recv_buf_size=") != std::string::npos) return url;
  // The kernel caps the request at net.core.rmem_max.
  return url + (url.find('?') == std::string::npos ? "?" : "&") + "recv_buf_size=4194304";
}

Logger::Logger(const LoggerConfig& config) : config_(config) {
  if (config_.queue_capacity < 1) {
    throw ConfigError("kitt-logger: queue capacity " + std::to_string(config_.queue_capacity) +
                      " must be at least 1");
  }
  lcm_ = bus::open(withReceiveBuffer(config_.lcm_url), "kitt-logger");
  log_ = std::make_unique<lcm::LogFile>(config_.path, "w");
  if (!log_->good()) throw ConfigError("kitt-logger: cannot write the log " + config_.path);
  lcm::Subscription* sub = lcm_->subscribe(".*", &Logger::onMessage, this);
  sub->setQueueCapacity(config_.queue_capacity);
}

void Logger::onMessage(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
  if (channel == config_.status_channel) {
    int64_t t = 0;
    if (codec::statusUtime(rbuf->data, rbuf->data_size, t)) robot_utime_ = t;
  }
  lcm::LogEvent ev;
  ev.eventnum = counters_.events;
  // lcm-logger's choice is the receive time, µs since the epoch.
  ev.timestamp = config_.robot_clock ? robot_utime_ : rbuf->recv_utime;
  ev.channel = channel;
  ev.datalen = static_cast<int32_t>(rbuf->data_size);
  ev.data = rbuf->data;
  if (log_->writeEvent(&ev) != 0) {
    ++counters_.write_errors;
    return;
  }
  ++counters_.events;
  counters_.bytes += rbuf->data_size;
}

LoggerCounters Logger::run(const std::atomic<bool>& stop) {
  while (!stop.load()) lcm_->handleTimeout(100);
  // What LCM already received is written too.
  while (lcm_->handleTimeout(0) > 0) {
  }
  std::fflush(log_->getFilePtr());
  return counters_;
}

}  // namespace kitt::tools

#include "kitt/bus/bus.hpp"

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include "kitt/core/check.hpp"

namespace kitt::bus {

bool setNoDelay(lcm::LCM& lcm, const std::string& url) {
  if (url.rfind("tcpq://", 0) != 0) return false;
  const int fd = lcm.getFileno();
  if (fd < 0) return false;
  const int one = 1;
  return ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one) == 0;
}

std::unique_ptr<lcm::LCM> open(const std::string& url, const std::string& who) {
  auto lcm = std::make_unique<lcm::LCM>(url);
  if (!lcm->good()) throw core::ConfigError(who + ": cannot open the LCM bus '" + url + "'");
  setNoDelay(*lcm, url);
  return lcm;
}

}  // namespace kitt::bus

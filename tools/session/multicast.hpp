#pragma once
/// @file
/// Is UDP multicast usable for LCM here, and how to get a private network namespace where it is.

#include <string>
#include <vector>

namespace kitt::tools {

/// True when a message published on @p url comes back to a subscriber of the same process
/// within @p timeout_ms (LCM's own self-test runs on the first subscribe).
bool multicastWorks(const std::string& url, int timeout_ms);

/// The commands that enable multicast on the loopback interface (for the error message).
std::string multicastHelp();

/// Re-executes this program (argv) inside a new private network namespace with loopback up and
/// a multicast route on it (requires root). Returns only on failure, with the reason.
std::string reexecInPrivateNetns(const std::vector<std::string>& argv);

/// True when this process runs in the namespace made by reexecInPrivateNetns.
bool inPrivateNetns();

}  // namespace kitt::tools

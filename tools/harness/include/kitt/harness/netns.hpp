#pragma once
/// @file
/// Private network (and mount) namespaces for kitt's multi-process runs, with the one set-up of
/// LCM's udpm on loopback (lo up, multicast on lo, the route 224.0.0.0/4 via lo), so that udpm
/// traffic stays inside the namespace. Namespaces need root. Not real-time.

#include <sys/types.h>

#include <string>
#include <vector>

namespace kitt::harness {

/// The bus every process uses inside a private namespace (ttl 0: loopback only).
inline constexpr const char* kLoopbackUrl = "udpm://239.255.76.67:7667?ttl=0";

/// Sets up udpm on loopback in the calling process's current network namespace (`ip`).
/// Returns false (with the reason in @p error) when a step fails.
bool setUpLoopbackMulticast(std::string* error = nullptr);

/// Moves the calling process (once; later calls return the first result) into a new network
/// namespace set up by setUpLoopbackMulticast().
bool enterPrivateNetwork(std::string* error = nullptr);

/// Moves the calling process (once) into a new mount namespace whose mounts do not propagate
/// back to the host.
bool enterPrivateMounts(std::string* error = nullptr);

/// Enters a private network namespace (enterPrivateNetwork) and executes @p program (a path, or
/// a name looked up in PATH) with @p argv there (inPrivateNetns() is then true in it). Returns
/// only on failure, with the reason.
std::string execInPrivateNetns(const std::string& program, const std::vector<std::string>& argv);

/// execInPrivateNetns of this program itself.
std::string reexecInPrivateNetns(const std::vector<std::string>& argv);

/// True in a program re-executed by reexecInPrivateNetns (or started by kitt-netns).
bool inPrivateNetns();

/// True when a message published on @p url comes back to a subscriber of the same process
/// within @p timeout_ms.
bool multicastWorks(const std::string& url, int timeout_ms);

/// Why udpm does not work here and how to make it work, for @p program's error message.
std::string multicastHelp(const std::string& program);

/// Runs @p command with /bin/sh; returns its exit code (-1 when it did not exit normally).
int shell(const std::string& command);

/// A holder process in a new network namespace of its own (a second "machine"); the namespace
/// lives as long as the holder. netnsFd() is for ChildOptions::netns_fd.
class NetnsHolder {
 public:
  NetnsHolder() = default;
  NetnsHolder(const NetnsHolder&) = delete;
  NetnsHolder& operator=(const NetnsHolder&) = delete;
  ~NetnsHolder();
  bool start(std::string* error = nullptr);
  pid_t pid() const { return pid_; }
  int netnsFd() const { return fd_; }
  /// Runs @p command with /bin/sh inside the namespace (nsenter); returns its exit code.
  int shell(const std::string& command) const;

 private:
  pid_t pid_ = -1;
  int fd_ = -1;
};

}  // namespace kitt::harness

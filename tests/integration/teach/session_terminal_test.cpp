// `kitt-teach session` on a terminal: the console runs under a pseudo-terminal (forkpty) on udpm
// in a private network namespace, with no controller (every STOP goes unanswered: exit 4 after
// --timeout 0.3 s, which shows that it was sent). Asserted:
//  - the prompt carries the status line and follows the bus while it waits: a TTC_STATUS
//    published by this test turns "[controller silent" into "[controller TEACH" with no key
//    pressed;
//  - a lone Esc sends STOP ("Esc: no reply from controller to STOP");
//  - the arrow keys still work: Up recalls the previous line ("stop") without a STOP of its own;
//  - `quit` sends STOP before leaving (exit 4: not answered).
// Every wait is a deadline (poll on the terminal, the bus), never a sleep.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <string>

#include "kitt/core/channels.hpp"
#include "kitt/harness/netns.hpp"
#include "kitt/test/paths.hpp"
#include "kitt/ttc_status_t.hpp"

namespace kitt::teach {
namespace {

using Clock = std::chrono::steady_clock;

size_t count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

class Terminal {
 public:
  explicit Terminal(const std::string& url) {
    winsize ws{};
    ws.ws_row = 40;
    ws.ws_col = 160;
    pid_ = forkpty(&fd_, nullptr, nullptr, &ws);
    if (pid_ == 0) {
      const std::string bin = test::binDir() + "/kitt-teach";
      execl(bin.c_str(), bin.c_str(), "--lcm-url", url.c_str(), "--timeout", "0.3", "session",
            static_cast<char*>(nullptr));
      _exit(127);
    }
  }
  ~Terminal() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    if (fd_ >= 0) ::close(fd_);
  }
  bool started() const { return pid_ > 0 && fd_ >= 0; }

  void type(const std::string& keys) {
    ASSERT_EQ(::write(fd_, keys.data(), keys.size()), static_cast<ssize_t>(keys.size()));
  }

  // Reads the terminal until @p done(output) or @p timeout_s; @p idle runs between reads.
  bool readUntil(const std::function<bool(const std::string&)>& done, double timeout_s,
                 const std::function<void()>& idle = [] {}) {
    const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(timeout_s));
    while (!done(output_)) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
      if (left <= 0) return false;
      pollfd p{fd_, POLLIN, 0};
      if (!closed_ && ::poll(&p, 1, static_cast<int>(std::min<int64_t>(left, 50))) > 0) {
        char buf[4096];
        const ssize_t n = ::read(fd_, buf, sizeof(buf));
        if (n > 0) {
          output_.append(buf, static_cast<size_t>(n));
        } else {
          closed_ = true;  // the session closed the terminal: it is ending
        }
      }
      idle();
    }
    return true;
  }
  bool waitText(const std::string& text, double timeout_s, size_t times = 1) {
    return readUntil([&](const std::string& o) { return count(o, text) >= times; }, timeout_s);
  }

  // The exit code once the child ended (within @p timeout_s), else -1.
  int exitCode(double timeout_s) {
    readUntil([&](const std::string&) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        exited_ = true;
        code_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      }
      return exited_;
    }, timeout_s);
    return exited_ ? code_ : -1;
  }

  const std::string& output() const { return output_; }

 private:
  pid_t pid_ = -1;
  int fd_ = -1;
  bool exited_ = false;
  bool closed_ = false;
  int code_ = -1;
  std::string output_;
};

TEST(TeachSessionTerminal, LiveStatusEscArrowKeysAndQuit) {
  std::string why;
  ASSERT_TRUE(harness::enterPrivateNetwork(&why)) << why;
  const std::string url = harness::kLoopbackUrl;
  lcm::LCM lcm(url);
  ASSERT_TRUE(lcm.good());
  Terminal term(url);
  ASSERT_TRUE(term.started());
  ASSERT_TRUE(term.waitText("[controller silent", 20.0)) << term.output();
  ASSERT_TRUE(term.waitText("kitt> ", 5.0)) << term.output();

  // The status follows the bus while the prompt waits.
  kitt::ttc_status_t ttc{};
  ttc.mode = kitt::ttc_status_t::MODE_TEACH;
  ttc.num_stacks = 0;
  auto publishTtc = [&] {
    ttc.utime += 1000;
    lcm.publish(channels::kTtcStatus, &ttc);
  };
  EXPECT_TRUE(term.readUntil(
      [](const std::string& o) { return o.find("[controller TEACH") != std::string::npos; }, 10.0,
      publishTtc))
      << term.output();

  // A lone Esc: STOP (no controller: unanswered, exit 4 after 0.3 s).
  term.type("\x1b");
  EXPECT_TRUE(term.waitText("Esc: no reply from controller to STOP", 10.0)) << term.output();

  // A line, then Up and Enter: the same line again from the history; no STOP from the arrow key.
  term.type("stop\r");
  EXPECT_TRUE(term.waitText("(exit 4)", 10.0)) << term.output();
  term.type("\x1b[A\r");
  EXPECT_TRUE(term.waitText("(exit 4)", 10.0, 2)) << term.output();
  EXPECT_EQ(count(term.output(), "Esc: "), 1u) << term.output();

  term.type("quit\r");
  EXPECT_EQ(term.exitCode(10.0), 4) << term.output();
  EXPECT_NE(term.output().find("leaving: no reply from controller to STOP"), std::string::npos)
      << term.output();
}

}  // namespace
}  // namespace kitt::teach

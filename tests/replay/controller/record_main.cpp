// controller_replay_record PATH: writes the controller's recorded-behaviour log
// (recorded_session.hpp). Regenerating tests/data/replay/controller.lcmlog is a decision that
// the controller's behaviour changes: tests/data/replay/README.md.

#include <cstdio>
#include <exception>

#include "recorded_session.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: controller_replay_record PATH\n");
    return 2;
  }
  try {
    kitt::controller::replay::recordSession(argv[1]);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "controller_replay_record: %s\n", e.what());
    return 1;
  }
  std::printf("controller_replay_record: wrote %s\n", argv[1]);
  return 0;
}

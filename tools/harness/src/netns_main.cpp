// kitt-netns COMMAND [ARGS...]: runs COMMAND in a new private network namespace with LCM's udpm
// on loopback (kitt::harness::execInPrivateNetns; needs root).

#include <cstdio>
#include <string>
#include <vector>

#include "kitt/harness/netns.hpp"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: kitt-netns COMMAND [ARGS...]\n");
    return 2;
  }
  const std::vector<std::string> command(argv + 1, argv + argc);
  const std::string why = kitt::harness::execInPrivateNetns(command[0], command);
  std::fprintf(stderr, "kitt-netns: %s\n", why.c_str());
  return 127;
}

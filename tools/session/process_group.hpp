#pragma once
/// @file
/// kitt-session's process supervision is the harness's (tools/harness/, kitt/harness/child.hpp).

#include "kitt/harness/child.hpp"

namespace kitt::tools {

using harness::ChildExit;
using harness::ChildSpec;
using harness::ProcessGroup;

}  // namespace kitt::tools

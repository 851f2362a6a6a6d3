#!/usr/bin/env bash
# ./kitt demo: the main job on the simulator. Until the simulated teaching session exists, it
# shows what the project has: the robot model as kitt loads it.
set -euo pipefail
build="${1:?usage: demo.sh BUILD_DIR}"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$build/bin/kitt-info" --urdf "$root/robots/lwr4plus.urdf"

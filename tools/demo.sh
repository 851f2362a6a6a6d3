#!/usr/bin/env bash
# ./kitt demo: the simulated teaching session. kitt-session runs each scenario with kitt-sim in
# lockstep, kitt-controller, kitt-learner and lcm-logger (in a private network namespace when
# multicast is not available and we are root), one LCM log per scenario; kitt-report then writes
# the figures and the summary.
set -euo pipefail
build="${1:?usage: demo.sh BUILD_DIR}"
shift
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
run="${KITT_RUN_DIR:-$root/logs/$(date +%Y%m%d-%H%M%S)}"
scenarios=(batch ee-refine elbow-refine thresholds impedance)
files=()
for s in "${scenarios[@]}"; do files+=("$root/scenarios/$s.yaml"); done
start=$(date +%s)
"$build/bin/kitt-session" --run-dir "$run" "$@" "${files[@]}"
logs=()
for s in "${scenarios[@]}"; do logs+=("$run/$s.lcmlog"); done
"$build/bin/kitt-report" --out "$run/report" "${logs[@]}"
echo "kitt demo: $(( $(date +%s) - start )) s; logs in $run (one .lcmlog per scenario, process logs"
echo "  beside them), report in $run/report/report.md"

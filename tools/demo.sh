#!/usr/bin/env bash
# ./kitt demo: the simulated teaching session. kitt-session runs each scenario with kitt-sim in
# lockstep, kitt-controller, kitt-learner and lcm-logger (in a private network namespace when
# multicast is not available and we are root), one LCM log per scenario; kitt-report then writes
# the figures and the summary. kitt-console runs beside the session with a headless browser on
# it (kitt-session --console-shots): the report shows a screenshot of each of its views, or says
# in one line why it does not (no chromium: `./kitt test` installs it; no kitt-console built).
# The scenarios run with realistic sensing (their sensing blocks, sim/README.md); the same
# session then runs once more with ideal sensing (kitt-session --sensing ideal, logs in
# RUN/ideal) and the report shows both claims tables side by side; then batch, ee-refine and
# elbow-refine with ideal sensing and the learner's raw refinement (RUN/raw), for the report's
# engineered / raw table. KITT_DEMO_IDEAL=0 (or a --sensing option, which applies to every
# scenario) skips both.
set -euo pipefail
build="${1:?usage: demo.sh BUILD_DIR [--console] [kitt-session options]}"
shift
# --console: kitt-console on port KITT_CONSOLE_PORT (default 8765) for the whole session, on
# kitt-session's lossless relay bus (reachable from this machine's browser).
# The bus is kitt-session's lossless relay (--relay) unless an --lcm-url is given: every process
# gets every message whatever the machine's load, so two demos give the same claims table
# (docs/testing.md); on udpm a loaded machine drops datagrams and the numbers differ.
args=()
plain=()  # the options without the console's, for the ideal-sensing run
relay=(--relay)
ideal_run="${KITT_DEMO_IDEAL:-1}"
for a in "$@"; do
  [[ "$a" == --lcm-url* ]] && relay=()
  [[ "$a" == --sensing* ]] && ideal_run=0  # the sensing is chosen: no comparison run
  if [[ "$a" == "--console" ]]; then
    [[ -x "$build/bin/kitt-console" ]] || { echo "kitt demo: --console: $build/bin/kitt-console is not built (npm missing at configure?)" >&2; exit 1; }
    args+=(--console "${KITT_CONSOLE_PORT:-8765}")
  else
    args+=("$a")
    plain+=("$a")
  fi
done
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
run="${KITT_RUN_DIR:-$root/logs/$(date +%Y%m%d-%H%M%S)}"
shots="$run/report/console"
if [[ -x "$build/bin/kitt-console" && -x "$build/bin/kitt-console-shots" ]]; then
  args+=(--console-shots "$shots")
else
  mkdir -p "$shots"
  echo "kitt-console is not built (npm or CivetWeb missing at configure)" > "$shots/not_taken.txt"
fi
scenarios=(batch ee-refine elbow-refine thresholds impedance)
files=()
for s in "${scenarios[@]}"; do files+=("$root/scenarios/$s.yaml"); done
start=$(date +%s)
"$build/bin/kitt-session" --run-dir "$run" "${relay[@]}" "${args[@]}" "${files[@]}"
logs=()
for s in "${scenarios[@]}"; do logs+=("$run/$s.lcmlog"); done
compare=()
if [[ "$ideal_run" != 0 ]]; then
  echo "kitt demo: the same session with ideal sensing, for the report's comparison"
  "$build/bin/kitt-session" --run-dir "$run/ideal" --sensing ideal "${relay[@]}" "${plain[@]}" "${files[@]}"
  compare=(--compare)
  for s in "${scenarios[@]}"; do compare+=("$run/ideal/$s.lcmlog"); done
  # The refinement scenarios once more, ideal sensing, the learner refining with the HMM alone
  # (no reference splice, no end anchor): the report's engineered / raw table.
  echo "kitt demo: batch, ee-refine and elbow-refine with raw refinement, for the report's comparison"
  raw_scenarios=(batch ee-refine elbow-refine)
  raw_files=()
  for s in "${raw_scenarios[@]}"; do raw_files+=("$root/scenarios/$s.yaml"); done
  "$build/bin/kitt-session" --run-dir "$run/raw" --sensing ideal --raw-refinement "${relay[@]}" \
    "${plain[@]}" "${raw_files[@]}"
  compare+=(--raw)
  for s in "${raw_scenarios[@]}"; do compare+=("$run/raw/$s.lcmlog"); done
fi
"$build/bin/kitt-report" --out "$run/report" --console-shots "$shots" "${logs[@]}" "${compare[@]}"
echo "kitt demo: $(( $(date +%s) - start )) s; logs in $run (one .lcmlog per scenario, process logs"
echo "  beside them), report in $run/report/report.md"

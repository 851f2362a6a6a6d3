#!/usr/bin/env bash
# docs/replay.md, checked: lcm-logplayer plays a session log's DEMONSTRATION and TEACH_COMMAND
# events over UDP multicast into a running kitt-learner, which learns and publishes PRIMITIVE
# (seen by lcm-logger). Runs itself inside a private network namespace (root, kitt-netns),
# loopback with multicast, so that it cannot disturb or be disturbed by other tests.
# Usage: logplayer_learner.sh BIN_DIR LOG
set -euo pipefail
bin="${1:?usage: logplayer_learner.sh BIN_DIR LOG}"
log="${2:?usage: logplayer_learner.sh BIN_DIR LOG}"
source "$(dirname "$0")/shell_test_lib.sh" "$bin" "$0" "$@"

logged() { [[ -f "$tmp/bus.lcmlog" ]] && grep -aq "$1" "$tmp/bus.lcmlog"; }

lcm-logger --lcm-url="$url" -c 'PRIMITIVE|LEARNER_STATUS' -f "$tmp/bus.lcmlog" >"$tmp/logger.txt" 2>&1 &
pids+=($!)
"$bin/kitt-learner" --store "$tmp/store" --lcm-url "$url" >"$tmp/learner.txt" 2>&1 &
pids+=($!)
# The learner reports once at start and every second: once the logger has it, both are up.
wait_for 30 logged LEARNER_STATUS || { echo "no LEARNER_STATUS"; cat "$tmp"/*.txt; exit 1; }

lcm-logplayer --lcm-url="$url" -e '^(DEMONSTRATION|TEACH_COMMAND)$' -s 20 "$log"

if ! wait_for 60 logged PRIMITIVE; then
  echo "no PRIMITIVE after the replay"; cat "$tmp"/*.txt; ls -R "$tmp/store"; exit 1
fi
test -f "$tmp/store/models/ee/v000001.json"
echo "kitt-learner published PRIMITIVE ee v1 from the replayed log; store:"
ls "$tmp/store/demos" "$tmp/store/models/ee"

#!/usr/bin/env bash
# README (replay), checked: lcm-logplayer plays a session log over UDP multicast into a running
# kitt-console, whose GET /api/state then shows the log's robot: the utime of one of the log's
# last LWR_STATUS messages (within kWindow µs of the last: the console keeps the latest state it
# was handed, and LCM may drop a state message that arrives while one is queued) and its 7
# joint positions. In a private network namespace (root, kitt-netns).
# Usage: console_logplayer.sh BIN_DIR LOG PYTHON_TYPES
set -euo pipefail
bin="${1:?usage: console_logplayer.sh BIN_DIR LOG PYTHON_TYPES}"
log="${2:?usage: console_logplayer.sh BIN_DIR LOG PYTHON_TYPES}"
types="${3:?usage: console_logplayer.sh BIN_DIR LOG PYTHON_TYPES}"
source "$(dirname "$0")/shell_test_lib.sh" "$bin" "$0" "$@"
port=8768
kWindow=50000  # µs: the last 50 statuses of the log

# The utime of the log's last LWR_STATUS (decoded with the generated classes).
last=$(PYTHONPATH="$types:$(dirname "$0")/../../../tools/report" /usr/bin/python3 -c '
import sys, lcmlog
from kitt import lwr_status_t
u = -1
for ch, ts, data in lcmlog.scan(sys.argv[1]):
    if ch == "LWR_STATUS":
        u = lwr_status_t.decode(data).utime
print(u)' "$log")
(( last > 0 )) || { echo "no LWR_STATUS in $log"; exit 1; }

"$bin/kitt-console" --lcm-url "$url" --port "$port" >"$tmp/console.txt" 2>&1 &
pids+=($!)
state() { curl -sf "http://127.0.0.1:$port/api/state" >"$tmp/state.json"; }
wait_for 30 state || { echo "kitt-console does not answer"; cat "$tmp/console.txt"; exit 1; }

# The curated log's event times span 5 ms for its 2.6 s of robot time: slowed 1000 times, about
# 500 statuses a second.
lcm-logplayer --lcm-url="$url" -s 0.001 "$log"

shows_log() {
  state && /usr/bin/python3 - "$tmp/state.json" "$last" "$kWindow" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
last, window = int(sys.argv[2]), int(sys.argv[3])
sys.exit(0 if last - window <= s["utime"] <= last and len(s["joint_position"]) == 7 else 1)
PY
}
if ! wait_for 10 shows_log; then
  echo "the console does not show the log's last statuses (last utime $last):"; cat "$tmp/state.json"; echo
  cat "$tmp/console.txt"; exit 1
fi
echo "kitt-console shows the replayed log: $(head -c 300 "$tmp/state.json")"

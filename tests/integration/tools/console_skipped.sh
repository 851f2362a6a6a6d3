#!/usr/bin/env bash
# Without npm at configure time kitt-console is skipped with one configure message, and the rest
# of the build does not depend on it: a fresh tree configured with an npm that does not exist generates,
# has no console target and no console process test, and its whole build graph is complete
# (ninja's dry run of every target finds a rule or a file for every input).
# Usage: console_skipped.sh SOURCE_DIR
set -euo pipefail
src="${1:?usage: console_skipped.sh SOURCE_DIR}"
tree="$(mktemp -d)"
trap 'rm -rf "$tree"' EXIT
cmake -S "$src" -B "$tree" -G Ninja -DKITT_NPM=/nonexistent/npm -DKITT_BUILD_BENCH=OFF \
  > "$tree/configure.txt" 2>&1 || { cat "$tree/configure.txt"; echo "FAIL: configure failed"; exit 1; }
n="$(grep -c 'kitt-console is skipped: npm not found' "$tree/configure.txt" || true)"
[[ "$n" == 1 ]] || { cat "$tree/configure.txt"; echo "FAIL: expected one 'kitt-console is skipped' line, got $n"; exit 1; }
if ninja -C "$tree" -t targets all | grep -E '^(kitt-console|kitt_console_web|kitt_console_node)\b'; then
  echo "FAIL: console targets in a tree without npm"; exit 1
fi
if (cd "$tree" && ctest -N) | grep -E 'tools_console_(test|browser_test)'; then
  echo "FAIL: console process tests in a tree without npm"; exit 1
fi
ninja -C "$tree" -n > "$tree/dry_run.txt" 2>&1 || { tail -20 "$tree/dry_run.txt"; echo "FAIL: the build graph is incomplete"; exit 1; }
echo "OK: kitt-console skipped with one message; $(ninja -C "$tree" -t targets all | wc -l) targets, the build graph complete"

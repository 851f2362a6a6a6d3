#!/usr/bin/env bash
# spy_loads_types.sh SPY_SH JAR LCMTYPES_DIR: lcm-spy, headless and on memq://, must report
# "Found N LCM types" from the jar, N being the number of .lcm files in LCMTYPES_DIR.
set -u
spy="$1" jar="$2"
expected="$(find "$3" -name '*.lcm' | wc -l)"
out="$(KITT_SPY_JAVA_OPTS=-Djava.awt.headless=true timeout 45 bash "$spy" "$jar" -l memq:// 2>&1)"
if grep -q "Found $expected LCM types" <<<"$out"; then
  echo "lcm-spy found $expected LCM types in $jar"
  exit 0
fi
echo "lcm-spy did not report $expected types; its output:" >&2
echo "$out" >&2
exit 1

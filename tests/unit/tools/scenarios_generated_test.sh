#!/usr/bin/env bash
# The scenario files in scenarios/ are what tools/scenarios/make_scenarios.py writes: regenerate
# them in a scratch directory and compare byte for byte (a hand edit, or a generator change not
# run, fails here with the diff).
set -euo pipefail
src="${1:?usage: scenarios_generated_test.sh SOURCE_DIR}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
mkdir "$tmp/scenarios"
(cd "$tmp" && /usr/bin/python3 "$src/tools/scenarios/make_scenarios.py")
count=0
for f in "$tmp"/scenarios/*.yaml; do
  name="$(basename "$f")"
  diff -u "$src/scenarios/$name" "$f"
  count=$((count + 1))
done
# batch, ee-refine, elbow-refine, thresholds, impedance (session and sim files) + the two
# task configurations.
[[ $count -eq 12 ]] || { echo "expected 12 generated files, got $count" >&2; exit 1; }
echo "scenarios: $count generated files match"

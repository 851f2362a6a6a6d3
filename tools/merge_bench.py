#!/usr/bin/env python3
"""Merge Google Benchmark JSON files into one results file: {"suites": {name: <json>}}."""
import json
import os
import sys


def main(argv):
    if len(argv) < 2:
        print("usage: merge_bench.py OUT.json IN.json...", file=sys.stderr)
        return 2
    out, inputs = argv[1], argv[2:]
    merged = {"suites": {}}
    for path in inputs:
        name = os.path.splitext(os.path.basename(path))[0]
        with open(path, encoding="utf-8") as f:
            text = f.read()
        # Google Benchmark writes nothing when its filter matches no benchmark: the suite ran.
        merged["suites"][name] = json.loads(text) if text.strip() else {
            "benchmarks": [], "note": "no benchmark matched the filter"}
    tmp = out + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(merged, f, indent=1)
    os.replace(tmp, out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

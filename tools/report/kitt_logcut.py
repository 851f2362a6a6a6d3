#!/usr/bin/env python3
"""kitt-logcut: copy a part of an LCM log (some channels, a range of events) into a new log.

Usage: kitt-logcut IN OUT [--channels A,B,...] [--after CHANNEL:N] [--until CHANNEL:N]

  --channels   only these channels (default: all)
  --after      start after the N-th event of CHANNEL (counted over the whole input log)
  --until      stop after the N-th event of CHANNEL (counted over the whole input log)

Events keep their timestamps and order and are renumbered from 0. Used to cut the small
curated logs of tests/data/replay/ from session logs, e.g. the batch teaching without the 1 kHz
traffic:

  kitt-logcut logs/<time>/batch.lcmlog tests/data/replay/batch.lcmlog \\
      --channels DEMONSTRATION,TEACH_COMMAND,PRIMITIVE

Needs no message classes (the payloads are copied as they are).
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import lcmlog  # noqa: E402


def parse_count(text, option):
    channel, sep, n = text.rpartition(":")
    if not sep or not channel or not n.isdigit() or int(n) < 1:
        sys.exit("kitt-logcut: %s '%s': expected CHANNEL:N with N >= 1" % (option, text))
    return channel, int(n)


def cut(src, dst, channels=None, after=None, until=None):
    """Copies the selected events; returns {channel: events written}."""
    seen, written = {}, {}
    started = after is None
    number = 0
    tmp = dst + ".tmp"
    with open(tmp, "wb") as f:
        for channel, timestamp, data in lcmlog.scan(src):
            seen[channel] = seen.get(channel, 0) + 1
            if started and (channels is None or channel in channels):
                lcmlog.write_event(f, number, timestamp, channel, data)
                number += 1
                written[channel] = written.get(channel, 0) + 1
            if not started and channel == after[0] and seen[channel] == after[1]:
                started = True
            if until is not None and channel == until[0] and seen[channel] == until[1]:
                break
    os.replace(tmp, dst)
    return written


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("input")
    parser.add_argument("output")
    parser.add_argument("--channels", default=None, help="comma-separated channel names")
    parser.add_argument("--after", default=None, metavar="CHANNEL:N")
    parser.add_argument("--until", default=None, metavar="CHANNEL:N")
    args = parser.parse_args(argv)
    if not os.path.isfile(args.input):
        sys.exit("kitt-logcut: %s: no such log file" % args.input)
    channels = set(c for c in args.channels.split(",") if c) if args.channels else None
    after = parse_count(args.after, "--after") if args.after else None
    until = parse_count(args.until, "--until") if args.until else None
    written = cut(args.input, args.output, channels, after, until)
    print("kitt-logcut: %s: %s (%d bytes)" % (
        args.output, ", ".join("%s %d" % kv for kv in sorted(written.items())) or "no events",
        os.path.getsize(args.output)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

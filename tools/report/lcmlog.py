"""Reading and writing LCM log files (the standard event-log format) without the lcm Python module.

Each event: a 28-byte big-endian header (sync word 0xEDA1DA01, event number i64, timestamp
i64 in µs since the epoch, channel length u32, data length u32), the channel name, the payload.
The payload starts with the type's 8-byte fingerprint; decoding uses the classes lcm-gen -p wrote
into the build tree (pure Python).

The file is memory-mapped and only the events of the requested channels are copied out, so a log
of several hundred MB is scanned at the speed of its headers (~1 µs per event).
"""
import mmap
import os
import struct

SYNC = 0xEDA1DA01
HEADER = struct.Struct(">IqqII")
_SYNC_BYTES = struct.pack(">I", SYNC)


class Event:
    __slots__ = ("number", "timestamp", "channel", "data")

    def __init__(self, number, timestamp, channel, data):
        self.number = number
        self.timestamp = timestamp
        self.channel = channel
        self.data = data


def scan(path, channels=None, counts=None):
    """Yield (channel, timestamp, data) for the events of the given channels (all if None), in
    file order. counts, if a dict, receives the number of events of every channel seen
    (selected or not). A truncated last event ends the iteration; bytes that are not at a sync
    word (a damaged region) are skipped up to the next sync word."""
    size = os.path.getsize(path)
    if size < HEADER.size:
        return
    want = None if channels is None else {c.encode("utf-8") for c in channels}
    with open(path, "rb") as f:
        blob = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
    try:
        unpack = HEADER.unpack_from
        end = len(blob)
        pos = 0
        names = {}
        while pos + HEADER.size <= end:
            sync, _, timestamp, clen, dlen = unpack(blob, pos)
            if sync != SYNC:
                nxt = blob.find(_SYNC_BYTES, pos + 1)
                if nxt < 0:
                    return
                pos = nxt
                continue
            start = pos + HEADER.size
            stop = start + clen + dlen
            if stop > end:
                return
            raw = blob[start:start + clen]
            if counts is not None:
                counts[raw] = counts.get(raw, 0) + 1
            if want is None or raw in want:
                name = names.get(raw)
                if name is None:
                    name = names[raw] = raw.decode("utf-8", "replace")
                yield name, timestamp, blob[start + clen:stop]
            pos = stop
    finally:
        if counts is not None:
            for k in [k for k in counts if isinstance(k, bytes)]:
                name = k.decode("utf-8", "replace")
                counts[name] = counts.get(name, 0) + counts.pop(k)
        blob.close()


def events(path, channels=None):
    """Yield the events (Event) of a log, optionally only those of the given channels."""
    number = 0
    for channel, timestamp, data in scan(path, channels):
        yield Event(number, timestamp, channel, data)
        number += 1


def decode_all(path, channel_types):
    """{channel: [decoded message, ...]} for the channels in channel_types ({channel: class}).
    Messages whose fingerprint does not match the class are counted in the 'rejected' entry."""
    out = {c: [] for c in channel_types}
    rejected = 0
    fingerprints = {c: t._get_packed_fingerprint() for c, t in channel_types.items()}
    for channel, _, data in scan(path, set(channel_types)):
        if data[:8] != fingerprints[channel]:
            rejected += 1
            continue
        try:
            out[channel].append(channel_types[channel].decode(data))
        except (ValueError, struct.error, UnicodeDecodeError):
            rejected += 1
    out["rejected"] = rejected
    return out


def write_event(f, number, timestamp, channel, data):
    """Append one event to a binary file object (the format lcm-logger writes)."""
    name = channel.encode("utf-8")
    f.write(HEADER.pack(SYNC, number, timestamp, len(name), len(data)))
    f.write(name)
    f.write(data)

"""Reading LCM log files (the standard event-log format) without the lcm Python module.

Each event: a 28-byte big-endian header (sync word 0xEDA1DA01, event number i64, timestamp
i64 in µs since the epoch, channel length u32, data length u32), the channel name, the payload.
The payload starts with the type's 8-byte fingerprint; decoding uses the classes lcm-gen -p wrote
into the build tree (pure Python).
"""
import struct

SYNC = 0xEDA1DA01
HEADER = struct.Struct(">IqqII")


class Event:
    __slots__ = ("number", "timestamp", "channel", "data")

    def __init__(self, number, timestamp, channel, data):
        self.number = number
        self.timestamp = timestamp
        self.channel = channel
        self.data = data


def events(path, channels=None):
    """Yield the events of a log, optionally only those of the given channels. A truncated last
    event ends the iteration; bytes that are not at a sync word are skipped."""
    with open(path, "rb") as f:
        blob = f.read()
    pos = 0
    end = len(blob)
    sync = struct.pack(">I", SYNC)
    while pos + HEADER.size <= end:
        if blob[pos:pos + 4] != sync:
            nxt = blob.find(sync, pos + 1)
            if nxt < 0:
                return
            pos = nxt
            continue
        _, number, timestamp, clen, dlen = HEADER.unpack_from(blob, pos)
        start = pos + HEADER.size
        if start + clen + dlen > end:
            return
        channel = blob[start:start + clen].decode("utf-8", "replace")
        if channels is None or channel in channels:
            yield Event(number, timestamp, channel, blob[start + clen:start + clen + dlen])
        pos = start + clen + dlen


def decode_all(path, channel_types):
    """{channel: [decoded message, ...]} for the channels in channel_types ({channel: class}).
    Messages whose fingerprint does not match the class are counted in the 'rejected' entry."""
    out = {c: [] for c in channel_types}
    rejected = 0
    fingerprints = {c: t._get_packed_fingerprint() for c, t in channel_types.items()}
    for ev in events(path, set(channel_types)):
        if ev.data[:8] != fingerprints[ev.channel]:
            rejected += 1
            continue
        try:
            out[ev.channel].append(channel_types[ev.channel].decode(ev.data))
        except (ValueError, struct.error):
            rejected += 1
    out["rejected"] = rejected
    return out

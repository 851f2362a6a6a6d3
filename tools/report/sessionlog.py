"""One pass over a teaching-session log: the executions (runs) of TTC_STATUS with their
statistics, the demonstrations, primitives, world states, learner statuses, commands, and the
fastest change of the barycentric weights. Used by kitt-report (figures) and by the claims oracle
(claims.py); no plotting here.

Speed: the log is memory-mapped and only the channels used are read. TTC_STATUS (1 kHz) is
parsed at full rate only for the statistics (weights, desired stack, force, EE error; a partial
parse, ~5 µs a message); full messages are decoded every ttc_period seconds (default 5 ms)
inside executions, and the last message of every execution always.
"""
import math
import os
import struct
import sys
import time

sys.path.insert(0, os.environ.get("KITT_PYTHON_TYPES", ""))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import lcmlog  # noqa: E402

try:
    from kitt import (demonstration_t, learner_status_t, primitive_t,  # noqa: E402
                      sim_world_t, teach_command_t, ttc_status_t)
except ImportError as e:  # pragma: no cover - a build problem, said clearly
    sys.exit("kitt-report: cannot import the generated message classes (%s); run it as "
             "build/bin/kitt-report or set KITT_PYTHON_TYPES=build/lcmtypes/python" % e)

MODE_EXECUTE = ttc_status_t.MODE_EXECUTE
MODE_IMPEDANCE = ttc_status_t.MODE_IMPEDANCE
MODE_TEACH = ttc_status_t.MODE_TEACH
RUN_MODES = (MODE_EXECUTE, MODE_IMPEDANCE)


# The paper's experiment 2 (Fig. 3): the release position is moved to p̄.
P_BAR = (-0.5, 0.006, 0.027)
# A run whose fi is at least this is position control: the interaction can never be inserted,
# the arm only follows T_ee (no human push in the scenarios exceeds 30 N).
POSITION_CONTROL_FI = 100.0

FIRST_WINDOW = 3.0           # s, the motion before the interaction (paper Fig. 3)

_TTC_HEAD = struct.Struct(">qbii")
_U32 = struct.Struct(">I")
_B = struct.Struct(">b")
_D = struct.Struct(">d")
_ID = struct.Struct(">id")
_TTC_FP = ttc_status_t._get_packed_fingerprint()


def ttc_peek(data):
    """The fields of an encoded ttc_status_t (fingerprint included) that the statistics need,
    without building the message: (utime, mode, sequence, weights, desired_stack, force_norm,
    has_contact_link, ee_position_error, has_ns_link, ns_error, primitive_version,
    execution_time, ee_primitive_error). Follows the field order of lcmtypes/ttc_status_t.lcm; the unit test checks
    it against the generated decoder."""
    utime, mode, seq, n = _TTC_HEAD.unpack_from(data, 8)
    off = 25
    for _ in range(n):
        off += 4 + _U32.unpack_from(data, off)[0]
    weights = struct.unpack_from(">%dd" % n, data, off)
    off += 8 * n
    desired = _B.unpack_from(data, off)[0]
    force_norm = _D.unpack_from(data, off + 25)[0]
    off += 33
    clen = _U32.unpack_from(data, off)[0]
    off += 4 + clen
    ee_err = _D.unpack_from(data, off + 72)[0]
    prim_err = _D.unpack_from(data, off + 128)[0]
    off += 136
    nlen = _U32.unpack_from(data, off)[0]
    off += 4 + nlen
    ns_err = _D.unpack_from(data, off + 48)[0]
    off += 56
    off += 4 + _U32.unpack_from(data, off)[0]
    version, exec_time = _ID.unpack_from(data, off)
    return (utime, mode, seq, weights, desired, force_norm, clen > 1, ee_err, nlen > 1, ns_err,
            version, exec_time, prim_err)


class ErrStats:
    """Count, sum of squares and maximum of an error series."""
    __slots__ = ("n", "ss", "max")

    def __init__(self):
        self.n, self.ss, self.max = 0, 0.0, 0.0

    def add(self, e):
        self.n += 1
        self.ss += e * e
        if e > self.max:
            self.max = e

    def merge(self, o):
        self.n += o.n
        self.ss += o.ss
        self.max = max(self.max, o.max)

    def rms(self):
        return math.sqrt(self.ss / self.n) if self.n else float("nan")


class Run:
    """One execution: a maximal stretch of TTC_STATUS in EXECUTE or IMPEDANCE mode."""

    def __init__(self, index, mode, fi, fs):
        self.index = index
        self.mode = mode
        self.fi, self.fs = fi, fs
        self.params_changed = False
        self.samples = []          # decoded ttc_status_t, decimated
        self.last = None           # the last message, decoded
        self.first_utime = None
        self.last_utime = None
        self.last_exec_time = 0.0
        self.version = 0
        self.n = 0
        self.n_run = 0             # samples of the primitive's run (execution_time > 0)
        self.free = ErrStats()     # EE error without contact, m
        self.contact = ErrStats()  # EE error in contact, m
        # The same against the primitive's own reference (ttc_status_t.ee_primitive_error), m,
        # and that error at the run's last sample (what stays after the interaction), m.
        self.prim_free = ErrStats()
        self.prim_contact = ErrStats()
        self.prim_end = 0.0
        self.ns = ErrStats()       # null-space error while a null-space primitive runs, m
        self.desired = []          # steps per desired stack
        self.weight_max = []
        self.transitions = 0
        self.transition_utimes = []  # utime of each change of the desired stack
        self.weight_rate = 0.0       # largest |w_i(k) - w_i(k-1)| / dt over the run, 1/s
        self._prev_weights = None
        self.max_force = 0.0
        self.first_contact = None  # execution time of the first contact, s
        self.has_ns = False
        self._prev_desired = None
        self._last_decoded = None
        self._pending = None

    @property
    def label(self):
        if self.mode == MODE_IMPEDANCE:
            return "impedance"
        if self.fi is not None and self.fi >= POSITION_CONTROL_FI:
            return "position"
        return "TTC"

    @property
    def stack_names(self):
        m = self.last or (self.samples[0] if self.samples else None)
        return list(m.stack_names) if m else []

    @property
    def primitive(self):
        m = self.last or (self.samples[0] if self.samples else None)
        return m.primitive if m else ""

    @property
    def ns_link(self):
        for m in reversed(self.samples):
            if m.ns_link:
                return m.ns_link
        return self.last.ns_link if self.last else ""

    @property
    def had_contact(self):
        return self.contact.n > 0

    def duration(self):
        return (self.last_utime - self.first_utime) * 1e-6 if self.n else 0.0

    def run_samples(self):
        """Decoded samples of the primitive's run (execution_time > 0), else all."""
        s = [m for m in self.samples if m.execution_time > 0.0]
        return s or self.samples


def stack_index(names, lead, second=None):
    """Index of the stack whose first task is `lead` (and second `second`), or None."""
    for i, name in enumerate(names):
        tasks = [t.strip().lower() for t in name.strip("[] ").split(",") if t.strip()]
        if tasks and tasks[0] == lead and (second is None or (len(tasks) > 1 and
                                                              tasks[1] == second)):
            return i
    return None


class LogData:
    """Everything the report uses from one log, read in one pass."""

    def __init__(self, path, ttc_period=0.005, contact_force=2.0):
        self.path = path
        self.name = os.path.splitext(os.path.basename(path))[0]
        self.counts = {}
        self.rejected = {}
        self.demos, self.prims, self.world, self.learner = [], [], [], []
        self.commands = []        # (log timestamp, teach_command_t)
        self.param_sets = []      # (log timestamp, name, value) of fi / fs
        self.runs = []
        self.ttc_total = 0
        self.ttc_decoded = 0
        self.contact_force = contact_force
        self.seconds = 0.0
        t0 = time.time()
        self._read(int(round(ttc_period * 1e6)))
        self.seconds = time.time() - t0

    def placements(self):
        """Parts put down by the simulated gripper (SIM_WORLD parts_placed, 10 Hz): [(utime µs
        of the first SIM_WORLD that shows it, position (m, world))], in order. Empty for a world
        without a part."""
        out, seen = [], 0
        for w in self.world:
            if w.part_present and w.parts_placed > seen:
                seen = w.parts_placed
                out.append((w.utime, tuple(w.last_placed)))
        return out

    @property
    def missed_grasps(self):
        """Closings of the simulated gripper with the part out of reach."""
        return max((w.missed_grasps for w in self.world), default=0)

    @property
    def sensing(self):
        """kitt-sim's sensing of the session as SIM_WORLD says ("ideal", "realistic (seed 1,
        ...)"), "" when the log has no SIM_WORLD (not a lockstep-sim session)."""
        return self.world[-1].sensing if self.world else ""

    @property
    def sensing_preset(self):
        """The first word of sensing ("ideal", "realistic", "custom") or "—"."""
        return self.sensing.split(" ")[0] if self.sensing else "—"

    def _reject(self, channel):
        self.rejected[channel] = self.rejected.get(channel, 0) + 1

    def _read(self, period_us):
        types = {"DEMONSTRATION": (demonstration_t, self.demos),
                 "PRIMITIVE": (primitive_t, self.prims),
                 "SIM_WORLD": (sim_world_t, self.world),
                 "LEARNER_STATUS": (learner_status_t, self.learner)}
        fps = {c: t._get_packed_fingerprint() for c, (t, _) in types.items()}
        cmd_fp = teach_command_t._get_packed_fingerprint()
        fi = fs = None
        run = None
        contact_force = self.contact_force
        for channel, timestamp, data in lcmlog.scan(
                self.path, set(types) | {"TTC_STATUS", "TEACH_COMMAND"}, self.counts):
            if channel == "TTC_STATUS":
                self.ttc_total += 1
                if data[:8] != _TTC_FP:
                    self._reject(channel)
                    continue
                try:
                    p = ttc_peek(data)
                except struct.error:
                    self._reject(channel)
                    continue
                mode = p[1]
                if mode not in RUN_MODES:
                    if run is not None:
                        self._close(run)
                        run = None
                    continue
                if run is not None and (run.mode != mode or p[11] < run.last_exec_time - 1e-9
                                        or p[10] != run.version):
                    self._close(run)
                    run = None
                if run is None:
                    run = Run(len(self.runs) + 1, mode, fi, fs)
                    run.version = p[10]
                    run.first_utime = p[0]
                    self.runs.append(run)
                elif (fi, fs) != (run.fi, run.fs):
                    run.params_changed = True
                self._sample(run, p, data, period_us, contact_force)
            elif channel == "TEACH_COMMAND":
                if data[:8] != cmd_fp:
                    self._reject(channel)
                    continue
                try:
                    c = teach_command_t.decode(data)
                except (ValueError, struct.error, UnicodeDecodeError):
                    self._reject(channel)
                    continue
                self.commands.append((timestamp, c))
                if c.command == teach_command_t.SET_PARAMS:
                    for name, value in zip(c.param_names, c.param_values):
                        if name in ("fi", "fs") and math.isfinite(value):
                            self.param_sets.append((timestamp, name, value))
                            if name == "fi":
                                fi = value
                            else:
                                fs = value
            else:
                cls, out = types[channel]
                if data[:8] != fps[channel]:
                    self._reject(channel)
                    continue
                try:
                    out.append(cls.decode(data))
                except (ValueError, struct.error, UnicodeDecodeError):
                    self._reject(channel)
        if run is not None:
            self._close(run)

    def _sample(self, run, p, data, period_us, contact_force):
        (utime, _, _, weights, desired, force_norm, has_contact, ee_err, has_ns, ns_err, _,
         exec_time, prim_err) = p
        run.n += 1
        if run._prev_weights is not None and len(weights) == len(run._prev_weights[1]):
            dt = (utime - run._prev_weights[0]) * 1e-6
            if dt > 0.0:
                dw = max(abs(a - b) for a, b in zip(weights, run._prev_weights[1])) if weights \
                    else 0.0
                run.weight_rate = max(run.weight_rate, dw / dt)
        run._prev_weights = (utime, weights)
        run.last_utime = utime
        run.last_exec_time = exec_time
        if run._last_decoded is None or utime - run._last_decoded >= period_us:
            try:
                run.samples.append(ttc_status_t.decode(data))
                run._last_decoded = utime
                run._pending = None
                self.ttc_decoded += 1
            except (ValueError, struct.error, UnicodeDecodeError):
                self._reject("TTC_STATUS")
        else:
            run._pending = data
        if exec_time <= 0.0:
            return
        run.n_run += 1
        contact = has_contact or force_norm >= contact_force
        run.prim_end = prim_err
        if contact:
            run.contact.add(ee_err)
            run.prim_contact.add(prim_err)
            if run.first_contact is None:
                run.first_contact = exec_time
        else:
            run.free.add(ee_err)
            run.prim_free.add(prim_err)
        if has_ns:
            run.has_ns = True
            run.ns.add(ns_err)
        if force_norm > run.max_force:
            run.max_force = force_norm
        n = len(weights)
        if len(run.desired) < n:
            run.desired += [0] * (n - len(run.desired))
            run.weight_max += [0.0] * (n - len(run.weight_max))
        if 0 <= desired < n:
            run.desired[desired] += 1
        for i, w in enumerate(weights):
            if w > run.weight_max[i]:
                run.weight_max[i] = w
        if run._prev_desired is not None and desired != run._prev_desired:
            run.transitions += 1
            run.transition_utimes.append(utime)
        run._prev_desired = desired

    def _close(self, run):
        if run._pending is not None:
            try:
                run.samples.append(ttc_status_t.decode(run._pending))
                self.ttc_decoded += 1
            except (ValueError, struct.error, UnicodeDecodeError):
                self._reject("TTC_STATUS")
            run._pending = None
        run.last = run.samples[-1] if run.samples else None

    def count(self, channel):
        return self.counts.get(channel, 0)



def dist(a, b):
    return math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b)))


def interp(ts, vs, t):
    """Linear interpolation of the series vs (tuples) at t; None outside [ts[0], ts[-1]]."""
    if not ts or t < ts[0] or t > ts[-1]:
        return None
    lo, hi = 0, len(ts) - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if ts[mid] <= t:
            lo = mid
        else:
            hi = mid
    if ts[hi] == ts[lo]:
        return vs[lo]
    u = (t - ts[lo]) / (ts[hi] - ts[lo])
    return tuple(a + u * (b - a) for a, b in zip(vs[lo], vs[hi]))




def world_link_distances(log, link, u0, u1):
    """[(utime, [distance per obstacle])] of `link` between utimes u0 and u1."""
    out = []
    for w in log.world:
        if w.utime < u0 or w.utime > u1 or link not in w.link_names or w.num_obstacles == 0:
            continue
        li = w.link_names.index(link)
        row = w.link_obstacle_distance[li * w.num_obstacles:(li + 1) * w.num_obstacles]
        if len(row) == w.num_obstacles:
            out.append((w.utime, list(row)))
    return out


def obstacle_names(log):
    for w in reversed(log.world):
        if w.num_obstacles:
            return [o.name for o in w.obstacles]
    return []


"""An independent forward kinematics for the report: the arm's chain read from its URDF with
Python's XML parser and evaluated with numpy, sharing no code with kitt's C++ kinematics
(core/kinematics). kitt-report uses it to recompute the flange position from LWR_STATUS joint
angles and to flag any disagreement with what the controller reported on TTC_STATUS.

Conventions (URDF): a joint's origin is xyz then rpy (fixed axes: R = Rz(yaw) Ry(pitch)
Rx(roll)), placing the child link in the parent link's frame at q = 0; a revolute or continuous
joint then turns the child about its unit axis by q. The flange is the tip link's origin.
"""
import math
import struct
import xml.etree.ElementTree as ET

import numpy as np

import lcmlog


def _rpy(r, p, y):
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y),
                              math.sin(y))
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _axis_angle(axis, angle):
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def _floats(text, default):
    return [float(v) for v in text.split()] if text else default


class Chain:
    """The serial chain from base to tip of a URDF file."""

    def __init__(self, urdf_path, base="link_0", tip="link_7"):
        root = ET.parse(urdf_path).getroot()
        by_child = {}
        for j in root.findall("joint"):
            by_child[j.find("child").get("link")] = j
        joints, link = [], tip
        while link != base:
            if link not in by_child:
                raise ValueError("%s: no joint leads to link '%s' on the way from '%s' to '%s'"
                                 % (urdf_path, link, tip, base))
            j = by_child[link]
            joints.append(j)
            link = j.find("parent").get("link")
        self.steps = []
        for j in reversed(joints):
            o = j.find("origin")
            xyz = _floats(o.get("xyz") if o is not None else None, [0.0, 0.0, 0.0])
            rpy = _floats(o.get("rpy") if o is not None else None, [0.0, 0.0, 0.0])
            moving = j.get("type") in ("revolute", "continuous")
            a = j.find("axis")
            axis = np.array(_floats(a.get("xyz") if a is not None else None, [1.0, 0.0, 0.0]))
            self.steps.append((np.array(xyz), _rpy(*rpy), axis / np.linalg.norm(axis), moving))
        self.num_joints = sum(1 for s in self.steps if s[3])

    def tip_position(self, q):
        """The tip link's origin in the base frame, m, for joint angles q (rad)."""
        if len(q) != self.num_joints:
            raise ValueError("%d joint angles for a chain of %d joints" % (len(q), self.num_joints))
        R, p, k = np.eye(3), np.zeros(3), 0
        for xyz, rot, axis, moving in self.steps:
            p = p + R @ xyz
            R = R @ rot
            if moving:
                R = R @ _axis_angle(axis, q[k])
                k += 1
        return p


# A disagreement larger than this between the recomputed and the reported flange position is
# flagged, m. Both sides evaluate the same URDF in double precision from the same angles: they
# agree to about 1e-15 m; 1 µm leaves room for another libm and nothing for a wrong frame.
TOLERANCE = 1e-6

_STATUS_HEAD = struct.Struct(">qi")


class CrossCheck:
    """The flange recomputed from LWR_STATUS joint angles against TTC_STATUS, on the
    controller's statuses in @p modes (executions, teach mode) sampled every period_us, each paired with the
    LWR_STATUS of the same utime (the status it answered)."""

    def __init__(self, path, chain, modes, period_us=5000):
        from kitt import lwr_status_t, ttc_status_t  # the build's generated classes
        self.samples = 0
        self.unpaired = 0
        self.undecodable = 0
        self.max_position = 0.0       # |FK(q) - ee_position_measured|, m
        self.max_primitive = 0.0      # | |FK(q) - ee_position_primitive| - ee_primitive_error |, m
        self.worst_utime = None
        recent = {}
        next_us = None
        ttc_fp = ttc_status_t._get_packed_fingerprint()
        lwr_fp = lwr_status_t._get_packed_fingerprint()
        for channel, _, data in lcmlog.scan(path, {"LWR_STATUS", "TTC_STATUS"}):
            if channel == "LWR_STATUS":
                if data[:8] != lwr_fp or len(data) < 20:
                    continue
                utime = _STATUS_HEAD.unpack_from(data, 8)[0]
                recent[utime] = data
                if len(recent) > 64:
                    recent.pop(next(iter(recent)))
                continue
            if data[:8] != ttc_fp:
                continue
            try:
                m = ttc_status_t.decode(data)
            except (ValueError, struct.error, UnicodeDecodeError):
                self.undecodable += 1
                continue
            if m.mode not in modes:
                continue
            if next_us is not None and m.utime < next_us:
                continue
            next_us = m.utime + period_us
            raw = recent.get(m.utime)
            if raw is None:
                self.unpaired += 1
                continue
            try:
                q = lwr_status_t.decode(raw).joint_position_measured
                p = chain.tip_position(q)
            except (ValueError, struct.error):
                self.undecodable += 1
                continue
            d = float(np.linalg.norm(p - np.array(m.ee_position_measured)))
            e = abs(float(np.linalg.norm(p - np.array(m.ee_position_primitive))) -
                    m.ee_primitive_error)
            self.samples += 1
            if max(d, e) > max(self.max_position, self.max_primitive):
                self.worst_utime = m.utime
            self.max_position = max(self.max_position, d)
            self.max_primitive = max(self.max_primitive, e)

    @property
    def agrees(self):
        return self.max_position <= TOLERANCE and self.max_primitive <= TOLERANCE

    def line(self, name):
        """One line for the report."""
        if self.samples == 0:
            return ("%s: no status of an execution or of teach mode paired with an LWR_STATUS of "
                    "the same utime (%d unpaired): not checked" % (name, self.unpaired))
        verdict = ("agree" if self.agrees else
                   "**DISAGREE** (worst at utime %d µs)" % self.worst_utime)
        return ("%s: %d statuses; flange recomputed from LWR_STATUS against "
                "TTC_STATUS: largest difference %.2g m in position, %.2g m in the error against "
                "the primitive (limit %.0e m): %s%s" %
                (name, self.samples, self.max_position, self.max_primitive, TOLERANCE, verdict,
                 "; %d unpaired" % self.unpaired if self.unpaired else "") +
                ("; %d undecodable" % self.undecodable if self.undecodable else ""))

#!/usr/bin/python3
"""kitt-report on synthetic session logs written with the lcm-gen Python classes.

Four logs are built event by event in the LCM log format (lcmlog.write_event): an end-effector
refinement (5 batch demonstrations, FIT, v1, a corrected execution, v2, an execution without
contact), an elbow refinement with an obstacle in SIM_WORLD, a threshold study (fs = 30 N and
fi = fs = 5 N, fi/fs told by TEACH_COMMAND SET_PARAMS) and a controller comparison (TTC,
impedance, position control). Every number the claims table shows is known by construction and
checked, as are the figures and CSV files. Logs that are empty, truncated or garbage must give
a report with "not in this log" / n.a. rows instead of an error.

Run by CTest with KITT_PYTHON_TYPES (generated classes) and KITT_REPORT_DIR (tools/report).
"""
import csv
import math
import os
import random
import re
import shutil
import sys
import tempfile
import unittest

sys.path.insert(0, os.environ["KITT_PYTHON_TYPES"])
sys.path.insert(0, os.environ["KITT_REPORT_DIR"])

import claims  # noqa: E402
import kinematics  # noqa: E402
import kitt_report  # noqa: E402
import lcmlog  # noqa: E402
import sessionlog  # noqa: E402
from kitt import (demonstration_t, lwr_status_t, primitive_t, sim_obstacle_t,  # noqa: E402
                  sim_world_t, teach_command_t, ttc_status_t)

P_BAR = (-0.5, 0.006, 0.027)
STACKS = ["[Tee]", "[Tee,Tic]", "[Tic,Tee]"]
DT = 0.005  # s, TTC_STATUS period of the synthetic logs (the report's default decimation)


class LogWriter:
    def __init__(self, path):
        self.f = open(path, "wb")
        self.n = 0
        self.t = 1_700_000_000_000_000  # log timestamps, µs
        self.sim_us = 0                 # simulated time, µs
        self.seq = 0

    def put(self, channel, msg):
        self.t += 100
        lcmlog.write_event(self.f, self.n, self.t, channel, msg.encode())
        self.n += 1

    def command(self, c, primitive="", **params):
        m = teach_command_t()
        self.seq += 1
        m.utime, m.sequence, m.command, m.primitive = self.sim_us, self.seq, c, primitive
        m.param_names = list(params)
        m.param_values = [float(v) for v in params.values()]
        m.num_params = len(params)
        self.put("TEACH_COMMAND", m)

    def close(self):
        self.f.close()


P_NOM = (-0.6, 0.14, 0.027)  # the demonstrated release position (the paper's p)


def smooth(u):
    u = min(max(u, 0.0), 1.0)
    return u * u * (3 - 2 * u)


def path_point(t, end):
    """A 4 s motion from (-0.45, -0.2, 0.05) to P_NOM, moved to `end` from 2.5 s on (so every
    version agrees before 2.5 s)."""
    s, b = smooth(t / 4.0), smooth((t - 2.5) / 1.5)
    start = (-0.45, -0.2, 0.05)
    return tuple(a + s * (n - a) + b * (e - n) for a, n, e in zip(start, P_NOM, end))


def primitive(name, version, end, n=81, period=0.05, method="phase-gmr"):
    p = primitive_t()
    p.utime, p.name, p.version = 1, name, version
    p.num_states, p.num_mixtures, p.dim = 7, 1, 3
    p.num_transitions = 49
    p.priors = [1.0] + [0.0] * 6
    p.transitions = [0.0] * 49
    p.num_gaussians, p.cov_size = 7, 9
    p.mixture_weights = [1.0] * 7
    p.means = [list(path_point(4.0 * i / 6, end)) for i in range(7)]
    p.covariances = [[1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 1e-4] for _ in range(7)]
    p.time_mean = [0.5] * 7
    p.time_variance = [0.08] * 7
    p.time_space_covariance = [[0.0] * 3 for _ in range(7)]
    p.state_durations = [4.0 / 7] * 7
    p.phase_mean = [(i + 0.5) / 7 for i in range(7)]
    p.phase_variance = [0.002] * 7
    p.phase_space_covariance = [[0.0] * 3 for _ in range(7)]
    p.phase_space_mean = [list(m) for m in p.means]
    p.state_weights = [1.0 / 7] * 7
    p.duration = (n - 1) * period
    p.log_likelihood = 123.0
    p.generation_method = method
    p.sample_period = period
    p.num_samples = n
    p.position = [list(path_point(k * period, end)) for k in range(n)]
    p.velocity = [[0.0] * 3 for _ in range(n)]
    return p


def demonstration(k, end):
    d = demonstration_t()
    d.utime, d.id, d.primitive = 1, "ee-batch-%d" % k, "ee"
    d.kind, d.base_version, d.source = demonstration_t.KIND_BATCH, 0, "test"
    d.correction_start, d.sample_period = -1.0, 0.05
    d.num_samples, d.num_dims, d.dim_names = 81, 3, ["x", "y", "z"]
    d.t = [0.05 * i for i in range(81)]
    d.position = [[c + 0.002 * k for c in path_point(t, end)] for t in d.t]
    return d


def execution(w, *, version, end, mode=ttc_status_t.MODE_EXECUTE, error=lambda t: 0.0005,
              force=lambda t: 0.0, desired=lambda t, f: 0, ns=None, approach=0.5,
              duration=4.5, offset=(0.0, 0.0, 0.0), weight_rate=None):
    """TTC_STATUS of one execution: `approach` s with execution_time 0, then the primitive's
    run. The measured point follows path_point(t, end) + offset; the weights jump to the
    desired stack, or with `weight_rate` move towards it at that many 1/s."""
    steps_a, steps_r = int(round(approach / DT)), int(round(duration / DT)) + 1
    w_now = [1.0, 0.0, 0.0]
    for k in range(steps_a + steps_r):
        t = max(0.0, (k - steps_a) * DT)
        m = ttc_status_t()
        m.utime, m.mode, m.last_command_sequence = w.sim_us, mode, w.seq
        m.num_stacks, m.stack_names = 3, list(STACKS)
        f = force(t) if k >= steps_a else 0.0
        d = desired(t, f) if k >= steps_a else 0
        target = [1.0 if i == d else 0.0 for i in range(3)]
        if weight_rate is None:
            w_now = target
        else:
            step = weight_rate * DT
            w_now = [w + max(-step, min(step, g - w)) for w, g in zip(w_now, target)]
        m.weights = list(w_now)
        m.desired_stack = d
        m.force_external = [f, 0.0, 0.0]
        m.force_norm = f
        m.contact_link = "link_7" if f > 0 else ""
        p = path_point(t, end)
        meas = tuple(a + b for a, b in zip(p, offset))
        e = error(t) if k >= steps_a else 0.0
        m.ee_position_desired = [meas[0] + e, meas[1], meas[2]]
        m.ee_position_measured = list(meas)
        m.ee_position_error = e
        m.ee_position_primitive = list(m.ee_position_desired)
        m.ee_primitive_error = e
        if ns:
            m.ns_link = "link_4"
            m.ns_point_desired = [meas[0], meas[1], meas[2] + 0.3]
            m.ns_point_measured = [meas[0], meas[1] + ns, meas[2] + 0.3]
            m.ns_error = ns
        m.primitive, m.primitive_version = "ee", version
        m.execution_time = t if k >= steps_a else 0.0
        w.put("TTC_STATUS", m)
        w.sim_us += int(DT * 1e6)
    idle(w, 20)


def idle(w, n):
    for _ in range(n):
        m = ttc_status_t()
        m.utime, m.mode, m.num_stacks = w.sim_us, ttc_status_t.MODE_HOME, 3
        m.stack_names, m.weights = list(STACKS), [1.0, 0.0, 0.0]
        w.put("TTC_STATUS", m)
        w.sim_us += int(DT * 1e6)


def world(w, distances):
    m = sim_world_t()
    m.utime = w.sim_us
    o = sim_obstacle_t()
    o.name, o.kind, o.p0, o.p1, o.radius = "pole", sim_obstacle_t.KIND_CAPSULE, [-0.3, -0.2, 0.2], \
        [-0.3, -0.2, 0.9], 0.04
    m.num_obstacles, m.obstacles = 1, [o]
    m.num_links, m.link_names = 2, ["link_3", "link_4"]
    m.num_distances, m.link_obstacle_distance = 2, list(distances)
    w.put("SIM_WORLD", m)


def write_ee_refine(path):
    w = LogWriter(path)
    end1 = P_NOM
    for k in range(5):
        w.put("DEMONSTRATION", demonstration(k, end1))
    w.command(teach_command_t.FIT, "ee")
    w.put("PRIMITIVE", primitive("ee", 1, end1))
    w.command(teach_command_t.SET_PARAMS, fi=5, fs=15)
    w.command(teach_command_t.EXECUTE, "ee")
    # Execution 1: the human pulls from 2 s on; it ends 10 mm beyond p̄ in x.
    execution(w, version=1, end=(P_BAR[0] - 0.010, P_BAR[1], P_BAR[2]),
              force=lambda t: 12.0 if t >= 2.0 else 0.0,
              desired=lambda t, f: 1 if f >= 5 else 0, error=lambda t: 0.004 if t >= 2 else 5e-4)
    w.put("PRIMITIVE", primitive("ee", 2, P_BAR, method="phase-gmr+reference"))
    # Execution 2, no contact: 0.3 mm off in y everywhere (first-3-s change 0.3 mm), release
    # 3 mm from p̄ in x and +1 mm in z.
    w.command(teach_command_t.EXECUTE, "ee")
    execution(w, version=2, end=(P_BAR[0] + 0.003, P_BAR[1] - 0.0003, P_BAR[2] + 0.001),
              offset=(0.0, 0.0003, 0.0))
    w.close()


def write_elbow(path):
    w = LogWriter(path)
    w.command(teach_command_t.SET_PARAMS, fi=5, fs=15)
    # A SIM_WORLD every 0.1 s through both executions.
    # The end-effector primitive stays v3; the elbow's changes between the executions.
    for version, dmin, contact in ((3, 0.02, True), (3, 0.07, False)):
        w.command(teach_command_t.EXECUTE, "ee")
        start = w.sim_us
        world(w, [0.3, 0.5])
        execution(w, version=version, end=P_BAR, ns=0.002,
                  force=(lambda t: 8.0 if 1.0 <= t < 2.0 else 0.0) if contact else
                  (lambda t: 0.0), desired=lambda t, f: 1 if f >= 5 else 0,
                  error=lambda t: 0.0002)
        stop = w.sim_us
        # SIM_WORLD after the fact, in the same simulated clock (the report matches by utime).
        saved = w.sim_us
        for u in range(start, stop, 100_000):
            w.sim_us = u
            frac = (u - start) / (stop - start)
            world(w, [0.3, dmin + 0.2 * abs(frac - 0.5)])
        w.sim_us = saved
    w.close()


def write_thresholds(path):
    w = LogWriter(path)
    # fs = 30 N: pushes up to 25 N stay below fs; [Tee,Tic] only, for 2 s, EE error 5 µm.
    w.command(teach_command_t.SET_PARAMS, fi=5, fs=30)
    w.command(teach_command_t.EXECUTE, "ee")
    execution(w, version=3, end=P_BAR, force=lambda t: 25.0 if 1.0 <= t < 3.0 else 0.0,
              desired=lambda t, f: 0 if f < 5 else (1 if f < 30 else 2), error=lambda t: 5e-6,
              weight_rate=2.0)
    # fi = fs = 5 N: [Tic,Tee] directly; EE error 4 mm during the push (above the 3 mm limit).
    w.command(teach_command_t.SET_PARAMS, fi=5, fs=5)
    w.command(teach_command_t.EXECUTE, "ee")
    execution(w, version=3, end=P_BAR, force=lambda t: 10.0 if 1.0 <= t < 3.0 else 0.0,
              desired=lambda t, f: 0 if f < 5 else 2,
              error=lambda t: 0.004 if 1.0 <= t < 3.0 else 0.001, weight_rate=1.0)
    w.close()


def write_controllers(path):
    w = LogWriter(path)
    w.command(teach_command_t.SET_PARAMS, fi=5, fs=15)
    w.command(teach_command_t.EXECUTE, "ee")
    execution(w, version=3, end=P_BAR, error=lambda t: 0.00001)
    w.command(teach_command_t.EXECUTE, "ee", impedance=1)
    execution(w, version=3, end=P_BAR, mode=ttc_status_t.MODE_IMPEDANCE, error=lambda t: 0.005)
    w.command(teach_command_t.EXECUTE, "ee", impedance=1)
    execution(w, version=3, end=P_BAR, mode=ttc_status_t.MODE_IMPEDANCE, error=lambda t: 0.009,
              force=lambda t: 10.0 if 2.0 <= t < 3.0 else 0.0)
    w.command(teach_command_t.SET_PARAMS, fi=1000, fs=1000)
    w.command(teach_command_t.EXECUTE, "ee")
    execution(w, version=3, end=P_BAR, error=lambda t: 0.0002,
              force=lambda t: 20.0 if 2.0 <= t < 3.0 else 0.0)
    w.close()


def number(text, pattern):
    m = re.search(pattern, text)
    assert m, "%r not in %r" % (pattern, text)
    return float(m.group(1))


class ReportTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="kitt_report_test_")
        cls.logs = {}
        for name, fn in (("ee-refine", write_ee_refine), ("elbow", write_elbow),
                         ("thresholds", write_thresholds), ("controllers", write_controllers)):
            cls.logs[name] = os.path.join(cls.dir, name + ".lcmlog")
            fn(cls.logs[name])
        cls.out = os.path.join(cls.dir, "report")
        rc = kitt_report.main(["--out", cls.out] + list(cls.logs.values()))
        assert rc == 0
        with open(os.path.join(cls.out, "claims.csv"), encoding="utf-8") as f:
            cls.claims = {}
            for row in csv.DictReader(f):
                cls.claims.setdefault(row["key"], []).append(row)
        with open(os.path.join(cls.out, "report.md"), encoding="utf-8") as f:
            cls.report = f.read()

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.dir)

    def claim(self, key, log):
        rows = [r for r in self.claims[key] if r["log"] == log]
        self.assertEqual(len(rows), 1, (key, log, self.claims[key]))
        return rows[0]

    def test_peek_matches_the_generated_decoder(self):
        rng = random.Random(7)
        for _ in range(200):
            m = ttc_status_t()
            m.utime, m.mode, m.last_command_sequence = rng.randrange(1 << 40), rng.randrange(8), \
                rng.randrange(1000)
            m.num_stacks = rng.randrange(1, 5)
            m.stack_names = ["s" * rng.randrange(0, 9) for _ in range(m.num_stacks)]
            m.weights = [rng.random() for _ in range(m.num_stacks)]
            m.desired_stack = rng.randrange(m.num_stacks)
            m.force_norm = rng.random() * 30
            m.contact_link = rng.choice(["", "link_7", "link_4"])
            m.ee_position_error = rng.random()
            m.ee_primitive_error = rng.random()
            m.ns_link = rng.choice(["", "link_4"])
            m.ns_error = rng.random()
            m.primitive = rng.choice(["", "ee", "a-long-primitive-name"])
            m.primitive_version = rng.randrange(100)
            m.execution_time = rng.random() * 10
            p = sessionlog.ttc_peek(m.encode())
            self.assertEqual(p, (m.utime, m.mode, m.last_command_sequence, tuple(m.weights),
                                 m.desired_stack, m.force_norm, bool(m.contact_link),
                                 m.ee_position_error, bool(m.ns_link), m.ns_error,
                                 m.primitive_version, m.execution_time, m.ee_primitive_error))

    def test_batch_fit(self):
        c = self.claim("batch", "ee-refine")
        self.assertEqual(c["result"], "PASS")
        self.assertIn("L = 7, M = 1, 5 batch demonstrations", c["measured"])

    def test_reach_first_seconds_and_z(self):
        c = self.claim("reach", "ee-refine")
        self.assertEqual(c["result"], "PASS")
        self.assertIn("execution 2 (v2 = 1 refinements, no contact)", c["measured"])
        # Release at p̄ + (3, -0.3 + 0.3, 1) mm: sqrt(9 + 1) = 3.16 mm.
        self.assertAlmostEqual(number(c["measured"], r": ([\d.]+) mm"), math.sqrt(10), places=1)
        c = self.claim("first3", "ee-refine")
        self.assertEqual(c["result"], "PASS")
        # 0.3 mm offset in y, compared before execution 1's contact at 2 s.
        self.assertAlmostEqual(number(c["measured"], r": ([\d.]+) mm"), 0.3, places=2)
        self.assertIn("0–2.00 s", c["measured"])
        c = self.claim("z", "ee-refine")
        self.assertEqual(c["result"], "PASS")
        self.assertAlmostEqual(number(c["measured"], r"p̄'s z: ([-\d.]+) mm"), 1.0, places=1)
        self.assertAlmostEqual(number(c["measured"], r"([-\d.]+) mm from v1's end z"), 1.0,
                               places=1)
        # Without a refined execution the Fig. 3 claims are not evaluated on a log.
        for key in ("reach", "first3", "z"):
            self.assertEqual([r["log"] for r in self.claims[key]], ["ee-refine"])

    def test_elbow(self):
        c = self.claim("elbow", "elbow")
        self.assertEqual(c["result"], "PASS")
        # The last execution (no contact): closest 0.07 m, EE error 0.2 mm.
        self.assertIn("execution 2 (v3)", c["measured"])
        self.assertAlmostEqual(number(c["measured"], r"link_4 ([\d.]+) cm"), 7.0, places=0)
        self.assertAlmostEqual(number(c["measured"], r"EE error ([\d.]+) mm"), 0.2, places=2)

    def test_thresholds(self):
        c = self.claim("fs30", "thresholds")
        self.assertEqual(c["result"], "PASS")
        self.assertIn("[T_ic, T_ee] in 0 steps", c["measured"])
        self.assertAlmostEqual(number(c["measured"], r"\[T_ee, T_ic\] desired ([\d.]+) s"), 2.0,
                               delta=0.01)
        self.assertAlmostEqual(number(c["measured"], r"in contact ([\d.]+) mm"), 0.005, places=4)
        c = self.claim("fifs5", "thresholds")
        self.assertEqual(c["result"], "PASS")
        # 2 s of 10 N: [Tic,Tee] desired for 2 s (400 steps at 200 Hz).
        self.assertAlmostEqual(number(c["measured"], r"\[T_ic, T_ee\] desired ([\d.]+) s"), 2.0,
                               delta=0.01)
        # The weights move at 2 /s and 1 /s.
        c = self.claim("smooth", "thresholds")
        self.assertEqual(c["result"], "PASS")
        self.assertAlmostEqual(number(c["measured"], r"weight rate ([\d.]+) /s"), 2.0, places=6)
        self.assertIn("(execution 1)", c["measured"])
        # A jump of the weights (the ee-refine log's first execution: 1 in one 5 ms step).
        log = sessionlog.LogData(self.logs["ee-refine"])
        v = claims.check_smooth([r for r in log.runs if r.transitions])
        self.assertEqual(v.result, "FAIL")
        self.assertAlmostEqual(v.value, 1.0 / DT, places=6)
        c = self.claim("fifs5err", "thresholds")
        self.assertEqual(c["result"], "FAIL")
        self.assertAlmostEqual(number(c["measured"], r"max EE error ([\d.]+) mm against the primitive"),
                               4.0, places=2)

    def test_controllers(self):
        c = self.claim("impedance", "controllers")
        self.assertEqual(c["result"], "PASS")
        self.assertAlmostEqual(number(c["measured"], r"([\d.]+)×"), 500.0, places=1)
        with open(os.path.join(self.out, "controllers_fig6_summary.csv"), encoding="utf-8") as f:
            rows = {(r["controller"], r["contact"]): r for r in csv.DictReader(f)}
        self.assertAlmostEqual(float(rows[("position", "1")]["max"]), 0.0002)
        self.assertAlmostEqual(int(rows[("position", "1")]["steps"]), 200, delta=1)
        self.assertAlmostEqual(int(rows[("impedance", "1")]["steps"]), 200, delta=1)
        self.assertEqual(int(rows[("TTC", "1")]["steps"]), 0)

    def test_claims_without_data_are_not_applicable(self):
        # Every claim has a row; the impedance comparison only in 'controllers'.
        self.assertEqual(set(self.claims), {c.key for c in claims.CLAIMS})
        self.assertNotIn("section failed", self.report)

    def test_files(self):
        for name in ["report.md", "claims.csv", "ee-refine_fig2_ee.png", "ee-refine_fig2_ee_v1.csv",
                     "ee-refine_fig3_refinement.png", "ee-refine_fig3_refinement.csv",
                     "ee-refine_fig3_summary.csv", "elbow_fig4_elbow.png",
                     "elbow_fig4_elbow.csv", "elbow_fig4_distance.csv",
                     "controllers_fig6_tracking.png", "controllers_fig6_tracking.csv",
                     "controllers_fig6_summary.csv", "thresholds_fig7_weights.png",
                     "thresholds_fig7_weights.csv", "thresholds_runs.csv", "elbow_world.png"]:
            p = os.path.join(self.out, name)
            self.assertTrue(os.path.isfile(p) and os.path.getsize(p) > 0, name)
        with open(os.path.join(self.out, "thresholds_fig7_weights.csv"), encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
        self.assertEqual({(r["fi"], r["fs"]) for r in rows}, {("5.0", "30.0"), ("5.0", "5.0")})

    def test_raw_refinement_beside_the_engineered_one(self):
        out = os.path.join(self.dir, "raw")
        self.assertEqual(kitt_report.main(["--no-figures", "--out", out, self.logs["ee-refine"],
                                           "--raw", self.logs["elbow"]]), 0)
        with open(os.path.join(out, "report.md"), encoding="utf-8") as f:
            text = f.read()
        self.assertIn("## Engineered against raw refinement", text)
        rows = [line for line in text.splitlines() if line.startswith("| Fig. 3: the robot reaches")]
        self.assertEqual(len(rows), 2, rows)  # the claims table and the refinement table
        cells = [c.strip() for c in rows[1].split("|")]
        self.assertIn("3.2 mm", cells[4])
        self.assertEqual(cells[5], "**PASS**")
        self.assertEqual(cells[6], "not in the raw logs")  # the elbow log refines no 'ee'
        self.assertEqual(cells[7], "**n.a.**")

    def test_console_screenshots_or_why_not(self):
        shots = os.path.join(self.dir, "shots")
        os.makedirs(shots)
        with open(os.path.join(shots, "console_view.png"), "wb") as f:
            f.write(b"\x89PNG")
        with open(os.path.join(shots, "shots.txt"), "w", encoding="utf-8") as f:
            f.write("console_view.png\tthe 3-D view at t = 3.20 s\n")
        out = os.path.join(self.dir, "with_shots")
        self.assertEqual(kitt_report.main(["--out", out, "--console-shots", shots, "--no-figures",
                                           self.logs["elbow"]]), 0)
        with open(os.path.join(out, "report.md"), encoding="utf-8") as f:
            text = f.read()
        self.assertIn("The 3-D view at t = 3.20 s:\n\n![the 3-D view at t = 3.20 s]"
                      "(../shots/console_view.png)", text)
        os.remove(os.path.join(shots, "shots.txt"))
        with open(os.path.join(shots, "not_taken.txt"), "w", encoding="utf-8") as f:
            f.write("kitt-console-shots: chromium not found (./kitt test installs chromium)\n")
        self.assertEqual(kitt_report.main(["--out", out, "--console-shots", shots, "--no-figures",
                                           self.logs["elbow"]]), 0)
        with open(os.path.join(out, "report.md"), encoding="utf-8") as f:
            text = f.read()
        self.assertIn("kitt-console screenshots: not taken: kitt-console-shots: chromium not found",
                      text)
        self.assertNotIn("![", text)

    def test_damaged_and_empty_logs(self):
        out = os.path.join(self.dir, "damaged")
        empty = os.path.join(self.dir, "empty.lcmlog")
        open(empty, "wb").close()
        garbage = os.path.join(self.dir, "garbage.lcmlog")
        with open(garbage, "wb") as f:
            f.write(bytes(random.Random(3).randrange(256) for _ in range(5000)))
        truncated = os.path.join(self.dir, "truncated.lcmlog")
        with open(self.logs["ee-refine"], "rb") as f:
            blob = f.read()
        with open(truncated, "wb") as f:
            f.write(blob[:len(blob) // 3 + 17])
        # A log whose TTC_STATUS events are cut in the middle of their payload.
        cut = os.path.join(self.dir, "cut.lcmlog")
        with open(cut, "wb") as f:
            for channel, ts, data in lcmlog.scan(self.logs["elbow"]):
                lcmlog.write_event(f, 0, ts, channel, data[:40] if channel == "TTC_STATUS" and
                                   ts % 3 == 0 else data)
        self.assertEqual(kitt_report.main(["--out", out, empty, garbage, truncated, cut]), 0)
        with open(os.path.join(out, "report.md"), encoding="utf-8") as f:
            text = f.read()
        self.assertIn("not in this log", text)
        self.assertNotIn("section failed", text)
        self.assertIn("undecodable: TTC_STATUS", text)


LWR_URDF = os.path.join(os.environ["KITT_REPORT_DIR"], "..", "..", "robots", "lwr4plus.urdf")


class IndependentKinematicsTest(unittest.TestCase):
    """tools/report/kinematics.py: the chain at poses whose flange is known by hand from the
    URDF's joint origins, and the cross-check's flag on a log whose reported flange is off."""

    def test_known_poses(self):
        chain = kinematics.Chain(LWR_URDF)
        self.assertEqual(chain.num_joints, 7)
        # Upright: the joint origins' heights 0.102 + 0.2085 + 0.1915 + 0.2085 + 0.1915 + 0.1985
        # + 0.078 m.
        p = chain.tip_position([0.0] * 7)
        for got, want in zip(p, (0.0, 0.0, 1.1785)):
            self.assertAlmostEqual(got, want, places=12)
        # A2 (axis -y) at +90 degrees lays everything above it (0.868 m from 0.3105 m high)
        # along -x.
        p = chain.tip_position([0.0, math.pi / 2, 0, 0, 0, 0, 0])
        for got, want in zip(p, (-0.868, 0.0, 0.3105)):
            self.assertAlmostEqual(got, want, places=12)
        # A1 then turns that about z: +90 degrees puts it along -y.
        p = chain.tip_position([math.pi / 2, math.pi / 2, 0, 0, 0, 0, 0])
        for got, want in zip(p, (0.0, -0.868, 0.3105)):
            self.assertAlmostEqual(got, want, places=12)
        with self.assertRaises(ValueError):
            chain.tip_position([0.0] * 6)

    def write(self, path, offset_at=None, offset=0.001):
        chain = kinematics.Chain(LWR_URDF)
        w = LogWriter(path)
        rng = random.Random(5)
        for k in range(200):
            w.sim_us = 1000 * k
            q = [rng.uniform(-1.0, 1.0) for _ in range(7)]
            s = lwr_status_t()
            s.utime, s.num_joints = w.sim_us, 7
            s.joint_position_measured = q
            for name in ("joint_velocity_estimated", "joint_position_commanded",
                         "joint_position_ipo", "joint_torque_measured",
                         "joint_torque_commanded", "joint_torque_external"):
                setattr(s, name, [0.0] * 7)
            w.put("LWR_STATUS", s)
            m = ttc_status_t()
            m.utime, m.mode = w.sim_us, ttc_status_t.MODE_EXECUTE
            m.num_stacks, m.stack_names, m.weights = 3, STACKS, [1.0, 0.0, 0.0]
            p = list(chain.tip_position(q))
            if k == offset_at:
                p[1] += offset
            m.ee_position_measured = p
            m.ee_position_primitive = [p[0] + 0.003, p[1], p[2]]
            m.ee_primitive_error = 0.003
            m.num_joints, m.tau_bias, m.contact_threshold = 7, [0.0] * 7, [1.0] * 7
            w.put("TTC_STATUS", m)
        w.close()
        return chain

    def test_the_cross_check_agrees_and_flags_a_millimetre(self):
        d = tempfile.mkdtemp(prefix="kitt_kinematics_test_")
        try:
            good, bad = os.path.join(d, "good.lcmlog"), os.path.join(d, "bad.lcmlog")
            chain = self.write(good)
            self.write(bad, offset_at=150)
            modes = (ttc_status_t.MODE_EXECUTE,)
            c = kinematics.CrossCheck(good, chain, modes, period_us=1000)
            self.assertEqual(c.samples, 200)
            self.assertTrue(c.agrees, c.line("good"))
            self.assertLess(c.max_position, 1e-12)
            c = kinematics.CrossCheck(bad, chain, modes, period_us=1000)
            self.assertFalse(c.agrees)
            self.assertAlmostEqual(c.max_position, 0.001, places=9)
            self.assertEqual(c.worst_utime, 150000)
            self.assertIn("DISAGREE", c.line("bad"))
            # The report says so under its claims table.
            out = os.path.join(d, "report")
            self.assertEqual(kitt_report.main(["--no-figures", "--out", out, "--urdf", LWR_URDF,
                                               good, bad]), 0)
            with open(os.path.join(out, "report.md"), encoding="utf-8") as f:
                text = f.read()
            self.assertIn("- good: 40 statuses", text)
            self.assertRegex(text, r"- bad: \d+ statuses.*\*\*DISAGREE\*\*")
        finally:
            shutil.rmtree(d)


if __name__ == "__main__":
    unittest.main(verbosity=2)

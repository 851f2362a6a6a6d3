#!/usr/bin/python3
"""Every claim check of tools/report/claims.py fails on a session broken on purpose.

The sessions are the demo's scenarios with one thing changed each, run by kitt-session on its
lossless bus in a private network namespace (root), from the learner store of a good session
(the session test's snapshots, given by KITT_CLAIMS_STORES, or made here):

  batch      the learner re-fits the five demonstrations      batch fails
             with 5 states instead of 7
  eta0       ee-refine with eta = 0 (corrections ignored),   reach fails
             one corrected execution
  nosplice   ee-refine without the reference splice          first3 fails (the HMM alone moves
                                                             the motion before the correction)
  zhand      ee-refine, the hand pulls 20 mm above p̄         z fails
  norefine   elbow-refine with no correction long enough
             to count (min_correction_time 1000 s), one      elbow fails (no null-space primitive)
             corrected execution
  thresholds four executions: (5, 15) judged as fi = fs;     fifs5, fs30, smooth, fifs5err fail
             (5, 5) judged as fs = 30 N (fi = fs); a hard
             switch (ttc_pole 1000 1/s: 99 % in 8 ms instead
             of 0.84 s); k_ee = 1 1/s instead of 20
  stiff      impedance with 10x the stiffness (damping       impedance fails
             ratio kept), the two executions without contact

The check functions are called on the executions chosen by position (the selection by
SET_PARAMS values would, rightly, not apply a claim to a session that does not claim it).
The same checks pass on the good session (session_test, ThePapersClaimsHold).

Environment (set by CTest): KITT_BIN (kitt executables), KITT_SOURCE (project root),
KITT_PYTHON_TYPES, KITT_REPORT_DIR; optional KITT_CLAIMS_STORES.
"""
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

sys.path.insert(0, os.environ["KITT_PYTHON_TYPES"])
sys.path.insert(0, os.environ["KITT_REPORT_DIR"])

import claims  # noqa: E402
import sessionlog  # noqa: E402

BIN = os.environ["KITT_BIN"]
SOURCE = os.environ["KITT_SOURCE"]


def scenario(name):
    with open(os.path.join(SOURCE, "scenarios", name + ".yaml"), encoding="utf-8") as f:
        return f.read()


def replace(text, old, new, count=None):
    n = text.count(old)
    assert n and (count is None or n == count), (old, n)
    return text.replace(old, new)


class Variant:
    """One kitt-session run of variant scenario texts from a copy of a store."""

    def __init__(self, root, name, texts, store=None):
        self.name, self.dir = name, os.path.join(root, name)
        os.makedirs(self.dir)
        self.store = os.path.join(self.dir, "store")
        if store:
            shutil.copytree(store, self.store)
        files = []
        for k, text in enumerate(texts):
            path = os.path.join(self.dir, "scenario%d.yaml" % k)
            with open(path, "w", encoding="utf-8") as f:
                f.write(text)
            files.append(path)
        self.out = open(os.path.join(self.dir, "session.out"), "w")
        self.proc = subprocess.Popen(
            [os.path.join(BIN, "kitt-session"), "--netns", "--relay", "--sensing", "ideal",
             "--run-dir", self.dir,
             "--store", self.store] + files, stdout=self.out, stderr=subprocess.STDOUT)

    def wait(self):
        rc = self.proc.wait()
        self.out.close()
        if rc != 0:
            with open(os.path.join(self.dir, "session.out"), encoding="utf-8") as f:
                raise AssertionError("%s: kitt-session exited %d:\n%s" % (self.name, rc, f.read()))

    def log(self, scenario_name):
        return sessionlog.LogData(os.path.join(self.dir, scenario_name + ".lcmlog"))


def executions(log, primitive=None):
    return [r for r in log.runs if r.last and r.n_run and (primitive is None or
                                                           r.primitive == primitive)]


def blocks(text, key):
    """The text before the list under `key:` and that list's items (each "  - name: ..." block)."""
    head, rest = text.split(key + ":\n", 1)
    items = ["  - name: " + b for b in rest.split("  - name: ")[1:]]
    return head + key + ":\n", items


def keep(text, key, names):
    """text with only the items of the list under `key:` whose names are in `names`."""
    head, items = blocks(text, key)
    kept = [b for b in items if b.split("\n", 1)[0][len("  - name: "):] in names]
    assert len(kept) == len(names), (names, len(kept))
    return head + "".join(kept)


def part(root, name, phases, sim_name, interactions):
    """Scenario `name` with only `phases`, its kitt-sim scenario `sim_name` with only
    `interactions` (written into root)."""
    with open(os.path.join(SOURCE, "scenarios", sim_name), encoding="utf-8") as f:
        sim = f.read()
    sim = (keep(sim, "interactions", interactions) if interactions
           else blocks(sim, "interactions")[0].rstrip("\n") + " []\n")
    path = os.path.join(root, "part_" + sim_name)
    with open(path, "w", encoding="utf-8") as f:
        f.write(sim)
    return replace(keep(scenario(name), "phases", phases), "scenarios/" + sim_name, path, 1)


def refit_variant():
    """A FIT of 'ee' with 5 states from the five demonstrations in the store (batch's, whose
    header, sim and controller it keeps): no motion needed."""
    text = scenario("batch")
    head = text[:text.index("phases:\n")]
    return head + """phases:
  - name: primitives
    until: {primitive_version: {name: ee, at_least: 1}}
    timeout: 30
  - name: five states
    send: [{command: SET_PARAMS, params: {states: 5}}]
    until: {sim_time: 0.1}
    timeout: 30
  - name: batch fit with five states
    send: [{command: FIT, primitive: ee}]
    until: {primitive_version: {name: ee, increase: 1}}
    timeout: 60
"""


def thresholds_variant(root):
    """thresholds.yaml with four executions, (fi, fs) and gains as the docstring says, and the
    simulated push repeated for the fourth."""
    text = scenario("thresholds")
    first = "  - name: fi = 5 N, fs = 5 N\n"
    head, rest = text.split(first, 1)
    block = first + rest.split("  - name: fi = 5 N, fs = 30 N\n", 1)[0]
    blocks = []
    for k, params in enumerate(["fi: 5, fs: 15", "fi: 5, fs: 5", "fi: 5, fs: 5, ttc_pole: 1000",
                                "fi: 5, fs: 5, ttc_pole: 10, k_ee: 1"], 1):
        b = replace(block, "{fi: 5, fs: 5}", "{%s}" % params, 1)
        b = replace(b, "name: fi = 5 N, fs = 5 N", "name: variant %d" % k, 1)
        b = replace(b, "lets go 1", "lets go %d" % k, 1)
        b = replace(b, "after execution 1", "after execution %d" % k, 1)
        blocks.append(b)
    with open(os.path.join(SOURCE, "scenarios", "sim_thresholds.yaml"), encoding="utf-8") as f:
        sim = f.read()
    third = sim[sim.index("  - name: elbow_fi5_fs15\n"):]
    fourth = replace(third, "name: elbow_fi5_fs15", "name: elbow_4", 1)
    fourth = replace(fourth, "after: elbow_fi5_fs30", "after: elbow_fi5_fs15", 1)
    sim_path = os.path.join(root, "sim_thresholds_4.yaml")
    with open(sim_path, "w", encoding="utf-8") as f:
        f.write(sim.rstrip("\n") + "\n" + fourth)
    return replace(head, "scenarios/sim_thresholds.yaml", sim_path, 1) + "".join(blocks)


def good_stores(root):
    """The stores after batch, after ee-refine and after elbow-refine: the session test's
    snapshots (KITT_CLAIMS_STORES=BATCH:EE:ELBOW), else made here."""
    given = os.environ.get("KITT_CLAIMS_STORES")
    if given:
        return given.split(":")
    stores = []
    for name in ("batch", "ee-refine", "elbow-refine"):
        v = Variant(root, "good-" + name, [scenario(name)], stores[-1] if stores else None)
        v.wait()
        stores.append(os.path.join(root, "store-" + name))
        shutil.copytree(v.store, stores[-1])
    return stores


class BrokenSessions(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        if os.geteuid() != 0:
            raise AssertionError("the broken-session test needs root for its private namespace")
        cls.root = tempfile.mkdtemp(prefix="kitt_claims_broken_")
        store_batch, store_ee, store_elbow = good_stores(cls.root)
        ee = scenario("ee-refine")
        sim_ee = os.path.join(cls.root, "sim_ee_refine_z.yaml")
        with open(os.path.join(SOURCE, "scenarios", "sim_ee_refine.yaml"), encoding="utf-8") as f:
            text = replace(f.read(), "[-0.5000, 0.0060, 0.0270]", "[-0.5000, 0.0060, 0.0470]")
        with open(sim_ee, "w", encoding="utf-8") as f:
            f.write(text)
        thresholds = thresholds_variant(cls.root)
        # Where a claim fails after one corrected execution as after three, the variant keeps
        # one (and the simulated hand's first correction): eta = 0 ignores every correction,
        # and without refinement no correction counts.
        one = ["parameters", "corrected execution 1", "the human lets go 1",
               "home after execution 1", "execution without the human"]
        # ee-refine's grasp is taught by a touch first; the part is put down at the end.
        ee_one = part(cls.root, "ee-refine", one + ["the part is put down"],
                      "sim_ee_refine.yaml", ["grasp_touch", "correction_1"])
        elbow_one = part(cls.root, "elbow-refine",
                         ["parameters", "the original motion", "the human lets go 0",
                          "home after execution 0"] + one[1:],
                         "sim_elbow_refine.yaml", ["elbow_away_1"])
        # The impedance claim compares the two executions without contact: only they run, with
        # no simulated hand.
        impedance_free = part(cls.root, "impedance",
                              ["primitives", "TTC without contact", "the human lets go 3",
                               "home after execution 3", "impedance control without contact"],
                              "sim_impedance.yaml", [])
        variants = [
            ("batch", [refit_variant()], store_batch),
            ("eta0", [replace(ee_one, "{eta: 0.9}", "{eta: 0}", 1)], store_batch),
            ("nosplice", [replace(ee, "{eta: 0.9}}", "{eta: 0.9, splice: 0}}", 1)], store_batch),
            ("zhand", [replace(ee, "scenarios/sim_ee_refine.yaml", sim_ee, 1)], store_batch),
            ("norefine", [replace(replace(elbow_one, "{fi: 5, fs: 15}}",
                                          "{fi: 5, fs: 15, min_correction_time: 1000}}", 1),
                                  ", primitive_version: {name: null_space, increase: 1}}", "}",
                                  1)], store_ee),
        ]
        # The threshold and impedance variants need the null-space primitive of elbow-refine.
        variants += [
            ("thresholds", [thresholds], store_elbow),
            ("stiff", [replace(impedance_free, "{fi: 5, fs: 15}",
                               "{fi: 5, fs: 15, impedance_stiffness: 2000}", None)], store_elbow),
        ]
        cls.v = {}
        # Two sessions at a time (the machine's cores); each is gated, so load changes nothing.
        pending = list(variants)
        running = []
        while pending or running:
            while pending and len(running) < 2:
                name, texts, store = pending.pop(0)
                running.append(Variant(cls.root, name, texts, store))
            v = running.pop(0)
            v.wait()
            cls.v[v.name] = v
        cls.ok = True

    @classmethod
    def tearDownClass(cls):
        if getattr(cls, "ok", False):
            shutil.rmtree(cls.root, ignore_errors=True)

    def assertFails(self, verdict):
        print("%s: %s" % (self.id().split(".")[-1], verdict.measured))
        self.assertIs(verdict.ok, False, verdict.measured)

    def test_batch_with_five_states(self):
        log = self.v["batch"].log("batch")
        fitted = [p for p in log.prims if p.name == "ee"]
        self.assertTrue(fitted)
        self.assertEqual(fitted[-1].version, 2)
        self.assertEqual(fitted[-1].num_states, 5)
        # The five batch demonstrations are the store's (batch's), not in this log.
        self.assertFails(claims.check_batch(fitted[-1], claims.BATCH_DEMONSTRATIONS))

    def test_reach_with_eta_zero(self):
        runs = executions(self.v["eta0"].log("ee-refine"), "ee")
        self.assertEqual(len(runs), 2)
        self.assertEqual(runs[-1].version - runs[0].version, 1)  # refined (with eta = 0)
        self.assertFails(claims.check_reach(runs[0], runs[-1], sessionlog.P_BAR))

    def test_place_with_eta_zero(self):
        # With eta = 0 the refinement ignores the correction: the release the correction taught
        # follows the primitive, which still ends at p, so the part goes down there and not
        # where the human put it.
        log = self.v["eta0"].log("ee-refine")
        placements = log.placements()
        self.assertEqual(len(placements), 2)
        self.assertFails(claims.check_place(placements, executions(log), log.missed_grasps))

    def test_first_three_seconds_without_the_splice(self):
        runs = executions(self.v["nosplice"].log("ee-refine"), "ee")
        self.assertEqual(len(runs), 4)
        self.assertFails(claims.check_first3(runs[0], runs[1:]))
        # What the HMM refinement alone gives for the other Fig. 3 claims (reported, not judged).
        print("without the splice: %s; %s" % (
            claims.check_reach(runs[0], runs[-1], sessionlog.P_BAR).measured,
            claims.check_z(runs[-1], sessionlog.P_BAR).measured))

    def test_z_with_a_hand_above_the_target(self):
        runs = executions(self.v["zhand"].log("ee-refine"), "ee")
        self.assertEqual(len(runs), 4)
        self.assertFails(claims.check_z(runs[-1], sessionlog.P_BAR))

    def test_elbow_without_refinement(self):
        log = self.v["norefine"].log("elbow-refine")
        runs = executions(log)
        self.assertEqual(len(runs), 3)  # the original, one corrected, one without the human
        self.assertTrue(any(w.human_active for w in log.world))  # the hand did push the elbow
        self.assertFalse(any(p.name != "ee" for p in log.prims))  # nothing taught to the elbow
        self.assertFails(claims.check_elbow(log, runs[-1]))

    def test_thresholds(self):
        log = self.v["thresholds"].log("thresholds")
        runs = executions(log)
        self.assertEqual(len(runs), 4)
        self.assertEqual([(r.fi, r.fs) for r in runs], [(5.0, 15.0), (5.0, 5.0), (5.0, 5.0),
                                                        (5.0, 5.0)])
        with self.subTest("fifs5 on fi < fs"):
            self.assertFails(claims.check_fifs5([runs[0]]))
        with self.subTest("fs30 on fi = fs"):
            self.assertFails(claims.check_fs30([runs[1]]))
        with self.subTest("smooth with a hard switch"):
            self.assertFails(claims.check_smooth([runs[2]]))
        with self.subTest("fifs5err with a weak EE task"):
            self.assertFails(claims.check_fifs5err([runs[3]]))

    def test_impedance_with_stiff_gains(self):
        log = self.v["stiff"].log("impedance")
        runs = executions(log)
        self.assertEqual([r.label for r in runs], ["TTC", "impedance"])
        self.assertFalse(runs[0].had_contact or runs[1].had_contact)
        self.assertFails(claims.check_impedance([runs[1]], [runs[0]]))


if __name__ == "__main__":
    unittest.main(verbosity=2)

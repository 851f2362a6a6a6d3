"""The paper's claims judged on session logs: the one oracle of kitt-report's claims table and of
the session test (tests/integration/session, through `kitt-report --claims-json`).

Each claim has a check function over explicitly chosen executions (Run objects of
sessionlog.LogData) that returns a Verdict, and a selection rule that picks those executions
from a log by what the log says about them (the fi, fs of SET_PARAMS, the mode, contact, the
primitive's versions). The broken-variant test (tests/integration/session/claims_broken_test.py)
calls the check functions on executions of deliberately broken sessions, chosen by position, and
expects them to fail.

Limits. The sessions are reproducible (the same build gives the same numbers), so each limit is
about twice the value measured in `./kitt demo` (noted as "measured"), or a limit with a stated
physical reason where that is tighter. Measured values are those of scenarios/*.yaml on the
simulator with ideal sensing.
"""
import sessionlog
from sessionlog import MODE_EXECUTE, FIRST_WINDOW, dist, interp

# Fig. 2: the batch fit of scenarios/batch.yaml (the learner's defaults and the scenario's count).
BATCH_STATES, BATCH_MIXTURES, BATCH_DEMONSTRATIONS = 7, 1, 5
# Fig. 3. The paper says the robot reaches p̄ after three refinements; measured 1.9 mm.
LIMIT_REACH = 0.004            # m
LIMIT_REFINEMENTS = 3
# Two executions of the same reference differ by at most the sum of their tracking errors
# (measured 0.17 mm free-motion EE error each): 0.35 mm. Measured 0.000 mm (see first3 below).
LIMIT_FIRST_3S = 0.00035       # m
# p and p̄ share z (paper Sec. V-B); measured −1.1 mm.
LIMIT_Z = 0.002                # m
# Fig. 4: the claim's clearance (measured 8.2 cm for the null-space link; the original motion
# passes at 1.9 mm) and the EE error (measured 0.17 mm).
LIMIT_ELBOW_CLEARANCE = 0.05   # m
LIMIT_ELBOW_EE_ERROR = 0.00035  # m
# Fig. 7, fs = 30 N: measured 1.613 s of [T_ee, T_ic] desired (half of it required: the
# interaction was inserted) and 0.005 mm EE error during the push (T_ic in the null space of
# T_ee).
MIN_FS30_NULL_SPACE_TIME = 0.8  # s
LIMIT_FS30_CONTACT_EE_ERROR = 0.00001  # m
# Fig. 7, fi = fs = 5 N: measured 1.516 s of [T_ic, T_ee] desired; the weight of [T_ee, T_ic]
# stays 0 (measured 0.000: a transition through it would show as a weight).
MIN_FIFS5_TOP_TIME = 0.7  # s
LIMIT_FIFS5_MIDDLE_WEIGHT = 0.01
# Fig. 7, fi = fs = 5 N, tasks not in conflict: the paper's "no practical effect", taken as
# 3 mm. Not reproduced: measured 52 mm against the primitive while T_ic leads (0.17 mm once the
# push ends). The simulated hand pulls the elbow 6 cm along a straight line tangent to its
# self-motion at the first touch, while the self-motion is a circle that moves with the
# primitive; with [T_ic, T_ee] the elbow goes where the hand pulls and the 6-D T_ee, in the 4
# dimensions T_ic leaves on 7 joints, pays for every part of that pull off the self-motion.
# (Against the controller's reference, which followed the end effector in any contact before
# issue 18, the same run gave 2.70 mm and stayed 57 mm off the primitive to the end.)
LIMIT_THRESHOLD_EE_ERROR = 0.003  # m
# Fig. 6: measured 911x; half of it.
LIMIT_IMPEDANCE_RATIO = 450.0
# TTC (Sec. IV-A, Eqs. (1)-(5)): a change of the desired stack moves the barycentric weights
# continuously. The largest |dw_i/dt| between two statuses; for the repeated pole p and order s
# of controller/ttc.hpp it is p s^s e^-s / s! (2.7 /s at p = 10 /s, s = 2), measured 2.7 /s;
# the limit is twice that. A hard switch moves a weight by 1 in one 1 ms step (1000 /s).
LIMIT_WEIGHT_RATE = 5.4        # 1/s

# Sec. V-A: grasp and release taught by touch. An execution without the human puts the part
# down where the human last put it down (batch: by the taught release's end offset, measured
# 0.0 mm; ee-refine: where the refined primitive ends, measured 0.5 mm, 2.1 mm with the raw
# refinement). In ee-refine the part goes down where the learned motion ends, so the limit is
# the reach claim's.
LIMIT_PLACE = LIMIT_REACH     # m
# A placement belongs to the execution that ended at most this long before SIM_WORLD shows it
# (SIM_WORLD comes every 0.1 s).
PLACE_AFTER_RUN = 0.2         # s

POSITION_CONTROL_FI = sessionlog.POSITION_CONTROL_FI


class Verdict:
    """measured: the text of the table; value: the number compared; ok: True, False, or None when
    the executions hold nothing to judge."""

    def __init__(self, measured, ok, value=None):
        self.measured, self.ok, self.value = measured, ok, value

    @property
    def result(self):
        return "n.a." if self.ok is None else ("PASS" if self.ok else "FAIL")


class Claim:
    def __init__(self, key, text, limit):
        self.key, self.text, self.limit = key, text, limit


CLAIMS = [
    Claim("batch", "Fig. 2: batch fit of 'ee' from 5 demonstrations, 7 states, 1 Gaussian",
          "L = %d, M = %d, %d demonstrations" % (BATCH_STATES, BATCH_MIXTURES,
                                                 BATCH_DEMONSTRATIONS)),
    Claim("reach", "Fig. 3: the robot reaches p̄ after three refinements",
          "release ≤ %.0f mm from p̄ after ≤ %d refinements" % (LIMIT_REACH * 1e3,
                                                               LIMIT_REFINEMENTS)),
    Claim("first3", "Fig. 3: the first 3 s (before the interaction) stay unchanged",
          "< %.2f mm vs the first execution" % (LIMIT_FIRST_3S * 1e3)),
    Claim("z", "Fig. 3: z is not changed by the teaching",
          "release z within %.0f mm of p̄'s (= p's) z" % (LIMIT_Z * 1e3)),
    Claim("elbow", "Fig. 4: after the elbow refinements both tasks run and the obstacle is "
          "avoided", "a null-space primitive runs, elbow ≥ %.0f cm from the obstacle, EE error "
          "≤ %.2f mm" % (LIMIT_ELBOW_CLEARANCE * 1e2, LIMIT_ELBOW_EE_ERROR * 1e3)),
    Claim("fs30", "Fig. 7: fs = 30 N keeps T_ic in the null space of T_ee",
          "[T_ee, T_ic] desired ≥ %.1f s, [T_ic, T_ee] never, EE error in contact < %.3f mm" %
          (MIN_FS30_NULL_SPACE_TIME, LIMIT_FS30_CONTACT_EE_ERROR * 1e3)),
    Claim("fifs5", "Fig. 7: fi = fs = 5 N gives T_ic the first priority directly",
          "[T_ic, T_ee] desired ≥ %.1f s, [T_ee, T_ic] weight ≤ %g" %
          (MIN_FIFS5_TOP_TIME, LIMIT_FIFS5_MIDDLE_WEIGHT)),
    Claim("fifs5err", "Fig. 7: fi = fs = 5 N, tasks not in conflict: EE tracking error",
          "< %.0f mm" % (LIMIT_THRESHOLD_EE_ERROR * 1e3)),
    Claim("place", "Sec. V-A: grasp and release taught by touch; the robot then picks the "
          "part and puts it down where it was taught to",
          "no missed grasp; an execution without the human puts the part down ≤ %.0f mm from "
          "where the human last put it" % (LIMIT_PLACE * 1e3)),
    Claim("smooth", "Sec. IV-A: TTC switches stacks smoothly",
          "stack switches happen; every weight changes ≤ %.1f /s" % LIMIT_WEIGHT_RATE),
    Claim("impedance", "Fig. 6: impedance control tracks worse than TTC also without contact",
          "impedance EE error ≥ %.0f× TTC's (RMS, no contact)" % LIMIT_IMPEDANCE_RATIO),
]


def stacks(run):
    """Indices of [T_ic, T_ee] and [T_ee, T_ic] in the run's stacks (None when absent)."""
    names = run.stack_names
    return (sessionlog.stack_index(names, "tic", "tee"),
            sessionlog.stack_index(names, "tee", "tic"))


def _count(run, i):
    return run.desired[i] if i is not None and i < len(run.desired) else 0


def _time(run, i):
    """Time the stack i was desired, s: its steps times the run's status period."""
    if run.n < 2:
        return 0.0
    period = (run.last_utime - run.first_utime) * 1e-6 / (run.n - 1)
    return _count(run, i) * period


def _wmax(run, i):
    return run.weight_max[i] if i is not None and i < len(run.weight_max) else 0.0


def _ee_max(run):
    """The largest EE error of the run against the executed primitive's own reference
    (ttc_status_t.ee_primitive_error), m: the claims measure how far the arm is from the taught
    motion, not from the controller's reference, which follows a hand on the end effector."""
    return max(run.prim_free.max, run.prim_contact.max)


def _idx(runs):
    return ", ".join(str(r.index) for r in runs)


# ---------------------------------------------------------------------------------- checks


def check_batch(primitive, num_batch):
    ok = (primitive.num_states == BATCH_STATES and primitive.num_mixtures == BATCH_MIXTURES and
          num_batch == BATCH_DEMONSTRATIONS)
    return Verdict("v%d: L = %d, M = %d, %d batch demonstrations" %
                   (primitive.version, primitive.num_states, primitive.num_mixtures, num_batch), ok,
                   primitive.num_states)


def first_window_change(first, run):
    """Largest distance of run's measured flange to first's at the same execution time, over
    0–FIRST_WINDOW and before either execution's first contact: (change m, window end s)."""
    end = FIRST_WINDOW
    for c in (first.first_contact, run.first_contact):
        if c is not None:
            end = min(end, c)
    s0 = first.run_samples()
    ts0 = [m.execution_time for m in s0]
    ps0 = [tuple(m.ee_position_measured) for m in s0]
    change = 0.0
    for m in run.run_samples():
        if m.execution_time > end:
            break
        q = interp(ts0, ps0, m.execution_time)
        if q is not None:
            change = max(change, dist(tuple(m.ee_position_measured), q))
    return change, end


def check_reach(first, run, target):
    rel = tuple(run.last.ee_position_measured)
    d3 = dist(rel, target)
    refinements = run.version - first.version
    ok = d3 <= LIMIT_REACH and 0 < refinements <= LIMIT_REFINEMENTS and not run.had_contact
    return Verdict("execution %d (v%d = %d refinements, %s): %.1f mm (x–y %.1f mm)" %
                   (run.index, run.version, refinements,
                    "with contact" if run.had_contact else "no contact", 1e3 * d3,
                    1e3 * dist(rel[:2], target[:2])), ok, d3)


def check_first3(first, refined):
    """refined: the executions of refined versions after first."""
    changes = [(r,) + first_window_change(first, r) for r in refined]
    if not changes:
        return Verdict("no refined execution", None)
    r, ch, w = max(changes, key=lambda c: c[1])
    over = ("execution %d" % refined[0].index if len(refined) == 1 else
            "executions %d–%d" % (refined[0].index, refined[-1].index))
    return Verdict("largest over %s: %.3f mm (execution %d, 0–%.2f s)" %
                   (over, 1e3 * ch, r.index, w), ch < LIMIT_FIRST_3S, ch)


def check_z(run, target, prims=None, v0=None):
    """z of run's release against p̄'s; prims (the log's 'ee' versions) add context only."""
    dz = run.last.ee_position_measured[2] - target[2]
    extra = []
    base = [p for p in (prims or []) if p.version == v0 and p.dim >= 3 and p.num_samples]
    if base:
        b = base[0]
        extra.append("%.1f mm from v%d's end z" %
                     (1e3 * (run.last.ee_position_measured[2] - b.position[-1][2]), v0))
    return Verdict("release z of execution %d − p̄'s z: %.1f mm%s" %
                   (run.index, 1e3 * dz, "".join("; " + e for e in extra)),
                   abs(dz) < LIMIT_Z, dz)


def link_min_distance(log, run, link):
    ds = sessionlog.world_link_distances(log, link, run.first_utime, run.last_utime)
    return min(min(d) for _, d in ds) if ds else None


def check_elbow(log, run, default_link="link_4"):
    link = run.ns_link or default_link
    mind = link_min_distance(log, run, link)
    if mind is None:
        return Verdict("execution %d: no obstacle distances of %s" % (run.index, link), None)
    ee = _ee_max(run)
    ok = (run.has_ns and not run.had_contact and mind >= LIMIT_ELBOW_CLEARANCE and
          ee <= LIMIT_ELBOW_EE_ERROR)
    return Verdict("execution %d (v%d%s%s): %s %.1f cm from the obstacle, EE error %.2f mm" %
                   (run.index, run.version, "" if run.has_ns else ", no null-space primitive",
                    ", with contact" if run.had_contact else "", link, 1e2 * mind, 1e3 * ee), ok,
                   mind)


def check_fs30(runs):
    n_top = sum(_count(r, stacks(r)[0]) for r in runs)
    t_mid = sum(_time(r, stacks(r)[1]) for r in runs)
    w = max(_wmax(r, stacks(r)[0]) for r in runs)
    f = max(r.max_force for r in runs)
    err = max(r.prim_contact.max for r in runs)
    ok = n_top == 0 and t_mid >= MIN_FS30_NULL_SPACE_TIME and err < LIMIT_FS30_CONTACT_EE_ERROR
    return Verdict("executions %s: [T_ee, T_ic] desired %.3f s, [T_ic, T_ee] in %d steps (max "
                   "weight %.3f), EE error in contact %.4f mm (max ‖f_e‖ %.1f N)" %
                   (_idx(runs), t_mid, n_top, w, 1e3 * err, f), ok, n_top)


def check_fifs5(runs):
    n_mid = sum(_count(r, stacks(r)[1]) for r in runs)
    t_top = sum(_time(r, stacks(r)[0]) for r in runs)
    w_mid = max(_wmax(r, stacks(r)[1]) for r in runs)
    ok = t_top >= MIN_FIFS5_TOP_TIME and w_mid <= LIMIT_FIFS5_MIDDLE_WEIGHT
    return Verdict("executions %s: [T_ic, T_ee] desired %.3f s; [T_ee, T_ic] in %d steps, max "
                   "weight %.3f" % (_idx(runs), t_top, n_mid, w_mid), ok, w_mid)


def check_fifs5err(runs):
    err = max(_ee_max(r) for r in runs)
    moved = max(max(r.free.max, r.contact.max) for r in runs)
    end = max(r.prim_end for r in runs)
    return Verdict("executions %s: max EE error %.2f mm against the primitive (%.2f mm against "
                   "the controller's reference), %.2f mm at the end" %
                   (_idx(runs), 1e3 * err, 1e3 * moved, 1e3 * end),
                   err < LIMIT_THRESHOLD_EE_ERROR, err)


def check_smooth(runs):
    """runs: TTC executions in which the desired stack changed."""
    switched = [r for r in runs if r.transition_utimes]
    if not switched:
        return Verdict("no stack switch in executions %s" % _idx(runs), None)
    r = max(switched, key=lambda x: x.weight_rate)
    switches = sum(len(x.transition_utimes) for x in switched)
    return Verdict("executions %s, %d switches: largest weight rate %.2f /s (execution %d)" %
                   (_idx(switched), switches, r.weight_rate, r.index),
                   r.weight_rate <= LIMIT_WEIGHT_RATE, r.weight_rate)


def check_impedance(impedance_runs, ttc_runs):
    imp, ttc = sessionlog.ErrStats(), sessionlog.ErrStats()
    for r in impedance_runs:
        imp.merge(r.free)
    for r in ttc_runs:
        ttc.merge(r.free)
    if not imp.n or not ttc.n:
        return Verdict("no contact-free steps of both controllers", None)
    ratio = imp.rms() / ttc.rms() if ttc.rms() > 0 else float("inf")
    return Verdict("RMS without contact: impedance %.2f mm, TTC %.4f mm: %.1f×" %
                   (1e3 * imp.rms(), 1e3 * ttc.rms(), ratio), ratio >= LIMIT_IMPEDANCE_RATIO, ratio)


# ---------------------------------------------------------------------------------- selection


def check_place(placements, runs, missed):
    """placements: LogData.placements(); runs: the log's executions; missed: grasps missed.
    The last placement at the end of an execution without contact against the one before it
    (the human's)."""
    def autonomous(t):
        return any(r.last_utime is not None and not r.had_contact and
                   0 <= t - r.last_utime <= PLACE_AFTER_RUN * 1e6 for r in runs)
    k = [i for i, (t, _) in enumerate(placements) if i > 0 and autonomous(t)]
    if not k:
        return Verdict("no part put down by an execution without the human", None)
    i = k[-1]
    d = dist(placements[i][1], placements[i - 1][1])
    return Verdict("placement %d of %d (no contact) %.1f mm from placement %d; %d missed "
                   "grasp(s)" % (i + 1, len(placements), 1e3 * d, i, missed),
                   d <= LIMIT_PLACE and missed == 0, d)


def evaluate(log, target=sessionlog.P_BAR, elbow_link="link_4"):
    """Every claim the log holds data for: [(key, Verdict)], in CLAIMS order."""
    out = []
    runs = [r for r in log.runs if r.last]
    # batch: the last fitted version of 'ee' and the batch demonstrations of the log.
    batch = [d for d in log.demos if d.primitive == "ee" and
             d.kind == sessionlog.demonstration_t.KIND_BATCH]
    fitted = [p for p in log.prims if p.name == "ee" and
              not p.generation_method.endswith("+reference")]
    if batch and fitted:
        out.append(("batch", check_batch(fitted[-1], len(batch))))
    # Fig. 3: executions of 'ee' in TTC, where a later one runs a refined version.
    ee = [r for r in runs if r.mode == MODE_EXECUTE and r.primitive == "ee"]
    if ee:
        first = ee[0]
        refined = [r for r in ee if r.version > first.version]
        if refined:
            free = [r for r in refined if not r.had_contact and
                    r.version - first.version <= LIMIT_REFINEMENTS]
            if free:
                out.append(("reach", check_reach(first, free[-1], target)))
            out.append(("first3", check_first3(first, refined)))
            last = ([r for r in refined if not r.had_contact] or refined)[-1]
            prims = [p for p in log.prims if p.name == "ee"]
            out.append(("z", check_z(last, target, prims, first.version)))
    # Fig. 4: the last execution with a null-space primitive and without contact.
    ns_free = [r for r in runs if r.has_ns and not r.had_contact]
    if ns_free:
        v = check_elbow(log, ns_free[-1], elbow_link)
        if v.ok is not None:
            out.append(("elbow", v))
    # Fig. 7: TTC executions by their (fi, fs) from SET_PARAMS.
    ttc = [r for r in runs if r.mode == MODE_EXECUTE and r.n_run]
    fs30 = [r for r in ttc if r.fs == 30.0 and not r.params_changed]
    if fs30:
        out.append(("fs30", check_fs30(fs30)))
    eq5 = [r for r in ttc if r.fi == 5.0 and r.fs == 5.0 and not r.params_changed]
    if eq5:
        out.append(("fifs5", check_fifs5(eq5)))
        out.append(("fifs5err", check_fifs5err(eq5)))
    placements = log.placements()
    if placements:
        v = check_place(placements, runs, log.missed_grasps)
        if v.ok is not None:
            out.append(("place", v))
    studied = [r for r in ttc if r.fi is not None and r.fs is not None and
               r.fi < POSITION_CONTROL_FI and not r.params_changed]
    if studied:
        v = check_smooth(studied)
        if v.ok is not None:
            out.append(("smooth", v))
    # Fig. 6: impedance and TTC executions of one log without contact ("also without contact":
    # after a push the reference has moved, so those executions are not free tracking).
    imp = [r for r in runs if r.n_run and r.label == "impedance" and not r.had_contact]
    ttc_only = [r for r in runs if r.n_run and r.label == "TTC" and not r.had_contact]
    if imp and ttc_only:
        v = check_impedance(imp, ttc_only)
        if v.ok is not None:
            out.append(("impedance", v))
    return out

#!/usr/bin/env python3
"""Writes the session scenarios of the paper's experiments and the simulated human of each:
scenarios/<name>.yaml (the session's phases, for kitt-session) and scenarios/sim_<name>.yaml
(obstacles and the human, for kitt-sim).

Task (robot base frame, m): pick at G = [-0.45, -0.20, 0.05], place at the paper's release
position p = [-0.6, 0.14, 0.027] (Saveriano et al. 2015, Sec. V-B), lifting to about 0.25 m in
between. The arm starts at the task's home configuration Q_G, whose flange is at G pointing
down (scenarios/robot_task.yaml for kitt-sim, scenarios/controller_task.yaml for HOME), so that
every execution starts where the primitive starts.

batch: Each demonstration: the human first brings the flange to G (not recorded), then the
session starts the recording and the human drags the flange G -> lift -> over p -> p in about
8.5 s, holds it there for 1 s and lets go; then the session stops the recording. Variation: via points by up to 3 cm, lift height
0.22-0.30 m, timing by up to 0.6 s, drawn from random.Random(2015).

ee-refine: the release target moves to p_bar = [-0.5, 0.006, 0.027] m. In each of three
executions the human takes the flange 3.2 s into the execution, carries it over p_bar at the lift
height (0.26 m) by 7 s and puts it down on p_bar by 10.5 s (when the primitive comes to rest),
then holds it there until after the execution ends. The hand is a spring-damper (1500 N/m, 40 N s/m) with an
integral push (1000 N/(m s)): it pushes harder while the arm does not follow, its force limit
growing from 3 N at 8 N/s to 25 N, so fi = 5 N and fs = 15 N are crossed as in the paper. The
learner refines 'ee' after each (forgetting factor eta = 0.9: the paper leaves eta open, and
(1 - eta)^3 must bring 167 mm of displacement under 5 mm); the arm goes home between executions;
a last execution has no human.

elbow-refine: a pole next to the elbow's path (the original motion passes it within 1 cm); the
human pushes the forearm away from it in three executions, the learner teaches and refines a
null-space primitive, then both primitives run without the human (details at POLE below).

thresholds: the same elbow teaching, one execution each with (fi, fs) = (5, 5), (5, 30) and
(5, 15) N (details at THRESHOLDS below).

impedance: the refined primitive under position control (TTC with fi = 100 N), the Cartesian
impedance controller and TTC, with and without a 5 cm sideways pull on the flange; kitt-sim in
torque mode (details at IMPEDANCE_RUNS below).

Run from the project root: python3 tools/scenarios/make_scenarios.py
"""
import random

G = [-0.45, -0.20, 0.05]
P = [-0.60, 0.14, 0.027]
P_BAR = [-0.50, 0.006, 0.027]
# Flange at G pointing down, near the robot's standard home in the null space (numerical IK).
Q_G = [0.4531, 1.0969, -0.0444, -1.6874, 0.1124, 0.3598, 0.3276]
SEED = 2015
# batch: the hand holds the flange at p for HOLD s before letting go, so that every
# demonstration ends at rest at its target (the primitive's last state is the release).
HOLD = 1.0
# ee-refine: the hand takes the flange CORRECTION_START s into the execution, carries it over
# p_bar at the lift height (at OVER_AT s into the execution) and puts it down there at
# DOWN_AT s, when the primitive itself comes to rest (its duration is the demonstrations'
# 10.5 s): the release moves, the lift and the timing of the descent stay as taught. Times in
# the sim's path are from the moment the hand takes the flange.
CORRECTION_START = 3.2
LIFT = 0.26
P_BAR_OVER = [P_BAR[0], P_BAR[1], LIFT]
OVER_AT = 7.0
DOWN_AT = 10.8
OVER_TIME = OVER_AT - CORRECTION_START
DOWN_TIME = DOWN_AT - CORRECTION_START
# A firm grip: at fs = 15 N the hand yields 15 / 4000 m = 3.75 mm to the robot's own reference.
HAND_STIFFNESS = 4000
HOLD_UNTIL = DOWN_TIME + 0.8  # the hand holds p_bar until after the execution ends
N = 5
# Grasp and release taught by touch (paper Sec. V-A). batch: after the fit, the part lies at
# PART, GRASP_SHIFT from where the demonstrations started; the robot waits to be touched (the
# human brings the flange from p to the part and lets go: the grasp), closes the gripper and
# runs the primitive from there; at its end it waits again (the human takes the flange from
# the primitive's end to RELEASE and lets go: the release) and opens the gripper; then one
# execution without the human picks the feeder's next part and puts it down at the taught
# release. ee-refine: the part lies at G; the human lifts the flange 2 cm and sets it back
# (the touch that teaches the grasp), and the first correction teaches the release
# (controller/README.md, "Grasp and release").
GRASP_SHIFT = [0.03, 0.02, 0.0]
PART = [G[i] + GRASP_SHIFT[i] for i in range(3)]
RELEASE_SHIFT = [0.0, -0.04, 0.0]
RELEASE = [P[i] + RELEASE_SHIFT[i] for i in range(3)]
TOUCH_LIFT = 0.02


def v(p):
    return "[%.4f, %.4f, %.4f]" % tuple(p)


# The first phase of a teaching scenario: the paper's thresholds and our forgetting factor, and
# the 'ee' primitive of an earlier scenario in the store.
PARAMETERS_PHASE = ["  - name: parameters",
                    "    send:",
                    "      - {command: SET_PARAMS, params: {fi: 5, fs: 15}}   # controller",
                    "      - {command: SET_PARAMS, params: {eta: 0.9}}        # learner",
                    "    until: {primitive_version: {name: ee, at_least: 1}}",
                    "    timeout: 30"]


# The world files of ./kitt demo's scenarios run with realistic sensing: biased and noisy
# external torques, a model error, cycle jitter, a hand that grips along the link, trembles and
# reacts late (sim/README.md, "Sensing"). ./kitt demo runs them once more with --sensing ideal
# for the report's side-by-side claims table.
SENSING = ["# Realistic sensing and hand (sim/README.md, \"Sensing\"); kitt-sim --sensing ideal",
           "# replaces it.",
           "sensing: realistic"]
DEMO_WORLDS = ("sim_batch.yaml", "sim_ee_refine.yaml", "sim_elbow_refine.yaml",
               "sim_thresholds.yaml", "sim_impedance.yaml")


# The last phase of a session with a part: SIM_WORLD (10 Hz) shows it put down.
PART_DOWN_PHASE = ["  - name: the part is put down",
                   "    until: {sim_time: 0.3}",
                   "    timeout: 30"]


def touch(name, cue, path, tolerance, duration, after=None):
    """A touch of the flange on the session's cue, 0.5 s after it (the robot waits in
    WAIT_GRASP / WAIT_RELEASE, teach mode): the hand takes the flange and follows `path` (the
    waypoints after the start), then lets go."""
    return (["  - name: " + name] + (["    after: " + after] if after else []) +
            ["    cue: " + cue,
             "    link: link_7",
             "    start: {time: 0.5}",
             "    pull:",
             "      path:",
             "        - {t: 0.0, p: start}"] + ["        - " + w for w in path] +
            ["    stiffness: 1000",
             "    damping: 40",
             "    integral: 1000",
             "    force: {initial: 10, max: 40, rate: 20}",
             "    end: {tolerance: %g, duration: %g}" % (tolerance, duration)])


def part_lines(position):
    """A world's part for the simulated gripper (kitt-sim's `part:` block)."""
    return ["part: {position: %s, radius: 0.02}" % v(position)]


def write(name, lines):
    """Writes scenarios/NAME (run from the project root); a demo world gets the sensing block
    after its header comment."""
    # The part goes before the lists (a tool that keeps some interactions keeps it).
    part = [line for line in lines if line.startswith("part:")]
    if part:
        lines = [line for line in lines if not line.startswith("part:")]
        k = lines.index("interactions:")
        lines = lines[:k] + part + lines[k:]
    if name in DEMO_WORLDS:
        k = next(i for i, line in enumerate(lines) if not line.startswith("#"))
        lines = lines[:k] + SENSING + lines[k:]
    with open("scenarios/" + name, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")


def session_header(name, description, sim_args):
    """The top of a session file: its name, description, the processes' arguments."""
    return ["name: " + name,
            "description: " + description,
            "sim: [--config, scenarios/robot_task.yaml, %s]" % sim_args,
            "controller: [--config, scenarios/controller_task.yaml]",
            "phases:"]


def main():
    rng = random.Random(SEED)
    sim = ["# Generated by tools/scenarios/make_scenarios.py (seed %d): do not edit by hand." % SEED,
           "# Five kinesthetic demonstrations of a pick-and-place for the batch fit (see that",
           "# script for the task). The controller is in teach mode; the human pulls the flange.",
           "interactions:"]
    prev = None
    for k in range(1, N + 1):
        lift = rng.uniform(0.22, 0.30)
        j = lambda: rng.uniform(-0.03, 0.03)  # noqa: E731
        t1 = 2.0 + rng.uniform(-0.3, 0.3)
        t2 = t1 + 4.0 + rng.uniform(-0.6, 0.6)
        t3 = t2 + 2.5 + rng.uniform(-0.3, 0.3)
        via1 = [G[0] + j(), G[1] + j(), lift]
        via2 = [P[0] + j(), P[1] + j(), lift + rng.uniform(-0.02, 0.02)]
        # The arm starts at G; before each later demonstration the human brings it back.
        if prev:
            sim += ["  - name: approach_%d" % k,
                    "    after: %s" % prev,
                    "    link: link_7",
                    "    start: {time: 1.0}",
                    "    pull: {target: %s}" % v(G),
                    "    stiffness: 400",
                    "    damping: 30",
                    "    force: {initial: 10, max: 40, rate: 20}",
                    "    end: {tolerance: 0.01, duration: 15}"]
        sim += ["  - name: demonstration_%d" % k]
        if prev:
            sim += ["    after: approach_%d" % k]
        sim += ["    link: link_7",
                "    start: {time: 1.0}",
                "    pull:",
                "      path:",
                "        - {t: 0.0, p: %s}" % v(G),
                "        - {t: %.2f, p: %s}" % (t1, v(via1)),
                "        - {t: %.2f, p: %s}" % (t2, v(via2)),
                "        - {t: %.2f, p: %s}" % (t3, v(P)),
                "        - {t: %.2f, p: %s}" % (t3 + HOLD, v(P)),
                # The integral push takes the arm through the controller's 2 N dead band
                # (which alone would stop it 2 mm short of p at 1000 N/m).
                "    stiffness: 1000",
                "    damping: 40",
                "    integral: 1000",
                "    force: {initial: 10, max: 40, rate: 20}",
                "    end: {tolerance: 0.002, duration: %.1f}" % (t3 + HOLD + 4.0)]
        prev = "demonstration_%d" % k
    # The touches that teach the grasp and the release, each on the session's cue: the
    # robot waits in WAIT_GRASP / WAIT_RELEASE (teach mode) for them.
    # The human lets go once the flange is on the part: teach mode's 2 N dead band leaves it a
    # few mm short of the hand's aim, within the part's 2 cm.
    sim += touch("grasp_touch", "grasp", ["{t: 2.5, p: %s}" % v([PART[0], PART[1], 0.22]),
                                          "{t: 5.0, p: %s}" % v(PART),
                                          "{t: 5.5, p: %s}" % v(PART)], 0.005, 12, after=prev)
    sim += touch("release_touch", "release", ["{t: 2.0, p: %s}" % v(RELEASE),
                                              "{t: 2.5, p: %s}" % v(RELEASE)], 0.005, 8,
                 after="grasp_touch")
    sim += part_lines(PART)
    write("sim_batch.yaml", sim)

    ses = ["# Generated by tools/scenarios/make_scenarios.py: do not edit by hand.",
           "# Batch learning (paper Fig. 2): five kinesthetic demonstrations in teach mode, then the",
           "# learner fits the 'ee' primitive (7 states, 1 Gaussian per state)."]
    ses += session_header("batch", "five kinesthetic demonstrations of a pick-and-place, batch fit "
                          "of 'ee'", "--scenario, scenarios/sim_batch.yaml")
    ses += ["  - name: teach mode",
           "    send: [{command: TEACH}]",
           "    until: {controller_mode: TEACH}",
           "    timeout: 30"]
    for k in range(1, N + 1):
        if k > 1:
            ses += ["  - name: bring the arm to the grasp position %d" % k,
                    "    until: {human_idle: true}",
                    "    timeout: 120"]
        ses += ["  - name: demonstration %d" % k,
                "    send: [{command: RECORD_START, primitive: ee}]",
                "    until: {human_idle: true}",
                "    timeout: 120",
                "  - name: end of demonstration %d" % k,
                "    send: [{command: RECORD_STOP, primitive: ee}]",
                "    until: {demonstrations: {primitive: ee, count: 1}}",
                "    timeout: 30"]
    ses += ["  - name: batch fit",
            "    send: [{command: FIT, primitive: ee}]",
            "    until: {primitive_version: {name: ee, increase: 1}}",
            "    timeout: 60",
            "  - name: leave teach mode",
            "    send: [{command: STOP}]",
            "    until: {controller_mode: IDLE}",
            "    timeout: 30",
            "  - name: grasp taught by touch",
            "    send:",
            "      - {command: SET_PARAMS, params: {touch_targets: 1}}",
            "      - {command: EXECUTE, primitive: ee}",
            "      - {cue: grasp}",
            "    until: {controller_mode: WAIT_RELEASE}",
            "    timeout: 120",
            "  - name: release taught by touch",
            "    send: [{cue: release}]",
            "    until: {controller_mode: IDLE, human_inactive: true}",
            "    timeout: 60",
            "  - name: execution with the taught grasp and release",
            "    send: [{command: EXECUTE, primitive: ee}]",
            "    until: {execution_finished: true}",
            "    timeout: 120",
            PART_DOWN_PHASE[0], PART_DOWN_PHASE[1], PART_DOWN_PHASE[2]]
    write("batch.yaml", ses)

    with open("scenarios/robot_task.yaml", "w", encoding="utf-8") as f:
        f.write("# Generated by tools/scenarios/make_scenarios.py: the LWR 4+ starting at the task's\n"
                "# home, flange at the grasp position G = %s pointing down.\n"
                "urdf: ../robots/lwr4plus.urdf\nbase_link: link_0\ntip_link: link_7\n"
                "home: %s\n" % (v(G), Q_G))
    with open("scenarios/controller_task.yaml", "w", encoding="utf-8") as f:
        f.write("# Generated by tools/scenarios/make_scenarios.py: robots/controller.yaml's values,\n"
                "# with HOME at the task's home (flange at the grasp position G = %s).\n"
                "home: %s\n"
                "# The way home between executions at twice robots/controller.yaml's peak joint\n"
                "# speed: a third of the LWR 4+'s slowest joint limit (A1, A2: 1.92 rad/s), and\n"
                "# 4 s instead of 8 s of every scenario's simulated time per return.\n"
                "home_speed: 0.6\n" % (v(G), Q_G))

    iterations = 3
    sim = ["# Generated by tools/scenarios/make_scenarios.py: do not edit by hand.",
           "# End-effector refinement (paper Fig. 3): the human corrects three executions toward",
           "# p_bar = %s, each from 3 s into the execution, for 8.5 s." % v(P_BAR),
           "interactions:"]
    # The touch that teaches the grasp: the human lifts the flange and sets it back on the part.
    sim += touch("grasp_touch", "grasp", ["{t: 0.6, p: start, offset: %s}" %
                                          v([0.0, 0.0, TOUCH_LIFT]),
                                          "{t: 1.2, p: start}", "{t: 1.7, p: start}"], 0.003, 3)
    for k in range(1, iterations + 1):
        sim += ["  - name: correction_%d" % k,
                "    after: %s" % ("correction_%d" % (k - 1) if k > 1 else "grasp_touch")]
        # The arm is faster than 3 cm/s from about 1.2 s into the execution (the demonstrations
        # start with a rest); the approach to the primitive's start stays below 2 cm/s.
        sim += ["    link: link_7",
                "    start: {moving_for: %.1f, speed: 0.03, from: {point: %s, within: 0.03}}"
                % (CORRECTION_START - 1.2, v(G)),
                "    pull:",
                "      path:",
                "        - {t: 0.0, p: start}",
                "        - {t: %.2f, p: %s}" % (OVER_TIME, v(P_BAR_OVER)),
                "        - {t: %.2f, p: %s}" % (DOWN_TIME, v(P_BAR)),
                "        - {t: %.2f, p: %s}" % (HOLD_UNTIL, v(P_BAR)),
                "    stiffness: %d" % HAND_STIFFNESS,
                "    damping: 60",
                "    integral: 1000",
                "    force: {initial: 3, max: 25, rate: 8}",
                "    progress: {window: 0.2, min: 0.002}",
                "    end: {tolerance: 0.0005, duration: %.1f}" % (HOLD_UNTIL + 0.5)]
    sim += part_lines(G)
    write("sim_ee_refine.yaml", sim)
    ses = ["# Generated by tools/scenarios/make_scenarios.py: do not edit by hand.",
           "# End-effector refinement (paper Fig. 3); needs the 'ee' primitive of 'batch' (same store)."]
    ses += session_header("ee-refine", "three corrected executions toward p_bar, a refinement after "
                          "each, then one without the human",
                          "--scenario, scenarios/sim_ee_refine.yaml")
    ses += [line.replace("{fi: 5, fs: 15}}  ", "{fi: 5, fs: 15, touch_targets: 1}}")
            for line in PARAMETERS_PHASE]
    for k in range(1, iterations + 1):
        ses += execution_phases("corrected execution %d" % k, "{execution_finished: true, "
                                "primitive_version: {name: ee, increase: 1}}", k,
                                after=["{cue: grasp}"] if k == 1 else None)
    ses += ["  - name: execution without the human",
            "    send: [{command: EXECUTE, primitive: ee}]",
            "    until: {execution_finished: true}",
            "    timeout: 120"] + PART_DOWN_PHASE
    write("ee-refine.yaml", ses)

    impedance()
    elbow()


# impedance (paper Fig. 6): the refined 'ee' primitive under three controllers. With contact the
# human takes the flange CONTACT_START s into the execution and pulls it CONTACT_OFFSET m
# sideways for CONTACT_HOLD s (3 N, pushing harder up to 20 N while the arm does not follow);
# without contact nobody touches the arm. Position control = TTC with fi = 100 N (the
# interaction is never inserted). Order: position, impedance (with contact), TTC, impedance
# (without), TTC with contact last, since it teaches a refinement of 'ee'.
CONTACT_START = 4.0
CONTACT_OFFSET = [0.0, 0.05, 0.0]
CONTACT_HOLD = 3.0
IMPEDANCE_RUNS = [
    # (phase name, controller (fi, fs), impedance, contact)
    ("position control with contact", (100, 200), False, True),
    ("impedance control with contact", (5, 15), True, True),
    ("TTC without contact", (5, 15), False, False),
    ("impedance control without contact", (5, 15), True, False),
    ("TTC with contact", (5, 15), False, True),
]


def impedance():
    sim = ["# Generated by tools/scenarios/make_scenarios.py: do not edit by hand.",
           "# Position control, impedance control and TTC (paper Fig. 6): the human pulls the",
           "# flange %.0f cm sideways from %.1f s into the executions with contact." %
           (100 * max(abs(c) for c in CONTACT_OFFSET), CONTACT_START),
           "interactions:"]
    prev, watched = None, 0
    for k, (_, _, _, contact) in enumerate(IMPEDANCE_RUNS):
        if not contact:
            watched += 1
            continue
        target = "[%s]" % ", ".join("%.4f" % c for c in CONTACT_OFFSET)
        sim += ["  - name: contact_%d" % (k + 1)]
        if prev:
            sim += ["    after: %s" % prev]
        skip = ", skip: %d" % watched if watched else ""
        sim += ["    link: link_7",
                "    start: {moving_for: %.1f, speed: 0.03, from: {point: %s, within: 0.03}%s}"
                % (CONTACT_START - 1.2, v(G), skip),
                "    pull:",
                "      path:",
                "        - {t: 0.0, p: start}",
                "        - {t: 1.0, p: start, offset: %s}" % target,
                "        - {t: %.1f, p: start, offset: %s}" % (CONTACT_HOLD, target),
                "    stiffness: 1000",
                "    damping: 40",
                "    force: {initial: 3, max: 20, rate: 10}",
                "    end: {tolerance: 0.001, duration: %.1f}" % CONTACT_HOLD]
        prev, watched = "contact_%d" % (k + 1), 0
    write("sim_impedance.yaml", sim)

    ses = ["# Generated by tools/scenarios/make_scenarios.py: do not edit by hand.",
           "# Position control, Cartesian impedance control and TTC on the same execution, with and",
           "# without contact (paper Fig. 6); needs the 'ee' primitive (same store). kitt-sim runs",
           "# in torque mode (joint impedance): torques for the impedance controller, the stiff",
           "# servo for position commands."]
    ses += session_header("impedance", "position control, impedance control and TTC with and "
                          "without contact", "--mode, torque, --torque-damping, 0.3, --scenario, "
                          "scenarios/sim_impedance.yaml")
    # The controller must hold 'ee' (republished by the learner from the store at its start)
    # before the first EXECUTE.
    ses += ["  - name: primitives",
            "    until: {primitive_version: {name: ee, at_least: 1}}",
            "    timeout: 30"]
    for k, (name, (fi, fs), imp, _) in enumerate(IMPEDANCE_RUNS):
        execute = "{command: EXECUTE, primitive: ee%s}" % (
            ", params: {impedance: 1}" if imp else "")
        ses += execution_phases(name, "{execution_finished: true}", k + 1,
                                ["{command: SET_PARAMS, params: {fi: %g, fs: %g}}" % (fi, fs)],
                                execute)
    write("impedance.yaml", ses)


# The LWR 4+ joint origins (robots/lwr4plus.urdf: every rpy is 0, offsets along z) for the
# elbow's start point.
_Z = [0.102, 0.2085, 0.1915, 0.2085, 0.1915, 0.1985, 0.078]
_AXES = ["z", "-y", "z", "y", "z", "-y", "z"]


def joint_origins(q):
    """World positions of the joint origins a1..a7 at configuration q."""
    import math
    r = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    p = [0.0, 0.0, 0.0]
    out = []
    for j in range(7):
        p = [p[i] + r[i][2] * _Z[j] for i in range(3)]
        out.append(p)
        c, s_ = math.cos(q[j]), math.sin(q[j])
        axis = _AXES[j]
        sign = -1.0 if axis.startswith("-") else 1.0
        s_ *= sign
        if axis.endswith("z"):
            rj = [[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]]
        else:
            rj = [[c, 0.0, s_], [0.0, 1.0, 0.0], [-s_, 0.0, c]]
        r = [[sum(r[i][k] * rj[k][m] for k in range(3)) for m in range(3)] for i in range(3)]
    return out


# elbow-refine (paper Fig. 4-5): a pole stands next to the path of the elbow of the refined 'ee'
# primitive: the elbow sweeps towards +y while the flange moves over p_bar (3-7 s); link_4's
# capsule (elbow to the A5 axis point) passes 9 mm from the pole at 7.3 s and link_3's (the upper
# arm) 1-2 mm at the end of the motion (kitt-sim's SIM_WORLD: links are capsules of radius
# 0.06 m). The human pushes the forearm straight away from the pole from ELBOW_START s into each
# of three executions until its point is ELBOW_CLEARANCE from the pole's surface, 8 N growing up
# to 14 N (above fi, below fs = 15 N: the push stays in the null space of T_ee). The paper's user
# starts at about 5.4 s; here the upper arm is already 3.6 cm from the pole at 5 s, so a push at
# 5.4 s could not keep 5 cm everywhere (measured: the autonomous run came within 3.6 cm before
# the push point); at 4.0 s the forearm is 7 cm away. The learner teaches the null-space
# primitive of link_4 (the contact link the controller reports, its end the push point) from the
# first corrected execution and refines it after the next two; then the robot runs both
# primitives without the human. The session first runs the original motion once with nobody
# touching the arm (skip: 1), so the log shows the elbow passing the pole.
POLE = {"p0": [-0.24, 0.095, 0.20], "p1": [-0.24, 0.095, 0.90], "radius": 0.04}
ELBOW_START = 4.0
# Where the hand holds the arm: the end of link_4 (the A5 axis point on the forearm, link_4
# frame, m). Not the elbow itself: that point lies on the A3 axis and a sideways push there is
# along the A4 axis, so it loads only A1 and A2 and the controller can only place it on link_2
# (controller/README.md, force estimation limits); at the end of link_4 it loads A3 as well.
ELBOW_POINT = [0.0, 0.0, 0.1915]
ELBOW_CLEARANCE = 0.25
ELBOW_ITERATIONS = 3
# thresholds (paper Fig. 7): with (fi, fs) set before each execution, the human takes the end of
# link_4 THRESHOLD_START s into the execution (the flange descends onto p_bar, the learned elbow
# motion is slow: joint speeds below 20 % of the controller's limits) and moves it THRESHOLD_PUSH
# m in THRESHOLD_RISE s along the direction in which it can move while the flange keeps its path
# (the tangent of its self-motion circle about the shoulder-wrist axis there, down and away from
# the pole), holds it there for 1 s and lets go: the tasks do not conflict. At the elbow-refine
# learned motion's speed at 4-5 s the same push saturated joint 3 (0.5 x 2.23 rad/s) and the
# flange lagged 4 mm.
THRESHOLDS = [(5, 5), (5, 30), (5, 15)]
THRESHOLD_START = 7.3
THRESHOLD_RISE = 0.8
# 6 cm along -(0.00, 0.52, 0.85): the self-motion tangent at the end of link_4 at 7.3 s of
# elbow-refine's autonomous execution (from its logged joint angles: the circle about the axis
# through the A2 and A6 axis points; the tangent turns by a few degrees over 7-8 s).
THRESHOLD_PUSH = [0.0, -0.031, -0.051]
# elbow-refine's hand: it starts firmly (8 N > fi: a user who means to move the elbow, also when
# it already moves away on its own in later iterations) and stays below fs.
ELBOW_FORCE = {"initial": 8, "max": 14, "rate": 10}


def elbow_interactions(names):
    """elbow-refine's pushes, one per name; the first lets the original motion pass."""
    elbow0 = joint_origins(Q_G)[4]  # the end of link_4 (ELBOW_POINT) at the task's home
    # The end of link_4 is faster than 2 cm/s from 1.24 s into the execution (the approach to
    # the primitive's start stays below 1.3 cm/s; measured on ee-refine's logged joint angles).
    lines = []
    prev = None
    for k, name in enumerate(names):
        lines += ["  - name: %s" % name]
        if prev:
            lines += ["    after: %s" % prev]
        skip = ", skip: 1" if k == 0 else ""
        lines += ["    link: link_4",
                  "    point: %s          # link_4 frame: the end of link_4, on the forearm"
                  % v(ELBOW_POINT),
                  "    start: {moving_for: %.2f, speed: 0.02, from: {point: %s, within: 0.03}%s}"
                  % (ELBOW_START - 1.24, v(elbow0), skip),
                  "    push_away: {obstacle: pole, clearance: %.2f}" % ELBOW_CLEARANCE,
                  "    stiffness: 500",
                  "    damping: 20",
                  "    force: {initial: %(initial)d, max: %(max)d, rate: %(rate)d}" % ELBOW_FORCE,
                  "    end: {tolerance: 0.005, duration: 5.0}"]
        prev = name
    return lines


def pole_lines():
    return ["obstacles:",
            "  - name: pole",
            "    capsule: {p0: %s, p1: %s, radius: %.2f}" % (v(POLE["p0"]), v(POLE["p1"]),
                                                            POLE["radius"])]


def execution_phases(name, until, k, send_first=None,
                     execute="{command: EXECUTE, primitive: ee}", after=None):
    """An execution's phases: the commands (then EXECUTE, then `after`, e.g. a cue) until
    `until`, the human lets go, the arm goes home (k numbers the execution in the phase
    names)."""
    send = (send_first or []) + [execute] + (after or [])
    return ["  - name: %s" % name,
            "    send:"] + ["      - %s" % c for c in send] + [
            "    until: %s" % until,
            "    timeout: 120",
            "  - name: the human lets go %d" % k,
            "    until: {human_inactive: true, controller_mode: IDLE}",
            "    timeout: 60",
            "  - name: home after execution %d" % k,
            "    send: [{command: HOME}]",
            "    until: {command_taken: controller, controller_mode: IDLE, human_inactive: true}",
            "    timeout: 60"]


def elbow():
    names = ["elbow_away_%d" % k for k in range(1, ELBOW_ITERATIONS + 1)]
    sim = ["# Generated by tools/scenarios/make_scenarios.py: do not edit by hand.",
           "# Elbow refinement (paper Fig. 4-5): a pole next to the elbow's path; the human pushes",
           "# the elbow away from it from %.1f s into three executions." % ELBOW_START] + \
        pole_lines() + ["interactions:"] + elbow_interactions(names)
    write("sim_elbow_refine.yaml", sim)
    ses = ["# Generated by tools/scenarios/make_scenarios.py: do not edit by hand.",
           "# Elbow refinement (paper Fig. 4-5); needs the 'ee' primitive (same store)."]
    ses += session_header("elbow-refine", "three executions with the elbow pushed away from a pole, "
                          "a null-space primitive taught and refined, then both primitives "
                          "without the human", "--scenario, scenarios/sim_elbow_refine.yaml")
    ses += PARAMETERS_PHASE
    # The original motion first (the human watches it: the elbow passes the pole).
    ses += execution_phases("the original motion", "{execution_finished: true}", 0)
    for k in range(1, ELBOW_ITERATIONS + 1):
        ses += execution_phases("corrected execution %d" % k,
                                "{execution_finished: true, primitive_version: {name: null_space, "
                                "increase: 1}}", k)
    ses += ["  - name: execution without the human",
            "    send: [{command: EXECUTE, primitive: ee}]",
            "    until: {execution_finished: true}",
            "    timeout: 120"]
    write("elbow-refine.yaml", ses)

    sim = ["# Generated by tools/scenarios/make_scenarios.py: do not edit by hand.",
           "# Threshold study (paper Fig. 7): the elbow moved 6 cm along its free direction, up to",
           "# 20 N, in three executions with (fi, fs) = %s N." %
           ", ".join("(%d, %d)" % t for t in THRESHOLDS)] + pole_lines() + ["interactions:"]
    o = joint_origins(Q_G)
    push = v(THRESHOLD_PUSH)
    prev = None
    for fi, fs in THRESHOLDS:
        name = "elbow_fi%d_fs%d" % (fi, fs)
        sim += ["  - name: %s" % name] + (["    after: %s" % prev] if prev else []) + [
            "    link: link_4",
            "    point: %s          # link_4 frame: the end of link_4, on the forearm"
            % v(ELBOW_POINT),
            "    start: {moving_for: %.2f, speed: 0.02, from: {point: %s, within: 0.03}}"
            % (THRESHOLD_START - 1.24, v(o[4])),
            "    pull:",
            "      path:",
            "        - {t: 0.0, p: start}",
            "        - {t: %.1f, p: start, offset: %s}" % (THRESHOLD_RISE, push),
            "        - {t: %.1f, p: start, offset: %s}" % (THRESHOLD_RISE + 1.0, push),
            "    stiffness: 1000",
            "    damping: 40",
            "    force: {initial: 5, max: 20, rate: 10}",
            "    end: {tolerance: 0.001, duration: %.1f}" % (THRESHOLD_RISE + 1.0)]
        prev = name
    write("sim_thresholds.yaml", sim)
    ses = ["# Generated by tools/scenarios/make_scenarios.py: do not edit by hand.",
           "# Threshold study (paper Fig. 7); needs the primitives of elbow-refine (same store)."]
    ses += session_header("thresholds", "the elbow push with (fi, fs) = %s N" %
                          ", ".join("(%d, %d)" % t for t in THRESHOLDS),
                          "--scenario, scenarios/sim_thresholds.yaml")
    # Both stored primitives (republished by the learner at its start) must be in the
    # controller before the first EXECUTE: the null-space one can arrive after 'ee'.
    ses += ["  - name: primitives",
           "    until: {primitive_version: {name: ee, at_least: 1}}",
           "    timeout: 30",
           "  - name: null-space primitive",
           "    until: {primitive_version: {name: null_space, at_least: 1}}",
           "    timeout: 30"]
    for k, (fi, fs) in enumerate(THRESHOLDS, start=1):
        ses += execution_phases("fi = %d N, fs = %d N" % (fi, fs), "{execution_finished: true}", k,
                                ["{command: SET_PARAMS, params: {fi: %d, fs: %d}}" % (fi, fs)])
    write("thresholds.yaml", ses)


if __name__ == "__main__":
    main()

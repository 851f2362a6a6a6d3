#!/usr/bin/env python3
"""kitt-report: figures (PNG), series (CSV) and a Markdown summary of teaching-session logs.

Usage: kitt-report [--out DIR] [--target X Y Z] [--ttc-period S] [--contact-force N]
                   [--claims-json FILE] [--no-figures] LOG.lcmlog...

Each log is read with the pure-Python message classes lcm-gen wrote into the build tree
(KITT_PYTHON_TYPES, set by the build/bin/kitt-report wrapper). What is drawn depends on what a
log holds, in the paper's numbering:

  Fig. 2  demonstrations, the learned Gaussians' ellipses and the generated trajectory
  Fig. 3  executions approaching the new release position p̄ (x/y/z against time, x-y path,
          release distance to p̄, change of the first 3 s, z change)
  Fig. 4  null-space (elbow) point of each execution and its distance to the obstacles
  Fig. 6  end-effector tracking error of position control, impedance control and TTC, with and
          without contact
  Fig. 7  barycentric weights and end-effector error of each execution, labelled (fi, fs)

and a table of the measured numbers against the paper's claims with PASS / FAIL / n.a., judged by
claims.py (the same oracle the session test asserts on).
Every figure's series are also written as CSV. A log that lacks what a figure needs gets a line
saying so; the report never stops on a log with missing or damaged parts.

Reading the log: sessionlog.py.
"""
import argparse
import csv
import json
import math
import os
import sys

sys.path.insert(0, os.environ.get("KITT_PYTHON_TYPES", ""))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Ellipse  # noqa: E402

import xml.etree.ElementTree as ET  # noqa: E402

import claims as oracle  # noqa: E402
import kinematics  # noqa: E402
from sessionlog import (MODE_EXECUTE, MODE_TEACH, P_BAR, POSITION_CONTROL_FI, RUN_MODES,  # noqa: E402
                        ErrStats, LogData, demonstration_t, dist, world_link_distances)

FIG7_MAX_RUNS = 12
NOT_IN_LOG = "not in this log"


# ---------------------------------------------------------------------------------- helpers


def write_csv(path, header, rows):
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)



def mm(x):
    return "n.a." if x is None or (isinstance(x, float) and math.isnan(x)) else "%.2f" % (1e3 * x)


def fmt_params(fi, fs):
    f = lambda v: "?" if v is None else ("%g" % v)  # noqa: E731
    return "fi=%s, fs=%s" % (f(fi), f(fs))


def save(fig, out, name, summary):
    path = os.path.join(out, name)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    summary.append("![%s](%s)" % (name, name))
    summary.append("")


# ---------------------------------------------------------------------------------- Fig. 2


def ellipse(ax, mean, cov, i, j, **kw):
    c = [[cov[i][i], cov[i][j]], [cov[j][i], cov[j][j]]]
    tr, det = c[0][0] + c[1][1], c[0][0] * c[1][1] - c[0][1] * c[1][0]
    disc = math.sqrt(max(tr * tr / 4 - det, 0.0))
    l1, l2 = tr / 2 + disc, max(tr / 2 - disc, 0.0)
    angle = math.degrees(math.atan2(l1 - c[0][0], c[0][1])) if abs(c[0][1]) > 1e-15 else (
        0.0 if c[0][0] >= c[1][1] else 90.0)
    ax.add_patch(Ellipse((mean[i], mean[j]), 2 * 2 * math.sqrt(max(l1, 0.0)),
                         2 * 2 * math.sqrt(l2), angle=angle, fill=False, **kw))


def fig_primitives(log, out, summary):
    summary.append("### Fig. 2: demonstrations and primitives")
    summary.append("")
    demos, prims = log.demos, log.prims
    if not demos and not prims:
        summary.append("Fig. 2: %s (no DEMONSTRATION or PRIMITIVE messages)." % NOT_IN_LOG)
        summary.append("")
        return
    by_name = {}
    for p in prims:
        by_name.setdefault(p.name, []).append(p)
    names = sorted(set(d.primitive for d in demos) | set(by_name))
    for prim in names:
        ds = [d for d in demos if d.primitive == prim]
        ps = by_name.get(prim, [])
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
        for ax, (i, j, li, lj) in zip(axes, [(0, 1, "x [m]", "y [m]"), (0, 2, "x [m]", "z [m]")]):
            for k, d in enumerate(ds):
                if d.num_dims <= max(i, j):
                    continue
                ax.plot([s[i] for s in d.position], [s[j] for s in d.position], lw=0.8,
                        color="0.6" if d.kind == demonstration_t.KIND_BATCH else "tab:orange",
                        label="demonstrations" if k == 0 else None)
            if ps:
                p = ps[-1]
                if p.dim > max(i, j):
                    for g in range(p.num_gaussians):
                        cov = [p.covariances[g][r * p.dim:(r + 1) * p.dim] for r in range(p.dim)]
                        ellipse(ax, p.means[g], cov, i, j, color="tab:blue", lw=1.0)
                    ax.plot([s[i] for s in p.position], [s[j] for s in p.position], "k", lw=1.6,
                            label="generated (v%d)" % p.version)
            ax.set_xlabel(li)
            ax.set_ylabel(lj)
            ax.axis("equal")
            ax.grid(True, lw=0.3)
        axes[0].legend(loc="best", fontsize=8)
        fig.suptitle("%s: primitive '%s' (%d demonstrations, %d versions)" %
                     (log.name, prim, len(ds), len(ps)))
        save(fig, out, "%s_fig2_%s.png" % (log.name, prim), summary)
        for p in ps:
            write_csv(os.path.join(out, "%s_fig2_%s_v%d.csv" % (log.name, prim, p.version)),
                      ["t"] + ["p%d" % k for k in range(p.dim)],
                      [[k * p.sample_period] + list(row) for k, row in enumerate(p.position)])
        if ps:
            summary.append("'%s': %d versions, newest v%d (%s), log-likelihood %.1f, %d samples "
                           "at %.3f s" % (prim, len(ps), ps[-1].version,
                                          ps[-1].generation_method, ps[-1].log_likelihood,
                                          ps[-1].num_samples, ps[-1].sample_period))
            summary.append("")


# ---------------------------------------------------------------------------------- Fig. 3


def fig_refinement(log, out, summary, target):
    summary.append("### Fig. 3: executions approaching p̄")
    summary.append("")
    runs = [r for r in log.runs if r.mode == MODE_EXECUTE and r.primitive == "ee" and r.last]
    if not runs:
        summary.append("Fig. 3: %s (no execution of 'ee' in TTC_STATUS)." % NOT_IN_LOG)
        summary.append("")
        return
    series = []
    for r in runs:
        s = r.run_samples()
        series.append(([m.execution_time for m in s], [tuple(m.ee_position_measured) for m in s]))
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    rows = []
    for r, (ts, ps) in zip(runs, series):
        label = "%d: %s v%d%s" % (r.index, r.label, r.version, "" if r.had_contact else
                                  " (no contact)")
        for k, ax in enumerate((axes[0][0], axes[0][1], axes[1][0])):
            ax.plot(ts, [p[k] for p in ps], lw=0.9, label=label)
        axes[1][1].plot([p[0] for p in ps], [p[1] for p in ps], lw=0.9, label=label)
        for t, p in zip(ts, ps):
            rows.append([r.index, r.version, r.label, int(r.had_contact), t, p[0], p[1], p[2]])
    for k, (ax, name) in enumerate(zip((axes[0][0], axes[0][1], axes[1][0]), "xyz")):
        ax.axhline(target[k], color="k", ls="--", lw=0.8)
        ax.set_xlabel("execution time [s]")
        ax.set_ylabel("%s [m]" % name)
        ax.grid(True, lw=0.3)
    axes[1][1].plot([target[0]], [target[1]], "k*", ms=10, label="p̄")
    axes[1][1].set_xlabel("x [m]")
    axes[1][1].set_ylabel("y [m]")
    axes[1][1].axis("equal")
    axes[1][1].grid(True, lw=0.3)
    axes[1][1].legend(fontsize=7)
    fig.suptitle("%s: end-effector refinement (measured flange position)" % log.name)
    save(fig, out, "%s_fig3_refinement.png" % log.name, summary)
    write_csv(os.path.join(out, "%s_fig3_refinement.csv" % log.name),
              ["run", "version", "controller", "contact", "t", "x", "y", "z"], rows)

    # Per execution: release distance to p̄, first-3-s change and z change vs the first.
    first = runs[0]
    table = []
    for r, (ts, ps) in zip(runs, series):
        rel = tuple(r.last.ee_position_measured)
        d3 = dist(rel, target)
        dxy = dist(rel[:2], target[:2])
        dz = rel[2] - first.last.ee_position_measured[2]
        change, window = None, None
        if r is not first:
            change, window = oracle.first_window_change(first, r)
        table.append((r, rel, d3, dxy, dz, change, window))
    write_csv(os.path.join(out, "%s_fig3_summary.csv" % log.name),
              ["run", "version", "controller", "contact", "release_x", "release_y", "release_z",
               "dist_pbar", "dist_pbar_xy", "dz_vs_first", "first_window_change",
               "first_window_end"],
              [[r.index, r.version, r.label, int(r.had_contact), rel[0], rel[1], rel[2], d3, dxy,
                dz, "" if ch is None else ch, "" if w is None else w]
               for r, rel, d3, dxy, dz, ch, w in table])
    summary.append("p̄ = [%g, %g, %g] m. First-window change: largest distance to execution %d at "
                   "the same execution time, over 0–3 s and before either execution's first "
                   "contact (‖f_e‖ ≥ %g N or a contact link)." %
                   (target[0], target[1], target[2], first.index, log.contact_force))
    summary.append("")
    summary.append("| # | version | contact | release x, y, z [m] | to p̄ [mm] | to p̄ in x–y [mm] "
                   "| z − z₁ [mm] | first-window change [mm] (window) |")
    summary.append("|---|---|---|---|---|---|---|---|")
    for r, rel, d3, dxy, dz, ch, w in table:
        summary.append("| %d | %d | %s | %.4f, %.4f, %.4f | %.1f | %.1f | %.1f | %s |" %
                       (r.index, r.version, "yes" if r.had_contact else "no", rel[0], rel[1],
                        rel[2], 1e3 * d3, 1e3 * dxy, 1e3 * dz,
                        "—" if ch is None else "%.3f (0–%.2f s)" % (1e3 * ch, w)))
    summary.append("")




# ---------------------------------------------------------------------------------- Fig. 4


def obstacle_names(log):
    for w in reversed(log.world):
        if w.num_obstacles:
            return [o.name for o in w.obstacles]
    return []


def fig_elbow(log, out, summary, elbow_default):
    summary.append("### Fig. 4: null-space (elbow) motion and obstacle distance")
    summary.append("")
    runs = [r for r in log.runs if r.last]
    ns_runs = [r for r in runs if r.has_ns]
    obstacles = obstacle_names(log)
    if not ns_runs and not obstacles:
        summary.append("Fig. 4: %s (no null-space primitive executed, no obstacles in "
                       "SIM_WORLD)." % NOT_IN_LOG)
        summary.append("")
        return
    # Every execution: those before the null-space primitive existed show how close the
    # original motion came (distances of the same link as the later ones).
    show = runs
    ns_default = ns_runs[0].ns_link if ns_runs and ns_runs[0].ns_link else elbow_default
    if not show:
        summary.append("Fig. 4: %s (obstacles, but no execution)." % NOT_IN_LOG)
        summary.append("")
        return
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    rows, drows, table = [], [], []
    for r in show:
        link = r.ns_link or ns_default
        s = r.run_samples()
        label = "%d: v%d %s%s" % (r.index, r.version, link, "" if r.has_ns else " (none running)")
        colour = "C%d" % ((r.index - 1) % 10)  # one colour per execution in every panel
        if r.has_ns:
            axes[0][0].plot([m.ns_point_measured[0] for m in s],
                            [m.ns_point_measured[1] for m in s], lw=0.9, label=label, color=colour)
            axes[0][1].plot([m.execution_time for m in s],
                            [m.ns_point_measured[2] for m in s], lw=0.9, label=label,
                            color=colour)
            axes[1][0].plot([m.execution_time for m in s], [1e3 * m.ns_error for m in s],
                            lw=0.9, label=label, color=colour)
        for m in s:
            rows.append([r.index, r.version, m.ns_link, m.execution_time] +
                        list(m.ns_point_desired) + list(m.ns_point_measured) +
                        [m.ns_error, m.ee_position_error])
        # SIM_WORLD utime is the simulated time, the clock of TTC_STATUS.utime.
        ds = world_link_distances(log, link, r.first_utime, r.last_utime)
        t_start = r.first_utime
        for m in r.samples:
            if m.execution_time > 0:
                t_start = m.utime - int(m.execution_time * 1e6)
                break
        mind = None
        if ds:
            closest = [min(d) for _, d in ds]
            mind = min(closest)
            axes[1][1].plot([(u - t_start) * 1e-6 for u, _ in ds], closest, lw=0.9, label=label,
                            color=colour)
            for u, d in ds:
                drows.append([r.index, link, (u - t_start) * 1e-6, u] + d)
        table.append((r, link, mind))
    for a in (axes[0][0], axes[0][1], axes[1][0], axes[1][1]):
        a.grid(True, lw=0.3)
    axes[0][0].set_xlabel("x [m]")
    axes[0][0].set_ylabel("y [m]")
    axes[0][0].axis("equal")
    axes[0][0].set_title("null-space point, x–y", fontsize=9)
    axes[0][1].set_xlabel("execution time [s]")
    axes[0][1].set_ylabel("z [m]")
    axes[1][0].set_xlabel("execution time [s]")
    axes[1][0].set_ylabel("null-space error [mm]")
    axes[1][1].set_xlabel("execution time [s]")
    axes[1][1].set_ylabel("link–obstacle distance [m]")
    axes[1][1].axhline(oracle.LIMIT_ELBOW_CLEARANCE, color="k", ls="--", lw=0.8)
    if not drows:
        axes[1][1].text(0.5, 0.5, "no obstacle distances in SIM_WORLD", ha="center",
                        transform=axes[1][1].transAxes)
    for a in axes.flat:
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=7)
    fig.suptitle("%s: elbow (null-space) motion" % log.name)
    save(fig, out, "%s_fig4_elbow.png" % log.name, summary)
    write_csv(os.path.join(out, "%s_fig4_elbow.csv" % log.name),
              ["run", "version", "ns_link", "t", "xd", "yd", "zd", "x", "y", "z", "ns_error",
               "ee_error"], rows)
    write_csv(os.path.join(out, "%s_fig4_distance.csv" % log.name),
              ["run", "link", "t", "utime"] + obstacles, drows)
    if not ns_runs:
        summary.append("No null-space primitive ran in this log; distances of %s shown." %
                       elbow_default)
        summary.append("")
    if not obstacles:
        summary.append("Obstacle distances: %s (no obstacles in SIM_WORLD)." % NOT_IN_LOG)
        summary.append("")
    summary.append("| # | version | null-space link | contact | max null-space error [mm] | "
                   "max EE error [mm] | min distance to obstacles [mm] |")
    summary.append("|---|---|---|---|---|---|---|")
    for r, link, mind in table:
        ee = max(r.free.max, r.contact.max) if r.n_run else None
        summary.append("| %d | %d | %s | %s | %s | %s | %s |" %
                       (r.index, r.version, link if r.has_ns else link + " (none running)",
                        "yes" if r.had_contact else "no", mm(r.ns.max) if r.ns.n else "—",
                        mm(ee), mm(mind)))
    summary.append("")



# ---------------------------------------------------------------------------------- Fig. 6


def fig_tracking(log, out, summary):
    summary.append("### Fig. 6: end-effector tracking error by controller")
    summary.append("")
    runs = [r for r in log.runs if r.last and r.n_run]
    if not runs:
        summary.append("Fig. 6: %s (no execution in TTC_STATUS)." % NOT_IN_LOG)
        summary.append("")
        return
    colours = {"position": "tab:green", "impedance": "tab:red", "TTC": "tab:blue"}
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.5), gridspec_kw={"width_ratios": [3, 1]})
    rows = []
    seen = set()
    nan = float("nan")
    for r in runs:
        s = r.run_samples()
        lab = r.label
        t = [m.execution_time for m in s]
        e = [1e3 * m.ee_position_error for m in s]
        c = [bool(m.contact_link) or m.force_norm >= log.contact_force for m in s]
        ax.plot(t, [v if not k else nan for v, k in zip(e, c)], lw=0.8, color=colours[lab],
                label=lab + " (solid: no contact, dotted: contact)" if lab not in seen else None)
        ax.plot(t, [v if k else nan for v, k in zip(e, c)], lw=1.0, ls=":", color=colours[lab])
        seen.add(lab)
        for m, k in zip(s, c):
            rows.append([r.index, lab, m.execution_time, m.ee_position_error, m.force_norm,
                         int(k)])
    ax.set_xlabel("execution time [s]")
    ax.set_ylabel("EE position error [mm]")
    ax.set_yscale("symlog", linthresh=0.01)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    agg = {}
    for r in runs:
        a = agg.setdefault(r.label, (ErrStats(), ErrStats(), []))
        a[0].merge(r.free)
        a[1].merge(r.contact)
        a[2].append(r.index)
    labels = [lab for lab in ("position", "impedance", "TTC") if lab in agg]
    for k, lab in enumerate(labels):
        for j, st in enumerate(agg[lab][:2]):
            if st.n:
                bx.bar(k + 0.4 * j - 0.2, 1e3 * st.rms(), width=0.38, color=colours[lab],
                       alpha=1.0 if j == 0 else 0.5, hatch=None if j == 0 else "//")
    bx.set_xticks(range(len(labels)))
    bx.set_xticklabels(labels)
    bx.set_yscale("log")
    bx.set_ylabel("RMS EE error [mm] (left: no contact, hatched: contact)", fontsize=8)
    bx.grid(True, lw=0.3, axis="y")
    fig.suptitle("%s: tracking error (position control: fi ≥ %g N; impedance: IMPEDANCE mode)" %
                 (log.name, POSITION_CONTROL_FI))
    save(fig, out, "%s_fig6_tracking.png" % log.name, summary)
    write_csv(os.path.join(out, "%s_fig6_tracking.csv" % log.name),
              ["run", "controller", "t", "ee_error", "force_norm", "contact"], rows)
    summary.append("Statistics over every step of the primitive's run (1 kHz, execution time > "
                   "0); contact = ‖f_e‖ ≥ %g N or a contact link reported." % log.contact_force)
    summary.append("")
    summary.append("| controller | executions | no contact: steps, RMS / max [mm] | contact: steps, "
                   "RMS / max [mm] |")
    summary.append("|---|---|---|---|")
    srows = []
    for lab in ("position", "impedance", "TTC"):
        if lab not in agg:
            continue
        free, con, idx = agg[lab]
        summary.append("| %s | %s | %d, %s / %s | %d, %s / %s |" %
                       (lab, ", ".join(str(i) for i in idx), free.n, mm(free.rms()),
                        mm(free.max if free.n else None), con.n, mm(con.rms()),
                        mm(con.max if con.n else None)))
        srows.append([lab, 0, free.n, free.rms() if free.n else "", free.max if free.n else ""])
        srows.append([lab, 1, con.n, con.rms() if con.n else "", con.max if con.n else ""])
    summary.append("")
    write_csv(os.path.join(out, "%s_fig6_summary.csv" % log.name),
              ["controller", "contact", "steps", "rms", "max"], srows)
    missing = [lab for lab in ("position", "impedance", "TTC") if lab not in agg]
    if missing:
        summary.append("Not in this log: %s." % ", ".join(missing))
        summary.append("")



# ---------------------------------------------------------------------------------- Fig. 7


def fig_weights(log, out, summary):
    summary.append("### Fig. 7: barycentric weights and EE error, by (fi, fs)")
    summary.append("")
    runs = [r for r in log.runs if r.last and r.mode == MODE_EXECUTE and r.n_run]
    if not runs:
        summary.append("Fig. 7: %s (no TTC execution in TTC_STATUS)." % NOT_IN_LOG)
        summary.append("")
        return
    if not log.param_sets:
        summary.append("fi, fs: %s (no TEACH_COMMAND SET_PARAMS with fi or fs; the controller's "
                       "configuration applied)." % NOT_IN_LOG)
        summary.append("")
    shown = runs[:FIG7_MAX_RUNS]
    if len(runs) > len(shown):
        summary.append("The figure shows the first %d of %d executions; the CSV file has all." %
                       (len(shown), len(runs)))
        summary.append("")
    fig, axes = plt.subplots(len(shown), 1, figsize=(11, 2.2 * len(shown) + 0.8), squeeze=False)
    rows = []
    nmax = max(len(r.stack_names) for r in runs)
    for r in runs[len(shown):]:
        for m in r.run_samples():
            w = list(m.weights) + [""] * (nmax - len(m.weights))
            rows.append([r.index, "" if r.fi is None else r.fi, "" if r.fs is None else r.fs,
                         m.execution_time, m.desired_stack] + w +
                        [m.ee_position_error, m.force_norm])
    for ax, r in zip(axes[:, 0], shown):
        s = r.run_samples()
        t = [m.execution_time for m in s]
        names = r.stack_names
        for i, name in enumerate(names):
            ax.plot(t, [m.weights[i] if i < len(m.weights) else float("nan") for m in s],
                    lw=1.0, label=name)
        ax.set_ylabel("weights")
        ax.set_ylim(-0.05, 1.05)
        ax2 = ax.twinx()
        ax2.plot(t, [1e3 * m.ee_position_error for m in s], color="k", lw=0.6, alpha=0.6)
        ax2.set_ylabel("EE error [mm]", fontsize=8)
        ax.set_title("execution %d (v%d): %s%s" % (r.index, r.version, fmt_params(r.fi, r.fs),
                                                   " (changed during it)" if r.params_changed
                                                   else ""), fontsize=9)
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7, loc="upper left")
        for m in s:
            w = list(m.weights) + [""] * (nmax - len(m.weights))
            rows.append([r.index, "" if r.fi is None else r.fi, "" if r.fs is None else r.fs,
                         m.execution_time, m.desired_stack] + w +
                        [m.ee_position_error, m.force_norm])
    axes[-1][0].set_xlabel("execution time [s]")
    fig.suptitle("%s: barycentric weights (lines) and EE error (grey)" % log.name)
    save(fig, out, "%s_fig7_weights.png" % log.name, summary)
    rows.sort(key=lambda row: row[0])
    write_csv(os.path.join(out, "%s_fig7_weights.csv" % log.name),
              ["run", "fi", "fs", "t", "desired_stack"] + ["w%d" % i for i in range(nmax)] +
              ["ee_error", "force_norm"], rows)
    summary.append("Steps with each stack desired and its largest weight (1 kHz, the primitive's "
                   "run):")
    summary.append("")
    summary.append("| # | fi, fs [N] | stacks: desired steps (max weight) | transitions | max "
                   "‖f_e‖ [N] | max EE error [mm] |")
    summary.append("|---|---|---|---|---|---|")
    for r in runs:
        names = r.stack_names
        parts = ["%s %d (%.2f)" % (names[i] if i < len(names) else "#%d" % i, r.desired[i],
                                   r.weight_max[i]) for i in range(len(r.desired))]
        summary.append("| %d | %s | %s | %d | %.1f | %s |" %
                       (r.index, fmt_params(r.fi, r.fs), "; ".join(parts), r.transitions,
                        r.max_force, mm(max(r.free.max, r.contact.max))))
    summary.append("")




# ---------------------------------------------------------------------------------- world


def fig_world(log, out, summary):
    world = [w for w in log.world if w.num_obstacles and w.num_links]
    if not world:
        return
    w0 = world[0]
    t0 = w0.utime
    fig, ax = plt.subplots(figsize=(10, 4))
    rows = []
    for li in range(w0.num_links):
        for oi in range(w0.num_obstacles):
            k = li * w0.num_obstacles + oi
            series = [(m.utime, m.link_obstacle_distance[k]) for m in world
                      if m.num_links == w0.num_links and m.num_obstacles == w0.num_obstacles and
                      k < len(m.link_obstacle_distance)]
            if series and min(d for _, d in series) < 0.3:
                ax.plot([(u - t0) * 1e-6 for u, _ in series], [d for _, d in series], lw=0.8,
                        label="%s – %s" % (w0.link_names[li], w0.obstacles[oi].name))
            for u, d in series:
                rows.append([(u - t0) * 1e-6, w0.link_names[li], w0.obstacles[oi].name, d])
    ax.set_xlabel("simulated time [s]")
    ax.set_ylabel("distance [m]")
    ax.grid(True, lw=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    fig.suptitle("%s: link–obstacle distances (links closer than 0.3 m)" % log.name)
    summary.append("### World: link–obstacle distances")
    summary.append("")
    save(fig, out, "%s_world.png" % log.name, summary)
    write_csv(os.path.join(out, "%s_world.csv" % log.name), ["t", "link", "obstacle", "distance"],
              rows)


# ---------------------------------------------------------------------------------- main


def runs_table(log, out, summary, target):
    if not log.runs:
        summary.append("Executions: %s (TTC_STATUS never in EXECUTE or IMPEDANCE mode)." %
                       NOT_IN_LOG)
        summary.append("")
        return
    summary.append("| # | controller | primitive | version | fi, fs [N] | duration [s] | release "
                   "x, y, z [m] | to p̄ [mm] | max EE error [mm] | max EE error vs the primitive "
                   "[mm] | at the end [mm] | max ‖f_e‖ [N] |")
    summary.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    for r in log.runs:
        rel = tuple(r.last.ee_position_measured) if r.last else (float("nan"),) * 3
        ee = max(r.free.max, r.contact.max) if r.n_run else None
        prim = max(r.prim_free.max, r.prim_contact.max) if r.n_run else None
        prim_end = r.prim_end if r.n_run else None
        summary.append("| %d | %s | %s | %d | %s | %.2f | %.4f, %.4f, %.4f | %.1f | %s | %s | %s | "
                       "%.1f |" %
                       (r.index, r.label, r.primitive, r.version, fmt_params(r.fi, r.fs),
                        r.duration(), rel[0], rel[1], rel[2], 1e3 * dist(rel, target), mm(ee),
                        mm(prim), mm(prim_end), r.max_force))
        rows.append([r.index, r.label, r.primitive, r.version, "" if r.fi is None else r.fi,
                     "" if r.fs is None else r.fs, r.duration(), rel[0], rel[1], rel[2],
                     "" if ee is None else ee, "" if prim is None else prim,
                     "" if prim_end is None else prim_end, r.max_force, int(r.had_contact), r.n])
    summary.append("")
    summary.append("The EE error is against the controller's reference, which follows the end "
                   "effector while the interaction leads ([T_ic, T_ee]); the error vs the primitive "
                   "is against the executed primitive's own reference (TTC_STATUS "
                   "ee_primitive_error): how far the end effector is from the taught motion, and "
                   "at the end of the execution where it puts the object down.")
    summary.append("")
    write_csv(os.path.join(out, "%s_runs.csv" % log.name),
              ["run", "controller", "primitive", "version", "fi", "fs", "duration", "release_x",
               "release_y", "release_z", "max_ee_error", "max_primitive_error",
               "primitive_error_end", "max_force", "contact", "steps"], rows)


def guarded(section, log, summary, fn, *args):
    """Runs one section; a failure is reported (stderr and report) instead of ending the report."""
    try:
        fn(log, *args)
    except Exception as e:  # noqa: BLE001 - the report must survive any log
        msg = "%s: %s section failed: %s: %s" % (log.name, section, type(e).__name__, e)
        print("kitt-report: warning: " + msg, file=sys.stderr)
        summary.append("**%s**" % msg)
        summary.append("")
        plt.close("all")


def judge(log, rows, target, elbow):
    """The claims oracle (claims.py) on one log; rows gets {key: [(log, Verdict)]}."""
    for key, verdict in oracle.evaluate(log, target, elbow):
        rows.setdefault(key, []).append((log.name, verdict))


def console_section(shots_dir, out):
    """The kitt-console screenshots of the session (kitt-session --console-shots DIR): one image
    per line of DIR/shots.txt ("FILE<TAB>caption"), or the one line saying why there are none
    (DIR/not_taken.txt, or that DIR holds neither)."""
    lines = ["## kitt-console", ""]
    listing = os.path.join(shots_dir, "shots.txt")
    not_taken = os.path.join(shots_dir, "not_taken.txt")
    if os.path.isfile(listing):
        lines.append("Screenshots of the console's views taken while the session ran "
                     "(kitt-console-shots, headless chromium).")
        lines.append("")
        with open(listing, encoding="utf-8") as f:
            for row in f:
                name, _, caption = row.rstrip("\n").partition("\t")
                if not name:
                    continue
                rel = os.path.relpath(os.path.join(shots_dir, name), out)
                lines += ["%s:" % (caption[:1].upper() + caption[1:]), "",
                          "![%s](%s)" % (caption, rel), ""]
    elif os.path.isfile(not_taken):
        with open(not_taken, encoding="utf-8") as f:
            why = f.readline().strip()
        lines += ["kitt-console screenshots: not taken: %s" % why, ""]
    else:
        lines += ["kitt-console screenshots: not taken: %s has no shots.txt" % shots_dir, ""]
    return lines


DEFAULT_URDF = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..",
                                             "..", "robots", "lwr4plus.urdf"))


def cross_checks(paths, urdf, ttc_period):
    """The independent kinematics' lines for the report (kinematics.py), and whether every
    checked log agrees."""
    lines = ["## Independent kinematics", "",
             "The flange recomputed from LWR_STATUS joint angles with tools/report/kinematics.py "
             "(%s read by Python's XML parser, no code shared with kitt's kinematics) against the "
             "controller's TTC_STATUS positions and errors, every %.0f ms of every execution and of teach "
             "mode:"
             % (os.path.relpath(urdf) if os.path.isfile(urdf) else urdf, 1e3 * ttc_period), ""]
    if not os.path.isfile(urdf):
        return lines + ["not checked: no URDF at %s (--urdf)" % urdf, ""], True
    try:
        chain = kinematics.Chain(urdf)
    except (ValueError, ET.ParseError) as e:
        return lines + ["not checked: %s" % e, ""], True
    ok = True
    for path in paths:
        name = os.path.splitext(os.path.basename(path))[0]
        c = kinematics.CrossCheck(path, chain, RUN_MODES + (MODE_TEACH,),
                                  int(round(ttc_period * 1e6)))
        lines.append("- " + c.line(name))
        if c.samples and not c.agrees:
            ok = False
            print("kitt-report: DISAGREE: %s" % c.line(name), file=sys.stderr)
    return lines + [""], ok


# The claims that judge the refinement itself (learner/README.md, "Raw refinement").
REFINEMENT_CLAIMS = ("reach", "first3", "z", "elbow", "place")


def raw_section(args, engineered_rows, engineered_sensing, target):
    """The refinement claims of the --raw logs beside those of the engineered refinement."""
    raw_rows, raw_sensing = {}, []
    for path in args.raw:
        log = LogData(path, args.ttc_period, args.contact_force)
        raw_sensing.append(log.sensing)
        guarded("claims (raw)", log, [], judge, raw_rows, target, args.elbow)
    lines = ["## Engineered against raw refinement", "",
             "The refinement claims with the learner's engineered refinement (the reference "
             "splice before the correction, the end anchor η·end(correction) + (1−η)·end(reference)) "
             "and with the HMM alone (`kitt-session --raw-refinement`, kitt-learner --raw: the "
             "refined model's own generation; learner/README.md). Engineered: %s; raw: %s." %
             (preset_label(engineered_sensing), preset_label(raw_sensing)), "",
             "| claim | limit | log | engineered | result | raw | result |",
             "|---|---|---|---|---|---|---|"]
    for c in oracle.CLAIMS:
        if c.key not in REFINEMENT_CLAIMS:
            continue
        eng = engineered_rows.get(c.key, [])
        raw = raw_rows.get(c.key, [])
        for i in range(max(len(eng), len(raw), 1)):
            e = eng[i] if i < len(eng) else ("—", oracle.Verdict("not in these logs", None))
            r = raw[i] if i < len(raw) else ("—", oracle.Verdict("not in the raw logs", None))
            lines.append("| %s | %s | %s | %s | **%s** | %s | **%s** |" % (
                c.text, c.limit, e[0] if e[0] != "—" else r[0], e[1].measured, e[1].result,
                r[1].measured, r[1].result))
            print("kitt-report: %-5s %s (%s, raw refinement): %s" % (r[1].result, c.text, r[0],
                                                                    r[1].measured))
    return lines + [""]


def preset_label(sensings):
    """The sensing presets of a set of logs in one word each ("realistic", "ideal"), or
    "sensing not recorded"."""
    presets = sorted({x.split(" ")[0] for x in sensings if x})
    return " + ".join(presets) + " sensing" if presets else "sensing not recorded"


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("logs", nargs="+")
    parser.add_argument("--out", default=None, help="output directory (default: LOG dir/report)")
    parser.add_argument("--target", nargs=3, type=float, default=list(P_BAR),
                        metavar=("X", "Y", "Z"), help="new release position p̄, m")
    parser.add_argument("--ttc-period", type=float, default=0.005,
                        help="period of the decoded TTC_STATUS samples for plots and CSV, s")
    parser.add_argument("--contact-force", type=float, default=2.0,
                        help="‖f_e‖ from which a step counts as contact, N")
    parser.add_argument("--elbow", default="link_4",
                        help="link whose obstacle distance is shown when no null-space "
                        "primitive ran")
    parser.add_argument("--claims-json", default=None, metavar="FILE",
                        help="also write the claims table as JSON (a list of {key, claim, "
                        "limit, log, measured, value, result})")
    parser.add_argument("--no-figures", action="store_true",
                        help="only the claims (claims.csv, report.md's table, --claims-json)")
    parser.add_argument("--compare", nargs="+", default=[], metavar="LOG",
                        help="logs of the same scenarios under other conditions (./kitt demo: "
                        "the same session with ideal sensing): their claims are judged too and "
                        "shown beside the main logs' in the claims table")
    parser.add_argument("--raw", nargs="+", default=[], metavar="LOG",
                        help="logs of a session whose learner refined with the HMM alone "
                        "(kitt-session --raw-refinement: no reference splice, no end anchor); "
                        "the refinement claims are shown against the engineered refinement of "
                        "the --compare logs (or of the main logs without --compare)")
    parser.add_argument("--urdf", default=DEFAULT_URDF,
                        help="the arm's URDF for the independent recomputation of the flange "
                        "from LWR_STATUS (default: %(default)s)")
    parser.add_argument("--console-shots", default=None, metavar="DIR",
                        help="include kitt-console's screenshots of the session from DIR "
                             "(kitt-session --console-shots), or say why there are none")
    args = parser.parse_args(argv)
    out = args.out or os.path.join(os.path.dirname(os.path.abspath(args.logs[0])), "report")
    os.makedirs(out, exist_ok=True)
    for log in args.logs + args.compare + args.raw:
        if not os.path.isfile(log):
            sys.exit("kitt-report: %s: no such log file" % log)
    target = tuple(args.target)
    rows = {}
    summary = ["# kitt session report", ""]
    body = []
    names = set()
    sensing_of = []
    for path in args.logs:
        log = LogData(path, args.ttc_period, args.contact_force)
        sensing_of.append(log.sensing)
        base, k = log.name, 1
        while log.name in names:  # two logs of the same name (other run directories)
            k += 1
            log.name = "%s-%d" % (base, k)
        names.add(log.name)
        body.append("## %s" % log.name)
        body.append("")
        body.append("%s: %d TTC_STATUS (%d decoded), %d DEMONSTRATION, %d PRIMITIVE, "
                    "%d SIM_WORLD, %d TEACH_COMMAND messages; %d executions; read in %.1f s%s" %
                    (os.path.basename(path), log.ttc_total, log.ttc_decoded, len(log.demos),
                     len(log.prims), len(log.world), len(log.commands), len(log.runs),
                     log.seconds,
                     "; undecodable: " + ", ".join("%s %d" % kv for kv in
                                                   sorted(log.rejected.items()))
                     if log.rejected else ""))
        body.append("")
        guarded("claims", log, body, judge, rows, target, args.elbow)
        if args.no_figures:
            continue
        guarded("executions", log, body, runs_table, out, body, target)
        guarded("Fig. 2", log, body, fig_primitives, out, body)
        guarded("Fig. 3", log, body, fig_refinement, out, body, target)
        guarded("Fig. 4", log, body, fig_elbow, out, body, args.elbow)
        guarded("Fig. 6", log, body, fig_tracking, out, body)
        guarded("Fig. 7", log, body, fig_weights, out, body)
        guarded("world", log, body, fig_world, out, body)
    compare_rows, compare_sensing = {}, []
    for path in args.compare:
        log = LogData(path, args.ttc_period, args.contact_force)
        compare_sensing.append(log.sensing)
        guarded("claims (compared)", log, [], judge, compare_rows, target, args.elbow)
    main_sensing = sorted({s for s in sensing_of if s})
    summary.append("## The paper's claims, measured")
    summary.append("")
    summary.append("Judged by tools/report/claims.py (the oracle the session test uses too); "
                   "each limit is about twice the value `./kitt demo` measures with ideal "
                   "sensing, or a limit with its reason there.")
    summary.append("")
    label = preset_label(main_sensing)
    if args.compare:
        clabel = preset_label(sorted({s for s in compare_sensing if s}))
        summary.append("Sensing of the main logs: %s. Compared: %s (sim/README.md, \"Sensing\")."
                       % ("; ".join(main_sensing) or "not recorded",
                          "; ".join(sorted({s for s in compare_sensing if s})) or
                          "not recorded"))
        summary.append("")
        summary.append("| claim | limit | log | measured, %s | result | measured, %s | result |"
                       % (label, clabel))
        summary.append("|---|---|---|---|---|---|---|")
    else:
        if main_sensing:
            summary.append("Sensing: %s (sim/README.md, \"Sensing\")." % "; ".join(main_sensing))
            summary.append("")
        summary.append("| claim | limit | log | measured | result |")
        summary.append("|---|---|---|---|---|")
    crow, jrows = [], []
    for c in oracle.CLAIMS:
        entries = rows.get(c.key) or [("—", oracle.Verdict(
            NOT_IN_LOG if len(args.logs) == 1 else "not in these logs", None))]
        others = compare_rows.get(c.key, [])
        for i, (log_name, v) in enumerate(entries):
            if args.compare:
                o = others[i][1] if i < len(others) else oracle.Verdict("not in the compared logs",
                                                                         None)
                summary.append("| %s | %s | %s | %s | **%s** | %s | **%s** |" % (
                    c.text, c.limit, log_name, v.measured, v.result, o.measured, o.result))
            else:
                summary.append("| %s | %s | %s | %s | **%s** |" % (c.text, c.limit, log_name,
                                                                  v.measured, v.result))
            crow.append([c.key, c.text, c.limit, log_name, label, v.measured, v.result])
            jrows.append({"key": c.key, "claim": c.text, "limit": c.limit, "log": log_name,
                          "sensing": label, "measured": v.measured, "value": v.value,
                          "result": v.result})
            print("kitt-report: %-5s %s (%s): %s" % (v.result, c.text, log_name, v.measured))
        for log_name, o in others:
            clabel = preset_label(sorted({s for s in compare_sensing if s}))
            crow.append([c.key, c.text, c.limit, log_name, clabel, o.measured, o.result])
            jrows.append({"key": c.key, "claim": c.text, "limit": c.limit, "log": log_name,
                          "sensing": clabel, "measured": o.measured, "value": o.value,
                          "result": o.result, "compared": True})
            print("kitt-report: %-5s %s (%s, %s): %s" % (o.result, c.text, log_name, clabel,
                                                        o.measured))
    summary.append("")
    if args.raw:
        summary += raw_section(args, compare_rows if args.compare else rows,
                               compare_sensing if args.compare else sensing_of, target)
    checked, _ = cross_checks(list(args.logs) + list(args.compare), args.urdf,
                                  args.ttc_period)
    summary += checked
    if args.console_shots:
        summary += console_section(args.console_shots, out)
    write_csv(os.path.join(out, "claims.csv"),
              ["key", "claim", "limit", "log", "sensing", "measured", "result"], crow)
    if args.claims_json:
        with open(args.claims_json, "w", encoding="utf-8") as f:
            json.dump(jrows, f, indent=1)
    path = os.path.join(out, "report.md")
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(summary + body) + "\n")
    print("kitt-report: %s" % path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

#!/usr/bin/env python3
"""kitt-report: figures (PNG), series (CSV) and a Markdown summary of teaching-session logs.

Usage: kitt-report [--out DIR] LOG.lcmlog...

Each log is read with the pure-Python message classes lcm-gen wrote into the build tree
(KITT_PYTHON_TYPES, set by the build/bin/kitt-report wrapper). What is drawn depends on what a
log holds: demonstrations and primitives (Fig. 2 style: demonstrations, the learned Gaussians'
ellipses and the generated trajectory), executions (end-effector paths per execution, Fig. 3),
null-space executions and obstacle distances (Fig. 4), tracking error per controller mode
(Fig. 6) and the barycentric weights with the end-effector error (Fig. 7).
"""
import argparse
import csv
import math
import os
import sys

sys.path.insert(0, os.environ.get("KITT_PYTHON_TYPES", ""))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Ellipse  # noqa: E402

import lcmlog  # noqa: E402

try:
    from kitt import (demonstration_t, learner_status_t, primitive_t, sim_world_t,  # noqa: E402
                      ttc_status_t)
except ImportError as e:  # pragma: no cover - a build problem, said clearly
    sys.exit("kitt-report: cannot import the generated message classes (%s); run it as "
             "build/bin/kitt-report or set KITT_PYTHON_TYPES=build/lcmtypes/python" % e)

CHANNELS = {
    "TTC_STATUS": ttc_status_t,
    "DEMONSTRATION": demonstration_t,
    "PRIMITIVE": primitive_t,
    "SIM_WORLD": sim_world_t,
    "LEARNER_STATUS": learner_status_t,
}
MODE_EXECUTE = ttc_status_t.MODE_EXECUTE
MODE_IMPEDANCE = ttc_status_t.MODE_IMPEDANCE


def executions(ttc):
    """Split TTC_STATUS messages into executions: maximal runs in EXECUTE or IMPEDANCE mode."""
    runs, cur = [], []
    for m in ttc:
        if m.mode in (MODE_EXECUTE, MODE_IMPEDANCE):
            if cur and cur[-1].mode != m.mode:
                runs.append(cur)
                cur = []
            cur.append(m)
        elif cur:
            runs.append(cur)
            cur = []
    if cur:
        runs.append(cur)
    return runs


def write_csv(path, header, rows):
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def ellipse(ax, mean, cov, i, j, **kw):
    c = [[cov[i][i], cov[i][j]], [cov[j][i], cov[j][j]]]
    tr, det = c[0][0] + c[1][1], c[0][0] * c[1][1] - c[0][1] * c[1][0]
    disc = math.sqrt(max(tr * tr / 4 - det, 0.0))
    l1, l2 = tr / 2 + disc, max(tr / 2 - disc, 0.0)
    angle = math.degrees(math.atan2(l1 - c[0][0], c[0][1])) if abs(c[0][1]) > 1e-15 else (
        0.0 if c[0][0] >= c[1][1] else 90.0)
    ax.add_patch(Ellipse((mean[i], mean[j]), 2 * 2 * math.sqrt(l1), 2 * 2 * math.sqrt(l2),
                         angle=angle, fill=False, **kw))


def fig_primitives(name, data, out, summary):
    demos = [d for d in data["DEMONSTRATION"]]
    prims = data["PRIMITIVE"]
    if not demos and not prims:
        return
    by_name = {}
    for p in prims:
        by_name.setdefault(p.name, []).append(p)
    names = sorted(set([d.primitive for d in demos]) | set(by_name))
    for prim in names:
        ds = [d for d in demos if d.primitive == prim]
        ps = by_name.get(prim, [])
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
        for ax, (i, j, li, lj) in zip(axes, [(0, 1, "x [m]", "y [m]"), (0, 2, "x [m]", "z [m]")]):
            for k, d in enumerate(ds):
                ax.plot([s[i] for s in d.position], [s[j] for s in d.position], lw=0.8,
                        color="0.6" if d.kind == demonstration_t.KIND_BATCH else "tab:orange",
                        label="demonstrations" if k == 0 else None)
            if ps:
                p = ps[-1]
                for g in range(p.num_gaussians):
                    cov = [p.covariances[g][r * p.dim:(r + 1) * p.dim] for r in range(p.dim)]
                    if p.dim > max(i, j):
                        ellipse(ax, p.means[g], cov, i, j, color="tab:blue", lw=1.0)
                if p.dim > max(i, j):
                    ax.plot([s[i] for s in p.position], [s[j] for s in p.position], "k", lw=1.6,
                            label="generated (v%d)" % p.version)
            ax.set_xlabel(li)
            ax.set_ylabel(lj)
            ax.axis("equal")
            ax.grid(True, lw=0.3)
        axes[0].legend(loc="best", fontsize=8)
        fig.suptitle("%s: primitive '%s' (%d demonstrations, %d versions)" %
                     (name, prim, len(ds), len(ps)))
        path = os.path.join(out, "%s_primitive_%s.png" % (name, prim))
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        summary.append("- ![%s](%s)" % (os.path.basename(path), os.path.basename(path)))
        for p in ps:
            write_csv(os.path.join(out, "%s_primitive_%s_v%d.csv" % (name, prim, p.version)),
                      ["t"] + ["p%d" % k for k in range(p.dim)],
                      [[k * p.sample_period] + list(row) for k, row in enumerate(p.position)])
        if ps:
            summary.append("  - '%s': %d versions, newest v%d, log-likelihood %.1f, %d samples "
                           "at %.3f s" % (prim, len(ps), ps[-1].version, ps[-1].log_likelihood,
                                          ps[-1].num_samples, ps[-1].sample_period))


def fig_executions(name, data, out, summary):
    runs = executions(data["TTC_STATUS"])
    if not runs:
        return
    fig, axes = plt.subplots(3, 1, figsize=(10, 9))
    rows = []
    for k, run in enumerate(runs):
        t0 = run[0].utime
        t = [(m.utime - t0) * 1e-6 for m in run]
        mode = "impedance" if run[0].mode == MODE_IMPEDANCE else "TTC"
        label = "%d: %s v%d" % (k + 1, mode, run[0].primitive_version)
        axes[0].plot([m.ee_position_measured[0] for m in run],
                     [m.ee_position_measured[1] for m in run], lw=1.0, label=label)
        axes[1].plot(t, [1e3 * m.ee_position_error for m in run], lw=0.8, label=label)
        for s in range(run[0].num_stacks):
            axes[2].plot(t, [m.weights[s] for m in run], lw=0.8,
                         label="%d %s" % (k + 1, run[0].stack_names[s]) if k < 3 else None)
        last = run[-1]
        err = [m.ee_position_error for m in run]
        rows.append([k + 1, mode, run[0].primitive_version, t[-1],
                     last.ee_position_measured[0], last.ee_position_measured[1],
                     last.ee_position_measured[2], max(err), max(m.force_norm for m in run)])
        write_csv(os.path.join(out, "%s_execution_%d.csv" % (name, k + 1)),
                  ["t", "x", "y", "z", "ee_error", "force_norm", "desired_stack"] +
                  ["w%d" % s for s in range(run[0].num_stacks)] + ["ns_error"],
                  [[ti, m.ee_position_measured[0], m.ee_position_measured[1],
                    m.ee_position_measured[2], m.ee_position_error, m.force_norm,
                    m.desired_stack] + list(m.weights) + [m.ns_error]
                   for ti, m in zip(t, run)])
    axes[0].set_xlabel("x [m]")
    axes[0].set_ylabel("y [m]")
    axes[0].axis("equal")
    axes[0].legend(fontsize=7)
    axes[1].set_xlabel("t [s]")
    axes[1].set_ylabel("EE error [mm]")
    axes[2].set_xlabel("t [s]")
    axes[2].set_ylabel("stack weights")
    axes[2].legend(fontsize=7, ncol=3)
    for ax in axes:
        ax.grid(True, lw=0.3)
    fig.suptitle("%s: executions" % name)
    fig.tight_layout()
    path = os.path.join(out, "%s_executions.png" % name)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    summary.append("- ![%s](%s)" % (os.path.basename(path), os.path.basename(path)))
    summary.append("")
    summary.append("| # | controller | version | duration [s] | end x [m] | end y [m] | end z [m] "
                   "| max EE error [mm] | max ‖f_e‖ [N] |")
    summary.append("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        summary.append("| %d | %s | %d | %.2f | %.4f | %.4f | %.4f | %.2f | %.1f |" %
                       (r[0], r[1], r[2], r[3], r[4], r[5], r[6], 1e3 * r[7], r[8]))
    summary.append("")


def fig_world(name, data, out, summary):
    world = data["SIM_WORLD"]
    if not world or world[0].num_obstacles == 0:
        return
    w0 = world[0]
    t0 = w0.utime
    fig, ax = plt.subplots(figsize=(10, 4))
    for li in range(w0.num_links):
        for oi in range(w0.num_obstacles):
            k = li * w0.num_obstacles + oi
            series = [m.link_obstacle_distance[k] for m in world]
            if min(series) < 0.3:
                ax.plot([(m.utime - t0) * 1e-6 for m in world], series, lw=0.8,
                        label="%s – %s" % (w0.link_names[li], w0.obstacles[oi].name))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("distance [m]")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=7)
    fig.suptitle("%s: link–obstacle distances" % name)
    fig.tight_layout()
    path = os.path.join(out, "%s_obstacles.png" % name)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    summary.append("- ![%s](%s)" % (os.path.basename(path), os.path.basename(path)))


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("logs", nargs="+")
    parser.add_argument("--out", default=None, help="output directory (default: LOG dir/report)")
    args = parser.parse_args(argv)
    out = args.out or os.path.join(os.path.dirname(os.path.abspath(args.logs[0])), "report")
    os.makedirs(out, exist_ok=True)
    summary = ["# kitt session report", ""]
    for log in args.logs:
        if not os.path.isfile(log):
            sys.exit("kitt-report: %s: no such log file" % log)
        name = os.path.splitext(os.path.basename(log))[0]
        data = lcmlog.decode_all(log, CHANNELS)
        summary.append("## %s" % name)
        summary.append("")
        summary.append("%s: %d TTC_STATUS, %d DEMONSTRATION, %d PRIMITIVE, %d SIM_WORLD messages"
                       "%s" % (os.path.basename(log), len(data["TTC_STATUS"]),
                               len(data["DEMONSTRATION"]), len(data["PRIMITIVE"]),
                               len(data["SIM_WORLD"]),
                               ", %d undecodable" % data["rejected"] if data["rejected"] else ""))
        summary.append("")
        fig_primitives(name, data, out, summary)
        fig_executions(name, data, out, summary)
        fig_world(name, data, out, summary)
        summary.append("")
    path = os.path.join(out, "report.md")
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(summary) + "\n")
    print("kitt-report: %s" % path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

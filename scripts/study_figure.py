#!/usr/bin/python3
"""The fundamental diagram of a demand study (make study, sweeps/etoile-study.toml).

Usage:
    /usr/bin/python3 scripts/study_figure.py SWEEP_DIR [--out FILE] [--base-total N]

Reads SWEEP_DIR/results.csv (written by python3 -m lanefree.sweep) and, for each
run, its macro.csv and summary.json. Each run gives one point: the means over
its release window (macro samples starting before the last release) of
`on_roundabout` (vehicles on the ring) and of `exited` per minute. Runs of one
policy and demand level (demand.generate.total / N, N = 1600 by default, the
rush hour) differ only by seed: their mean is drawn with bars from the lowest
to the highest seed, and the levels of each policy are joined in order (a
level with fewer seeds than the others, in a sweep not yet finished, says
how many). Every
minute sample of every run is drawn faintly behind.

Writes FILE (default SWEEP_DIR/study-fd.png) and, beside it, the diagram's
points as a table, STEM-levels.csv (study-levels.csv by default), both
atomically. One row per policy and demand level, in that order:

    policy              rotating or entering
    demand_total        demand.generate.total of the level (vehicles)
    demand_factor       demand_total / N (the x of the labels)
    runs                runs of the level (seeds)
    ring_mean           vehicles on the ring: mean over the runs of each run's
    ring_min, ring_max  release-window mean, and the lowest and highest run's
    exits_per_min_mean  exits per minute: the same for exits (veh/min)
    exits_per_min_min, exits_per_min_max

Bad input: one message on stderr naming the file, exit status 2, nothing
written.
"""

import argparse
import csv
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import figures  # noqa: E402,F401  (sets the Agg backend)
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

POLICIES = {False: ("rotating priority", "#1f77b4", "o"),
            True: ("entering priority", "#d62728", "s")}


def fail(msg):
    print(f"study_figure.py: error: {msg}", file=sys.stderr)
    sys.exit(2)


def read_macro(path):
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        fail(f"{path}: cannot read ({e.strerror})")
    for k in ("t_start", "t_end", "on_roundabout", "exited"):
        if not rows or k not in rows[0]:
            fail(f"{path}: expected a macro.csv with column {k}")
    return rows


def run_point(run_dir):
    """(entering_priority, total, ring samples, exits/min samples, window means)."""
    summary_path = os.path.join(run_dir, "summary.json")
    try:
        with open(summary_path, encoding="utf-8") as f:
            s = json.load(f)
        entering = bool(s["parameters"]["policy"]["entering_priority"])
        total = int(s["parameters"]["demand"]["generate"]["total"])
        last_release = float(s["drain"]["last_release_s"])
    except (OSError, ValueError, KeyError, TypeError) as e:
        fail(f"{summary_path}: expected a summary.json of a generated demand ({e})")
    rows = read_macro(os.path.join(run_dir, "macro.csv"))
    ring, exits, window = [], [], []
    for r in rows:
        t0, t1 = float(r["t_start"]), float(r["t_end"])
        if t1 <= t0:
            continue
        ring.append(float(r["on_roundabout"]))
        exits.append(float(r["exited"]) * 60.0 / (t1 - t0))
        window.append(t0 < last_release)
    ring, exits, window = np.array(ring), np.array(exits), np.array(window)
    if not window.any():
        fail(f"{run_dir}/macro.csv: no sample inside the release window")
    return entering, total, ring, exits, (ring[window].mean(), exits[window].mean())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep_dir")
    ap.add_argument("--out", default=None)
    ap.add_argument("--base-total", type=int, default=1600,
                    help="demand.generate.total of the 1x level (default 1600, the rush hour)")
    args = ap.parse_args(argv)
    table = os.path.join(args.sweep_dir, "results.csv")
    try:
        with open(table, newline="", encoding="utf-8") as f:
            results = list(csv.DictReader(f))
    except OSError as e:
        fail(f"{table}: cannot read ({e.strerror})")
    if not results or "run" not in results[0]:
        fail(f"{table}: expected the results.csv of a sweep (column run)")

    groups = {}  # (entering, total) -> [(ring mean, exits mean)]
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for r in results:
        entering, total, ring, exits, point = run_point(os.path.join(args.sweep_dir, r["run"]))
        groups.setdefault((entering, total), []).append(point)
        ax.scatter(ring, exits, s=4, color=POLICIES[entering][1], alpha=0.12, linewidths=0)
    levels = level_stats(groups)
    for entering, (label, colour, marker) in POLICIES.items():
        mine = [lv for lv in levels if lv["entering"] == entering]
        if not mine:
            continue
        counts = sorted({lv["runs"] for lv in mine})
        for lv in mine:
            x, y = lv["ring_mean"], lv["exits_per_min_mean"]
            ax.errorbar(x, y, xerr=[[x - lv["ring_min"]], [lv["ring_max"] - x]],
                        yerr=[[y - lv["exits_per_min_min"]], [lv["exits_per_min_max"] - y]],
                        fmt=marker, color=colour, ms=6, capsize=3, lw=1.2)
            note = "" if len(counts) == 1 else f" ({lv['runs']} seeds)"
            ax.annotate(f"{lv['demand_total'] / args.base_total:g}x{note}", (x, y),
                        textcoords="offset points", xytext=(6, -12 if entering else 6),
                        fontsize=8, color=colour)
        seeds = f"{counts[0]}" if len(counts) == 1 else f"{counts[0]}-{counts[-1]}"
        ax.plot([lv["ring_mean"] for lv in mine], [lv["exits_per_min_mean"] for lv in mine],
                "-", color=colour, lw=1.2,
                label=f"{label}: mean of {seeds} seeds, bars lowest to highest seed")
    ax.set_xlabel("vehicles on the ring (release-window mean of the minute samples)")
    ax.set_ylabel("exits per minute")
    ax.set_title("Étoile, rush-hour profile at 0.25x-1.5x demand: fundamental diagram")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    out = args.out or os.path.join(args.sweep_dir, "study-fd.png")
    stem = os.path.splitext(out)[0]
    table_out = (stem[:-3] if stem.endswith("-fd") else stem) + "-levels.csv"
    tmp = f"{out}.partial-{os.getpid()}.png"
    fig.tight_layout()
    fig.savefig(tmp, dpi=120)
    try:
        write_levels(levels, args.base_total, table_out)
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    print(f"{out}: {len(results)} runs; {table_out}: {len(levels)} levels")
    return 0


LEVEL_COLUMNS = ("policy", "demand_total", "demand_factor", "runs", "ring_mean", "ring_min",
                 "ring_max", "exits_per_min_mean", "exits_per_min_min", "exits_per_min_max")


def level_stats(groups):
    """Each policy's levels (rotating first, by demand): the diagram's points and bars."""
    levels = []
    for entering in (False, True):
        for total in sorted(t for (e, t) in groups if e == entering):
            pts = np.array(groups[(entering, total)])
            ring, exits = pts[:, 0], pts[:, 1]
            levels.append({"entering": entering, "demand_total": total, "runs": len(pts),
                           "ring_mean": ring.mean(), "ring_min": ring.min(),
                           "ring_max": ring.max(), "exits_per_min_mean": exits.mean(),
                           "exits_per_min_min": exits.min(), "exits_per_min_max": exits.max()})
    return levels


def write_levels(levels, base_total, path):
    """The rows of level_stats as LEVEL_COLUMNS, atomically."""
    tmp = f"{path}.partial-{os.getpid()}"
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(LEVEL_COLUMNS)
        for lv in levels:
            w.writerow(["entering" if lv["entering"] else "rotating", lv["demand_total"],
                        f"{lv['demand_total'] / base_total:.6g}", lv["runs"]]
                       + [f"{lv[k]:.3f}" for k in LEVEL_COLUMNS[4:]])
    os.replace(tmp, path)

if __name__ == "__main__":
    sys.exit(main())

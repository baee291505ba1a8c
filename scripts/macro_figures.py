#!/usr/bin/python3
"""Macroscopic figures of one or more lanefree runs, as the paper's Figs. 13-17.

Usage:
    /usr/bin/python3 scripts/macro_figures.py RUN_DIR [RUN_DIR2 ...] [--out DIR]
                                              [--labels A,B] [--no-snapshot]

Reads from each RUN_DIR:
    macro.csv         header beginning t_start,t_end,on_roundabout,exited,mean_speed,flow_vph
                      (docs/outputs.md); mean_speed empty when no vehicle was on the ring
    summary.json      optional: scenario name and policy for the legend
    geometry.json     for the snapshot (as in scripts/figures.py)
    trajectories.csv  optional, for the snapshot (header t,id,x,y,theta,...,phase)

Writes into DIR (default: the only RUN_DIR; required with several), each
atomically (temp file, then os.replace):
    fd.png            the fundamental diagram: exits per sample and mean detector
                      flow against vehicles on the ring, one marker per sample
                      (Figs. 14 and 16); several runs are overlaid. On the exits
                      panel a line joins the means of the diagram's four quarters
                      by on_roundabout_start (decisions.md D45)
    timeseries.png    on_roundabout, exited, mean_speed and flow_vph per sample
                      (Figs. 15 and 17); several runs are overlaid
    snapshot.png      the whole roundabout at its busiest step (Fig. 13): the step
                      of the densest sample with the most vehicles on the ring;
                      with several runs snapshot-<label>.png, one per run

A run without trajectories.csv gets no snapshot (a note says so). Bad input:
one message on stderr naming the file, exit status 2, and no PNG written.
"""

import argparse
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import figures  # noqa: E402  (sets the Agg backend)
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

MACRO_COLUMNS = ["t_start", "t_end", "on_roundabout", "exited", "mean_speed", "flow_vph"]
RING_PHASES = {"ring_entering", "rotating", "ring_exiting"}
PHASE_COLOURS = {
    "entry_branch": "#1f77b4",
    "ring_entering": "#ff7f0e",
    "rotating": "#2ca02c",
    "ring_exiting": "#d62728",
    "exit_branch": "#9467bd",
}
RUN_STYLES = [("#1f77b4", "o"), ("#d62728", "s"), ("#2ca02c", "^"), ("#9467bd", "D"),
              ("#ff7f0e", "v"), ("#8c564b", "P")]


def fail(msg):
    print(f"macro_figures.py: error: {msg}", file=sys.stderr)
    sys.exit(2)


def note(msg):
    print(f"macro_figures.py: note: {msg}", file=sys.stderr)


InputError = figures.InputError


# --------------------------------------------------------------------------------------
# Input
# --------------------------------------------------------------------------------------


def read_macro(path):
    """Returns {column: float array} for every column of macro.csv (empty field: nan)."""
    if not os.path.isfile(path):
        raise InputError(f"{path}: file not found (expected CSV with header "
                         f"{','.join(MACRO_COLUMNS)},...; written by lanefree run)")
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.read().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read ({e})") from None
    if not lines:
        raise InputError(f"{path}: empty file; expected header {','.join(MACRO_COLUMNS)},...")
    header = [c.strip() for c in lines[0].lstrip("\ufeff").split(",")]
    if header[: len(MACRO_COLUMNS)] != MACRO_COLUMNS:
        raise InputError(f"{path}: bad header {','.join(header)!r}; expected it to begin with "
                         f"{','.join(MACRO_COLUMNS)!r}")
    rows = []
    for n, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        fields = line.split(",")
        if len(fields) != len(header):
            raise InputError(f"{path}:{n}: expected {len(header)} fields, got {len(fields)}")
        row = []
        for name, text in zip(header, fields):
            if text == "":
                row.append(math.nan)
                continue
            try:
                val = float(text)
            except ValueError:
                raise InputError(f"{path}:{n}: column {name}: expected a number, got {text!r}") \
                    from None
            if not math.isfinite(val):
                raise InputError(f"{path}:{n}: column {name}: expected a finite number, "
                                 f"got {text!r}")
            row.append(val)
        rows.append(row)
    data = np.array(rows, dtype=np.float64).reshape(-1, len(header))
    out = {name: data[:, k] for k, name in enumerate(header)}
    for name in ("t_start", "t_end", "on_roundabout", "exited", "flow_vph"):
        if np.any(np.isnan(out[name])):
            raise InputError(f"{path}: column {name} may not be empty")
    if np.any(out["t_end"] <= out["t_start"]):
        raise InputError(f"{path}: every sample needs t_end > t_start")
    return out


def read_summary(path):
    doc = figures.read_json(path)
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        raise InputError(f"{path}: expected a JSON object at the top level")
    return doc


def policy_of(summary):
    try:
        entering = summary["parameters"]["policy"]["entering_priority"]
    except (KeyError, TypeError):
        return None
    return "entering priority" if entering else "rotating priority"


def last_release_of(summary):
    try:
        t = summary["drain"]["last_release_s"]
    except (KeyError, TypeError):
        return None
    return float(t) if isinstance(t, (int, float)) and not isinstance(t, bool) else None


def busiest_sample(macro):
    """Index of the sample with most vehicles on the ring (the first of equals), or None."""
    ring = macro["on_roundabout"]
    if not ring.size or not np.any(ring > 0):
        return None
    return int(np.argmax(ring))


def read_snapshot(path, t_lo, t_hi, r_in, r_out):
    """The rows of the step in [t_lo, t_hi) with most reference points on the ring.

    Streams the file (it can hold millions of rows) and keeps only that window.
    Returns (t, rows) with rows a list of (id, x, y, theta, v, phase), or None
    when the file is absent or the window holds no row.
    """
    if not os.path.isfile(path):
        return None
    steps = {}
    try:
        with open(path, encoding="utf-8") as f:
            header = f.readline()
            if not header:
                raise InputError(f"{path}: empty file; expected header "
                                 f"{','.join(figures.TRAJ_COLUMNS)},...")
            figures._check_header(path, header, figures.TRAJ_COLUMNS)
            cols = [c.strip() for c in header.rstrip("\r\n").split(",")]
            phase_col = cols.index("phase") if "phase" in cols else None
            for n, line in enumerate(f, start=2):
                head = line.split(",", 1)[0]
                try:
                    t = float(head)
                except ValueError:
                    raise InputError(f"{path}:{n}: column t: expected a number, got {head!r}") \
                        from None
                if t >= t_hi - 1e-9:
                    break  # rows are in time order (docs/outputs.md)
                if t < t_lo - 1e-9:
                    continue
                fields = line.rstrip("\r\n").split(",")
                try:
                    row = (int(fields[1]), float(fields[2]), float(fields[3]), float(fields[4]),
                           float(fields[5]),
                           fields[phase_col] if phase_col is not None else "")
                except (ValueError, IndexError):
                    raise InputError(f"{path}:{n}: expected numbers in id,x,y,theta,v") from None
                steps.setdefault(round(t, 6), []).append(row)
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read ({e})") from None
    if not steps:
        return None

    def on_ring(rows):
        return sum(1 for r in rows if r_in <= math.hypot(r[1], r[2]) <= r_out)

    best = max(sorted(steps), key=lambda t: on_ring(steps[t]))  # the earliest of equals
    return best, steps[best]


# --------------------------------------------------------------------------------------
# Drawing
# --------------------------------------------------------------------------------------


def _style(k):
    return RUN_STYLES[k % len(RUN_STYLES)]


def _full(macro):
    """Samples of full length (a shorter last sample is drawn hollow)."""
    length = macro["t_end"] - macro["t_start"]
    return length >= np.max(length) - 1e-6


def diagram_quarter_indices(macro, full, column):
    """The samples `full` (indices) sorted by `column` (ascending, ties in time order)
    and cut into four quarters at floor(j n / 4), so that the densest quarter is the
    ceil(n / 4) samples with the highest counts; empty quarters (n < 4) are left out
    (docs/decisions.md D45)."""
    order = sorted(full, key=lambda i: (float(macro[column][i]), -i))
    n = len(order)
    cuts = [j * n // 4 for j in range(5)]
    return [order[lo:hi] for lo, hi in zip(cuts, cuts[1:]) if hi > lo]


def figure_fd(runs):
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.5))
    for k, run in enumerate(runs):
        colour, marker = _style(k)
        m = run["macro"]
        full = _full(m)
        for ax, col in ((axes[0], "exited"), (axes[1], "flow_vph")):
            ax.scatter(m["on_roundabout"][full], m[col][full], s=18, color=colour, marker=marker,
                       label=run["label"], zorder=3)
            if np.any(~full):
                ax.scatter(m["on_roundabout"][~full], m[col][~full], s=18, facecolors="none",
                           edgecolors=colour, marker=marker, zorder=3)
        # D45: the diagram's quarters by the ring count at each sample's start, each
        # at its mean count and mean exits (verify.py's saturation compares the last
        # with the highest)
        if "on_roundabout_start" in m:
            quarters = diagram_quarter_indices(m, list(np.flatnonzero(full)),
                                               "on_roundabout_start")
            if len(quarters) == 4:
                xs = [float(np.mean(m["on_roundabout"][q])) for q in quarters]
                ys = [float(np.mean(m["exited"][q])) for q in quarters]
                axes[0].plot(xs, ys, color=colour, lw=1.2, marker="D", ms=6, mfc="white",
                             zorder=4, label=f"{run['label']}: mean of each quarter")
    if any(np.any(~_full(r["macro"])) for r in runs):
        fig.text(0.5, 0.005, "hollow markers: a run's shorter last sample", ha="center",
                 va="bottom", fontsize=7, color="#555555")
    minutes = _sample_minutes(runs)
    axes[0].set_ylabel(f"exited vehicles per sample ({minutes})")
    axes[1].set_ylabel("mean detector flow (veh/h)")
    axes[0].set_title("Fundamental diagram: exits")
    axes[1].set_title("Fundamental diagram: flow")
    for ax in axes:
        ax.set_xlabel("vehicles on the ring (sample mean)")
        ax.grid(True, lw=0.4, color="#e0e0e0")
        ax.set_xlim(left=0)
        ax.set_ylim(bottom=0)
        ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    return fig


def _sample_minutes(runs):
    lengths = {round(float(np.max(r["macro"]["t_end"] - r["macro"]["t_start"])), 3)
               for r in runs if r["macro"]["t_end"].size}
    if len(lengths) == 1:
        s = lengths.pop()
        return f"{s / 60:g} min" if s >= 60 else f"{s:g} s"
    return "per sample"


def figure_timeseries(runs):
    fig, axes = plt.subplots(4, 1, figsize=(9.0, 10.0), sharex=True)
    panels = [("on_roundabout", "vehicles on the ring"), ("exited", "exited per sample"),
              ("mean_speed", "mean ring speed (m/s)"), ("flow_vph", "mean flow (veh/h)")]
    for k, run in enumerate(runs):
        colour, marker = _style(k)
        m = run["macro"]
        t = m["t_end"] / 60.0
        for ax, (col, _) in zip(axes, panels):
            ax.plot(t, m[col], color=colour, marker=marker, ms=3, lw=1.0, label=run["label"])
            if run.get("last_release") is not None:
                ax.axvline(run["last_release"] / 60.0, color=colour, lw=0.8, linestyle=":")
    for ax, (_, ylabel) in zip(axes, panels):
        ax.set_ylabel(ylabel)
        ax.grid(True, lw=0.4, color="#e0e0e0")
        ax.set_ylim(bottom=0)
    axes[0].legend(fontsize=8, loc="best")
    axes[0].set_title("Macroscopic variables per sample")
    axes[-1].set_xlabel("time at the end of the sample (min); dotted: last release")
    fig.tight_layout()
    return fig


def figure_snapshot(geo, t, rows, label):
    fig, ax = plt.subplots(figsize=(8.0, 7.5))
    extent, names = figures.draw_road(ax, geo)
    length, width = geo["vehicle"]["length"], geo["vehicle"]["width"]
    r_in, r_out = geo["inner_radius"], geo["outer_radius"]
    counts = {}
    for _, x, y, theta, _, phase in rows:
        h = np.array([math.cos(theta), math.sin(theta)])
        n = np.array([-h[1], h[0]])
        p = np.array([x, y])
        # the body spans [0, length] ahead of the reference point (rear-edge midpoint)
        corners = [p - 0.5 * width * n, p + length * h - 0.5 * width * n,
                   p + length * h + 0.5 * width * n, p + 0.5 * width * n]
        colour = PHASE_COLOURS.get(phase, "#333333")
        ax.add_patch(Polygon(corners, closed=True, facecolor=colour, edgecolor="black", lw=0.2,
                             zorder=5))
        counts[phase] = counts.get(phase, 0) + 1
    on_ring = sum(1 for r in rows if r_in <= math.hypot(r[1], r[2]) <= r_out)
    handles = [Polygon([[0, 0]], facecolor=c, edgecolor="black", lw=0.2,
                       label=f"{p.replace('_', ' ')} ({counts[p]})")
               for p, c in PHASE_COLOURS.items() if counts.get(p)]
    if handles:
        ax.legend(handles=handles, fontsize=7, loc="upper left")
    ax.set_aspect("equal", adjustable="box")
    figures.fit_square_limits(ax, 1.05 * extent, names)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{label}: t = {t:.1f} s, {on_ring} vehicles on the ring, "
                 f"{len(rows)} on the network")
    return fig


# --------------------------------------------------------------------------------------
# Main
# --------------------------------------------------------------------------------------


def _unique_labels(labels):
    out, seen = [], {}
    for lab in labels:
        seen[lab] = seen.get(lab, 0) + 1
        out.append(lab if seen[lab] == 1 else f"{lab}-{seen[lab]}")
    return out


def _safe_name(label):
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in label)


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="macro_figures.py",
        description="Write fd.png, timeseries.png and snapshot(-<label>).png of one or more runs.")
    parser.add_argument("run_dirs", metavar="RUN_DIR", nargs="+")
    parser.add_argument("--out", metavar="DIR", default=None,
                        help="where to write the PNGs (default: the RUN_DIR when there is one)")
    parser.add_argument("--labels", default=None,
                        help="comma-separated legend labels, one per RUN_DIR (default: the "
                             "directory name and the priority policy)")
    parser.add_argument("--no-snapshot", action="store_true",
                        help="do not read trajectories.csv or draw the snapshot")
    args = parser.parse_args(argv)

    if args.out is None:
        if len(args.run_dirs) > 1:
            fail("--out DIR is required with more than one RUN_DIR")
        args.out = args.run_dirs[0]
    labels = None
    if args.labels is not None:
        labels = [s.strip() for s in args.labels.split(",")]
        if len(labels) != len(args.run_dirs) or not all(labels):
            fail(f"--labels: expected {len(args.run_dirs)} non-empty comma-separated labels, "
                 f"got {args.labels!r}")

    runs = []
    notes = []  # said only once every input has been read (bad input: one message)
    try:
        for k, run_dir in enumerate(args.run_dirs):
            if not os.path.isdir(run_dir):
                raise InputError(f"{run_dir}: not a directory (expected a run directory with "
                                 "macro.csv)")
            macro = read_macro(os.path.join(run_dir, "macro.csv"))
            summary = read_summary(os.path.join(run_dir, "summary.json"))
            if labels is not None:
                label = labels[k]
            else:
                label = os.path.basename(os.path.normpath(run_dir))
                pol = policy_of(summary)
                if pol and len(args.run_dirs) > 1:
                    label += f" ({pol})"
            run = {"dir": run_dir, "macro": macro, "label": label, "snapshot": None,
                   "last_release": last_release_of(summary)}
            busy = busiest_sample(macro)
            if not args.no_snapshot and busy is not None:
                geo_path = os.path.join(run_dir, "geometry.json")
                traj_path = os.path.join(run_dir, "trajectories.csv")
                if not os.path.isfile(traj_path):
                    notes.append(f"{traj_path}: not present; no snapshot of {run_dir}")
                else:
                    geo = figures.read_geometry(geo_path)
                    snap = read_snapshot(traj_path, macro["t_start"][busy], macro["t_end"][busy],
                                         geo["inner_radius"], geo["outer_radius"])
                    if snap is None:
                        notes.append(f"{traj_path}: no rows in the busiest sample; no snapshot")
                    else:
                        run["snapshot"] = (geo, snap[0], snap[1])
            runs.append(run)
        os.makedirs(args.out, exist_ok=True)
    except InputError as e:
        fail(str(e))
    except OSError as e:
        fail(f"{args.out}: cannot create the output directory ({e})")
    for msg in notes:
        note(msg)

    names = _unique_labels([_safe_name(os.path.basename(os.path.normpath(r["dir"])))
                            for r in runs])
    figs = [("fd.png", figure_fd(runs)), ("timeseries.png", figure_timeseries(runs))]
    for run, name in zip(runs, names):
        if run["snapshot"] is None:
            continue
        geo, t, rows = run["snapshot"]
        fname = "snapshot.png" if len(runs) == 1 else f"snapshot-{name}.png"
        figs.append((fname, figure_snapshot(geo, t, rows, run["label"])))
        print(f"{os.path.join(args.out, fname)}: busiest step t = {t:.1f} s "
              f"({len(rows)} vehicles on the network)")
    try:
        figures.save_all(figs, args.out)
    except OSError as e:
        fail(f"{args.out}: cannot write the PNGs ({e})")
    for name, _ in figs[:2]:
        print(os.path.join(args.out, name))
    return 0


if __name__ == "__main__":
    sys.exit(main())

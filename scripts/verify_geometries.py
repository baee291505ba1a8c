#!/usr/bin/python3
"""Acceptance of generated roundabouts under demand (make verify-geometries).

Usage:
    /usr/bin/python3 scripts/verify_geometries.py [--seeds N [N ...]] [--out DIR]
                                                  [--bin LANEFREE] [--duration S]

For each generator seed (default: the 20 seeds 101-120, fixed before any result
was seen), `lanefree generate --seed N` draws a roundabout of the supported
envelope (docs/envelope.md) and three runs are made of it, each releasing its
demand over --duration s (default 1200) with OD weights entry width x exit
width (`lanefree generate --demand`):

    probe      a demand above what the ring can carry, sized from the geometry:
               PROBE_RATE_PER_M = 3 vehicles a minute per metre of entry width,
               summed over the branches (sum of entry_width). The run is cut at
               the end of its release (--set simulation.duration=S: its queues
               would take long to drain and it is held to no target). It is
               saturated when its capacity is at most PROBE_MAX_SHARE = 0.8 of
               its demand (a fifth of the demand or more is left waiting); if
               not, it is repeated once at PROBE_RETRY = 3 times the demand
               (row "probe x3"), and if that is not saturated either the
               roundabout fails ("probe not saturated").
    moderate   MODERATE = 0.5 x the probe's capacity, in vehicles a minute
    overload   OVERLOAD = 1.5 x the probe's capacity

Measures of every run (scripts/verify.py, whose functions this reuses):

    capacity   mean exits of the best quarter of samples (the ceil(n / 4) full
               macro.csv samples with the most exits) per hour (veh/h); the
               probe's is the roundabout's capacity
    critical occupancy
               mean on_roundabout (vehicles on the ring, averaged over each
               sample's steps) of those same samples: the best quarter of full
               samples by exits, ties in time order (earlier first) (vehicles)
    min ring speed
               lowest sample mean_speed among the samples with a vehicle on the
               ring (m/s)
    saturation the diagram's densest quarter against its best quarter
               (docs/decisions.md D45): full samples sorted by on_roundabout_start,
               cut into four quarters at floor(j n / 4); mean exits of the densest
               quarter / the highest quarter mean

Targets of the moderate and overload runs: 0 collisions (audit.collision_events),
0 off-road vehicle-steps, 0 wrong-way vehicle-steps, no wrong exit, no
unfinished trip (every vehicle out at its own exit), no non-finite controller
output (audit.numerical_issues), min ring speed >= 1 m/s, saturation >= 0.9.
The probe is held only to being saturated. A run that lanefree refuses to
load (exit 2, e.g. a default of corridor.phi_b_deg or corridor.exit_arc_radius
that does not suit the geometry) or that fails (any other non-zero exit) fails
its roundabout, whose other runs are then not made; the error is printed after
the table.

Writes into --out (default runs/verify-geometries): seed-N/<run>.toml (the
scenario) and seed-N/<run>/ (the run directory) for each run, results.csv (one
row per run, columns in RESULT_COLUMNS below and in docs/usage.md), table.txt
(the table printed) and capacity.png (capacity against ring width and ring
area, colour by branch count).

Exit status: 0 when every roundabout meets every target, 1 when one does not,
2 on bad input (bad option, missing binary).
"""

import argparse
import csv
import math
import os
import subprocess
import sys
import time
import tomllib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import verify  # noqa: E402
from macro_figures import InputError, read_macro  # noqa: E402  (sets the Agg backend)
import matplotlib.pyplot as plt  # noqa: E402

DEFAULT_SEEDS = tuple(range(101, 121))  # fixed before any result was seen
DEFAULT_OUT = "runs/verify-geometries"
DEFAULT_BIN = "build/lanefree"
DEFAULT_DURATION = 1200.0  # s of release, every run

PROBE_RATE_PER_M = 3.0  # veh/min per metre of entry width (sum over branches)
PROBE_MAX_SHARE = 0.8   # saturated probe: capacity <= this share of its demand
PROBE_RETRY = 3.0       # the one repeat of an unsaturated probe, x its demand
MODERATE = 0.5          # x capacity
OVERLOAD = 1.5          # x capacity
MIN_RING_SPEED = 1.0    # m/s
MIN_SATURATION = 0.9

RUNS = ("probe", "moderate", "overload")

# (the key of a hard count in summary.json's audit.hard, the target's name)
HARD_TARGETS = (("collision_events", "collisions"), ("offroad_vehicle_steps", "offroad"),
                ("wrong_way_vehicle_steps", "wrong-way"), ("wrong_exits", "wrong exits"),
                ("unfinished_trips", "unfinished"), ("numerical_issues", "numerical"))

RESULT_COLUMNS = (
    "seed",                    # generator seed (lanefree generate --seed)
    "name",                    # scenario name of the run
    "inner_radius_m",          # R_in (m)
    "outer_radius_m",          # R_out (m)
    "ring_width_m",            # R_out - R_in (m)
    "ring_area_m2",            # pi (R_out^2 - R_in^2) (m^2)
    "branches",                # number of branches
    "entry_width_sum_m",       # sum of the branches' entry_width (m)
    "run",                     # probe, probe x3, moderate or overload
    "demand_veh_per_min",      # release rate (veh/min) over release_s
    "release_s",               # release duration (s)
    "exit_status",             # lanefree run's exit status (empty: not run)
    "trips",                   # vehicles of the demand
    "exited",                  # vehicles out (by any exit)
    "wrong_exits",             # out by another branch than their destination
    "unfinished",              # trips not out when the run ended
    "collisions",              # audit.collision_events
    "offroad_steps",           # audit.offroad_vehicle_steps (vehicle-steps)
    "wrong_way_steps",         # audit.wrong_way_vehicle_steps (vehicle-steps)
    "numerical_issues",        # audit.numerical_issues
    "audit_passed",            # summary.json audit.passed (every hard count 0)
    "min_ring_speed_mps",      # lowest sample mean ring speed (m/s)
    "saturation",              # D45 measure (ratio)
    "capacity_vph",            # best-quarter mean exits per hour (veh/h)
    "critical_occupancy_veh",  # mean on_roundabout of the best quarter (vehicles)
    "ended_by",                # summary.json drain.ended_by
    "wall_s",                  # wall time of lanefree run (s)
    "result",                  # PASS, FAIL, probe (held to saturation only)
    "failed",                  # the targets missed, separated by "; "
    "error",                   # lanefree's message when it did not run the scenario
)


class BadInput(Exception):
    pass


# --------------------------------------------------------------------------------------
# Rules and measures
# --------------------------------------------------------------------------------------


def read_geometry(path):
    """R_in, R_out, branch count and entry widths of a generated scenario file."""
    try:
        with open(path, "rb") as f:
            doc = tomllib.load(f)
        g = doc["geometry"]
        entries = [float(b["entry_width"]) for b in g["branches"]]
        r_in, r_out = float(g["inner_radius"]), float(g["outer_radius"])
    except (OSError, tomllib.TOMLDecodeError, KeyError, TypeError, ValueError) as e:
        raise InputError(f"{path}: cannot read the geometry ({e})") from None
    return {"inner_radius": r_in, "outer_radius": r_out, "branches": len(entries),
            "entry_width_sum": sum(entries),
            "ring_width": r_out - r_in, "ring_area": math.pi * (r_out ** 2 - r_in ** 2)}


def probe_rate(geometry):
    """The probe's demand (veh/min): PROBE_RATE_PER_M per metre of entry width."""
    return round(PROBE_RATE_PER_M * geometry["entry_width_sum"], 2)


def sized_rate(factor, capacity_vph):
    """factor x the capacity, in vehicles a minute (two decimals, as generate gets it)."""
    return round(factor * capacity_vph / 60.0, 2)


def probe_saturated(demand_vpm, capacity_vph):
    """the probe's demand is clearly above what the ring carried."""
    return (not math.isnan(capacity_vph)) and capacity_vph <= PROBE_MAX_SHARE * demand_vpm * 60.0


def critical_occupancy(macro):
    """mean on_roundabout of the best quarter of full samples (the ceil(n / 4) with
    the most exits, ties in time order), whose mean exits make the capacity; nan
    when no sample is full."""
    full = verify.full_samples(macro)
    if not full:
        return math.nan
    k = max(1, math.ceil(len(full) / 4))
    best = sorted(full, key=lambda i: (-float(macro["exited"][i]), i))[:k]
    return sum(float(macro["on_roundabout"][i]) for i in best) / k


def measure_run(run_dir):
    """The counts and measures of one run directory (summary.json, macro.csv)."""
    s = verify.read_summary(os.path.join(run_dir, "summary.json"))
    macro = read_macro(os.path.join(run_dir, "macro.csv"))
    min_speed, capacity, sat = verify.measures(macro)
    return {
        "trips": s["trips"], "exited": s["exited"], "hard": s["hard"],
        "audit_passed": s["passed"], "ended_by": str(s["drain"].get("ended_by", "")),
        "min_ring_speed": min_speed, "saturation": sat["saturation"],
        "capacity": capacity, "critical_occupancy": critical_occupancy(macro),
    }


def failed_targets(m):
    """The targets of a moderate or overload run that `m` (measure_run) misses."""
    failed = [name for key, name in HARD_TARGETS if m["hard"][key]]
    if not verify.at_least(m["min_ring_speed"], MIN_RING_SPEED):
        failed.append("min speed")
    if not verify.at_least(m["saturation"], MIN_SATURATION):
        failed.append("saturation")
    return failed


# --------------------------------------------------------------------------------------
# Rows and the table
# --------------------------------------------------------------------------------------


def make_row(seed, geometry, run, demand, release, measured=None, failed=(), result=None,
             exit_status=None, wall=None, error="", name=""):
    """One row of the table and results.csv; `measured` from measure_run or None."""
    if result is None:
        result = "PASS" if not failed else "FAIL"
    return {"seed": seed, "geometry": geometry, "run": run, "demand": demand,
            "release": release, "measured": measured, "failed": list(failed),
            "result": result, "exit_status": exit_status, "wall": wall, "error": error,
            "name": name}


def _num(v, fmt):
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)


TABLE_HEADS = ("seed", "R_in (m)", "R_out (m)", "branches", "run", "demand (veh/min)",
               "collisions", "offroad", "wrong-way", "exited/trips", "min v (m/s)",
               "saturation", "capacity (veh/h)", "crit. occ. (veh)", "result")


def result_cell(row):
    if row["result"] == "FAIL":
        return "FAIL: " + ", ".join(row["failed"])
    return row["result"]


def table_cells(row):
    g, m = row["geometry"] or {}, row["measured"]
    cells = [str(row["seed"]), _num(g.get("inner_radius"), ".1f"),
             _num(g.get("outer_radius"), ".1f"), _num(g.get("branches"), "d"), row["run"],
             _num(row["demand"], ".2f")]
    if m is None:
        cells += ["-"] * 8
    else:
        exited = f"{m['exited']}/{m['trips']}"
        if m["hard"]["wrong_exits"]:
            exited += f" ({m['hard']['wrong_exits']} wrong)"
        cells += [str(m["hard"]["collision_events"]), str(m["hard"]["offroad_vehicle_steps"]),
                  str(m["hard"]["wrong_way_vehicle_steps"]), exited,
                  _num(m["min_ring_speed"], ".2f"),
                  # three decimals: a 0.897 must not read as the 0.90 it misses
                  _num(m["saturation"], ".3f"), _num(m["capacity"], ".0f"),
                  _num(m["critical_occupancy"], ".1f")]
    return cells + [result_cell(row)]


def roundabout_passes(rows):
    """a roundabout passes when no row of it failed."""
    return all(r["result"] != "FAIL" for r in rows)


def table(rows):
    cells = [table_cells(r) for r in rows]
    widths = [max(len(h), *(len(c[i]) for c in cells)) for i, h in enumerate(TABLE_HEADS)]
    out = ["  ".join(h.ljust(w) for h, w in zip(TABLE_HEADS, widths)).rstrip(),
           "  ".join("-" * w for w in widths)]
    out += ["  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip() for row in cells]
    return "\n".join(out)


def summary_lines(rows):
    """The errors, the targets and the pass count under the table."""
    seeds = list(dict.fromkeys(r["seed"] for r in rows))
    by_seed = {s: [r for r in rows if r["seed"] == s] for s in seeds}
    lines = [f"seed {r['seed']} {r['run']}: {r['error']}" for r in rows if r["error"]]
    lines.append(f"targets (moderate {MODERATE:g} x and overload {OVERLOAD:g} x the probe's "
                 f"capacity): 0 collisions, 0 off-road steps, 0 wrong-way steps, every "
                 f"vehicle out at its own exit, 0 numerical_issues, min ring speed >= "
                 f"{MIN_RING_SPEED:g} m/s, saturation >= {MIN_SATURATION:g}; the probe "
                 f"(capacity <= {PROBE_MAX_SHARE:g} x its demand) is held to being saturated")
    held = [r for r in rows if r["run"] in ("moderate", "overload")]
    passed = [s for s in seeds if roundabout_passes(by_seed[s])]
    failed = [str(s) for s in seeds if s not in passed]
    lines.append(f"passed: {len(passed)} of {len(seeds)} roundabouts "
                 f"({sum(r['result'] == 'PASS' for r in held)} of {len(held)} moderate and "
                 f"overload runs)" + (f"; failing seeds: {', '.join(failed)}" if failed else ""))
    return lines


def csv_record(row):
    g, m = row["geometry"] or {}, row["measured"]

    def num(v, digits):
        if v is None or (isinstance(v, float) and math.isnan(v)):
            return ""
        return f"{v:.{digits}f}" if isinstance(v, float) else str(v)
    rec = {
        "seed": row["seed"], "name": row["name"],
        "inner_radius_m": num(g.get("inner_radius"), 1),
        "outer_radius_m": num(g.get("outer_radius"), 1),
        "ring_width_m": num(g.get("ring_width"), 1), "ring_area_m2": num(g.get("ring_area"), 0),
        "branches": num(g.get("branches"), 0),
        "entry_width_sum_m": num(g.get("entry_width_sum"), 2),
        "run": row["run"], "demand_veh_per_min": num(row["demand"], 2),
        "release_s": num(row["release"], 1), "exit_status": num(row["exit_status"], 0),
        "wall_s": num(row["wall"], 1), "result": row["result"],
        "failed": "; ".join(row["failed"]), "error": row["error"],
    }
    keys = ("trips", "exited", "wrong_exits", "unfinished", "collisions", "offroad_steps",
            "wrong_way_steps", "numerical_issues", "audit_passed", "min_ring_speed_mps",
            "saturation", "capacity_vph", "critical_occupancy_veh", "ended_by")
    if m is None:
        rec.update({k: "" for k in keys})
    else:
        h = m["hard"]
        rec.update({
            "trips": m["trips"], "exited": m["exited"], "wrong_exits": h["wrong_exits"],
            "unfinished": h["unfinished_trips"], "collisions": h["collision_events"],
            "offroad_steps": h["offroad_vehicle_steps"],
            "wrong_way_steps": h["wrong_way_vehicle_steps"],
            "numerical_issues": h["numerical_issues"],
            "audit_passed": "true" if m["audit_passed"] else "false",
            "min_ring_speed_mps": num(m["min_ring_speed"], 3),
            "saturation": num(m["saturation"], 4), "capacity_vph": num(m["capacity"], 1),
            "critical_occupancy_veh": num(m["critical_occupancy"], 2),
            "ended_by": m["ended_by"],
        })
    return rec


def write_csv(rows, path):
    tmp = path + ".tmp"
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=RESULT_COLUMNS, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow(csv_record(r))
    os.replace(tmp, path)


def capacity_points(rows):
    """(seed, geometry, capacity) of each roundabout's saturated probe."""
    return [(r["seed"], r["geometry"], r["measured"]["capacity"]) for r in rows
            if r["run"].startswith("probe") and r["result"] == "probe"
            and r["measured"] is not None and not math.isnan(r["measured"]["capacity"])]


def figure_capacity(rows, path):
    points = capacity_points(rows)
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.5), sharey=True)
    for ax, key, label in (
            (axes[0], "ring_width", r"ring width $R_\mathrm{out} - R_\mathrm{in}$ (m)"),
            (axes[1], "ring_area",
             r"ring area $\pi\,(R_\mathrm{out}^2 - R_\mathrm{in}^2)$ (m$^2$)")):
        ax.set_xlabel(label)
        ax.grid(True, alpha=0.3)
        if not points:
            ax.text(0.5, 0.5, "no capacity measured", ha="center", va="center",
                    transform=ax.transAxes)
            continue
        sc = ax.scatter([g[key] for _, g, _ in points], [c for _, _, c in points],
                        c=[g["branches"] for _, g, _ in points], cmap="viridis",
                        vmin=3, vmax=16, s=45, edgecolors="k", linewidths=0.5)
        for seed, g, c in points:
            ax.annotate(str(seed), (g[key], c), textcoords="offset points", xytext=(4, 3),
                        fontsize=7)
    axes[0].set_ylabel("capacity (veh/h, best quarter of the probe's samples)")
    if points:
        fig.colorbar(sc, ax=axes, label="branches")
    fig.suptitle("Generated roundabouts: capacity under the probe demand")
    fig.savefig(path, dpi=120)
    plt.close(fig)


# --------------------------------------------------------------------------------------
# Running lanefree
# --------------------------------------------------------------------------------------


def last_line(text):
    lines = [ln for ln in (text or "").splitlines() if ln.strip()]
    return lines[-1].strip() if lines else ""


def generate(binary, seed, out, name, demand=None, duration=None):
    cmd = [binary, "generate", "--seed", str(seed), "--out", out, "--name", name]
    if demand is not None:
        cmd += ["--demand", f"{demand:.10g}", "--duration", f"{duration:.10g}"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    return r.returncode, last_line(r.stderr)


def run_scenario(binary, scenario, run_dir, sets=()):
    cmd = [binary, "run", scenario, "--out", run_dir, "--quiet", "--no-trajectories",
           "--no-replay"]
    for s in sets:
        cmd += ["--set", s]
    t0 = time.monotonic()
    r = subprocess.run(cmd, capture_output=True, text=True)
    return r.returncode, last_line(r.stderr), time.monotonic() - t0


def note(msg):
    print(f"verify_geometries.py: {msg}", file=sys.stderr, flush=True)


def one_run(args, seed, geometry, run, demand, sets=()):
    """Generates and runs one scenario of `seed`; returns its row."""
    tag = run.replace(" ", "")
    base = os.path.join(args.out, f"seed-{seed}")
    scenario, run_dir = os.path.join(base, f"{tag}.toml"), os.path.join(base, tag)
    name = f"generated-{seed}-{tag}"
    row = dict(seed=seed, geometry=geometry, run=run, demand=demand, release=args.duration,
               name=name)
    rc, msg = generate(args.bin, seed, scenario, name, demand, args.duration)
    if rc != 0:
        return make_row(**row, failed=["generate error"], exit_status=rc,
                        error=f"lanefree generate exited {rc}: {msg}")
    rc, msg, wall = run_scenario(args.bin, scenario, run_dir, sets)
    note(f"seed {seed} {run}: {demand:g} veh/min, exit {rc}, {wall:.1f} s wall")
    if rc == 2:
        return make_row(**row, failed=["load error"], exit_status=rc, wall=wall,
                        error=f"not loaded: {msg}")
    if rc != 0:
        return make_row(**row, failed=["run error"], exit_status=rc, wall=wall,
                        error=f"lanefree run exited {rc}: {msg}")
    try:
        measured = measure_run(run_dir)
    except InputError as e:
        return make_row(**row, failed=["bad output"], exit_status=rc, wall=wall, error=str(e))
    if run.startswith("probe"):
        ok = probe_saturated(demand, measured["capacity"])
        return make_row(**row, measured=measured, result="probe" if ok else "FAIL",
                        failed=[] if ok else ["probe not saturated"], exit_status=rc,
                        wall=wall)
    return make_row(**row, measured=measured, failed=failed_targets(measured),
                    exit_status=rc, wall=wall)


def not_run(seed, geometry, run, why):
    return make_row(seed, geometry, run, None, None, failed=[f"not run ({why})"])


def verify_roundabout(args, seed):
    """The rows of one roundabout: probe (and its repeat), moderate, overload."""
    base = os.path.join(args.out, f"seed-{seed}")
    os.makedirs(base, exist_ok=True)
    geo_file = os.path.join(base, "geometry.toml")
    rc, msg = generate(args.bin, seed, geo_file, f"generated-{seed}")
    if rc != 0:
        return [make_row(seed, None, "probe", None, args.duration, failed=["generate error"],
                         exit_status=rc, error=f"lanefree generate exited {rc}: {msg}")] + \
               [not_run(seed, None, r, "generate error") for r in RUNS[1:]]
    geometry = read_geometry(geo_file)
    cut = [f"simulation.duration={args.duration:g}"]
    demand = probe_rate(geometry)
    rows = [one_run(args, seed, geometry, "probe", demand, cut)]
    if rows[-1]["failed"] == ["probe not saturated"]:
        # the one repeat at PROBE_RETRY x the demand; the first row is then reported only
        rows[-1].update(result=f"probe: not saturated, repeated x{PROBE_RETRY:g}", failed=[])
        rows.append(one_run(args, seed, geometry, f"probe x{PROBE_RETRY:g}",
                            round(PROBE_RETRY * demand, 2), cut))
    probe = rows[-1]
    if probe["result"] != "probe":
        why = probe["failed"][0] if probe["failed"] else "no capacity"
        return rows + [not_run(seed, geometry, r, why) for r in RUNS[1:]]
    capacity = probe["measured"]["capacity"]
    rows.append(one_run(args, seed, geometry, "moderate", sized_rate(MODERATE, capacity)))
    rows.append(one_run(args, seed, geometry, "overload", sized_rate(OVERLOAD, capacity)))
    return rows


# --------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------


def parse_args(argv):
    parser = argparse.ArgumentParser(
        prog="verify_geometries.py",
        description="Acceptance of generated roundabouts under demand: a capacity probe, "
                    "then 0.5x and 1.5x the capacity, each roundabout held to the targets.")
    parser.add_argument("--seeds", nargs="+", metavar="N",
                        help=f"generator seeds (default {DEFAULT_SEEDS[0]}-{DEFAULT_SEEDS[-1]})")
    parser.add_argument("--out", default=DEFAULT_OUT,
                        help=f"output directory (default {DEFAULT_OUT})")
    parser.add_argument("--bin", default=DEFAULT_BIN,
                        help=f"the lanefree binary (default {DEFAULT_BIN})")
    parser.add_argument("--duration", default=str(DEFAULT_DURATION),
                        help=f"s of release of every run (default {DEFAULT_DURATION:g})")
    args = parser.parse_args(argv)
    try:
        seeds = [int(s) for s in args.seeds] if args.seeds else list(DEFAULT_SEEDS)
    except ValueError:
        raise BadInput(f"--seeds: expected integers >= 0, got {' '.join(args.seeds)}") from None
    if any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise BadInput(f"--seeds: expected distinct integers >= 0, got "
                       f"{' '.join(map(str, seeds))}")
    args.seeds = seeds
    try:
        args.duration = float(args.duration)
    except ValueError:
        raise BadInput(f"--duration: expected seconds, a number in (0, 86400], got "
                       f"{args.duration}") from None
    if not (math.isfinite(args.duration) and 0 < args.duration <= 86400):
        raise BadInput(f"--duration: expected seconds, a number in (0, 86400], got "
                       f"{args.duration:g}")
    if not (os.path.isfile(args.bin) and os.access(args.bin, os.X_OK)):
        raise BadInput(f"--bin: {args.bin}: not an executable file (build it with make build)")
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise BadInput(f"--out: {args.out}: exists and is not a directory")
    return args


def main(argv=None):
    try:
        args = parse_args(argv)
        os.makedirs(args.out, exist_ok=True)
    except (BadInput, OSError) as e:
        print(f"verify_geometries.py: error: {e}", file=sys.stderr)
        return 2
    rows = []
    for seed in args.seeds:
        rows += verify_roundabout(args, seed)
    text = "\n".join([table(rows), *summary_lines(rows)])
    print(text)
    with open(os.path.join(args.out, "table.txt"), "w", encoding="utf-8") as f:
        f.write(text + "\n")
    write_csv(rows, os.path.join(args.out, "results.csv"))
    figure_capacity(rows, os.path.join(args.out, "capacity.png"))
    by_seed = {s: [r for r in rows if r["seed"] == s] for s in args.seeds}
    return 0 if all(roundabout_passes(v) for v in by_seed.values()) else 1


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""Acceptance table of rush-hour runs: the paper's claims as measurable targets.

Usage:
    /usr/bin/python3 scripts/verify.py RUN_DIR [RUN_DIR ...] [--safety-only RUN_DIR]...
                                       [--min-ring-speed V] [--min-saturation S]
                                       [--min-top-saturation S] [--report]

Reads summary.json and macro.csv (docs/outputs.md) of each run and prints one row
per run:

    audit        summary.json's verdict, audit.passed, as `lanefree run` prints it:
                 PASSED when every hard count (audit.hard: collision_events,
                 offroad_vehicle_steps, wrong_way_vehicle_steps, wrong_exits,
                 unfinished_trips, numerical_issues) is 0, else FAILED and the keys
                 of the non-zero ones                            target PASSED
    soft         the non-zero soft counts (audit.soft): corridor (reference point
                 outside its corridor, vehicle-steps), Theta (orientation beyond
                 its phase's Theta, vehicle-steps), missed (exits missed and gone
                 round for); "0" when none. Reported only: they never fail the verdict
    collisions   audit.collision_events (part of the verdict; shown for reading)
    offroad      audit.offroad_vehicle_steps (part of the verdict)
    exited       exited / trips, "(n wrong)" when n left by another branch than
                 their destination (part of the verdict)
    min speed    lowest sample mean_speed among the samples with a vehicle on the
                 ring (m/s)                                      target >= --min-ring-speed
    saturation   the diagram's densest quarter against its best quarter: the full-length
                 samples sorted by on_roundabout_start (the ring count at each sample's
                 first step; ties in time order) and cut into four quarters at
                 floor(j n / 4); mean exits of the densest quarter / the highest of the
                 four quarters' mean exits (docs/decisions.md D45)
                                                 target >= --min-saturation
                 "-" (and the target missed) for runs without the column
    sat (mean)   the same with the quarters by on_roundabout (the sample mean count),
                 which a minute whose exits stall raises by itself (D31); reported only
    top (start)  mean exits of the densest quarter by on_roundabout_start over the mean
                 exits of the best quarter of samples (the ceil(n / 4) samples with the
                 most exits); reported only (D31, D45: a diagram that does not fall
                 scores about 0.89 on it with 1-minute samples)
    top (mean)   the same with the densest quarter by on_roundabout: the issue's example
                 measure read literally       target >= --min-top-saturation
    capacity     mean exits of the best quarter, per hour (veh/h; reported only)
    ended        how the run ended (summary.json drain.ended_by): "empty +N s" (every
                 trip out, N s after the last release), or "drain_limit", "duration" or
                 "collision" and ": N on the road, M queued" (the vehicles left behind,
                 drain.on_network_at_end and queued_at_end); reported only

The verdict is read from summary.json, not recomputed, so the table's audit column
is the line `lanefree run` printed for the same run. A run is held to the audit
verdict and to the three traffic targets (min speed, saturation, top (mean)).
Runs given with --safety-only (e.g. the entering-priority run, where the paper
itself shows a quasi-gridlock and trips are left unfinished by design) are held to
collisions and offroad only; their audit column still shows the verdict.

Exit status: 0 when every target holds (or with --report), 1 when one fails,
2 on bad input (one message naming the file).
"""

import argparse
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from figures import read_json  # noqa: E402
from macro_figures import InputError, diagram_quarter_indices, read_macro  # noqa: E402

DEFAULT_MIN_RING_SPEED = 2.0  # m/s: a sample mean below this is taken as (quasi-)gridlock
# the diagram's densest quarter keeps 90 % of the exits of its best quarter (D45)
DEFAULT_MIN_SATURATION = 0.9
# the densest minutes keep 80 % of the exits of the best minutes (the example
# measure; a flat diagram scores about 0.89 on it with 1-minute samples, D45)
DEFAULT_MIN_TOP_SATURATION = 0.8


def fail(msg):
    print(f"verify.py: error: {msg}", file=sys.stderr)
    sys.exit(2)


HARD_KEYS = ("collision_events", "offroad_vehicle_steps", "wrong_way_vehicle_steps",
             "wrong_exits", "unfinished_trips", "numerical_issues")
# the soft counts and their short names in the table's soft column
SOFT_KEYS = (("corridor_violation_vehicle_steps", "corridor"),
             ("orientation_beyond_theta_vehicle_steps", "Theta"),
             ("missed_exits", "missed"))


def read_summary(path):
    doc = read_json(path, "the summary.json of a lanefree run")
    try:
        audit = doc["audit"]
        hard, soft = audit["hard"], audit["soft"]
        if not isinstance(audit["passed"], bool) or not isinstance(hard, dict) \
                or not isinstance(soft, dict):
            raise TypeError("passed, hard, soft")
        out = {
            # the verdict as lanefree wrote it: every hard count 0
            "passed": audit["passed"],
            "hard": {k: int(hard[k]) for k in HARD_KEYS},
            "soft": {k: int(soft[k]) for k, _ in SOFT_KEYS},
            "collisions": int(audit["collision_events"]),
            "offroad": int(audit["offroad_vehicle_steps"]),
            "trips": int(doc["trips"]),
            "exited": int(doc["exited"]),
            # out, but by another branch than their destination
            "wrong": int(audit["wrong_exits"]),
            "scenario": str(doc.get("scenario", "")),
            "seed": doc.get("seed"),
            "drain": doc.get("drain") or {},
        }
    except (KeyError, TypeError, ValueError) as e:
        raise InputError(f"{path}: missing or bad key {e} (expected audit.passed, audit.hard "
                         f"and audit.soft with their counts, audit.collision_events, "
                         f"audit.offroad_vehicle_steps, audit.wrong_exits, trips, exited; a "
                         f"run written before the audit had hard and soft counts must be "
                         f"run again)") from None
    try:
        out["entering_priority"] = bool(doc["parameters"]["policy"]["entering_priority"])
    except (KeyError, TypeError):
        out["entering_priority"] = None
    return out


def audit_cell(s):
    """the verdict as lanefree prints it: PASSED, or FAILED and the hard keys at fault."""
    if s["passed"]:
        return "PASSED"
    return "FAILED (" + ", ".join(k for k in HARD_KEYS if s["hard"][k]) + ")"


def soft_cell(s):
    found = [f"{name} {s['soft'][k]}" for k, name in SOFT_KEYS if s["soft"][k]]
    return ", ".join(found) if found else "0"


def ended_cell(drain):
    """how the run ended: 'empty +N s', or the reason and the vehicles left behind."""
    ended = str(drain.get("ended_by", "?"))
    if ended == "empty":
        if isinstance(drain.get("drain_time_s"), (int, float)):
            ended += f" +{drain['drain_time_s']:.0f} s"
        return ended
    road, queued = (drain.get(k) for k in ("on_network_at_end", "queued_at_end"))
    if isinstance(road, int) and isinstance(queued, int):
        ended += f": {road} on the road, {queued} queued"
    return ended


def quarter_mean(values):
    values = sorted(values, reverse=True)
    k = max(1, math.ceil(len(values) / 4))
    return sum(values[:k]) / k


def full_samples(macro):
    """indices of the samples of full length (a shorter last one is left out)."""
    length = macro["t_end"] - macro["t_start"]
    return [i for i in range(len(length)) if length[i] >= max(length) - 1e-6] if len(length) else []


def top_saturation_by(macro, full, column):
    """mean exits of the densest quarter of the `full` samples by `column` over the
    mean exits of the best quarter of samples (most exits); nan when there is none."""
    if not full or column not in macro:
        return math.nan
    exits = [float(macro["exited"][i]) for i in full]
    ring = [float(macro[column][i]) for i in full]
    best = quarter_mean(exits)
    k = max(1, math.ceil(len(full) / 4))
    densest = sorted(range(len(full)), key=lambda i: (-ring[i], i))[:k]
    return sum(exits[i] for i in densest) / k / best if best > 0 else math.nan


def diagram_quarters(macro, full, column):
    """mean exits of the four quarters of the `full` samples by `column`
    (macro_figures.diagram_quarter_indices: ascending, ties in time order, cut at
    floor(j n / 4)); empty quarters (n < 4) are left out."""
    return [sum(float(macro["exited"][i]) for i in q) / len(q)
            for q in diagram_quarter_indices(macro, full, column)]


def saturation_by(macro, full, column):
    """(D45) mean exits of the diagram's densest quarter by `column` over the highest
    quarter mean; nan when the column is missing, no sample is full or none exits."""
    if not full or column not in macro:
        return math.nan
    means = diagram_quarters(macro, full, column)
    return means[-1] / max(means) if max(means) > 0 else math.nan


def measures(macro):
    """min ring speed, capacity (veh/h) and the four saturation measures (a dict)."""
    speeds = [v for v in macro["mean_speed"] if not math.isnan(v)]
    min_speed = min(speeds) if speeds else math.nan
    full = full_samples(macro)
    sat = {
        "saturation": saturation_by(macro, full, "on_roundabout_start"),
        "sat (mean)": saturation_by(macro, full, "on_roundabout"),
        "top (start)": top_saturation_by(macro, full, "on_roundabout_start"),
        "top (mean)": top_saturation_by(macro, full, "on_roundabout"),
    }
    if not full:
        return min_speed, math.nan, sat
    best = quarter_mean([float(macro["exited"][i]) for i in full])
    length = macro["t_end"] - macro["t_start"]
    capacity = best * 3600.0 / float(length[full[0]])
    return min_speed, capacity, sat


SATURATIONS = ("saturation", "sat (mean)", "top (start)", "top (mean)")


def at_least(value, target):
    """a measured value meets its target (an unmeasured one, nan, does not)."""
    return not math.isnan(value) and value >= target


def evaluate(run_dir, safety_only, min_speed_target, min_sat_target,
             min_top_target=DEFAULT_MIN_TOP_SATURATION):
    if not os.path.isdir(run_dir):
        raise InputError(f"{run_dir}: not a directory (expected a lanefree run directory)")
    s = read_summary(os.path.join(run_dir, "summary.json"))
    macro = read_macro(os.path.join(run_dir, "macro.csv"))
    min_speed, capacity, sat = measures(macro)
    if safety_only:
        checks = {"collisions": s["collisions"] == 0, "offroad": s["offroad"] == 0}
    else:
        # the audit's verdict (every trip out by its own destination, no collision,
        # no body off the road, ...), as summary.json holds it
        checks = {"audit": s["passed"],
                  "min speed": at_least(min_speed, min_speed_target),
                  "saturation": at_least(sat["saturation"], min_sat_target),
                  "top (mean)": at_least(sat["top (mean)"], min_top_target)}
    policy = {True: "entering", False: "rotating", None: "?"}[s["entering_priority"]]
    row = {
        "run": os.path.basename(os.path.normpath(run_dir)),
        "policy": policy + (" (safety only)" if safety_only else ""),
        "audit": audit_cell(s),
        "soft": soft_cell(s),
        "collisions": str(s["collisions"]),
        "offroad": str(s["offroad"]),
        "exited": f"{s['exited']}/{s['trips']}" + (f" ({s['wrong']} wrong)" if s["wrong"] else ""),
        "min speed": "-" if math.isnan(min_speed) else f"{min_speed:.2f}",
        "capacity": "-" if math.isnan(capacity) else f"{capacity:.0f}",
        "ended": ended_cell(s["drain"]),
        "checks": checks,
    }
    # three decimals: a 0.897 must not read as the 0.90 it misses
    row.update({k: "-" if math.isnan(v) else f"{v:.3f}" for k, v in sat.items()})
    return row


COLUMNS = ["run", "policy", "audit", "soft", "collisions", "offroad", "exited", "min speed",
           *SATURATIONS, "capacity", "ended", "result"]


def table(rows):
    cells = []
    for r in rows:
        failed = [k for k, ok in r["checks"].items() if not ok]
        r = dict(r, result="PASS" if not failed else "FAIL: " + ", ".join(failed))
        cells.append([r[c] for c in COLUMNS])
    heads = ["run", "policy", "audit", "soft", "collisions", "offroad", "exited", "min v (m/s)",
             *SATURATIONS, "capacity (veh/h)", "ended", "result"]
    widths = [max(len(h), *(len(c[i]) for c in cells)) for i, h in enumerate(heads)]
    out = ["  ".join(h.ljust(w) for h, w in zip(heads, widths)).rstrip(),
           "  ".join("-" * w for w in widths)]
    out += ["  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip() for row in cells]
    return "\n".join(out)


def main(argv=None):
    parser = argparse.ArgumentParser(prog="verify.py",
                                     description="Acceptance table of lanefree rush-hour runs.")
    parser.add_argument("run_dirs", metavar="RUN_DIR", nargs="*",
                        help="runs held to every target")
    parser.add_argument("--safety-only", metavar="RUN_DIR", action="append", default=[],
                        help="a run held to the safety targets only (repeatable)")
    parser.add_argument("--min-ring-speed", type=float, default=DEFAULT_MIN_RING_SPEED,
                        help=f"m/s, lowest acceptable sample mean ring speed "
                             f"(default {DEFAULT_MIN_RING_SPEED})")
    parser.add_argument("--min-saturation", type=float, default=DEFAULT_MIN_SATURATION,
                        help=f"lowest acceptable saturation: the diagram's densest quarter "
                             f"over its best quarter (default {DEFAULT_MIN_SATURATION})")
    parser.add_argument("--min-top-saturation", type=float,
                        default=DEFAULT_MIN_TOP_SATURATION,
                        help=f"lowest acceptable top (mean): the densest quarter of samples "
                             f"over the best quarter of samples (default "
                             f"{DEFAULT_MIN_TOP_SATURATION})")
    parser.add_argument("--report", action="store_true",
                        help="print the table and exit 0 whatever the targets say")
    args = parser.parse_args(argv)
    if not args.run_dirs and not args.safety_only:
        fail("expected at least one RUN_DIR")
    for name in ("min_ring_speed", "min_saturation", "min_top_saturation"):
        v = getattr(args, name)
        if not math.isfinite(v) or v < 0:
            fail(f"--{name.replace('_', '-')}: expected a finite number >= 0, got {v}")
    try:
        rows = [evaluate(d, False, args.min_ring_speed, args.min_saturation,
                         args.min_top_saturation) for d in args.run_dirs]
        rows += [evaluate(d, True, args.min_ring_speed, args.min_saturation,
                          args.min_top_saturation) for d in args.safety_only]
    except InputError as e:
        fail(str(e))
    print(table(rows))
    failed = [r["run"] for r in rows if not all(r["checks"].values())]
    print(f"targets: audit PASSED (every hard count 0: no collision, no body off the road, "
          f"no wrong-way travel, all out by their destinations, no numerical issue; soft "
          f"counts are reported only), min ring speed >= {args.min_ring_speed:g} m/s, "
          f"saturation >= {args.min_saturation:g}, top (mean) >= {args.min_top_saturation:g} "
          f"(safety-only runs: collisions and offroad)")
    if failed:
        print(f"{len(failed)} of {len(rows)} runs miss a target: {', '.join(failed)}")
        return 0 if args.report else 1
    print(f"all {len(rows)} runs meet their targets")
    return 0


if __name__ == "__main__":
    sys.exit(main())

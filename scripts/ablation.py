#!/usr/bin/python3
"""The ablation table (make ablation, not part of make test): which results come
from the paper's method and which from lanefree's extensions.

Configurations (decisions.md D64):

    paper      --profile paper: every extension off, the repairs of the paper's
               misprints and gaps kept
    default    every key at its default
    -KEY       the default with one extension switched off: KEY set to the value
               the paper profile gives it (`lanefree params --json`, "paper");
               one row per key whose paper value is not its default
    paper+KEY  the paper profile with one extension back on (--paper-plus KEY,
               default safety.crossing_priority: the paper's crossings stop
               both vehicles, and without the yield rule every run locks)
    -guards    the default with both guards off (safety.braking_guard = false,
               safety.guard_horizon = 0): "-safety.braking_guard" alone falls
               back to the contact guard of D21

`policy.entering_factor` acts only under entering priority and gets no row on
these rotating-priority runs, and `safety.guard_horizon` alone acts only with
the braking guard off (it is in -guards).

Scenarios, in the order they are run (one simulation at a time, `nice -n 10`,
no trajectories, no replay, one thread): the Étoile rush hour
(scenarios/etoile-rush.toml) for each --rush-seeds, scenarios/etoile-dense.toml,
and each --generated SEED:DEMAND (`lanefree generate --seed SEED --demand
DEMAND --duration 1200`, DEMAND in vehicles a minute, as make
verify-geometries draws them). A run whose summary.json is already in the output
directory is not run again, so an interrupted table resumes; --table-only
prints the table from the runs there.

Columns per run: collision events, off-road vehicle-steps, wrong-way
vehicle-steps, exits (out / trips), missed exits, how the run ended
("empty", or "drain limit: N left" when the network was still not empty
LIMIT s after the last release: a gridlock), the lowest sample mean ring speed
(m/s) and the capacity (mean exits of the best quarter of the full samples, in
veh/h; scripts/verify.py). Writes OUT/ablation.csv and OUT/ablation.md (the
markdown of docs/results.md's ablation section).
"""

import argparse
import csv
import hashlib
import json
import math
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import verify  # noqa: E402  (read_summary)
import verify_geometries  # noqa: E402  (measure_run, generate; sets the Agg backend)

RUSH = "scenarios/etoile-rush.toml"
DENSE = "scenarios/etoile-dense.toml"
# rotating priority only: keys that act in no row of this table on their own
NO_ROW = ("policy.entering_factor", "safety.guard_horizon")
GENERATED_DURATION = 1200.0  # s, release window of a generated demand


def note(msg):
    print(f"ablation.py: {msg}", file=sys.stderr, flush=True)


def parameters(binary):
    r = subprocess.run([binary, "params", "--json"], capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"ablation.py: {binary} params --json failed: {r.stderr.strip()}")
    return json.loads(r.stdout)


def configurations(params, paper_plus=()):
    """[(name, decisions, cli arguments)] in table order."""
    configs = [("paper", "all", ["--profile", "paper"])]
    by_key = {p["key"]: p for p in params}
    for key in paper_plus:
        p = by_key.get(key)
        if p is None or not p["paper"]:
            sys.exit(f"ablation.py: --paper-plus {key}: not a key of the paper profile")
        configs.append((f"paper+{key}", "all but " + p["paper_decision"],
                        ["--profile", "paper", "--set", f"{key}={p['default']}"]))
    configs.append(("default", "", []))
    for p in params:
        if not p["paper"] or p["key"] in NO_ROW:
            continue
        if p["paper"] == p["default"]:
            continue  # the default already has the extension off (an option)
        configs.append(("-" + p["key"], p["paper_decision"], ["--set", f"{p['key']}={p['paper']}"]))
    configs.append(("-guards", "D21, D36", ["--set", "safety.braking_guard=false",
                                            "--set", "safety.guard_horizon=0"]))
    return configs


def scenarios(args, out):
    """[(label, scenario file, extra arguments)] in run order; generated files
    are written under OUT/scenarios."""
    items = []
    seeds = args.rush_seeds
    # the first rush seed, the dense burst and the generated rings before the
    # other rush seeds: a table cut short by time still has every kind of run
    if seeds:
        items.append((f"rush s{seeds[0]}", RUSH, ["--seed", str(seeds[0])]))
    if args.dense:
        items.append(("dense", DENSE, []))
    for g in args.generated:
        seed, demand = g.split(":")
        path = os.path.join(out, "scenarios", f"generated-{seed}.toml")
        if not os.path.exists(path):
            os.makedirs(os.path.dirname(path), exist_ok=True)
            rc, msg = verify_geometries.generate(args.binary, int(seed), path, f"generated-{seed}",
                                                 float(demand), GENERATED_DURATION)
            if rc != 0:
                sys.exit(f"ablation.py: generate --seed {seed}: {msg}")
        items.append((f"gen {seed} ({demand}/min)", path, []))
    for s in seeds[1:]:
        items.append((f"rush s{s}", RUSH, ["--seed", str(s)]))
    return items


def run_dir(out, scenario_label, config_name):
    safe = lambda s: "".join(c if c.isalnum() or c in "-_." else "_" for c in s)
    return os.path.join(out, "runs", safe(scenario_label), safe(config_name))


def run_one(binary, scenario, extra, cfg_args, directory):
    cmd = ["nice", "-n", "10", binary, "run", scenario, "--out", directory, "--quiet",
           "--no-trajectories", "--no-replay", "--threads", "1"] + extra + cfg_args
    t0 = time.monotonic()
    r = subprocess.run(cmd, capture_output=True, text=True)
    return r.returncode, r.stderr.strip().splitlines()[-1:] or [""], time.monotonic() - t0


def trips_digest(directory):
    """sha256 of trips.csv: two runs with the same digest drove every trip alike."""
    with open(os.path.join(directory, "trips.csv"), "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def measure(directory):
    # the counts as verify.py reads them (its checks and messages), the measures
    # as make verify-geometries takes them
    m = verify_geometries.measure_run(directory)
    s = verify.read_summary(os.path.join(directory, "summary.json"))
    d = s["drain"]
    left = int(d.get("on_network_at_end", 0)) + int(d.get("queued_at_end", 0))
    return {
        "collisions": s["hard"]["collision_events"],
        "offroad": s["hard"]["offroad_vehicle_steps"],
        "wrong_way": s["hard"]["wrong_way_vehicle_steps"],
        "exited": s["exited"],
        "trips": s["trips"],
        "missed": s["soft"]["missed_exits"],
        "ended_by": str(d.get("ended_by", "")),
        "left": left,
        "min_ring_speed": m["min_ring_speed"],
        "capacity": m["capacity"],
        "trips_sha256": trips_digest(directory),
    }


def ended_cell(r):
    if r["ended_by"] == "empty":
        return "empty"
    return f"{r['ended_by'].replace('_', ' ')}: {r['left']} left"


def num(v, fmt):
    return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)


def row_cells(r, default):
    if r is None:
        return ["not run"] + [""] * 8
    same = default is not None and r["trips_sha256"] == default["trips_sha256"]
    return ["=" if same else "", str(r["collisions"]), str(r["offroad"]), str(r["wrong_way"]),
            f"{r['exited']}/{r['trips']}", str(r["missed"]), ended_cell(r),
            num(r["min_ring_speed"], ".2f"), num(r["capacity"], ".0f")]


def markdown(configs, scens, results):
    """One table per scenario, one row per configuration."""
    out = []
    for s in scens:
        out += [f"{s[0]}:", "",
                "| configuration | off | = default | collisions | off-road | wrong-way | out/trips "
                "| missed exits | end | lowest ring speed (m/s) | capacity (veh/h) |",
                "|---|---|---|---|---|---|---|---|---|---|---|"]
        default = results.get((s[0], "default"))
        for name, dec, _ in configs:
            label = f"`{name}`" if name.startswith("-") else f"**{name}**"
            r = results.get((s[0], name))
            out.append(f"| {label} | {dec} | "
                       + " | ".join(row_cells(r, default if name != "default" else None))
                       + " |")
        out.append("")
    return "\n".join(out)


def write_csv(path, configs, scens, results):
    cols = ["scenario", "configuration", "decisions", "collisions", "offroad", "wrong_way",
            "exited", "trips", "missed", "ended_by", "left", "min_ring_speed", "capacity",
            "trips_sha256"]
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        for s in scens:
            for name, dec, _ in configs:
                r = results.get((s[0], name))
                if r is not None:
                    w.writerow({"scenario": s[0], "configuration": name, "decisions": dec, **r})


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--binary", default="build/lanefree")
    ap.add_argument("--out", default="runs/ablation")
    ap.add_argument("--rush-seeds", type=int, nargs="*", default=[1, 2, 3, 4, 5])
    ap.add_argument("--no-dense", dest="dense", action="store_false")
    ap.add_argument("--generated", nargs="*", default=["108:28.5", "112:31.2"],
                    help="SEED:DEMAND (vehicles a minute) of generated roundabouts")
    ap.add_argument("--paper-plus", nargs="*", default=["safety.crossing_priority"],
                    help="keys of the paper profile put back to their default, one row each")
    ap.add_argument("--only", nargs="*", default=None, help="configuration names to run")
    ap.add_argument("--table-only", action="store_true", help="no runs: the table of those there")
    args = ap.parse_args(argv)
    if not os.access(args.binary, os.X_OK):
        sys.exit(f"ablation.py: {args.binary}: not an executable (make build first)")
    configs = configurations(parameters(args.binary), args.paper_plus)
    if args.only is not None:
        configs = [c for c in configs if c[0] in args.only]
    scens = scenarios(args, args.out)
    results = {}
    for label, path, extra in scens:
        for name, _, cfg_args in configs:
            d = run_dir(args.out, label, name)
            if not os.path.exists(os.path.join(d, "summary.json")):
                if args.table_only:
                    continue
                rc, last, wall = run_one(args.binary, path, extra, cfg_args, d)
                if rc not in (0, 3):
                    note(f"{label} {name}: exit {rc}: {last[0]}")
                    continue
                note(f"{label} {name}: {wall:.1f} s")
            results[(label, name)] = measure(d)
            write_csv(os.path.join(args.out, "ablation.csv"), configs, scens, results)
            with open(os.path.join(args.out, "ablation.md"), "w", encoding="utf-8") as f:
                f.write(markdown(configs, scens, results))
    sys.stdout.write(markdown(configs, scens, results))
    return 0


if __name__ == "__main__":
    sys.exit(main())

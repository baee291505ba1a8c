"""Sweeps: many lanefree runs on a Dask cluster, merged into one table.

    /usr/bin/python3 -m lanefree.sweep SWEEP.toml [--workers N | --scheduler ADDRESS]

A sweep file lists runs as grids (each the Cartesian product of its lists;
[grid], or several [[grid]]) and/or one by one (docs/python.md has the whole
format):

    [sweep]
    out = "runs/my-sweep"          # sweep directory: one directory a run, and results.csv
    trajectories = false           # write trajectories.csv (default false)
    replay = false                 # write replay.html (default false)

    [grid]
    scenario = ["scenarios/etoile-rush.toml", "scenarios/etoile-rush-entering.toml"]
    seed = [1, 2, 3]
    [grid.set]                     # overrides, each a list of values
    "demand.generate.total" = [800, 1600]

    [[runs]]                       # single runs, besides (or instead of) the grid
    scenario = "scenarios/etoile-20.toml"
    seed = 7
    set = { "speed.v_star" = 10.0 }

Each run's directory is named by its scenario and a hash of its resolved
parameters (and demand, and which files it writes); a run whose summary.json
exists (written last, with the whole directory renamed into place) is finished
and is skipped when the sweep starts again. Runs go to a local cluster of one
worker per core by default, or to an existing Dask scheduler (--scheduler); a
worker lost mid-run has its run redone on another. Every worker must see the
sweep directory (a shared file system) and import lanefree.
"""

import argparse
import csv
import glob
import hashlib
import io
import itertools
import json
import os
import shutil
import sys
import time
import tomllib

import lanefree

EXIT_BAD_INPUT = 2
# resubmissions of a run whose workers kept dying (beyond the scheduler's own
# reassignment, distributed.scheduler.allowed-failures)
RESUBMITS = 3

HARD = ["collision_events", "offroad_vehicle_steps", "wrong_way_vehicle_steps", "wrong_exits",
        "unfinished_trips", "numerical_issues"]
SOFT = ["corridor_violation_vehicle_steps", "orientation_beyond_theta_vehicle_steps",
        "missed_exits"]
MACRO = ["max_on_roundabout", "max_exited_per_sample", "max_flow_vph", "min_mean_speed_mps"]


class SweepError(Exception):
    """Bad sweep input: the message names the file and the key."""


def _fail(where, what):
    raise SweepError(f"{where}: {what}")


def _check_keys(where, table, allowed):
    for k in table:
        if k not in allowed:
            _fail(where, f"unknown key '{k}': expected one of {', '.join(allowed)}")


def _as_list(where, key, value):
    if isinstance(value, list):
        if not value:
            _fail(where, f"key '{key}': expected a non-empty list, got []")
        return value
    return [value]


def _seed(where, value):
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        _fail(where, f"key 'seed': expected an integer >= 0, got {value!r}")
    return value


def read_sweep(path):
    """(options, specs) of a sweep file; specs are dicts {scenario, seed, set}."""
    try:
        with open(path, "rb") as f:
            doc = tomllib.load(f)
    except OSError as e:
        _fail(path, f"cannot read sweep file: {e.strerror}")
    except tomllib.TOMLDecodeError as e:
        _fail(path, f"TOML syntax error: {e}")
    _check_keys(path, doc, ["sweep", "grid", "runs"])
    opts = doc.get("sweep", {})
    if not isinstance(opts, dict):
        _fail(path, "key 'sweep': expected a table")
    _check_keys(f"{path}: [sweep]", opts, ["out", "trajectories", "replay"])
    if not isinstance(opts.get("out"), str) or not opts["out"]:
        _fail(path, "key 'sweep.out': expected the sweep directory (a string)")
    for k in ("trajectories", "replay"):
        if not isinstance(opts.get(k, False), bool):
            _fail(path, f"key 'sweep.{k}': expected true or false, got {opts[k]!r}")
    options = {"out": opts["out"], "trajectories": opts.get("trajectories", False),
               "replay": opts.get("replay", False)}

    specs = []
    grids = doc.get("grid", [])
    if isinstance(grids, dict):
        grids = [grids]
    if not isinstance(grids, list):
        _fail(path, "key 'grid': expected a table ([grid]) or an array of tables ([[grid]])")
    for gi, grid in enumerate(grids):
        where = f"{path}: [grid]" if len(grids) == 1 else f"{path}: grid[{gi}]"
        if not isinstance(grid, dict):
            _fail(where, "expected a table")
        _check_keys(where, grid, ["scenario", "seed", "set"])
        if "scenario" not in grid:
            _fail(where, "key 'scenario': expected a scenario file or a list of them, got nothing")
        scenarios = _as_list(where, "scenario", grid["scenario"])
        for s in scenarios:
            if not isinstance(s, str):
                _fail(where, f"key 'scenario': expected file names (strings), got {s!r}")
        seeds = [_seed(where, s) for s in _as_list(where, "seed", grid.get("seed"))]
        sets = grid.get("set", {})
        if not isinstance(sets, dict):
            _fail(where, "key 'set': expected a table of dotted keys, each a list of values")
        keys = list(sets)
        values = [_as_list(where, f"set.{k}", sets[k]) for k in keys]
        for scenario, seed, combo in itertools.product(scenarios, seeds,
                                                       itertools.product(*values)):
            specs.append({"scenario": scenario, "seed": seed, "set": dict(zip(keys, combo))})
    runs = doc.get("runs", [])
    if not isinstance(runs, list):
        _fail(path, "key 'runs': expected an array of tables ([[runs]])")
    for i, r in enumerate(runs):
        where = f"{path}: runs[{i}]"
        if not isinstance(r, dict):
            _fail(where, "expected a table")
        _check_keys(where, r, ["scenario", "seed", "set"])
        if not isinstance(r.get("scenario"), str):
            _fail(where, "key 'scenario': expected a scenario file (a string)")
        sets = r.get("set", {})
        if not isinstance(sets, dict):
            _fail(where, "key 'set': expected a table of dotted keys and values")
        specs.append({"scenario": r["scenario"], "seed": _seed(where, r.get("seed")),
                      "set": dict(sets)})
    if not specs:
        _fail(path, "expected runs: a [grid] or [[runs]], got none")
    return options, specs


def override_list(spec):
    """The run's --set strings, the seed last (as `lanefree run --seed` adds it)."""
    sets = lanefree.override_strings(spec["set"])
    if spec["seed"] is not None:
        sets.append(f"simulation.seed={spec['seed']}")
    return sets


def resolve(options, specs, where):
    """Load and check every run (before any starts): the tasks for the workers."""
    out = os.path.abspath(options["out"])
    texts = {}
    tasks = []
    seen = {}
    for i, spec in enumerate(specs):
        path = spec["scenario"]
        if path not in texts:
            try:
                with open(path, encoding="utf-8") as f:
                    texts[path] = f.read()
            except (OSError, UnicodeDecodeError) as e:
                _fail(where, f"run {i}: {path}: cannot read scenario file ({e})")
        overrides = override_list(spec)
        try:
            sc = lanefree.parse(texts[path], overrides, name=path)
        except lanefree.ScenarioError as e:
            _fail(where, f"run {i}: {e}")
        params = sc.to_dict()
        params.pop("source_path", None)
        ident = {"parameters": params, "demand": sc.demand(),
                 "outputs": {"trajectories": options["trajectories"], "replay": options["replay"]}}
        digest = hashlib.sha256(json.dumps(ident, sort_keys=True, separators=(",", ":"))
                                .encode()).hexdigest()[:16]
        run_id = f"{sc.name}-{digest}"
        if run_id in seen:
            _fail(where, f"run {i}: the same resolved parameters as run {seen[run_id]}")
        seen[run_id] = i
        tasks.append({"index": i, "run_id": run_id, "run_dir": os.path.join(out, run_id),
                      "scenario_file": path, "scenario_text": texts[path],
                      "overrides": overrides, "spec": spec,
                      "trajectories": options["trajectories"], "replay": options["replay"]})
    return out, tasks


def execute(task):
    """On a worker: run one task unless it is finished; its summary.json."""
    summary = os.path.join(task["run_dir"], "summary.json")
    if not os.path.exists(summary):
        sc = lanefree.parse(task["scenario_text"], task["overrides"], name=task["scenario_file"])
        lanefree.run(sc, out=task["run_dir"], trajectories=task["trajectories"],
                     replay=task["replay"])
    with open(summary, encoding="utf-8") as f:
        return json.load(f)


def finished(task):
    return os.path.exists(os.path.join(task["run_dir"], "summary.json"))


def row(task, summary, set_keys):
    """One line of results.csv."""
    spec = task["spec"]
    a = summary["audit"]
    r = {"run": task["run_id"], "scenario": summary["scenario"],
         "scenario_file": task["scenario_file"], "seed": summary["seed"]}
    for k in set_keys:
        r[f"set.{k}"] = spec["set"].get(k, "")
    r["passed"] = a["passed"]
    for k in HARD:
        r[k] = a["hard"][k]
    for k in SOFT:
        r[k] = a["soft"][k]
    r["trips"] = summary["trips"]
    r["exited"] = summary["exited"]
    r["simulated_time_s"] = summary["simulated_time_s"]
    r["ended_by"] = summary["drain"]["ended_by"]
    for k in MACRO:
        v = summary["macro"].get(k)
        r[k] = "" if v is None else v
    r["wall_time_s"] = round(summary["timing"]["wall_time_s"], 3)
    return r


def write_table(path, rows):
    """results.csv, whole or not at all."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    tmp = f"{path}.partial-{os.getpid()}"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(buf.getvalue())
    os.replace(tmp, path)


def remove_partials(out):
    """Staging directories of runs whose worker died (nothing runs any more)."""
    for p in glob.glob(os.path.join(out, ".*.partial-*")):
        shutil.rmtree(p, ignore_errors=True)


def default_workers():
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def run_tasks(todo, scheduler, workers, report):
    """Runs the tasks on Dask; report(task, summary or None, error or None) as each ends."""
    from dask.distributed import Client, LocalCluster, as_completed
    from distributed.scheduler import KilledWorker

    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=40)
        client = Client(cluster)
    try:
        futures = {}
        for t in todo:
            f = client.submit(execute, t, key=f"lanefree-{t['run_id']}", pure=False)
            futures[f] = (t, 0)
        pending = as_completed(list(futures))
        for f in pending:
            t, tries = futures.pop(f)
            try:
                summary = f.result()
            except KilledWorker:
                # the scheduler gave up on it after several lost workers: once more, anew
                if tries < RESUBMITS:
                    g = client.submit(execute, t, key=f"lanefree-{t['run_id']}-r{tries + 1}",
                                      pure=False)
                    futures[g] = (t, tries + 1)
                    pending.add(g)
                    continue
                report(t, None, "its workers were lost too often")
                continue
            except Exception as e:  # the run itself failed: reported, the sweep goes on
                report(t, None, f"{type(e).__name__}: {e}")
                continue
            report(t, summary, None)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python3 -m lanefree.sweep",
                                 description="run a lanefree sweep on Dask (docs/python.md)")
    ap.add_argument("sweep", help="sweep file (TOML)")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, default=None,
                   help="workers of the local cluster (default: one per core)")
    g.add_argument("--scheduler", default=None,
                   help="address of an existing Dask scheduler, e.g. tcp://10.0.0.1:8786")
    ap.add_argument("--table-only", action="store_true",
                    help="run nothing: write results.csv from the runs finished so far")
    args = ap.parse_args(argv)
    if args.workers is not None and args.workers < 1:
        print("error: --workers: expected an integer >= 1", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        options, specs = read_sweep(args.sweep)
        out, tasks = resolve(options, specs, args.sweep)
    except SweepError as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT

    t0 = time.monotonic()
    os.makedirs(out, exist_ok=True)
    set_keys = list(dict.fromkeys(k for t in tasks for k in t["spec"]["set"]))
    todo = [t for t in tasks if not finished(t)]
    n = len(tasks)
    print(f"sweep {args.sweep}: {n} runs, {n - len(todo)} finished before, {len(todo)} to run "
          f"-> {out}", flush=True)
    failed = []
    if todo and not args.table_only:
        workers = args.workers or default_workers()
        where = args.scheduler or f"a local cluster of {workers} workers"
        print(f"running on {where}", flush=True)
        done = [0]

        def report(task, summary, error):
            done[0] += 1
            spec = task["spec"]
            label = f"{task['run_id']} ({task['scenario_file']}, seed {spec['seed']}"
            label += "".join(f", {k}={v}" for k, v in spec["set"].items()) + ")"
            if error is not None:
                failed.append(task)
                print(f"[{done[0]}/{len(todo)}] {label}: FAILED: {error}", flush=True)
            else:
                wall = summary["timing"]["wall_time_s"]
                verdict = "PASSED" if summary["audit"]["passed"] else "FAILED"
                print(f"[{done[0]}/{len(todo)}] {label}: audit {verdict}, {summary['exited']}/"
                      f"{summary['trips']} out, {wall:.1f} s", flush=True)

        try:
            run_tasks(todo, args.scheduler, workers, report)
        except KeyboardInterrupt:
            print(f"interrupted: {done[0]} of {len(todo)} runs done; start the sweep again to "
                  "go on (finished runs are kept)", file=sys.stderr, flush=True)
            return 130
        remove_partials(out)
    rows = []
    for t in tasks:
        if finished(t):
            with open(os.path.join(t["run_dir"], "summary.json"), encoding="utf-8") as f:
                rows.append(row(t, json.load(f), set_keys))
    table = os.path.join(out, "results.csv")
    if rows:
        write_table(table, rows)
    print(f"{len(rows)} of {n} runs finished; table {table}; {time.monotonic() - t0:.1f} s wall",
          flush=True)
    return 1 if failed or len(rows) < n else 0


if __name__ == "__main__":
    # through the package, so that the workers unpickle lanefree.sweep.execute, not __main__'s
    from lanefree import sweep as _sweep
    sys.exit(_sweep.main())

"""Tests of the sweeps (python/lanefree/sweep.py) on local Dask clusters.

Run with:  PYTHONPATH=build/python /usr/bin/python3 -m unittest discover -s tests/python
"""

import csv
import glob
import os
import re
import signal
import subprocess
import time
import unittest

from common import LANEFREE_BIN, PYTHON, SCENARIOS, TempDirTestCase, read_json

RUSH = os.path.join(SCENARIOS, "etoile-rush.toml")
# a small rush hour (100 to 120 vehicles over 2 min, about a second a run)
SWEEP = """
[sweep]
out = "{out}"

[grid]
scenario = "{scenario}"
seed = {seeds}

[grid.set]
"demand.generate.total" = {totals}
"demand.generate.duration" = 120.0
"demand.generate.profile" = [[1, 1]]
"demand.generate.drain_limit" = 300.0
"""


def cli_sets(total):
    return ["--set", f"demand.generate.total={total}", "--set", "demand.generate.duration=120.0",
            "--set", "demand.generate.profile=[1, 1]", "--set", "demand.generate.drain_limit=300.0"]


class SweepTest(TempDirTestCase):
    def write_sweep(self, seeds, totals, name="sweep.toml"):
        path = self.path(name)
        out = self.path("out")
        with open(path, "w", encoding="utf-8") as f:
            f.write(SWEEP.format(out=out, scenario=RUSH, seeds=seeds, totals=totals))
        return path, out

    def sweep(self, *args, **kw):
        return subprocess.run([PYTHON, "-m", "lanefree.sweep", *args], capture_output=True,
                              text=True, timeout=600, **kw)

    def table(self, out):
        with open(os.path.join(out, "results.csv"), newline="", encoding="utf-8") as f:
            return list(csv.DictReader(f))

    def test_a_worker_killed_mid_sweep_every_run_done_once_and_a_second_start_does_nothing(self):
        from dask.distributed import LocalCluster

        path, out = self.write_sweep("[1, 2, 3, 4]", "[100, 120]")
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                          dashboard_address=None, silence_logs=50) as cluster:
            proc = subprocess.Popen([PYTHON, "-m", "lanefree.sweep", path, "--scheduler",
                                     cluster.scheduler_address], stdout=subprocess.PIPE,
                                    stderr=subprocess.STDOUT, text=True)
            # a run in progress is a staging directory named after its worker's pid;
            # kill that worker, and check that the run was left unfinished
            killed = None
            tried = set()
            deadline = time.monotonic() + 300
            while killed is None and proc.poll() is None and time.monotonic() < deadline:
                for p in glob.glob(os.path.join(out, ".*.partial-*")):
                    pid = int(p.rsplit("-", 1)[1])
                    if pid in tried:
                        continue
                    tried.add(pid)
                    try:
                        os.kill(pid, signal.SIGKILL)
                    except ProcessLookupError:  # gone already: try the next run
                        break
                    time.sleep(0.2)
                    if os.path.isdir(p):  # died mid-run: nothing committed
                        killed = os.path.basename(p)[1:].split(".partial-")[0]
                    break
                time.sleep(0.01)
            log, _ = proc.communicate(timeout=600)
        self.assertEqual(proc.returncode, 0, log)
        self.assertIsNotNone(killed, f"no worker was killed mid-run (tried {tried}):\n{log}")

        rows = self.table(out)
        self.assertEqual(len(rows), 8)
        ids = [r["run"] for r in rows]
        self.assertEqual(len(set(ids)), 8)
        self.assertIn(killed, ids)
        # every run once: one progress line each, one directory each, no staging left
        done = re.findall(r"^\[\d+/8\] (\S+) ", log, re.M)
        self.assertEqual(sorted(done), sorted(ids), log)
        self.assertEqual(sorted(os.listdir(out)), sorted(ids + ["results.csv"]))
        for r in rows:
            self.assertEqual(sorted(os.listdir(os.path.join(out, r["run"]))),
                             ["corridors.json", "geometry.json", "macro.csv", "summary.json",
                              "trips.csv"])
        # the table: parameters, audit counts, macro figures, wall time
        grid = sorted((int(r["seed"]), int(r["set.demand.generate.total"])) for r in rows)
        self.assertEqual(grid, [(s, t) for s in (1, 2, 3, 4) for t in (100, 120)])
        for r in rows:
            summary = read_json(os.path.join(out, r["run"], "summary.json"))
            self.assertEqual(r["passed"], str(summary["audit"]["passed"]))
            self.assertEqual(int(r["collision_events"]), summary["audit"]["collision_events"])
            self.assertEqual(int(r["exited"]), summary["exited"])
            self.assertEqual(int(r["trips"]), int(r["set.demand.generate.total"]))
            self.assertEqual(float(r["max_flow_vph"]), summary["macro"]["max_flow_vph"])
            self.assertGreater(float(r["wall_time_s"]), 0.0)

        # a second start finds every run finished and changes nothing
        stamps = {i: os.stat(os.path.join(out, i, "summary.json")).st_mtime_ns for i in ids}
        with open(os.path.join(out, "results.csv"), "rb") as f:
            table = f.read()
        again = self.sweep(path, "--workers", "2")
        self.assertEqual(again.returncode, 0, again.stdout + again.stderr)
        self.assertIn("8 runs, 8 finished before, 0 to run", again.stdout)
        self.assertNotIn("running on", again.stdout)
        self.assertEqual(stamps, {i: os.stat(os.path.join(out, i, "summary.json")).st_mtime_ns
                                  for i in ids})
        with open(os.path.join(out, "results.csv"), "rb") as f:
            self.assertEqual(f.read(), table)

        # the same runs from the CLI give the same files, byte for byte
        for r in (rows[0], rows[-1]):
            cli = self.path("cli-" + r["run"])
            subprocess.run([LANEFREE_BIN, "run", RUSH, "--out", cli, "--quiet", "--no-replay",
                            "--no-trajectories", "--seed", r["seed"],
                            *cli_sets(r["set.demand.generate.total"])], check=True)
            self.assertSameRun(os.path.join(out, r["run"]), cli)

    def test_a_local_cluster_by_default(self):
        path, out = self.write_sweep("[5]", "[100, 110]")
        res = self.sweep(path, "--workers", "2")
        self.assertEqual(res.returncode, 0, res.stdout + res.stderr)
        self.assertIn("running on a local cluster of 2 workers", res.stdout)
        self.assertEqual(len(re.findall(r"^\[\d/2\] ", res.stdout, re.M)), 2)
        rows = self.table(out)
        self.assertEqual([r["set.demand.generate.total"] for r in rows], ["100", "110"])
        self.assertTrue(all(r["seed"] == "5" for r in rows))

    def test_grids_and_single_runs_in_file_order(self):
        from lanefree import sweep
        path = self.path("grids.toml")
        with open(path, "w", encoding="utf-8") as f:
            f.write(f"""[sweep]\nout = "o"\n
[[grid]]\nscenario = "{RUSH}"\nseed = [1, 2]\n[grid.set]\n"speed.v_star" = [10.0, 11.0]\n
[[grid]]\nscenario = "{RUSH}"\n[grid.set]\n"simulation.duration" = 60.0\n
[[runs]]\nscenario = "{RUSH}"\nseed = 9\nset = {{ "speed.v_star" = 9.0 }}\n""")
        options, specs = sweep.read_sweep(path)
        self.assertEqual(options, {"out": "o", "trajectories": False, "replay": False})
        self.assertEqual([(s["seed"], s["set"]) for s in specs],
                         [(1, {"speed.v_star": 10.0}), (1, {"speed.v_star": 11.0}),
                          (2, {"speed.v_star": 10.0}), (2, {"speed.v_star": 11.0}),
                          (None, {"simulation.duration": 60.0}), (9, {"speed.v_star": 9.0})])
        self.assertEqual(sweep.override_list(specs[0]), ["speed.v_star=10.0", "simulation.seed=1"])

    def test_bad_input_is_one_message_exit_2_and_nothing_written(self):
        path, out = self.write_sweep("[1]", "[100]")
        cases = [
            ("[sweep]\nout = 'o'\n[grid]\nscenario = 'x.toml'\nseeds = [1]\n", "unknown key 'seeds'"),
            ("[sweep]\nout = 3\n", "key 'sweep.out': expected the sweep directory"),
            ("[sweep]\nout = 'o'\n[grid]\nscenario = 'nothing.toml'\n", "cannot read scenario file"),
            ("[sweep]\nout = 'o'\n[grid]\nscenario = '{}'\nseed = [-1]\n".format(RUSH),
             "key 'seed': expected an integer >= 0"),
            ("[sweep]\nout = 'o'\n[grid]\nscenario = '{}'\n[grid.set]\n'speed.v_star' = [30]\n"
             .format(RUSH), "run 0: --set speed.v_star: key 'speed.v_star': expected a number in"),
            ("[sweep\n", "TOML syntax error"),
        ]
        for text, expected in cases:
            with open(path, "w", encoding="utf-8") as f:
                f.write(text)
            res = self.sweep(path, cwd=self.tmp)
            self.assertEqual(res.returncode, 2, text)
            self.assertEqual(res.stdout, "")
            self.assertTrue(res.stderr.startswith(f"error: {path}"), res.stderr)
            self.assertIn(expected, res.stderr)
            self.assertEqual(len(res.stderr.strip().splitlines()), 1, res.stderr)
            self.assertFalse(os.path.exists(out) or os.path.exists(self.path("o")))


if __name__ == "__main__":
    unittest.main()

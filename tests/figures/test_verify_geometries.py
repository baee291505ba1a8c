"""Tests of scripts/verify_geometries.py: the demand sizing rule, the measures, the
verdict, the table, and the whole procedure against a stand-in lanefree binary
that writes small synthetic run directories.

Run with:  /usr/bin/python3 -m unittest discover -s tests/figures
"""

import csv
import math
import os
import stat
import subprocess
import sys
import unittest

import numpy as np

from fixtures import HERE, PNG_SIGNATURE, PYTHON, ROOT, TempDirTestCase
from test_macro_figures import make_run

sys.path.insert(0, os.path.join(ROOT, "scripts"))
import verify_geometries as vg  # noqa: E402

SCRIPT = os.path.join(ROOT, "scripts", "verify_geometries.py")

# a run that meets every target: 84 of 84 out, lowest ring speed 4 m/s, the
# diagram's densest quarter 29 exits against its best 30 (saturation 0.967)
GOOD = dict(ring=[5, 20, 40, 45], exits=[5, 20, 30, 29], speeds=[11.0, 8.0, 5.0, 4.0])

# A stand-in for build/lanefree. `generate` writes a three-branch roundabout with
# entries 4 + 5 + 6 = 15 m (the probe: 45 veh/min) and the demand asked for; `run`
# writes one-minute samples whose exits are min(demand, capacity) a minute, then
# drains at capacity. Per seed (the scenario is named generated-<seed>-<run>):
#   1: capacity 30 veh/min, every run clean
#   2: refused at load, as lanefree does (exit 2 and one message)
#   3: capacity 30 veh/min, the overload run has a collision
#   4: capacity 40 veh/min: the first probe (45 veh/min) is not saturated, its
#      repeat at 135 veh/min is
#   5: the run fails with exit 1
STAND_IN = r'''
import math, os, sys, tomllib
sys.path.insert(0, {tests!r})
from test_macro_figures import make_run

args = sys.argv[1:]
opt = lambda k: args[args.index(k) + 1] if k in args else None
if args[0] == "generate":
    text = ('name = "%s"\n[geometry]\ninner_radius = 20.0\nouter_radius = 40.0\n' % opt("--name"))
    for k, w in enumerate((4.0, 5.0, 6.0)):
        text += ('[[geometry.branches]]\nname = "B%d"\nangle_deg = %d\nentry_width = %g\n'
                 'exit_width = 4.0\nlength = 40.0\n' % (k, 120 * k, w))
    if opt("--demand"):
        rate, duration = float(opt("--demand")), float(opt("--duration"))
        text += ("[demand.generate]\ntotal = %d\nduration = %g\n"
                 % (round(rate * duration / 60), duration))
    open(opt("--out"), "w").write(text)
    sys.exit(0)
doc = tomllib.load(open(args[1], "rb"))
seed = int(doc["name"].split("-")[1])
if seed == 2:
    print("error: %s: key 'corridor.phi_b_deg': expected a number below 27.3, got 30" % args[1],
          file=sys.stderr)
    sys.exit(2)
if seed == 5:
    print("error: cannot write", file=sys.stderr)
    sys.exit(1)
sets = [args[i + 1] for i, a in enumerate(args) if a == "--set"]
cut = any(s.startswith("simulation.duration=") for s in sets)
total, duration = doc["demand"]["generate"]["total"], doc["demand"]["generate"]["duration"]
cap = 40.0 if seed == 4 else 30.0
rate = total * 60.0 / duration
exits = [int(min(rate, cap))] * int(duration // 60)
left = total - sum(exits)
while left > 0 and not cut:
    exits.append(int(min(left, cap)))
    left -= exits[-1]
ring = [0.5 * e + 1 for e in exits]
collisions = 1 if seed == 3 and doc["name"].endswith("overload") else 0
make_run(opt("--out"), ring, exits, [8.0] * len(exits), trips=total, exited=sum(exits),
         collisions=collisions)
'''


def macro_of(ring, exits, speeds=None, length=60.0):
    n = len(exits)
    return {"t_start": np.array([length * k for k in range(n)]),
            "t_end": np.array([length * (k + 1) for k in range(n)]),
            "on_roundabout": np.array(ring, dtype=float),
            "on_roundabout_start": np.array(ring, dtype=float),
            "exited": np.array(exits, dtype=float),
            "mean_speed": np.array(speeds or [8.0] * n, dtype=float)}


class RulesTest(TempDirTestCase):
    prefix = "verify-geometries-test-"

    def test_the_probe_demand_is_3_per_metre_of_entry_width(self):
        path = self.path("g.toml")
        with open(path, "w") as f:
            f.write("[geometry]\ninner_radius = 20.0\nouter_radius = 32.0\n")
            for w in (3.0, 5.25, 7.5):
                f.write(f"[[geometry.branches]]\nname = \"b{w}\"\nangle_deg = 0\n"
                        f"entry_width = {w}\nexit_width = 4.0\n")
        g = vg.read_geometry(path)
        self.assertEqual(g["branches"], 3)
        self.assertAlmostEqual(g["entry_width_sum"], 15.75)
        self.assertAlmostEqual(g["ring_width"], 12.0)
        self.assertAlmostEqual(g["ring_area"], math.pi * (32.0 ** 2 - 20.0 ** 2))
        self.assertEqual(vg.PROBE_RATE_PER_M, 3.0)
        self.assertEqual(vg.probe_rate(g), 47.25)
        # moderate and overload: 0.5 and 1.5 x the capacity, in vehicles a minute
        self.assertEqual(vg.sized_rate(vg.MODERATE, 3000.0), 25.0)
        self.assertEqual(vg.sized_rate(vg.OVERLOAD, 3000.0), 75.0)
        self.assertEqual(vg.sized_rate(vg.MODERATE, 1001.0), 8.34)
        # saturated: the capacity is at most 0.8 of the demand (45 veh/min = 2700 veh/h)
        self.assertTrue(vg.probe_saturated(45.0, 2160.0))
        self.assertFalse(vg.probe_saturated(45.0, 2161.0))
        self.assertFalse(vg.probe_saturated(45.0, math.nan))
        with open(self.path("bad.toml"), "w") as f:
            f.write("[geometry]\ninner_radius = 20.0\n")
        with self.assertRaises(vg.InputError):
            vg.read_geometry(self.path("bad.toml"))

    def test_critical_occupancy_is_the_ring_count_of_the_best_quarter(self):
        # 8 full samples and a short last one: the best quarter is the two with the
        # most exits (40 and 38, ring 30 and 20); the short one (0.1 min) does not count
        macro = macro_of([5, 10, 20, 30, 40, 50, 25, 8, 60], [5, 12, 38, 40, 31, 30, 20, 6, 50])
        macro["t_end"][-1] = macro["t_start"][-1] + 6.0
        self.assertAlmostEqual(vg.critical_occupancy(macro), (30 + 20) / 2)
        # ties in exits: the earlier samples first (ceil(5 / 4) = 2 of 5)
        macro = macro_of([1, 2, 3, 4, 5], [7, 7, 7, 7, 7])
        self.assertAlmostEqual(vg.critical_occupancy(macro), 1.5)
        # its samples are those of the capacity: 39 exits a minute = 2340 veh/h
        macro = macro_of([5, 10, 20, 30, 40, 50, 25, 8], [5, 12, 38, 40, 31, 30, 20, 6])
        _, capacity, _ = vg.verify.measures(macro)
        self.assertAlmostEqual(capacity, 39.0 * 60.0)


class VerdictTest(TempDirTestCase):
    prefix = "verify-geometries-test-"

    def measured(self, name, ring=GOOD["ring"], exits=GOOD["exits"], speeds=GOOD["speeds"],
                 **kw):
        make_run(self.path(name), ring, exits, speeds, **kw)
        return vg.measure_run(self.path(name))

    def test_a_clean_run_passes(self):
        m = self.measured("good")
        self.assertEqual(vg.failed_targets(m), [])
        self.assertAlmostEqual(m["saturation"], 29 / 30)
        self.assertAlmostEqual(m["min_ring_speed"], 4.0)
        self.assertAlmostEqual(m["capacity"], 30 * 60.0)
        self.assertAlmostEqual(m["critical_occupancy"], 40.0)

    def test_each_target_alone_fails_by_its_name(self):
        falling = dict(ring=[5, 20, 40, 45], exits=[5, 20, 30, 20], speeds=GOOD["speeds"])
        cases = (("collisions", {"collisions": 1}), ("offroad", {"offroad": 3}),
                 ("wrong-way", {"wrong_way": 2}), ("wrong exits", {"wrong_exits": 1}),
                 ("unfinished", {"trips": 90}),
                 ("min speed", {"speeds": [11.0, 8.0, 0.9, 4.0]}),
                 ("saturation", falling))
        for target, kw in cases:
            with self.subTest(target=target):
                m = self.measured("f-" + target.replace(" ", "-"), **kw)
                self.assertEqual(vg.failed_targets(m), [target])
        # 1 m/s is the target itself: met
        m = self.measured("at-1", speeds=[11.0, 8.0, 1.0, 4.0])
        self.assertEqual(vg.failed_targets(m), [])
        # no full sample to measure saturation on: missed, not skipped
        m = self.measured("none", ring=[], exits=[], speeds=[])
        self.assertEqual(vg.failed_targets(m), ["min speed", "saturation"])

    def test_table_and_pass_count(self):
        g = {"inner_radius": 20.0, "outer_radius": 40.0, "branches": 3, "ring_width": 20.0,
             "ring_area": 3770.0, "entry_width_sum": 15.0}
        probe = self.measured("probe", trips=180, exited=84)
        good, crash = self.measured("good"), self.measured("crash", collisions=2, offroad=5)
        rows = [vg.make_row(1, g, "probe", 45.0, 240.0, probe, result="probe"),
                vg.make_row(1, g, "moderate", 15.0, 240.0, good),
                vg.make_row(1, g, "overload", 45.0, 240.0, good),
                vg.make_row(2, g, "probe", 45.0, 240.0, probe, result="probe"),
                vg.make_row(2, g, "moderate", 15.0, 240.0, good),
                vg.make_row(2, g, "overload", 45.0, 240.0, crash,
                            failed=vg.failed_targets(crash)),
                vg.make_row(3, g, "probe", 45.0, 240.0, failed=["load error"],
                            error="not loaded: error: key 'corridor.phi_b_deg'"),
                vg.not_run(3, g, "moderate", "load error"),
                vg.not_run(3, g, "overload", "load error")]
        text = vg.table(rows)
        lines = text.splitlines()
        for head in ("seed", "R_in (m)", "R_out (m)", "branches", "run", "demand (veh/min)",
                     "collisions", "offroad", "wrong-way", "exited/trips", "min v (m/s)",
                     "saturation", "capacity (veh/h)", "crit. occ. (veh)", "result"):
            self.assertIn(head, lines[0])
        self.assertEqual(len(lines), 2 + len(rows))
        self.assertRegex(lines[2], r"^1 +20\.0 +40\.0 +3 +probe +45\.00 +0 +0 +0 +84/180 +4\.00 "
                                   r"+0\.967 +1800 +40\.0 +probe$")
        self.assertRegex(lines[3], r"^1 .* moderate +15\.00 +0 +0 +0 +84/84 .* PASS$")
        self.assertTrue(lines[7].endswith("FAIL: collisions, offroad"), lines[7])
        self.assertRegex(lines[7], r" overload +45\.00 +2 +5 +0 +84/84 ")
        self.assertRegex(lines[8], r"^3 .* probe +45\.00( +-){8} +FAIL: load error$")
        self.assertTrue(lines[9].endswith("FAIL: not run (load error)"), lines[9])
        summary = vg.summary_lines(rows)
        self.assertIn("seed 3 probe: not loaded: error: key 'corridor.phi_b_deg'", summary)
        self.assertEqual(summary[-1], "passed: 1 of 3 roundabouts (3 of 6 moderate and "
                                      "overload runs); failing seeds: 2, 3")
        self.assertTrue(vg.roundabout_passes(rows[:3]))
        self.assertFalse(vg.roundabout_passes(rows[3:6]))
        # results.csv: one row per run, the documented columns
        vg.write_csv(rows, self.path("results.csv"))
        with open(self.path("results.csv"), newline="") as f:
            records = list(csv.DictReader(f))
        self.assertEqual(list(records[0].keys()), list(vg.RESULT_COLUMNS))
        self.assertEqual(len(records), len(rows))
        self.assertEqual(records[5]["failed"], "collisions; offroad")
        self.assertEqual(records[5]["collisions"], "2")
        self.assertEqual(records[0]["capacity_vph"], "1800.0")
        self.assertEqual(records[0]["unfinished"], "96")
        self.assertEqual(records[6]["capacity_vph"], "")


class ProcedureTest(TempDirTestCase):
    """The script end to end against the stand-in binary."""
    prefix = "verify-geometries-test-"

    def setUp(self):
        super().setUp()
        self.bin = self.path("lanefree")
        with open(self.bin, "w") as f:
            f.write(f"#!{PYTHON}\n" + STAND_IN.format(tests=HERE))
        os.chmod(self.bin, os.stat(self.bin).st_mode | stat.S_IXUSR)

    def script(self, *args):
        return subprocess.run([PYTHON, SCRIPT, "--bin", self.bin, "--out", self.path("out"),
                               "--duration", "240", *args],
                              capture_output=True, text=True, timeout=120)

    def test_a_clean_roundabout_passes(self):
        r = self.script("--seeds", "1")
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        lines = r.stdout.splitlines()
        # the probe: 3 x 15 m = 45 veh/min, cut at 240 s: 4 samples of 30 exits
        self.assertRegex(lines[2], r"^1 +20\.0 +40\.0 +3 +probe +45\.00 +0 +0 +0 +120/180 "
                                   r"+8\.00 +1\.000 +1800 +16\.0 +probe$")
        # 0.5 and 1.5 x 1800 veh/h
        self.assertRegex(lines[3], r" moderate +15\.00 +0 +0 +0 +60/60 .* PASS$")
        self.assertRegex(lines[4], r" overload +45\.00 +0 +0 +0 +180/180 .* PASS$")
        self.assertIn("passed: 1 of 1 roundabouts (2 of 2 moderate and overload runs)",
                      r.stdout)
        out = self.path("out")
        for name in ("results.csv", "table.txt", "capacity.png", "seed-1/probe.toml",
                     "seed-1/moderate/summary.json", "seed-1/overload/macro.csv"):
            self.assertTrue(os.path.isfile(os.path.join(out, name)), name)
        with open(os.path.join(out, "capacity.png"), "rb") as f:
            self.assertEqual(f.read(8), PNG_SIGNATURE)
        with open(os.path.join(out, "table.txt")) as f:
            self.assertEqual(f.read(), r.stdout)
        # the probe ran cut at the end of its release; the others drained
        with open(os.path.join(out, "results.csv"), newline="") as f:
            records = list(csv.DictReader(f))
        self.assertEqual([x["run"] for x in records], ["probe", "moderate", "overload"])
        self.assertEqual([x["demand_veh_per_min"] for x in records], ["45.00", "15.00", "45.00"])
        self.assertEqual(records[0]["unfinished"], "60")

    def test_failures_are_reported_and_exit_1(self):
        r = self.script("--seeds", "2", "3", "4", "5")
        self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
        lines = r.stdout.splitlines()
        by = {}
        for ln in lines[2:]:
            if ln[:1].isdigit():  # the first row of each seed and run ("probe x3" after "probe")
                by.setdefault((ln.split()[0], ln.split()[4]), ln)
        # a load error fails its roundabout, and its other runs are not made
        self.assertTrue(by[("2", "probe")].endswith("FAIL: load error"))
        self.assertTrue(by[("2", "moderate")].endswith("FAIL: not run (load error)"))
        self.assertIn("seed 2 probe: not loaded: error: ", r.stdout)
        self.assertIn("corridor.phi_b_deg", r.stdout)
        self.assertFalse(os.path.exists(self.path("out", "seed-2", "moderate.toml")))
        # a collision in the overload run
        self.assertTrue(by[("3", "moderate")].endswith("PASS"))
        self.assertTrue(by[("3", "overload")].endswith("FAIL: collisions"))
        # an unsaturated probe is repeated once at 3 x its demand
        self.assertTrue(by[("4", "probe")].endswith("probe: not saturated, repeated x3"))
        probe3 = [ln for ln in lines if ln.startswith("4 ") and " probe x3 " in ln]
        self.assertEqual(len(probe3), 1, r.stdout)
        self.assertRegex(probe3[0], r" 135\.00 .* 2400 .* probe$")
        self.assertRegex(by[("4", "moderate")], r" 20\.00 .* PASS$")
        self.assertRegex(by[("4", "overload")], r" 60\.00 .* PASS$")
        # a run that fails
        self.assertTrue(by[("5", "probe")].endswith("FAIL: run error"))
        self.assertIn("seed 5 probe: lanefree run exited 1: error: cannot write", r.stdout)
        self.assertIn("passed: 1 of 4 roundabouts (3 of 8 moderate and overload runs); "
                      "failing seeds: 2, 3, 5", r.stdout)

    def test_bad_input_exits_2(self):
        for args in (("--seeds", "x"), ("--seeds", "1", "1"), ("--seeds", "-3"),
                     ("--duration", "0"), ("--duration", "nan"), ("--duration", "abc")):
            with self.subTest(args=args):
                r = self.script(*args)
                self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
                self.assertIn("error:", r.stderr)
                self.assertEqual(r.stdout, "")
        r = subprocess.run([PYTHON, SCRIPT, "--bin", self.path("missing"), "--seeds", "1",
                            "--out", self.path("out")], capture_output=True, text=True)
        self.assertEqual(r.returncode, 2)
        self.assertIn("--bin", r.stderr)
        self.assertFalse(os.path.exists(self.path("out")))


if __name__ == "__main__":
    unittest.main()

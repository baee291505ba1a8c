"""Tests of scripts/study_figure.py on a small synthetic sweep directory.

Run with:  /usr/bin/python3 -m unittest discover -s tests/figures
"""

import csv
import json
import os
import subprocess

from fixtures import PNG_SIGNATURE, PYTHON, ROOT, TempDirTestCase

SCRIPT = os.path.join(ROOT, "scripts", "study_figure.py")
HEADER = "t_start,t_end,on_roundabout,exited,mean_speed,flow_vph"


def make_run(sweep, run, entering, total, ring, exits, last_release=120.0):
    d = os.path.join(sweep, run)
    os.makedirs(d)
    with open(os.path.join(d, "summary.json"), "w", encoding="utf-8") as f:
        json.dump({"parameters": {"policy": {"entering_priority": entering},
                                  "demand": {"generate": {"total": total}}},
                   "drain": {"last_release_s": last_release}}, f)
    with open(os.path.join(d, "macro.csv"), "w", encoding="utf-8") as f:
        f.write(HEADER + "\n")
        for k, (n, e) in enumerate(zip(ring, exits)):
            f.write(f"{60.0 * k:.3f},{60.0 * (k + 1):.3f},{n:.3f},{e},10.000,{e * 60.0:.3f}\n")


class StudyFigure(TempDirTestCase):
    def run_script(self, *args):
        return subprocess.run([PYTHON, SCRIPT, *args], capture_output=True, text=True)

    def test_one_point_a_run_spread_across_seeds(self):
        sweep = self.path("sweep")
        runs = []
        for entering in (False, True):
            for total in (400, 800):
                for seed in (1, 2):
                    run = f"r-{entering}-{total}-{seed}"
                    make_run(sweep, run, entering, total, [total / 40 + seed, total / 40, 0.0],
                             [total / 100, total / 100 + seed, 0])
                    runs.append(run)
        with open(os.path.join(sweep, "results.csv"), "w", encoding="utf-8") as f:
            f.write("run,seed\n" + "".join(f"{r},1\n" for r in runs))
        res = self.run_script(sweep)
        self.assertEqual(res.returncode, 0, res.stderr)
        self.assertIn("8 runs", res.stdout)
        with open(os.path.join(sweep, "study-fd.png"), "rb") as f:
            self.assertEqual(f.read(8), PNG_SIGNATURE)
        # the diagram's points: each run's release-window means (the samples
        # starting before 120 s), total / 40 + seed / 2 on the ring and
        # total / 100 + seed / 2 exits a minute, over seeds 1 and 2
        with open(os.path.join(sweep, "study-levels.csv"), encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
        self.assertEqual([(r["policy"], r["demand_total"]) for r in rows],
                         [("rotating", "400"), ("rotating", "800"),
                          ("entering", "400"), ("entering", "800")])
        for r in rows:
            total = int(r["demand_total"])
            self.assertEqual(r["runs"], "2")
            self.assertAlmostEqual(float(r["demand_factor"]), total / 1600)
            self.assertAlmostEqual(float(r["ring_mean"]), total / 40 + 0.75)
            self.assertAlmostEqual(float(r["ring_min"]), total / 40 + 0.5)
            self.assertAlmostEqual(float(r["ring_max"]), total / 40 + 1.0)
            self.assertAlmostEqual(float(r["exits_per_min_mean"]), total / 100 + 0.75)
            self.assertAlmostEqual(float(r["exits_per_min_min"]), total / 100 + 0.5)
            self.assertAlmostEqual(float(r["exits_per_min_max"]), total / 100 + 1.0)
        self.assertEqual(os.listdir(sweep).count("study-levels.csv"), 1)
        self.assertFalse([n for n in os.listdir(sweep) if "partial" in n])

    def test_bad_input_exit_2_and_no_png(self):
        sweep = self.path("sweep")
        os.makedirs(sweep)
        res = self.run_script(sweep)
        self.assertEqual(res.returncode, 2)
        self.assertIn("results.csv", res.stderr)
        with open(os.path.join(sweep, "results.csv"), "w", encoding="utf-8") as f:
            f.write("run\nmissing\n")
        res = self.run_script(sweep)
        self.assertEqual(res.returncode, 2)
        self.assertIn("summary.json", res.stderr)
        self.assertFalse(os.path.exists(os.path.join(sweep, "study-fd.png")))
        self.assertFalse(os.path.exists(os.path.join(sweep, "study-levels.csv")))

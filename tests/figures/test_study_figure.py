"""Tests of scripts/study_figure.py on a small synthetic sweep directory.

Run with:  /usr/bin/python3 -m unittest discover -s tests/figures
"""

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

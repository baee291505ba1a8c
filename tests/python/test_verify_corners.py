"""scripts/verify_corners.py: lone trips on rings at the envelope's corners."""

import csv
import os
import subprocess
import unittest

from common import PYTHON, ROOT, TempDirTestCase

SCRIPT = os.path.join(ROOT, "scripts", "verify_corners.py")


class VerifyCorners(TempDirTestCase):
    def run_script(self, *args):
        return subprocess.run([PYTHON, SCRIPT, "--out", self.tmp, *args], capture_output=True, text=True,
                              check=False)

    def test_the_smallest_thinnest_ring_meets_the_bar_and_is_written_out(self):
        # ring A: R_in 15 m, R_out 27 m, three branches of 3 m halves: 9 ODs x 3 laterals
        r = self.run_script("--rings", "A", "--speeds", "v*")
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        with open(os.path.join(self.tmp, "corners.csv"), newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
        self.assertEqual(len(rows), 1)
        self.assertEqual(rows[0]["ring"], "A")
        self.assertEqual(int(rows[0]["trips"]), 27)
        self.assertEqual(int(rows[0]["failing"]), 0)
        self.assertIn("27 trips, 0 failing the bar; rings failing: none", r.stdout)
        self.assertTrue(os.path.exists(os.path.join(self.tmp, "table.txt")))

    def test_a_bad_speed_is_refused_with_exit_2_and_nothing_written(self):
        r = self.run_script("--rings", "A", "--speeds", "fast")
        self.assertEqual(r.returncode, 2)
        self.assertIn('--speeds: expected "v*" or a speed in m/s, got "fast"', r.stderr)
        self.assertFalse(os.path.exists(os.path.join(self.tmp, "corners.csv")))


if __name__ == "__main__":
    unittest.main()

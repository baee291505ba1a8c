"""Tests of scripts/macro_figures.py and scripts/verify.py on small synthetic run directories.

Run with:  /usr/bin/python3 -m unittest discover -s tests/figures
"""

import json
import math
import os
import subprocess
import sys
import unittest

from fixtures import BRANCHES, INNER, OUTER, PNG_SIGNATURE, PYTHON, ROOT, TempDirTestCase

FIGURES = os.path.join(ROOT, "scripts", "macro_figures.py")
VERIFY = os.path.join(ROOT, "scripts", "verify.py")

HEADER = ("t_start,t_end,on_roundabout,exited,mean_speed,flow_vph,entered,released,queued,"
          "max_queue,on_network,on_roundabout_start")


def macro_rows(ring, exits, speeds, length=60.0, last_length=None):
    rows = []
    for k, (n, e, v) in enumerate(zip(ring, exits, speeds)):
        t0 = k * length
        t1 = t0 + (last_length if (last_length and k == len(ring) - 1) else length)
        vs = "" if v is None else f"{v:.3f}"
        rows.append(f"{t0:.3f},{t1:.3f},{n:.3f},{e},{vs},{e * 60.0:.3f},{e},{e},0,0,{n:.3f},"
                    f"{round(n)}")
    return rows


def make_run(path, ring, exits, speeds, collisions=0, offroad=0, trips=None, exited=None,
             entering=False, busy_t=None, last_length=None, wrong_exits=0, wrong_way=0,
             corridor=0, theta=0, missed=0, queued_at_end=0, ended_by=None):
    """A run directory; with busy_t, trajectories.csv has a crowd of 3 on the ring at busy_t.

    Its summary.json is laid out as lanefree writes it: the audit's verdict
    (passed iff every hard count is 0), the counts by level and under their own
    keys, and a drain consistent with the trips left behind (empty when all are
    out, else the drain limit with the unfinished ones on the road or queued)."""
    os.makedirs(path, exist_ok=True)
    with open(os.path.join(path, "macro.csv"), "w") as f:
        f.write("\n".join([HEADER] + macro_rows(ring, exits, speeds, last_length=last_length))
                + "\n")
    total = sum(exits) if trips is None else trips
    out = sum(exits) if exited is None else exited
    hard = {"collision_events": collisions, "offroad_vehicle_steps": offroad,
            "wrong_way_vehicle_steps": wrong_way, "wrong_exits": wrong_exits,
            "unfinished_trips": total - out, "numerical_issues": 0}
    soft = {"corridor_violation_vehicle_steps": corridor,
            "orientation_beyond_theta_vehicle_steps": theta, "missed_exits": missed}
    if ended_by is None:
        ended_by = "empty" if out == total else "drain_limit"
    drain = {"ended_by": ended_by, "last_release_s": 100.0,
             "drain_time_s": 30.0 if ended_by == "empty" else None,
             "drain_limit_hit": ended_by == "drain_limit",
             "on_network_at_end": total - out - queued_at_end, "queued_at_end": queued_at_end}
    summary = {
        "scenario": os.path.basename(path), "seed": 1, "trips": total, "exited": out,
        "audit": {"passed": not any(hard.values()), "hard": hard, "soft": soft, **hard, **soft},
        "drain": drain,
        "parameters": {"policy": {"entering_priority": entering}},
    }
    with open(os.path.join(path, "summary.json"), "w") as f:
        json.dump(summary, f)
    with open(os.path.join(path, "geometry.json"), "w") as f:
        json.dump({"inner_radius": INNER, "outer_radius": OUTER, "dt": 0.1,
                   "vehicle": {"length": 4.0, "width": 1.8}, "branches": BRANCHES}, f)
    if busy_t is not None:
        lines = ["t,id,x,y,theta,v,F,delta,phase"]
        for step in range(-2, 3):
            t = busy_t + 0.1 * step
            n = 3 if step == 0 else 1  # the crowd is at busy_t only
            for vid in range(n):
                phi = 0.5 * vid
                lines.append(f"{t:.3f},{vid},{27 * math.cos(phi):.6f},{27 * math.sin(phi):.6f},"
                             f"{phi + math.pi / 2:.7f},5.0,0.0,0.0,rotating")
            lines.append(f"{t:.3f},9,60.0,1.0,3.1415927,5.0,0.0,0.0,entry_branch")
        with open(os.path.join(path, "trajectories.csv"), "w") as f:
            f.write("\n".join(lines) + "\n")


def run(script, *args):
    return subprocess.run([PYTHON, script, *args], capture_output=True, text=True, timeout=120)


def row_of(stdout, run_name):
    """the table row of run_name (exactly one)."""
    rows = [line for line in stdout.splitlines() if line.split(" ", 1)[0] == run_name]
    assert len(rows) == 1, (run_name, stdout)
    return rows[0]


def is_png(path):
    with open(path, "rb") as f:
        return f.read(8) == PNG_SIGNATURE


class MacroFiguresTest(TempDirTestCase):
    prefix = "macro-figures-test-"

    def test_one_run_writes_three_pngs_into_the_run_dir(self):
        make_run(self.path("a"), [2, 8, 12, 5], [3, 9, 10, 4], [11.0, 7.0, 5.5, 9.0], busy_t=150.0)
        r = run(FIGURES, self.path("a"))
        self.assertEqual(r.returncode, 0, r.stderr)
        for name in ("fd.png", "timeseries.png", "snapshot.png"):
            self.assertTrue(is_png(self.path("a", name)), name)
        # the busiest sample is the third (120-180 s); its busiest step is busy_t
        self.assertIn("busiest step t = 150.0 s (4 vehicles on the network)", r.stdout)

    def test_fd_joins_the_means_of_the_diagram_quarters(self):
        # D45: on the exits panel, one line through the four quarters (by the count at
        # each sample's start) at their mean count and mean exits
        sys.path.insert(0, os.path.join(ROOT, "scripts"))
        import macro_figures
        make_run(self.path("q"), [2, 8, 12, 20, 22, 30, 28, 35], [3, 9, 10, 20, 25, 24, 30, 26],
                 [11.0, 9.0, 8.0, 7.0, 6.5, 6.0, 6.2, 5.5])
        macro = macro_figures.read_macro(self.path("q", "macro.csv"))
        fig = macro_figures.figure_fd([{"macro": macro, "label": "q"}])
        lines = fig.axes[0].get_lines()
        self.assertEqual(len(lines), 1)
        # the fixture's starting count is round(mean count): quarters 2, 8 | 12, 20 |
        # 22, 28 | 30, 35
        xs, ys = lines[0].get_data()
        self.assertEqual([round(x, 6) for x in xs], [5.0, 16.0, 25.0, 32.5])
        self.assertEqual([round(y, 6) for y in ys], [6.0, 15.0, 27.5, 25.0])
        self.assertEqual(len(fig.axes[1].get_lines()), 0)  # the flow panel has none

    def test_two_runs_overlay_and_one_snapshot_each(self):
        make_run(self.path("rot"), [2, 8, 12], [3, 9, 10], [11.0, 7.0, 5.5], busy_t=130.0)
        make_run(self.path("ent"), [3, 15, 30], [3, 6, 1], [10.0, 3.0, 0.4], entering=True,
                 busy_t=125.0)
        r = run(FIGURES, self.path("rot"), self.path("ent"), "--out", self.path("cmp"))
        self.assertEqual(r.returncode, 0, r.stderr)
        for name in ("fd.png", "timeseries.png", "snapshot-rot.png", "snapshot-ent.png"):
            self.assertTrue(is_png(self.path("cmp", name)), name)
        self.assertFalse(os.path.exists(self.path("rot", "fd.png")))

    def test_several_runs_need_out(self):
        make_run(self.path("a"), [1], [1], [5.0])
        make_run(self.path("b"), [1], [1], [5.0])
        r = run(FIGURES, self.path("a"), self.path("b"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("--out", r.stderr)

    def test_no_trajectories_no_snapshot(self):
        make_run(self.path("a"), [2, 8], [3, 9], [11.0, None])  # an empty ring speed is allowed
        r = run(FIGURES, self.path("a"))
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(is_png(self.path("a", "fd.png")))
        self.assertFalse(os.path.exists(self.path("a", "snapshot.png")))
        self.assertIn("no snapshot", r.stderr)

    def test_bad_input_exits_2_and_writes_nothing(self):
        make_run(self.path("a"), [2, 8], [3, 9], [11.0, 7.0])
        # each bad file with the message it must get (rows of the 12 header fields, so
        # that only the named defect is wrong)
        cases = {
            "missing": (None, "file not found"),
            "header": ("t,on_roundabout\n0,1\n", "bad header"),
            "value": (HEADER + "\n0.000,60.000,abc,1,2.0,3.0,1,1,0,0,1,1\n",
                      ":2: column on_roundabout: expected a number, got 'abc'"),
            "fields": (HEADER + "\n0.000,60.000,1.0\n", ":2: expected 12 fields, got 3"),
            "nan": (HEADER + "\n0.000,60.000,nan,1,2.0,3.0,1,1,0,0,1,1\n",
                    ":2: column on_roundabout: expected a finite number"),
            "times": (HEADER + "\n60.000,60.000,1.0,1,2.0,3.0,1,1,0,0,1,1\n",
                      "every sample needs t_end > t_start"),
        }
        for case, (text, message) in cases.items():
            with self.subTest(case=case):
                d = self.path(case)
                make_run(d, [1], [1], [5.0])
                if text is None:
                    os.remove(os.path.join(d, "macro.csv"))
                else:
                    with open(os.path.join(d, "macro.csv"), "w") as f:
                        f.write(text)
                r = run(FIGURES, self.path("a"), d, "--out", self.path("out-" + case))
                self.assertEqual(r.returncode, 2, r.stderr)
                self.assertIn(os.path.join(d, "macro.csv"), r.stderr)
                self.assertIn(message, r.stderr)
                self.assertEqual(len(r.stderr.strip().splitlines()), 1, r.stderr)
                out = self.path("out-" + case)
                self.assertFalse(os.path.exists(out) and os.listdir(out), os.listdir(out)
                                 if os.path.exists(out) else None)
        r = run(FIGURES, self.path("nope"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("not a directory", r.stderr)

    def test_deterministic_png(self):
        make_run(self.path("a"), [2, 8, 12], [3, 9, 10], [11.0, 7.0, 5.5], busy_t=130.0)
        self.assertEqual(run(FIGURES, self.path("a"), "--out", self.path("o1")).returncode, 0)
        self.assertEqual(run(FIGURES, self.path("a"), "--out", self.path("o2")).returncode, 0)
        for name in ("fd.png", "timeseries.png", "snapshot.png"):
            with open(self.path("o1", name), "rb") as f1, open(self.path("o2", name), "rb") as f2:
                self.assertEqual(f1.read(), f2.read(), name)


class VerifyTest(TempDirTestCase):
    prefix = "verify-test-"

    def test_measures(self):
        sys.path.insert(0, os.path.join(ROOT, "scripts"))
        import verify
        # 8 full samples: quarters of 2; densest ring 40, 50 have exits 30, 31; best exits 40, 38
        macro = {
            "t_start": [60.0 * k for k in range(9)],
            "t_end": [60.0 * (k + 1) for k in range(8)] + [500.0],  # the last is partial
            "on_roundabout": [5, 10, 20, 30, 40, 50, 25, 8, 60],
            "exited": [5, 12, 38, 40, 31, 30, 20, 6, 0],
            "mean_speed": [11.0, 10.0, 8.0, 6.0, 4.5, 3.0, 7.0, math.nan, 0.1],
        }
        import numpy as np
        macro = {k: np.array(v, dtype=float) for k, v in macro.items()}
        min_speed, capacity, sat = verify.measures(macro)
        self.assertAlmostEqual(min_speed, 0.1)  # the partial sample's speed still counts
        self.assertAlmostEqual(capacity, 39.0 * 60.0)  # the partial one does not count
        # the example read literally: the two densest by mean count exit 30 and
        # 31, the best two samples 40 and 38
        self.assertAlmostEqual(sat["top (mean)"], (30 + 31) / (40 + 38))
        # the diagram's quarters by mean count: 5, 8 | 10, 20 | 25, 30 | 40, 50 exit
        # 5.5 | 25 | 30 | 30.5: its densest quarter is its best
        self.assertAlmostEqual(sat["sat (mean)"], 1.0)
        # no on_roundabout_start column (older runs): not measured
        self.assertTrue(math.isnan(sat["saturation"]))
        self.assertTrue(math.isnan(sat["top (start)"]))
        # by the count at each sample's start the densest two are the samples that
        # start with 45 and 42 (exits 38 and 20), not those of the highest means
        macro["on_roundabout_start"] = np.array([0, 6, 45, 25, 35, 40, 42, 9, 70], dtype=float)
        _, _, sat = verify.measures(macro)
        self.assertAlmostEqual(sat["top (start)"], (38 + 20) / (40 + 38))
        # quarters by start: 0, 6 | 9, 25 | 35, 40 | 42, 45 exit 8.5 | 23 | 30.5 | 29
        self.assertAlmostEqual(sat["saturation"], 29 / 30.5)

    def test_quarters_of_the_diagram(self):
        sys.path.insert(0, os.path.join(ROOT, "scripts"))
        import verify
        import numpy as np

        def quarters(counts, exits):
            macro = {"on_roundabout": np.array(counts, dtype=float),
                     "exited": np.array(exits, dtype=float)}
            return verify.diagram_quarters(macro, list(range(len(counts))), "on_roundabout")
        # cut at floor(j n / 4): 5 samples give 1 | 1 | 1 | 2, the densest quarter being
        # the ceil(5 / 4) = 2 densest samples
        self.assertEqual(quarters([1, 2, 3, 4, 5], [10, 20, 30, 40, 50]), [10, 20, 30, 45])
        # ties in count: the later sample counts as the less dense one
        self.assertEqual(quarters([7, 7, 7, 7], [1, 2, 3, 4]), [4, 3, 2, 1])
        # fewer than 4 samples: the empty quarters are left out
        self.assertEqual(quarters([3, 1, 2], [30, 10, 20]), [10, 20, 30])

    def test_a_flat_diagram_saturates_and_a_falling_one_does_not(self):
        # D45: 24 samples whose counts rise 20..43 and whose exits do not depend on
        # the count: the spread of a 1-minute count (here 55..75) around 65
        sys.path.insert(0, os.path.join(ROOT, "scripts"))
        import verify
        import numpy as np
        spread = [65, 55, 75, 60, 70, 65, 58, 72, 62, 68, 65, 56,
                  74, 61, 69, 65, 57, 73, 63, 67, 65, 59, 71, 64]
        counts = list(range(20, 44))
        macro = {"t_start": np.array([60.0 * k for k in range(24)]),
                 "t_end": np.array([60.0 * (k + 1) for k in range(24)]),
                 "on_roundabout": np.array(counts, dtype=float),
                 "on_roundabout_start": np.array(counts, dtype=float),
                 "exited": np.array(spread, dtype=float),
                 "mean_speed": np.full(24, 6.0)}
        _, _, sat = verify.measures(macro)
        # the best quarter of samples is the top of the spread (72.5), so a diagram
        # that does not fall scores under 0.9 against it...
        self.assertLess(sat["top (start)"], 0.9)
        # ...while its quarters of the diagram stay within 3 % of one another
        self.assertGreater(sat["saturation"], 0.97)
        # the same spread on a diagram that falls by a third over its densest half
        falling = [e * (1.0 if c < 32 else 1.0 - (c - 31) / 36.0) for c, e in zip(counts, spread)]
        macro["exited"] = np.array(falling)
        _, _, sat = verify.measures(macro)
        self.assertLess(sat["saturation"], 0.8)

    def test_table_and_exit_codes(self):
        make_run(self.path("good"), [5, 20, 40, 45], [5, 20, 30, 29], [11.0, 8.0, 5.0, 4.0])
        # 27 of 100 out when the drain limit ended it: 60 on the road, 13 queued
        make_run(self.path("jam"), [5, 40, 80, 80], [5, 20, 2, 0], [11.0, 4.0, 0.2, 0.0],
                 trips=100, exited=27, queued_at_end=13)
        make_run(self.path("crash"), [5, 20], [5, 20], [11.0, 8.0], collisions=2, entering=True)
        r = run(VERIFY, self.path("good"))
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        head = r.stdout.splitlines()[0]
        for col in ("audit", "soft", "collisions", "offroad", "exited", "min v (m/s)",
                    "saturation", "sat (mean)", "top (start)", "top (mean)", "ended", "result"):
            self.assertIn(col, head)
        good = row_of(r.stdout, "good")
        self.assertRegex(good, r"^good +rotating +PASSED +0 +0 +0 +84/84 ")
        self.assertTrue(good.endswith("empty +30 s  PASS"), good)
        self.assertIn("all 1 runs meet their targets", r.stdout)
        r = run(VERIFY, self.path("good"), self.path("jam"))
        self.assertEqual(r.returncode, 1)
        jam = row_of(r.stdout, "jam")
        self.assertIn("27/100", jam)
        # the verdict names the hard count at fault, as lanefree's audit line does
        self.assertIn("FAILED (unfinished_trips)", jam)
        self.assertTrue(jam.endswith("FAIL: audit, min speed, saturation, top (mean)"), jam)
        # the table names how each run ended, and what the drain limit left behind
        self.assertIn("drain_limit: 60 on the road, 13 queued", jam)
        self.assertNotIn("drain_limit", row_of(r.stdout, "good"))
        self.assertIn("1 of 2 runs miss a target: jam", r.stdout)
        # safety-only runs are held to collisions and offroad only; their audit column
        # still shows the verdict
        r = run(VERIFY, "--safety-only", self.path("jam"))
        self.assertEqual(r.returncode, 0, r.stdout)
        jam = row_of(r.stdout, "jam")
        self.assertIn("(safety only)", jam)
        self.assertIn("FAILED (unfinished_trips)", jam)
        self.assertTrue(jam.endswith("  PASS"), jam)
        r = run(VERIFY, self.path("good"), "--safety-only", self.path("crash"))
        self.assertEqual(r.returncode, 1)
        crash = row_of(r.stdout, "crash")
        self.assertIn("FAILED (collision_events)", crash)
        self.assertTrue(crash.endswith("FAIL: collisions"), crash)
        # --report never fails on targets
        r = run(VERIFY, "--report", self.path("jam"))
        self.assertEqual(r.returncode, 0)
        self.assertIn("1 of 1 runs miss a target: jam", r.stdout)
        # looser targets let the jam pass its speed and saturation checks, not the audit
        r = run(VERIFY, self.path("jam"), "--min-ring-speed", "0", "--min-saturation", "0",
                "--min-top-saturation", "0")
        self.assertEqual(r.returncode, 1, r.stdout)
        self.assertTrue(row_of(r.stdout, "jam").endswith("FAIL: audit"), r.stdout)
        # each saturation target has its own option: 29 / 30 = 0.967 in "good"
        for option, check in (("--min-saturation", "saturation"),
                              ("--min-top-saturation", "top (mean)")):
            r = run(VERIFY, self.path("good"), option, "0.97")
            self.assertEqual(r.returncode, 1, r.stdout)
            self.assertIn("0.967", r.stdout)
            self.assertTrue(row_of(r.stdout, "good").endswith("FAIL: " + check), r.stdout)
            r = run(VERIFY, self.path("good"), option, "0.96")
            self.assertEqual(r.returncode, 0, r.stdout)
        # all out, but one by a branch other than its destination: a hard count
        make_run(self.path("wrong"), [5, 20, 40, 45], [5, 20, 30, 29], [11.0, 8.0, 5.0, 4.0],
                 wrong_exits=1)
        r = run(VERIFY, self.path("wrong"))
        self.assertEqual(r.returncode, 1, r.stdout)
        row = row_of(r.stdout, "wrong")
        self.assertIn("84/84 (1 wrong)", row)
        self.assertIn("FAILED (wrong_exits)", row)
        self.assertTrue(row.endswith("FAIL: audit"), row)

    def test_each_hard_count_alone_fails_the_verdict(self):
        # the verdict is summary.json's audit.passed: a hard count the other columns do
        # not show (wrong-way travel) fails it just the same
        for key, kw in (("collision_events", {"collisions": 1}),
                        ("offroad_vehicle_steps", {"offroad": 3}),
                        ("wrong_way_vehicle_steps", {"wrong_way": 2}),
                        ("wrong_exits", {"wrong_exits": 1}),
                        ("unfinished_trips", {"trips": 90})):
            with self.subTest(key=key):
                d = self.path("h-" + key)
                make_run(d, [5, 20, 40, 45], [5, 20, 30, 29], [11.0, 8.0, 5.0, 4.0], **kw)
                r = run(VERIFY, d)
                self.assertEqual(r.returncode, 1, r.stdout)
                row = row_of(r.stdout, "h-" + key)
                self.assertIn(f"FAILED ({key})", row)
                self.assertTrue(row.endswith("FAIL: audit"), row)

    def test_each_soft_count_alone_is_reported_and_passes(self):
        for kw, shown in (({"corridor": 12}, "corridor 12"), ({"theta": 3}, "Theta 3"),
                          ({"missed": 1}, "missed 1"),
                          ({"corridor": 12, "theta": 3}, "corridor 12, Theta 3")):
            with self.subTest(shown=shown):
                d = self.path("s-" + shown.replace(" ", "").replace(",", "-"))
                make_run(d, [5, 20, 40, 45], [5, 20, 30, 29], [11.0, 8.0, 5.0, 4.0], **kw)
                r = run(VERIFY, d)
                self.assertEqual(r.returncode, 0, r.stdout)
                row = row_of(r.stdout, os.path.basename(d))
                self.assertRegex(row, r" PASSED +" + shown + " +0 +0 +84/84 ")
                self.assertTrue(row.endswith("  PASS"), row)

    def test_bad_input(self):
        make_run(self.path("a"), [1], [1], [5.0])
        os.remove(self.path("a", "summary.json"))
        r = run(VERIFY, self.path("a"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("summary.json", r.stderr)
        with open(self.path("a", "summary.json"), "w") as f:
            f.write("{\"trips\": 1}")
        r = run(VERIFY, self.path("a"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("missing or bad key", r.stderr)
        # a summary written before the audit had levels: no verdict to read
        with open(self.path("a", "summary.json"), "w") as f:
            json.dump({"trips": 1, "exited": 1, "audit": {
                "passed": True, "collision_events": 0, "offroad_vehicle_steps": 0,
                "wrong_exits": 0}}, f)
        r = run(VERIFY, self.path("a"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("audit.hard", r.stderr)
        self.assertEqual(run(VERIFY).returncode, 2)
        self.assertEqual(run(VERIFY, self.path("missing")).returncode, 2)


if __name__ == "__main__":
    unittest.main()

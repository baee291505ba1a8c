"""Tests of the Python module lanefree (python/module.cpp, python/lanefree).

Run with:  PYTHONPATH=build/python /usr/bin/python3 -m unittest discover -s tests/python
"""

import json
import os
import subprocess
import unittest

from common import LANEFREE_BIN, ROOT, SCENARIOS, TempDirTestCase

import numpy as np
import lanefree

E20 = os.path.join(SCENARIOS, "etoile-20.toml")
# a short etoile-20: 30 s keeps the tests quick and still puts vehicles on the ring
SHORT = {"simulation.duration": 30.0}


class LoadTest(TempDirTestCase):
    def test_load_a_file_with_overrides(self):
        sc = lanefree.load(E20, {"simulation.seed": 7, "speed.v_star": 10.0, **SHORT})
        self.assertEqual(sc.name, "etoile-20")
        self.assertEqual(sc.seed, 7)
        self.assertEqual(sc.vehicle_count, 20)
        p = sc.to_dict()
        self.assertEqual(p["speed"]["v_star"], 10.0)
        self.assertEqual(p["simulation"]["duration"], 30.0)
        # exit_arc_width is derived from the vehicle when the file does not give it
        self.assertEqual(sc.derived["corridor.exit_arc_width"],
                         {"value": 4.2 + 1.7, "unit": "m", "rule": "vehicle.length + vehicle.width"})

    def test_the_paper_profile_from_an_override_dict(self):
        # {"method": "paper"} is the CLI's --profile paper (decisions.md D64): every
        # extension at the registry's paper value, a key given beside it wins
        sc = lanefree.load(E20, {"method": "paper", "safety.braking_guard": True, **SHORT})
        p = sc.to_dict()
        self.assertEqual(p["method"], "paper")
        self.assertFalse(p["safety"]["deadlock_release"])
        self.assertTrue(p["safety"]["braking_guard"])
        self.assertEqual(lanefree.load(E20).to_dict()["method"], "lanefree")
        paper = {r["key"]: r["paper"] for r in lanefree.parameters() if r["paper"]}
        self.assertEqual(paper["safety.deadlock_release"], "false")
        with self.assertRaises(lanefree.ScenarioError) as e:
            lanefree.load(E20, {"method": "papers"})
        self.assertIn("key 'method'", str(e.exception))

    def test_parse_a_string(self):
        with open(E20, encoding="utf-8") as f:
            text = f.read()
        sc = lanefree.parse(text, {"controller.circular.mu1": 12}, name="inline.toml")
        self.assertEqual(sc.source_path, "inline.toml")
        self.assertEqual(sc.to_dict()["controller"]["circular"]["mu1"], 12.0)

    def test_a_bad_override_raises_naming_the_key_as_the_cli_does(self):
        with self.assertRaises(lanefree.ScenarioError) as cm:
            lanefree.load(E20, {"controller.circular.mu1": -3})
        msg = str(cm.exception)
        self.assertIn("key 'controller.circular.mu1'", msg)
        self.assertIn("expected a number > 0, got -3", msg)
        self.assertIsInstance(cm.exception, ValueError)
        cli = subprocess.run([LANEFREE_BIN, "check", E20, "--set", "controller.circular.mu1=-3"],
                             capture_output=True, text=True)
        self.assertEqual(cli.returncode, 2)
        self.assertEqual(cli.stderr.strip(), f"error: {msg}")

    def test_an_unknown_key_and_a_bad_type_raise(self):
        with self.assertRaisesRegex(lanefree.ScenarioError, "unknown key 'speed.v_sta'"):
            lanefree.load(E20, {"speed.v_sta": 10})
        with self.assertRaisesRegex(lanefree.ScenarioError, "key 'simulation.dt': expected a number"):
            lanefree.load(E20, {"simulation.dt": "fast"})
        with self.assertRaisesRegex(TypeError, "override 'simulation.dt'"):
            lanefree.load(E20, {"simulation.dt": object()})

    def test_a_missing_file_raises(self):
        with self.assertRaisesRegex(lanefree.ScenarioError, "cannot open scenario file"):
            lanefree.load(self.path("nothing.toml"))


class SimulationTest(TempDirTestCase):
    def test_step_and_read_the_state(self):
        sim = lanefree.Simulation(E20, SHORT)
        self.assertEqual(sim.time, 0.0)
        self.assertEqual(sim.step(100), 100)
        self.assertAlmostEqual(sim.time, 10.0)
        self.assertEqual(sim.steps, 100)
        s = sim.state()
        n = len(s["id"])
        self.assertGreater(n, 0)
        for k in ("x", "y", "theta", "v", "F", "delta", "phase", "origin", "destination"):
            self.assertEqual(len(s[k]), n, k)
        self.assertEqual(s["x"].dtype, np.float64)
        self.assertTrue(np.all(s["v"] >= 0.0))
        self.assertTrue(set(s["phase"]) <= {"entry_branch", "ring_entering", "rotating",
                                            "ring_exiting", "exit_branch"})
        # the rest of the run: step returns the steps taken, fewer at the end
        taken = sim.step(10**6)
        self.assertEqual(sim.steps, 100 + taken)
        self.assertTrue(sim.finished)
        sim.finalize()
        trips = sim.trips()
        self.assertEqual(len(trips), 20)
        self.assertEqual(sorted(t["id"] for t in trips), list(range(20)))
        audit = sim.audit()
        self.assertIn("passed", audit)
        self.assertTrue(audit["line"].startswith("audit: "))
        # pandas-ready records
        frame = lanefree.trips_frame(sim)
        self.assertEqual(list(frame["id"]), [t["id"] for t in trips])

    def test_same_steps_as_the_cli_run(self):
        """Stepping from Python gives the trajectories the CLI writes."""
        sim = lanefree.Simulation(E20, SHORT)
        sim.step(50)
        rows = sim.last_rows()
        out = self.path("cli")
        subprocess.run([LANEFREE_BIN, "run", E20, "--out", out, "--quiet", "--no-replay",
                        "--set", "simulation.duration=30.0"], check=True)
        with open(os.path.join(out, "trajectories.csv"), encoding="utf-8") as f:
            t49 = [line.split(",") for line in f if line.startswith("4.900,")]
        self.assertEqual([int(r[1]) for r in t49], list(rows["id"]))
        self.assertEqual([r[2] for r in t49], [f"{x:.6f}" for x in rows["x"]])
        self.assertEqual([r[7] for r in t49], [f"{d:.7f}" for d in rows["delta"]])

    def test_outside_control_of_one_vehicle(self):
        sc = lanefree.load(E20, SHORT)
        sim = lanefree.Simulation(sc)
        sim.step(60)
        s = sim.state()
        vid = int(s["id"][np.argmax(s["v"])])  # the fastest vehicle
        v0 = float(s["v"][s["id"] == vid][0])
        self.assertGreater(v0, 1.0)
        before = sim.audit()["vehicle_steps"]
        # our own controller: brake hard and steer straight for 10 steps
        for _ in range(10):
            sim.set_command(vid, -4.0, 0.0)
            sim.step(1)
            r = sim.last_rows()
            k = list(r["id"]).index(vid)
            self.assertEqual(r["F"][k], -4.0)
            self.assertEqual(r["delta"][k], 0.0)
        s = sim.state()
        v1 = float(s["v"][s["id"] == vid][0])
        self.assertAlmostEqual(v1, max(0.0, v0 - 4.0 * 1.0), places=6)
        # the audit still judges every vehicle, the controlled one included
        audit = sim.audit()
        self.assertGreater(audit["vehicle_steps"], before)
        # the command is for one step only: then the controllers decide again
        sim.step(1)
        r = sim.last_rows()
        k = list(r["id"]).index(vid)
        self.assertNotEqual((r["F"][k], r["delta"][k]), (-4.0, 0.0))

    def test_outside_commands_are_clipped_to_the_vehicle_limits(self):
        sim = lanefree.Simulation(E20, SHORT)
        sim.step(30)
        vid = int(sim.state()["id"][0])
        sim.set_commands({vid: (100.0, 3.0)})
        sim.step(1)
        r = sim.last_rows()
        k = list(r["id"]).index(vid)
        self.assertEqual(r["F"][k], 0.6)  # F_max
        self.assertAlmostEqual(r["delta"][k], np.deg2rad(50.0))  # delta_max
        with self.assertRaises(KeyError):
            sim.set_command(10**6, 0.0, 0.0)
        with self.assertRaises(ValueError):
            sim.set_command(vid, float("nan"), 0.0)


class RunTest(TempDirTestCase):
    def test_run_gives_the_files_of_the_cli(self):
        py_out = self.path("py")
        summary = lanefree.run(lanefree.load(E20, {"simulation.seed": 3, **SHORT}), out=py_out)
        self.assertEqual(summary["run_dir"], py_out)
        self.assertEqual(summary["seed"], 3)
        self.assertTrue(summary["audit"]["line"].startswith("audit: "))
        cli_out = self.path("cli")
        subprocess.run([LANEFREE_BIN, "run", E20, "--out", cli_out, "--quiet", "--seed", "3",
                        "--set", "simulation.duration=30.0"], check=True)
        self.assertSameRun(py_out, cli_out)

    def test_run_of_a_path_with_overrides_and_no_files_left_on_a_bad_one(self):
        out = self.path("run")
        s = lanefree.run(E20, out=out, trajectories=False, replay=False, overrides=SHORT)
        self.assertFalse(os.path.exists(os.path.join(out, "trajectories.csv")))
        self.assertEqual(s["trips"], 20)
        bad = self.path("bad")
        with self.assertRaises(lanefree.ScenarioError):
            lanefree.run(E20, out=bad, overrides={"vehicle.width": 0})
        self.assertFalse(os.path.exists(bad))


class ParametersTest(unittest.TestCase):
    def test_every_parameter_with_unit_range_default_and_meaning(self):
        params = lanefree.parameters()
        by_key = {p["key"]: p for p in params}
        self.assertEqual(len(by_key), len(params))
        mu1 = by_key["controller.circular.mu1"]
        self.assertEqual((mu1["unit"], mu1["range"], mu1["default"]), ("1/s", "> 0", "10"))
        self.assertTrue(mu1["meaning"])
        self.assertTrue(by_key["speed.omega_star"]["derived"])
        self.assertTrue(by_key["speed.omega_star"]["default"].startswith("derived: "))
        # the same registry as the CLI's
        cli = subprocess.run([LANEFREE_BIN, "params", "--json"], capture_output=True, text=True,
                             check=True)
        self.assertEqual(json.loads(cli.stdout), params)
        # every key of the resolved parameters has an entry, and no entry is left over
        flat = []

        def walk(d, prefix):
            for k, v in d.items():
                if isinstance(v, dict):
                    walk(v, prefix + k + ".")
                else:
                    flat.append(prefix + k)
        sc = lanefree.load(E20).to_dict()
        walk({k: sc[k] for k in sc
              if k not in ("name", "source_path", "method", "geometry", "demand")}, "")
        self.assertEqual(sorted(flat), sorted(p["key"] for p in params))


if __name__ == "__main__":
    unittest.main()

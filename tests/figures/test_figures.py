"""Tests of scripts/figures.py on small synthetic run directories.

Run with:  /usr/bin/python3 -m unittest discover -s tests/figures
"""

import json
import math
import os
import struct
import subprocess
import unittest

import numpy as np

from fixtures import BRANCHES, INNER, OUTER, PNG_SIGNATURE, PYTHON, ROOT, TempDirTestCase

SCRIPT = os.path.join(ROOT, "scripts", "figures.py")

OUTPUTS = ["paths.png", "speed.png", "acceleration.png", "steering.png"]

# Colour of the first vehicle drawn (matplotlib's tab10 blue) and of the road fill.
FIRST_COLOUR = (0x1F, 0x77, 0xB4)
ROAD_COLOUR = (0xDC, 0xDC, 0xDC)

VEH_LENGTH = 4.0


def make_run_dir(path, n_vehicles=4, corridors=False, extra_column=True):
    """A 4-branch roundabout and n vehicles, each driving a counter-clockwise arc on the ring."""
    os.makedirs(path, exist_ok=True)
    dt = 0.1
    geometry = {
        "inner_radius": INNER,
        "outer_radius": OUTER,
        "dt": dt,
        "vehicle": {"length": VEH_LENGTH, "width": 1.8},
        "branches": BRANCHES,
    }
    with open(os.path.join(path, "geometry.json"), "w") as f:
        json.dump(geometry, f, indent=2)

    header = "t,id,x,y,theta,v,F,delta" + (",phase" if extra_column else "")
    traj = [header]
    trips = ["id,origin,destination,release_time,exit_time,exit_branch"]
    for k in range(n_vehicles):
        vid = k + 1
        origin = k % 4
        dest = (origin + 1 + k % 3) % 4
        r = INNER + (OUTER - INNER) * (0.25 + 0.5 * ((k * 0.37) % 1.0))
        phi0 = math.radians(BRANCHES[origin]["angle_deg"])
        span = math.radians(90.0 * (1 + k % 3))
        release = 0.5 * k
        steps = 60 + 10 * (k % 3)
        phi = phi0
        for s in range(steps):
            t = release + s * dt
            v = 10.0 + 1.5 * math.sin(0.7 * s * dt + k)
            F = 1.05 * math.cos(0.7 * s * dt + k)
            delta = math.atan(VEH_LENGTH / r) * (1.0 + 0.2 * math.sin(s * dt))
            x, y = r * math.cos(phi), r * math.sin(phi)
            theta = phi + math.pi / 2
            row = f"{t:.3f},{vid},{x:.4f},{y:.4f},{theta:.5f},{v:.4f},{F:.4f},{delta:.5f}"
            if extra_column:
                row += ",ring"
            traj.append(row)
            phi += span / steps
        exited = k % 2 == 0
        exit_time = f"{release + steps * dt:.3f}" if exited else ""
        exit_branch = BRANCHES[dest]["name"] if exited else ""
        trips.append(f"{vid},{origin},{dest},{release:.3f},{exit_time},{exit_branch}")
    with open(os.path.join(path, "trajectories.csv"), "w") as f:
        f.write("\n".join(traj) + "\n")
    with open(os.path.join(path, "trips.csv"), "w") as f:
        f.write("\n".join(trips) + "\n")

    if corridors:
        entries = []
        for o in range(4):
            for d in range(4):
                a0 = math.radians(BRANCHES[o]["angle_deg"])
                a1 = a0 + math.radians(90.0 * (((d - o) % 4) or 4))
                ang = np.linspace(a0, a1, 40)
                rr = INNER + 2.0 + 3.0 * np.sin(np.linspace(0.0, math.pi, 40))
                pts = np.column_stack((rr * np.cos(ang), rr * np.sin(ang)))
                entries.append({"origin": o, "destination": d, "inner": pts.round(3).tolist()})
        with open(os.path.join(path, "corridors.json"), "w") as f:
            json.dump({"corridors": entries}, f)


def run_script(run_dir, *args):
    return subprocess.run([PYTHON, SCRIPT, run_dir, *args], capture_output=True, text=True,
                          timeout=300)


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(33)
    if len(head) < 33 or head[:8] != PNG_SIGNATURE or head[12:16] != b"IHDR":
        return None
    return struct.unpack(">II", head[16:24])


def read_rgb(path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.image as mpimg

    img = mpimg.imread(path)
    if img.dtype != np.uint8:
        img = np.round(img * 255.0).astype(np.int32)
    return img[:, :, :3].astype(np.int32)


def colour_mask(img, rgb, tol=12):
    return np.all(np.abs(img - np.array(rgb)) <= tol, axis=2)


def read_bytes(path):
    with open(path, "rb") as f:
        return f.read()


def pngs_in(path):
    return sorted(n for n in os.listdir(path) if n.endswith(".png"))


def leftovers(path):
    """Temp files the script may have left behind."""
    return sorted(n for n in os.listdir(path) if n.startswith(".") or n.endswith(".tmp"))


class FiguresTest(TempDirTestCase):
    prefix = "lanefree-figures-"

    def setUp(self):
        super().setUp()
        self.run_dir = os.path.join(self.tmp, "run")

    def assertOk(self, proc):
        self.assertEqual(proc.returncode, 0, f"stdout:\n{proc.stdout}\nstderr:\n{proc.stderr}")

    def assertFailsCleanly(self, proc, *words):
        self.assertEqual(proc.returncode, 2, f"stdout:\n{proc.stdout}\nstderr:\n{proc.stderr}")
        lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
        self.assertEqual(len(lines), 1, f"expected one message on stderr, got:\n{proc.stderr}")
        for w in words:
            self.assertIn(w, proc.stderr)
        self.assertNotIn("Traceback", proc.stderr)
        self.assertEqual(pngs_in(self.run_dir), [])
        self.assertEqual(leftovers(self.run_dir), [])

    def assertPlotted(self, path, min_pixels=300, min_span=150):
        """The first vehicle's colour covers a stretch of the image, not just a legend sample."""
        img = read_rgb(path)
        mask = colour_mask(img, FIRST_COLOUR)
        count = int(mask.sum())
        self.assertGreater(count, min_pixels, f"{path}: too few pixels of the path colour")
        ys, xs = np.nonzero(mask)
        span = max(xs.max() - xs.min(), ys.max() - ys.min())
        self.assertGreater(span, min_span, f"{path}: path colour covers only a small patch")
        return img, mask

    def test_writes_four_valid_pngs(self):
        make_run_dir(self.run_dir)
        proc = run_script(self.run_dir)
        self.assertOk(proc)
        self.assertEqual(pngs_in(self.run_dir), sorted(OUTPUTS))
        self.assertEqual(leftovers(self.run_dir), [])
        for name in OUTPUTS:
            path = os.path.join(self.run_dir, name)
            size = png_size(path)
            self.assertIsNotNone(size, f"{name} is not a PNG")
            w, h = size
            self.assertTrue(400 <= w <= 4000 and 300 <= h <= 4000, f"{name}: {w}x{h}")
            img = read_rgb(path)
            self.assertEqual(img.shape[:2], (h, w))
            self.assertPlotted(path)

    def test_paths_drawn_to_scale_on_road(self):
        make_run_dir(self.run_dir)
        self.assertOk(run_script(self.run_dir))
        img, mask = self.assertPlotted(os.path.join(self.run_dir, "paths.png"))
        # The road (ring plus 4 symmetric branches) fills a square: equal aspect.
        road = colour_mask(img, ROAD_COLOUR, 3)
        # Rows and columns with a real run of road pixels (antialiased text has a few too).
        cols = np.nonzero(road.sum(axis=0) >= 30)[0]
        rows = np.nonzero(road.sum(axis=1) >= 30)[0]
        xs, ys = cols, rows
        w, h = cols.max() - cols.min(), rows.max() - rows.min()
        self.assertGreater(w, 300)
        self.assertLess(abs(w - h) / w, 0.03, f"road extent {w}x{h} px is not square")
        # Vehicle 1 drives on the ring (radius between inner and outer): its pixels lie within
        # the road's extent and inside the outer circle, away from the branch ends.
        cx, cy = (xs.max() + xs.min()) / 2.0, (ys.max() + ys.min()) / 2.0
        px_per_m = w / (2.0 * (OUTER + BRANCHES[0]["length"]))
        pys, pxs = np.nonzero(mask)
        # Ignore the legend, which sits right of the road.
        inside = pxs <= xs.max()
        r = np.hypot(pxs[inside] - cx, pys[inside] - cy) / px_per_m
        self.assertGreater(inside.sum(), 200)
        self.assertGreater(np.median(r), INNER - 1.0)
        self.assertLess(np.median(r), OUTER + 1.0)

    def test_deterministic_output(self):
        make_run_dir(self.run_dir)
        self.assertOk(run_script(self.run_dir))
        first = {n: read_bytes(os.path.join(self.run_dir, n)) for n in OUTPUTS}
        self.assertOk(run_script(self.run_dir))
        for n in OUTPUTS:
            with open(os.path.join(self.run_dir, n), "rb") as f:
                self.assertEqual(f.read(), first[n], f"{n} differs between two runs")
            self.assertNotIn(b"Software", first[n][:4096], f"{n} carries a Software tag")

    def test_corridors(self):
        make_run_dir(self.run_dir, corridors=True)
        self.assertOk(run_script(self.run_dir))
        plain = read_bytes(os.path.join(self.run_dir, "paths.png"))
        proc = run_script(self.run_dir, "--corridors")
        self.assertOk(proc)
        self.assertEqual(pngs_in(self.run_dir), sorted(OUTPUTS))
        with_corridors = read_bytes(os.path.join(self.run_dir, "paths.png"))
        self.assertNotEqual(plain, with_corridors, "--corridors drew nothing")
        self.assertPlotted(os.path.join(self.run_dir, "paths.png"))
        # Corridors are drawn in the vehicle's colour: more of it than without them.
        plain_path = os.path.join(self.tmp, "plain.png")
        with open(plain_path, "wb") as f:
            f.write(plain)
        img_plain = read_rgb(plain_path)
        img_corr = read_rgb(os.path.join(self.run_dir, "paths.png"))
        self.assertGreater(colour_mask(img_corr, FIRST_COLOUR).sum(),
                           colour_mask(img_plain, FIRST_COLOUR).sum())

    def test_corridors_file_absent_is_not_an_error(self):
        make_run_dir(self.run_dir, corridors=False)
        proc = run_script(self.run_dir, "--corridors")
        self.assertOk(proc)
        self.assertIn("corridors.json", proc.stderr)
        self.assertEqual(pngs_in(self.run_dir), sorted(OUTPUTS))

    def test_bad_corridors_file(self):
        make_run_dir(self.run_dir)
        with open(os.path.join(self.run_dir, "corridors.json"), "w") as f:
            json.dump({"corridors": [{"origin": 0, "destination": 1, "inner": "no"}]}, f)
        self.assertFailsCleanly(run_script(self.run_dir, "--corridors"), "corridors.json")

    def test_missing_trajectories(self):
        make_run_dir(self.run_dir)
        os.remove(os.path.join(self.run_dir, "trajectories.csv"))
        self.assertFailsCleanly(run_script(self.run_dir), "trajectories.csv")

    def test_bad_trajectories_header(self):
        make_run_dir(self.run_dir)
        path = os.path.join(self.run_dir, "trajectories.csv")
        with open(path) as f:
            lines = f.read().splitlines()
        lines[0] = "time,id,x,y,theta,v,F,delta"
        with open(path, "w") as f:
            f.write("\n".join(lines) + "\n")
        self.assertFailsCleanly(run_script(self.run_dir), "trajectories.csv",
                                "t,id,x,y,theta,v,F,delta")

    def test_bad_trajectories_value(self):
        make_run_dir(self.run_dir)
        path = os.path.join(self.run_dir, "trajectories.csv")
        with open(path, "a") as f:
            f.write("9.0,1,abc,0,0,0,0,0,ring\n")
        self.assertFailsCleanly(run_script(self.run_dir), "trajectories.csv")

    def test_missing_geometry_and_trips(self):
        make_run_dir(self.run_dir)
        os.remove(os.path.join(self.run_dir, "trips.csv"))
        self.assertFailsCleanly(run_script(self.run_dir), "trips.csv")
        os.remove(os.path.join(self.run_dir, "geometry.json"))
        self.assertFailsCleanly(run_script(self.run_dir), "geometry.json")

    def test_bad_geometry(self):
        make_run_dir(self.run_dir)
        path = os.path.join(self.run_dir, "geometry.json")
        with open(path) as f:
            geo = json.load(f)
        del geo["branches"][2]["exit_width"]
        with open(path, "w") as f:
            json.dump(geo, f)
        self.assertFailsCleanly(run_script(self.run_dir), "geometry.json", "exit_width")

    def test_bad_trips_header(self):
        make_run_dir(self.run_dir)
        with open(os.path.join(self.run_dir, "trips.csv"), "w") as f:
            f.write("id,from,to\n1,0,1\n")
        self.assertFailsCleanly(run_script(self.run_dir), "trips.csv", "origin")

    def test_failure_keeps_previous_pngs(self):
        make_run_dir(self.run_dir)
        self.assertOk(run_script(self.run_dir))
        before = {n: read_bytes(os.path.join(self.run_dir, n)) for n in OUTPUTS}
        os.remove(os.path.join(self.run_dir, "trajectories.csv"))
        proc = run_script(self.run_dir)
        self.assertEqual(proc.returncode, 2)
        for n in OUTPUTS:
            self.assertEqual(read_bytes(os.path.join(self.run_dir, n)), before[n])
        self.assertEqual(leftovers(self.run_dir), [])

    def test_missing_run_dir(self):
        proc = run_script(os.path.join(self.tmp, "nowhere"))
        self.assertEqual(proc.returncode, 2)
        self.assertIn("nowhere", proc.stderr)

    def test_ids_and_max_vehicles(self):
        make_run_dir(self.run_dir, n_vehicles=30, extra_column=False)
        proc = run_script(self.run_dir, "--ids", "1,5,9")
        self.assertOk(proc)
        self.assertPlotted(os.path.join(self.run_dir, "paths.png"))
        ids_only = read_bytes(os.path.join(self.run_dir, "speed.png"))
        # 30 vehicles drawn, no legend; then 10 of them.
        self.assertOk(run_script(self.run_dir))
        all_30 = read_bytes(os.path.join(self.run_dir, "speed.png"))
        self.assertOk(run_script(self.run_dir, "--max-vehicles", "10"))
        ten = read_bytes(os.path.join(self.run_dir, "speed.png"))
        self.assertEqual(len({ids_only, all_30, ten}), 3)
        for name in OUTPUTS:
            self.assertIsNotNone(png_size(os.path.join(self.run_dir, name)))
        # An id that is not in the run is bad input.
        for n in OUTPUTS:
            os.remove(os.path.join(self.run_dir, n))
        self.assertFailsCleanly(run_script(self.run_dir, "--ids", "1,999"), "999")

    def test_empty_trajectories(self):
        make_run_dir(self.run_dir)
        with open(os.path.join(self.run_dir, "trajectories.csv"), "w") as f:
            f.write("t,id,x,y,theta,v,F,delta,phase\n")
        self.assertOk(run_script(self.run_dir))
        self.assertEqual(pngs_in(self.run_dir), sorted(OUTPUTS))


if __name__ == "__main__":
    unittest.main()

"""What the tests of the Python module and the sweeps share: paths to the source
tree and the build, the module on sys.path (and on PYTHONPATH for subprocesses
and Dask workers), and a test case with its own temporary directory."""

import filecmp
import json
import os
import shutil
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
PYTHON = "/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable
BUILD = os.path.join(ROOT, os.environ.get("LANEFREE_BUILD_DIR", "build"))
MODULE_DIR = os.path.join(BUILD, "python")
LANEFREE_BIN = os.environ.get("LANEFREE_BIN", os.path.join(BUILD, "lanefree"))
SCENARIOS = os.path.join(ROOT, "scenarios")

if MODULE_DIR not in sys.path:
    sys.path.insert(0, MODULE_DIR)
_paths = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
if MODULE_DIR not in _paths:
    os.environ["PYTHONPATH"] = os.pathsep.join([MODULE_DIR] + _paths)

# the run directory's files; summary.json is compared without its timing
RUN_FILES = ["trajectories.csv", "trips.csv", "macro.csv", "geometry.json", "corridors.json",
             "replay.html"]


def read_json(path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


class TempDirTestCase(unittest.TestCase):
    """A test case with a fresh temporary directory self.tmp, removed afterwards."""

    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="lanefree-pytest-")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def path(self, *parts):
        return os.path.join(self.tmp, *parts)

    def assertSameRun(self, a, b, files=RUN_FILES):
        """Two run directories hold the same files, byte for byte (summary.json
        apart from its timing, the one value that is not deterministic)."""
        self.assertEqual(sorted(os.listdir(a)), sorted(os.listdir(b)))
        for f in files:
            if os.path.exists(os.path.join(a, f)) or os.path.exists(os.path.join(b, f)):
                self.assertTrue(filecmp.cmp(os.path.join(a, f), os.path.join(b, f), shallow=False),
                                f"{f} differs between {a} and {b}")
        sa, sb = (read_json(os.path.join(d, "summary.json")) for d in (a, b))
        sa.pop("timing")
        sb.pop("timing")
        self.assertEqual(sa, sb)

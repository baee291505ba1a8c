"""What the tests of the figure and verify scripts share: paths, a small synthetic
four-branch ring, and a test case with its own temporary directory."""

import os
import shutil
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
PYTHON = "/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

INNER, OUTER = 20.0, 35.0
BRANCHES = [
    {"name": "East", "angle_deg": 0.0, "entry_width": 6.0, "exit_width": 5.0, "length": 30.0},
    {"name": "North", "angle_deg": 90.0, "entry_width": 6.0, "exit_width": 5.0, "length": 30.0},
    {"name": "West", "angle_deg": 180.0, "entry_width": 6.0, "exit_width": 5.0, "length": 30.0},
    {"name": "South", "angle_deg": 270.0, "entry_width": 6.0, "exit_width": 5.0, "length": 30.0},
]


class TempDirTestCase(unittest.TestCase):
    """A test case with a fresh temporary directory self.tmp, removed afterwards."""

    prefix = "lanefree-test-"

    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix=self.prefix)

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def path(self, *parts):
        return os.path.join(self.tmp, *parts)

"""The README's Python quick start runs and plots (as a reader would run it).

Run with:  PYTHONPATH=build/python /usr/bin/python3 -m unittest discover -s tests/python
"""

import os
import re
import subprocess

from common import PYTHON, ROOT, SCENARIOS, TempDirTestCase

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


class ReadmeQuickStart(TempDirTestCase):
    def test_the_five_lines_run_and_plot(self):
        with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as f:
            readme = f.read()
        blocks = re.findall(r"```python\n(.*?)```", readme, re.S)
        self.assertEqual(len(blocks), 1, "expected one Python block in README.md")
        code = blocks[0]
        self.assertLessEqual(len([ln for ln in code.splitlines() if ln.strip()]), 5)
        # from the repository root, as the README says: the scenario path is relative
        os.symlink(SCENARIOS, self.path("scenarios"))
        with open(self.path("quickstart.py"), "w", encoding="utf-8") as f:
            f.write(code)
        env = dict(os.environ, MPLBACKEND="Agg")
        res = subprocess.run([PYTHON, "quickstart.py"], cwd=self.tmp, env=env,
                             capture_output=True, text=True, timeout=300)
        self.assertEqual(res.returncode, 0, res.stderr)
        with open(self.path("etoile-20.png"), "rb") as f:
            self.assertEqual(f.read(8), PNG_SIGNATURE)

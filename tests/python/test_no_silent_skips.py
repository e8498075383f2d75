"""The suite's own rule: with RISKPLAN_NO_SKIPS=1 (scripts/test.sh), one skipped test fails the run."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path


def test_a_skip_fails_the_run_when_skips_are_refused(tmp_path):
    shutil.copy(Path(__file__).with_name("conftest.py"), tmp_path / "conftest.py")
    (tmp_path / "test_planted.py").write_text("import pytest\n\ndef test_ok():\n    pass\n\n"
                                             "def test_skipped():\n    pytest.skip('a dependency is missing')\n")
    run = lambda env: subprocess.run([sys.executable, "-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider",  # noqa: E731
                                      str(tmp_path)], capture_output=True, text=True, cwd=tmp_path,
                                     env={**os.environ, **env})
    strict = run({"RISKPLAN_NO_SKIPS": "1"})
    assert strict.returncode == 1 and "1 tests were skipped" in strict.stdout, strict.stdout[-800:]
    assert "SKIPPED" in strict.stdout  # -rs names it
    relaxed = run({"RISKPLAN_NO_SKIPS": "0"})
    assert relaxed.returncode == 0, relaxed.stdout[-800:]

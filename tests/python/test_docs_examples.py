"""Every Python example in the README and docs/ runs as written, so a documented call cannot silently break.

Each ```python block is run in a fresh interpreter from the repository root. A block the page marks
``<!-- example: compiled, not run (why) -->`` on the line before it (the ROS 2 node: rclpy cannot be installed
here) is compiled only, and a page may mark no other way; every runnable block must end without an error.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
_BLOCK = re.compile(r"(?:^(<!-- example: compiled, not run \([^)]+\) -->)\n)?^```python\n(.*?)^```", re.M | re.S)


def _examples():
    out = []
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        text = page.read_text(encoding="utf-8")
        for m in _BLOCK.finditer(text):
            line = text[:m.start(2)].count("\n") + 1
            out.append(pytest.param(page, line, m.group(2), m.group(1) is None,
                                    id=f"{page.relative_to(ROOT)}:{line}"))
    return out


EXAMPLES = _examples()


def test_the_pages_have_examples_and_the_finder_sees_markers():
    assert len(EXAMPLES) >= 5
    text = "<!-- example: compiled, not run (needs a robot) -->\n```python\nimport rclpy\n```\n\n```python\nx = 1\n```\n"
    found = [(m.group(1) is None, m.group(2)) for m in _BLOCK.finditer(text)]
    assert found == [(False, "import rclpy\n"), (True, "x = 1\n")]


@pytest.mark.parametrize("page, line, code, runs", EXAMPLES)
def test_the_documented_example_runs_as_written(page, line, code, runs):
    compile(code, f"{page.name}:{line}", "exec")
    if not runs:
        return
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, f"{page.relative_to(ROOT)}:{line}\n{proc.stderr[-3000:]}"

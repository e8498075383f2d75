"""Layers only point down: no module imports a package of a higher layer (docs/architecture.md).

Every import statement counts, module level or inside a function (a lazy import is still a dependency).
The package's own ``riskplan/__init__.py`` is the public facade and may re-export from any layer below cli.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "python" / "riskplan"

# lowest first; a module may import its own layer and any layer below it
LAYERS = [
    ("foundation", {"errors", "files", "jax_config", "jax_cache", "angles", "arrays", "_core"}),
    ("scenario", {"scenario", "scenarios"}),
    ("fields and dynamics", {"risk", "dynamics", "models"}),
    ("planning and perception", {"planning", "perception"}),
    ("refinement and evaluation", {"refine", "evaluation"}),
    ("end to end", {"end_to_end"}),
    ("batches and interop", {"experiments", "ros"}),
    ("figures", {"viz"}),
    ("command line", {"cli"}),
]
LEVEL = {name: i for i, (_, names) in enumerate(LAYERS) for name in names}


def _unit(module_path: Path, package: Path) -> str:
    return module_path.relative_to(package).parts[0].removesuffix(".py")


def _imports(path: Path):
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.lineno, node.module
            if node.module == "riskplan":  # from riskplan import _core, ...
                for alias in node.names:
                    yield node.lineno, f"riskplan.{alias.name}"


def _violations(package: Path = PACKAGE):
    out = []
    for path in sorted(package.rglob("*.py")):
        if path == package / "__init__.py":
            continue
        unit = _unit(path, package)
        assert unit in LEVEL, f"{path.relative_to(package)}: no layer assigned to {unit!r} in test_layers.LAYERS"
        for line, name in _imports(path):
            parts = name.split(".")
            if parts[0] != "riskplan" or len(parts) < 2 or parts[1] not in LEVEL:
                continue
            if LEVEL[parts[1]] > LEVEL[unit]:
                out.append(f"{path.relative_to(package)}:{line}: {unit} ({LAYERS[LEVEL[unit]][0]}) imports "
                           f"{name} ({LAYERS[LEVEL[parts[1]]][0]})")
    return out


def test_no_layer_imports_a_higher_one():
    assert _violations() == []


def test_the_checker_sees_a_violation(tmp_path):
    """The test can fail: a planted upward import (planning -> viz), even a lazy one, is reported."""
    fake = tmp_path / "riskplan"
    (fake / "planning").mkdir(parents=True)
    (fake / "planning" / "bad.py").write_text("def f():\n    from riskplan.viz.plan_plot import save_plan_figure\n")
    assert _violations(fake) == ["planning/bad.py:2: planning (planning and perception) imports riskplan.viz.plan_plot (figures)"]


@pytest.mark.parametrize("layer", ["experiments", "evaluation", "planning", "refine"])
def test_data_layers_never_import_matplotlib(layer):
    for path in (PACKAGE / layer).rglob("*.py"):
        for line, name in _imports(path):
            assert not name.startswith("matplotlib"), f"{path.relative_to(PACKAGE)}:{line} imports {name}"

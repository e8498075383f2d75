"""Layers only point down: no module imports a package of a higher layer (docs/architecture.md), in Python and
in the C++ core; and the map names every module.

Every import counts, module level or inside a function (a lazy import is still a dependency), in every form:
``import riskplan.x``, ``from riskplan.x import y``, relative imports (``from ..x import y``), names taken from
the package front (``from riskplan import plan``, resolved through ``riskplan._EXPORTS`` to the module that
defines them), ``importlib.import_module("riskplan.x")``, and ``import riskplan`` followed by ``riskplan.x``.
The package's own ``riskplan/__init__.py`` is the public facade and may name any layer below cli.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "python" / "riskplan"

# lowest first; a module may import its own layer and any layer below it
LAYERS = [
    ("foundation", {"errors", "files", "jax_config", "jax_cache", "angles", "arrays", "option_table", "_core"}),
    ("scenario", {"scenario", "scenarios"}),
    ("fields and dynamics", {"risk", "dynamics", "models"}),
    ("planning and perception", {"planning", "perception"}),
    ("refinement and evaluation", {"refine", "evaluation"}),
    ("end to end", {"end_to_end"}),
    ("batches, interop and missions", {"experiments", "ros", "driving"}),
    ("figures", {"viz"}),
    ("command line", {"cli"}),
]
LEVEL = {name: i for i, (_, names) in enumerate(LAYERS) for name in names}


def _unit(module_path: Path, package: Path) -> str:
    return module_path.relative_to(package).parts[0].removesuffix(".py")


def _front_exports(package: Path) -> dict:
    """{public name: defining module} from riskplan/__init__.py's _EXPORTS table."""
    init = package / "__init__.py"
    if not init.exists():
        return {}
    for node in ast.walk(ast.parse(init.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "_EXPORTS" for t in node.targets):
            return ast.literal_eval(node.value)
    return {}


def _module_name(path: Path, package: Path) -> list:
    parts = list(path.relative_to(package).with_suffix("").parts)
    return ["riskplan"] + (parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, package: Path):
    """(line, dotted module name) of every riskplan module the file imports, in any of the forms above."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    exports = _front_exports(package)
    here = _module_name(path, package)
    is_package = path.name == "__init__.py"
    bound_to_package = set()  # local names bound to the riskplan package itself (import riskplan [as rp])
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == "riskplan":
                    bound_to_package.add(alias.asname or "riskplan")
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here if is_package else here[:-1]
                base = base[:len(base) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if module == "riskplan":  # from riskplan import _core, plan, ...
                for alias in node.names:
                    yield node.lineno, exports.get(alias.name, f"riskplan.{alias.name}")
            elif module:
                yield node.lineno, module
                for alias in node.names:  # from riskplan.x import submodule
                    yield node.lineno, f"{module}.{alias.name}"
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and \
                node.func.attr == "import_module" and node.args and isinstance(node.args[0], ast.Constant):
            yield node.lineno, str(node.args[0].value)
    for node in ast.walk(tree):  # riskplan.<name> after import riskplan
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in bound_to_package:
            yield node.lineno, exports.get(node.attr, f"riskplan.{node.attr}")


def _violations(package: Path = PACKAGE):
    out = []
    for path in sorted(package.rglob("*.py")):
        if path == package / "__init__.py":
            continue
        unit = _unit(path, package)
        assert unit in LEVEL, f"{path.relative_to(package)}: no layer assigned to {unit!r} in test_layers.LAYERS"
        for line, name in sorted(set(_imports(path, package))):
            parts = name.split(".")
            if parts[0] != "riskplan" or len(parts) < 2 or parts[1] not in LEVEL:
                continue
            if LEVEL[parts[1]] > LEVEL[unit]:
                out.append(f"{path.relative_to(package)}:{line}: {unit} ({LAYERS[LEVEL[unit]][0]}) imports "
                           f"{name} ({LAYERS[LEVEL[parts[1]]][0]})")
    return out


def test_no_layer_imports_a_higher_one():
    assert _violations() == []


@pytest.mark.parametrize("source, seen", [
    ("def f():\n    from riskplan.viz.plan_plot import save_plan_figure\n", "riskplan.viz.plan_plot"),
    ("from ...viz import plan_plot\n", "riskplan.viz"),
    ("from riskplan import plan\n", "riskplan.end_to_end"),
    ("import importlib\nm = importlib.import_module('riskplan.cli.main')\n", "riskplan.cli.main"),
    ("import riskplan\nr = riskplan.plan(None)\n", "riskplan.end_to_end"),
    ("import riskplan as rp\nr = rp.viz\n", "riskplan.viz"),
])
def test_the_checker_sees_a_violation_in_every_form(tmp_path, source, seen):
    """The test can fail: a planted upward import from planning (layer 3), in each form, is reported."""
    fake = tmp_path / "riskplan"
    (fake / "planning" / "sub").mkdir(parents=True)
    (fake / "__init__.py").write_text('_EXPORTS = {"plan": "riskplan.end_to_end"}\n')
    (fake / "planning" / "sub" / "bad.py").write_text(source)
    found = _violations(fake)
    assert len(found) >= 1 and all(f.startswith("planning/sub/bad.py:") for f in found), found
    assert any(f"imports {seen} " in f for f in found), found


@pytest.mark.parametrize("layer", ["experiments", "evaluation", "planning", "refine", "driving"])
def test_data_layers_never_import_matplotlib(layer):
    for path in (PACKAGE / layer).rglob("*.py"):
        for line, name in _imports(path, PACKAGE):
            assert not name.startswith("matplotlib"), f"{path.relative_to(PACKAGE)}:{line} imports {name}"


def test_importing_a_submodule_or_the_front_does_not_load_the_planners():
    """riskplan/__init__.py is lazy: importing riskplan, or a light submodule, does not import planning,
    end_to_end or JAX (a subprocess, so that this test's own imports do not count)."""
    import subprocess
    import sys

    code = ("import sys, riskplan, riskplan.scenario, riskplan.files; "
            "print(sorted(m for m in sys.modules if m.startswith(('riskplan.planning', 'riskplan.end_to_end', 'jax'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[]", out
    import riskplan
    assert riskplan.plan.__module__ == "riskplan.end_to_end" and "plan" in dir(riskplan)


# ---- the C++ core: base, geometry -> risk, collision, dynamics -> planning -> io, ompl_bridge ------------------

CPP_LAYERS = {"base": 0, "geometry": 0, "risk": 1, "collision": 1, "dynamics": 1, "planning": 2, "io": 3, "service": 4,
              "ompl_bridge": 3}
_INCLUDE = re.compile(r'^\s*#\s*include\s*[<"]riskplan/(\w+)/', re.M)


def _cpp_violations(cpp: Path = ROOT / "cpp"):
    out = []
    for path in sorted([*cpp.glob("include/riskplan/*/*.hpp"), *cpp.glob("src/*/*.cpp")]):
        area = path.parent.name
        assert area in CPP_LAYERS, f"{path}: no C++ layer assigned to {area!r} in test_layers.CPP_LAYERS"
        text = path.read_text(encoding="utf-8")
        if re.search(r'#\s*include\s*[<"]pybind11', text):
            out.append(f"{path.relative_to(cpp)}: the core includes pybind11")
        for m in _INCLUDE.finditer(text):
            target = m.group(1)
            if CPP_LAYERS.get(target, 99) > CPP_LAYERS[area]:
                line = text[:m.start()].count("\n") + 1
                out.append(f"{path.relative_to(cpp)}:{line}: {area} includes riskplan/{target}")
    for path in sorted(cpp.glob("tools/*.cpp")):  # the on-board tools link the core only
        if re.search(r'#\s*include\s*[<"](pybind11|riskplan/ompl_bridge)', path.read_text(encoding="utf-8")):
            out.append(f"{path.relative_to(cpp)}: an on-board tool includes pybind11 or the OMPL bridge")
    return out


def test_cpp_includes_point_down():
    assert _cpp_violations() == []


def test_the_cpp_checker_sees_a_violation(tmp_path):
    (tmp_path / "include" / "riskplan" / "geometry").mkdir(parents=True)
    (tmp_path / "src" / "risk").mkdir(parents=True)
    (tmp_path / "include" / "riskplan" / "geometry" / "bad.hpp").write_text('#include "riskplan/planning/aorrt.hpp"\n')
    (tmp_path / "src" / "risk" / "bad.cpp").write_text('#include <pybind11/pybind11.h>\n')
    assert _cpp_violations(tmp_path) == ["include/riskplan/geometry/bad.hpp:1: geometry includes riskplan/planning",
                                         "src/risk/bad.cpp: the core includes pybind11"]


# ---- the map: docs/architecture.md names every module -----------------------------------------------------------

def _named(path: Path, tokens: set) -> bool:
    """Whether a code span of the map (``tokens``) names the module at ``path`` as a whole: its name (``loop``,
    ``loop.py``), its folder and name (``driving/loop``), any longer path ending so, or its dotted module."""
    parts = path.with_suffix("").parts
    forms = {parts[-1], path.name, "/".join(parts[-2:]), "/".join(path.parts[-2:]), ".".join(parts[-2:])}
    return any(t in forms or t.endswith("/" + path.name) or t.endswith("." + ".".join(parts[-2:])) for t in tokens)


def _unnamed_modules(doc_text: str, root: Path = ROOT):
    tokens = {t.strip().rstrip("()") for t in re.findall(r"`([^`\n]+)`", doc_text)}
    names = [p for p in (root / "python" / "riskplan").rglob("*.py") if p.name != "__init__.py"]
    names += [p for p in (root / "cpp").rglob("*") if p.suffix in (".hpp", ".cpp")]
    return sorted(str(p.relative_to(root)) for p in names if not _named(p.relative_to(root), tokens))


def test_the_architecture_map_names_every_module():
    doc = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    assert _unnamed_modules(doc) == []


def test_the_map_check_sees_a_missing_module(tmp_path):
    (tmp_path / "python" / "riskplan" / "planning").mkdir(parents=True)
    (tmp_path / "cpp" / "src").mkdir(parents=True)
    (tmp_path / "python" / "riskplan" / "planning" / "named.py").write_text("")
    (tmp_path / "python" / "riskplan" / "planning" / "hidden_room.py").write_text("")
    (tmp_path / "cpp" / "src" / "secret.cpp").write_text("")
    (tmp_path / "python" / "riskplan" / "planning" / "loop.py").write_text("")
    # a name in prose, or inside a longer name, does not count: only a code span naming the module as a whole
    text = "`named.py`; the loop, the secret, `hidden_rooms`, `my_loop`"
    assert _unnamed_modules(text, tmp_path) == ["cpp/src/secret.cpp", "python/riskplan/planning/hidden_room.py",
                                                "python/riskplan/planning/loop.py"]
    assert _unnamed_modules(text + " `planning/loop.py` `secret` `riskplan.planning.hidden_room`", tmp_path) == []

"""Print requirements named in pyproject.toml, one per line, for scripts/setup.sh.

pyproject.toml is the one place the project's requirements are written:

    python scripts/requirements_from_pyproject.py build          # [build-system].requires
    python scripts/requirements_from_pyproject.py run test       # dependencies + the "test" extra

The set-up installs the printed requirements *with* pip's build isolation, so a
dependency that comes as a source distribution (cyipopt, which links Debian's
Ipopt) is built with the build requirements it declares itself; only riskplan is
then installed with --no-build-isolation, to reuse its persistent build folder.
"""

from __future__ import annotations

import sys
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]


def requirements(pyproject: Path, what: str, extras: list[str]) -> list[str]:
    data = tomllib.loads(pyproject.read_text(encoding="utf-8"))
    if what == "build":
        return list(data["build-system"]["requires"])
    if what != "run":
        raise SystemExit(f"{sys.argv[0]}: expected 'build' or 'run', got {what!r}")
    project = data["project"]
    out = list(project.get("dependencies", []))
    optional = project.get("optional-dependencies", {})
    for extra in extras:
        if extra not in optional:
            raise SystemExit(f"{pyproject}: [project.optional-dependencies]: no extra named {extra!r}")
        out += [r for r in optional[extra] if r not in out]
    return out


def main(argv: list[str]) -> None:
    if not argv:
        raise SystemExit(f"usage: {sys.argv[0]} build | run [EXTRA ...]")
    pyproject = Path(__file__).resolve().parent.parent / "pyproject.toml"
    print("\n".join(requirements(pyproject, argv[0], argv[1:])))


if __name__ == "__main__":
    main(sys.argv[1:])

"""Shared fixtures: bundled scenarios and a writer for scenario variants."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

import riskplan

BUNDLED = sorted(riskplan.bundled_scenarios())


@pytest.fixture(params=BUNDLED)
def bundled(request) -> riskplan.Scenario:
    """Every bundled scenario, one test per scenario."""
    return riskplan.load_scenario(request.param)


@pytest.fixture
def paper_dict() -> dict:
    """The bundled paper scenario as a plain dict, to mutate."""
    path = riskplan.bundled_scenarios()["paper"]
    return copy.deepcopy(yaml.safe_load(Path(path).read_text()))


@pytest.fixture
def write_yaml(tmp_path):
    def write(data, name="scenario.yaml") -> Path:
        p = tmp_path / name
        p.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
        return p

    return write


@pytest.fixture(scope="session", autouse=True)
def _jax_cache_in_tmp(tmp_path_factory):
    """Worker processes share a JAX compilation cache; keep the tests' one out of the home folder."""
    import os

    old = os.environ.get("JAX_COMPILATION_CACHE_DIR")
    os.environ["JAX_COMPILATION_CACHE_DIR"] = str(tmp_path_factory.mktemp("jax-cache"))
    yield
    if old is None:
        os.environ.pop("JAX_COMPILATION_CACHE_DIR", None)
    else:
        os.environ["JAX_COMPILATION_CACHE_DIR"] = old


def pytest_sessionfinish(session, exitstatus):
    """With RISKPLAN_NO_SKIPS=1 (scripts/test.sh sets it; the test extra installs every optional dependency),
    a skipped test fails the run: a silent skip would hide the only independent reference of a check."""
    import os

    if os.environ.get("RISKPLAN_NO_SKIPS") != "1":
        return
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    skipped = reporter.stats.get("skipped", []) if reporter is not None else []
    if skipped and exitstatus == 0:
        session.exitstatus = 1
        if reporter is not None:
            reporter.write_line(f"error: {len(skipped)} tests were skipped (RISKPLAN_NO_SKIPS=1): "
                                + ", ".join(r.nodeid for r in skipped[:5]), red=True)

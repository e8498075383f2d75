"""A small client of the on-board planning service, ``riskplan_plan --serve``
(the protocol: cpp/include/riskplan/service/plan_service.hpp), so that Python can
drive the same compiled planner the rover flies, process and all (the drive
loop, riskplan.driving, uses the binding: riskplan.planning.replan.Replanner).

    with PlannerService(scenario, aorrt_options(seed=1)) as service:
        doc = service.plan(iterations=12000)       # a riskplan.trajectory/1 document
        service.advance(state, time_s)
        service.update(perceived_scenario)
        doc = service.plan(iterations=2000)

The service process keeps its tree between requests; a request it cannot
serve raises :class:`riskplan.errors.RiskplanError` with its message, and the
service stays up. Every answer carries its ``timings``.
"""

from __future__ import annotations

import json
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from riskplan import _core
from riskplan.dynamics import default_conformal_path, default_model_path
from riskplan.errors import RiskplanError
from riskplan.files import write_json_atomic


def onboard_tool() -> Path | None:
    """The installed ``riskplan_plan`` next to the compiled core, or None."""
    tool = Path(_core.__file__).parent / "bin" / "riskplan_plan"
    return tool if tool.exists() else None


class PlannerService:
    """One ``riskplan_plan --serve`` process planning ``scenario`` with ``options`` (an AoRrtOptions); ``model`` and
    ``conformal``: files (default: the bundled ones); ``risk_budget``: what every plan answer is judged by (the
    service's default, planning.risk_budget.DEFAULT_RISK_BUDGET, when None)."""

    def __init__(self, scenario, options: "_core.AoRrtOptions | None" = None, model=None, conformal=None,
                 tool=None, risk_budget: float | None = None):
        tool = Path(tool) if tool is not None else onboard_tool()
        if tool is None or not Path(tool).exists():
            raise RiskplanError("PlannerService: riskplan_plan is not installed next to riskplan._core (build the "
                                "package: bash scripts/setup.sh)")
        self._dir = tempfile.TemporaryDirectory(prefix="riskplan-service-")
        folder = Path(self._dir.name)
        write_json_atomic(folder / "scenario.json", scenario.to_dict())
        args = [str(tool), "--serve", "--scenario", str(folder / "scenario.json"),
                "--model", str(model or default_model_path()), "--conformal", str(conformal or default_conformal_path())]
        if options is not None:
            write_json_atomic(folder / "options.json", options.to_dict())
            args += ["--options", str(folder / "options.json")]
        if risk_budget is not None:
            args += ["--risk-budget", repr(float(risk_budget))]
        self._process = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                         text=True, bufsize=1)

    def request(self, op: str, **fields) -> dict:
        """Send one request and return its answer; RiskplanError for an {"error"} answer or a stopped service."""
        if self._process.poll() is not None:
            raise RiskplanError(f"PlannerService: the service has stopped ({self._process.stderr.read().strip()})")
        self._process.stdin.write(json.dumps({"op": op, **fields}, default=_plain) + "\n")
        self._process.stdin.flush()
        line = self._process.stdout.readline()
        if not line:
            raise RiskplanError(f"PlannerService: no answer ({self._process.stderr.read().strip()})")
        answer = json.loads(line)
        if "error" in answer:
            raise RiskplanError(f"planning service: {answer['error']}")
        return answer

    def plan(self, iterations: int | None = None, fresh: bool = False, start=None, goal=None,
             time_limit: float | None = None, risk_budget: float | None = None) -> dict:
        """Grow the service's tree (a riskplan.trajectory/1 document of the best plan, with stats and timings; its
        ``status`` over_risk_budget when the plan's collision probability exceeds the budget, with
        ``nav2_error_code``)."""
        fields = {"fresh": bool(fresh)}
        for key, value in (("iterations", iterations), ("start", start), ("goal", goal), ("time_limit", time_limit),
                           ("risk_budget", risk_budget)):
            if value is not None:
                fields[key] = value
        return self.request("plan", **fields)

    def advance(self, state, time_s: float) -> dict:
        return self.request("advance", state=state, time=float(time_s))["report"]

    def update(self, scenario) -> dict:
        return self.request("update", scenario=scenario.to_dict())["report"]

    def stats(self) -> dict:
        return self.request("stats")

    def close(self) -> int:
        """Ask the service to quit; its exit status."""
        if self._process.poll() is None:
            try:
                self._process.stdin.write('{"op": "quit"}\n')
                self._process.stdin.flush()
                self._process.stdin.close()
            except BrokenPipeError:
                pass
            self._process.wait(timeout=30)
        for stream in (self._process.stdout, self._process.stderr):
            stream.close()
        self._dir.cleanup()
        return self._process.returncode

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _plain(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON-able: {type(value).__name__}")


__all__ = ["PlannerService", "onboard_tool"]

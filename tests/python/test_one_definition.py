"""One definition per concept: where C++ and Python both hold one, the pair is named here and held equal.

| concept | C++ | Python |
| --- | --- | --- |
| angle wrapping | geometry::wrapAngle (geometry/angles.hpp) | riskplan.angles.wrap_angle (numpy and JAX) |
| Kanayama command | planning::kanayamaCommand (tracking_controller.hpp) | riskplan.planning.tracking.kanayama_command |
| control effort | planning::controlEffort (control_options.hpp) | riskplan.planning.control.control_effort |
| gains and effort weights | planning::ControlOptions (control_options.hpp) | read from it: _core.ControlOptions |
| trajectory metrics | planning::trajectoryMetrics | riskplan.planning.metrics calls it |
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest

import riskplan
from riskplan import _core
from riskplan.angles import wrap_angle
from riskplan.planning.control import DEFAULT_CONTROL, control_effort
from riskplan.planning.tracking import kanayama_command

RNG = np.random.default_rng(17)


def test_wrap_angle_twins():
    from riskplan.jax_config import jax  # noqa: F401  (float64)
    import jax.numpy as jnp

    a = np.concatenate([RNG.uniform(-50, 50, 2000), [0.0, np.pi, -np.pi, 3 * np.pi, -3 * np.pi, 2 * np.pi]])
    cpp = np.array([_core.wrap_angle(float(x)) for x in a])
    np.testing.assert_allclose(wrap_angle(a), cpp, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(wrap_angle(jnp.asarray(a), jnp)), cpp, rtol=0, atol=1e-12)
    assert np.all((cpp > -np.pi) & (cpp <= np.pi)) and np.all((wrap_angle(a) > -np.pi) & (wrap_angle(a) <= np.pi))


def test_kanayama_twins_numpy_jax_and_cpp():
    import jax.numpy as jnp

    control = gains = _core.ControlOptions(k_x=1.5, k_y=4.0, k_theta=3.3)
    pose = np.column_stack([RNG.uniform(0, 8, 200), RNG.uniform(0, 6, 200), RNG.uniform(-7, 7, 200)])
    ref = pose + RNG.normal(0, 0.3, pose.shape)
    u_ff = np.column_stack([RNG.uniform(-0.2, 0.6, 200), RNG.uniform(-1, 1, 200)])
    cpp = np.array([_core.kanayama_command(control, p, r, u) for p, r, u in zip(pose, ref, u_ff)])
    np.testing.assert_allclose(kanayama_command(gains, pose, ref, u_ff), cpp, rtol=0, atol=1e-12)
    one = np.array([np.asarray(kanayama_command(gains, jnp.asarray(p), jnp.asarray(r), jnp.asarray(u), jnp))
                    for p, r, u in zip(pose[:20], ref[:20], u_ff[:20])])
    np.testing.assert_allclose(one, cpp[:20], rtol=0, atol=1e-12)
    # with no error the controller returns the feed-forward exactly
    np.testing.assert_array_equal(kanayama_command(gains, pose, pose, u_ff), u_ff)


def test_control_effort_twins():
    controls = RNG.uniform(-1, 1, (50, 2))
    durations = RNG.uniform(0.05, 2.0, 50)
    for weights in (DEFAULT_CONTROL, _core.ControlOptions(effort_weight_v=2.5, effort_weight_omega=0.7)):
        cpp = np.asarray(_core.control_effort(weights, controls, durations))
        assert control_effort(controls, durations, weights) == pytest.approx(float(cpp.sum()), rel=1e-13)
        by_hand = (weights.effort_weight_v * controls[:, 0] ** 2 + weights.effort_weight_omega * controls[:, 1] ** 2)
        np.testing.assert_allclose(cpp, by_hand * durations, rtol=1e-14)


def test_every_reader_takes_the_gains_and_effort_weights_from_one_definition():
    """One struct, ControlOptions, holds the five fields; AO-RRT's and the refiners' options nest it, and every
    other reader defaults to it."""
    from riskplan.evaluation.montecarlo import monte_carlo
    from riskplan.planning import aorrt_options
    from riskplan.planning.ensemble import edge_ensembles
    from riskplan.refine import RefineOptions

    fields = ("k_x", "k_y", "k_theta", "effort_weight_v", "effort_weight_omega")
    truth = {f: getattr(_core.ControlOptions(), f) for f in fields}
    assert truth == {"k_x": 2.0, "k_y": 6.0, "k_theta": 4.9, "effort_weight_v": 1.0, "effort_weight_omega": 0.1}
    assert [r[0] for r in _core.ControlOptions.fields()] == list(fields)  # the binding is made from the X-macro
    for reader in (aorrt_options().control, RefineOptions().control, DEFAULT_CONTROL):
        assert reader == _core.ControlOptions() and reader.to_dict() == truth
    for options in (aorrt_options(), RefineOptions()):
        assert not any(hasattr(options, f) for f in fields), "the fields live in options.control only"
    assert inspect.signature(monte_carlo).parameters["control"].default is None  # None: DEFAULT_CONTROL
    assert inspect.signature(edge_ensembles).parameters["control"].default is DEFAULT_CONTROL
    # the nested table in JSON and from a dict, validated as its own
    assert aorrt_options(control={"k_x": 3.0}).control == _core.ControlOptions(k_x=3.0)
    assert aorrt_options(control={"k_x": 3.0}).to_dict()["control"]["k_x"] == 3.0
    with pytest.raises(ValueError, match="k_x: must be in"):
        _core.ControlOptions(k_x=-1.0)


def test_trajectory_metrics_are_the_cpp_ones_and_inf_without_obstacles():
    s = riskplan.load_scenario("paper")
    plan = riskplan.plan_aorrt(s, max_iterations=1500, time_limit=300.0, seed=4)
    m = plan.metrics
    cpp = _core.trajectory_metrics(s.field, plan.states, plan.controls, plan.durations, plan.dense, DEFAULT_CONTROL)
    assert m["joint_collision_risk"] == cpp.joint_collision_risk and m["control_cost"] == cpp.control_cost
    assert m["min_clearance"] == pytest.approx(float(np.min(s.sdf(plan.dense[:, 1:3]))), abs=0)
    assert m["control_cost"] == pytest.approx(control_effort(plan.controls, plan.durations, DEFAULT_CONTROL),
                                              rel=1e-13)
    empty = riskplan.scenario_from_dict({**s.to_dict(), "obstacles": []})
    none = _core.trajectory_metrics(empty.field, plan.states, plan.controls, plan.durations, plan.dense,
                                    DEFAULT_CONTROL)
    assert none.min_clearance == np.inf and none.joint_collision_risk == 0.0
    with pytest.raises(ValueError, match="controls must be"):
        _core.trajectory_metrics(s.field, plan.states, plan.controls[:-1], plan.durations, plan.dense,
                                 DEFAULT_CONTROL)


def test_monte_carlo_feeds_forward_the_slip_adjusted_reference_velocity():
    """The feed-forward is the plan's reference velocity divided by the learned steady-state gain: the command
    under which the learned model, at rest, moves at exactly that velocity."""
    from riskplan.dynamics import load_model
    from riskplan.evaluation.montecarlo import slip_adjusted_feedforward

    model = load_model()
    p, net = model.rover, model.core().residual
    dense = np.zeros((40, 6))
    dense[:, 0] = 0.05 * np.arange(40)
    dense[:, 4] = np.linspace(0.05, 0.5, 40)
    dense[:, 5] = np.linspace(-0.8, 0.8, 40)
    ff = slip_adjusted_feedforward(model, dense)
    for (v, w), (uv, uw) in zip(dense[:, 4:6], ff):
        ph = net.phi(np.array([v, w]))
        # steady state of the nominal + residual model: v = u + tau Phi(v)_ii u
        assert uv * (1 + p.tau_v * ph[0, 0]) == pytest.approx(v, rel=1e-12)
        assert uw * (1 + p.tau_omega * ph[1, 1]) == pytest.approx(w, rel=1e-12, abs=1e-15)
    assert not np.allclose(ff, dense[:, 4:6])  # the learned slip is there to compensate


def _bad_scenarios(paper: dict):
    import copy

    def variant(path, value):
        d = copy.deepcopy(paper)
        node = d
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
        return d

    c = paper["obstacles"][0]
    centre = c["circle"]["center"] if "circle" in c else [sum(v[i] for v in c["polygon"]) / len(c["polygon"])
                                                          for i in (0, 1)]
    return {
        "start outside": variant(["start"], [0.05, 3.0, 0.0, 0.0, 0.0]),
        "goal outside": variant(["goal"], [7.5, 9.0, 0.0, 0.0, 0.0]),
        "start in an obstacle": variant(["start"], [*centre, 0.0, 0.0, 0.0]),
        "goal in an obstacle": variant(["goal"], [*centre, 0.0, 0.0, 0.0]),
        "rover too big": variant(["robot", "radius"], 3.5),
        "workspace zero": variant(["workspace"], [0.0, 6.0]),
        "sigma zero": variant(["obstacles", 0, "sigma"], 0.0),
        "unknown key": {**paper, "extra": 1},
        "unknown kind": variant(["obstacles", 0, "kind"], "lava"),
        "kind not a string": variant(["obstacles", 1, "kind"], 3),
    }


@pytest.mark.parametrize("case", ["start outside", "goal outside", "start in an obstacle", "goal in an obstacle",
                                  "rover too big", "workspace zero", "sigma zero", "unknown key", "unknown kind",
                                  "kind not a string"])
def test_scenario_checks_cpp_and_python_name_the_same_key_and_problem(paper_dict, case):
    """The Python loader (riskplan.scenario.loader) and the on-board reader (io::parseScenario) are twins."""
    import json

    from riskplan.errors import RiskplanError

    doc = json.loads(json.dumps(_bad_scenarios(paper_dict)[case]))
    with pytest.raises(RiskplanError) as py_err:
        riskplan.scenario_from_dict(doc, source="s.json")
    with pytest.raises(ValueError) as cpp_err:
        _core.check_scenario_json(json.dumps(doc), "s.json")
    py_msg, cpp_msg = str(py_err.value), str(cpp_err.value)
    if case in ("start outside", "goal outside", "start in an obstacle", "goal in an obstacle", "rover too big",
                "workspace zero", "unknown kind", "kind not a string"):
        assert cpp_msg == py_msg
    else:  # the general readers word type problems their own way; both name the file and the key
        key = py_msg.split(": ")[1]
        assert cpp_msg.startswith(f"s.json: {key}"), (cpp_msg, py_msg)
    assert _core.check_scenario_json(json.dumps(paper_dict), "paper.json")[1] == len(paper_dict["obstacles"])


def _edge_cvar_by_jax(scenario, states, controls, substeps, alpha, control):
    """The closed-loop CVaR of each edge from the JAX twin (riskplan.planning.edge_jax) and numpy: the RiskSDF
    violation integral of every tracked rollout, then the mean of the worst alpha-fraction (a fractional atom
    at the boundary), written here without the C++ scorePath."""
    from riskplan.dynamics import load_conformal, load_model
    from riskplan.dynamics import model_jax as mj
    from riskplan.planning import edge_jax as ej

    model, W = load_model(), np.asarray(load_conformal().grid)
    edge = ej.JaxEdge(mj.JaxRover.from_model(model), control)
    out = []
    for x0, u, n in zip(states, controls, substeps):
        _, tracked = edge.track_ensemble(np.asarray(x0), np.asarray(u), W, int(n))
        tracked = np.asarray(tracked)
        f = scenario.risk_sdf(tracked[:, 1:, :2].reshape(-1, 2), alpha).reshape(len(W), int(n))
        v = np.sort(np.sum(np.maximum(0.0, -f), axis=1) * model.rover.dt)[::-1]
        tail = alpha * len(v)
        whole = int(np.floor(tail))
        out.append((v[:whole].sum() + (tail - whole) * (v[whole] if whole < len(v) else 0.0)) / tail)
    return np.array(out)


def test_one_cvar_scale_for_every_stage():
    """cvar_sum is the closed-loop CVaR of the tracked ensemble at one recorded alpha and the planner's gains,
    for a risk-neutral AO-RRT plan too, and for the refined stage of riskplan.plan: checked against the JAX twin
    of the tracked ensemble, not against the C++ scoring that made it."""
    s = riskplan.load_scenario("paper")
    neutral = riskplan.plan_aorrt(s, max_iterations=2000, time_limit=300.0, seed=1, risk_weight=0.0)
    ref = _edge_cvar_by_jax(s, neutral.states, neutral.controls, neutral.substeps, 0.01, DEFAULT_CONTROL)
    assert neutral.metrics["cvar_alpha"] == 0.01  # the planner's own alpha, though w_risk is 0
    assert neutral.metrics["cvar_sum"] == pytest.approx(ref.sum(), rel=1e-8) and ref.sum() > 0
    result = riskplan.plan(s, refiner="scp", aorrt={"risk_weight": 50.0, "alpha": 0.03, "max_iterations": 2000,
                                                    "time_limit": 300.0, "seed": 1}, refine={"progress": False})
    aware, refined = result.stages["aorrt"], result.stages["scp"]
    ref = _edge_cvar_by_jax(s, aware.states, aware.controls, aware.substeps, 0.03, DEFAULT_CONTROL)
    assert aware.metrics["cvar_sum"] == pytest.approx(ref.sum(), rel=1e-8, abs=1e-12)
    # SCP's own alpha is 0.1: the refined stage is reported at the planner's 0.03
    assert refined.metrics["cvar_alpha"] == aware.metrics["cvar_alpha"] == 0.03
    ref = _edge_cvar_by_jax(s, refined.states, refined.controls, refined.substeps, 0.03, DEFAULT_CONTROL)
    assert refined.metrics["cvar_sum"] == pytest.approx(ref.sum(), rel=1e-8, abs=1e-12)
    with pytest.raises(TypeError):
        refined.metrics["cvar_sum"] = 0.0  # a stage's result is built once and never edited
"""The seeded scenario generator (riskplan scenarios generate): reproducible, as dense as asked, no overlapping
footprints, start and goal clear, a route left open, and plannable."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest
import yaml

import riskplan
from riskplan.cli.main import main as cli
from riskplan.errors import RiskplanError
from riskplan.scenario.generate import GeneratorOptions, generate_scenario


def _scenario(seed, **kw):
    return riskplan.scenario_from_dict(generate_scenario(seed, GeneratorOptions(**kw)))


def _inside_counts(s, step=0.02):
    """How many nominal footprints contain each point of a fine grid (independent of the generator's probes)."""
    width, height = s.workspace
    X, Y = np.meshgrid(np.arange(step / 2, width, step), np.arange(step / 2, height, step))
    pts = np.stack([X.ravel(), Y.ravel()], axis=1)
    footprint_sdf = s.sdf(pts, per_obstacle=True) + s.robot_radius  # sdf_i of the point itself
    return (footprint_sdf < 0).sum(axis=1).reshape(X.shape), step


def test_same_seed_same_map_other_seed_other_map():
    assert generate_scenario(11) == generate_scenario(11)
    assert generate_scenario(11)["obstacles"] != generate_scenario(12)["obstacles"]


@pytest.mark.parametrize("density", [0.05, 0.12, 0.2])
def test_density_reached_and_footprints_disjoint(density):
    s = _scenario(3, density=density)
    counts, step = _inside_counts(s)
    assert counts.max() <= 1  # no point lies in two obstacles
    covered = (counts > 0).mean()
    largest = np.pi * 0.5 ** 2 / (s.workspace[0] * s.workspace[1])
    assert density - 0.01 <= covered <= density + largest + 0.01
    assert set(np.round(s.sigmas, 6)) <= {0.02, 0.05, 0.1}


def test_start_and_goal_clear_and_a_route_open():
    for seed in range(5):
        s = _scenario(seed, density=0.2)
        assert np.all(s.sdf(np.stack([s.start[:2], s.goal[:2]])) >= 0.4 - 1e-9)
        # an independent flood fill on a finer grid through cells the rover disc can occupy
        step = 0.05
        width, height = s.workspace
        X, Y = np.meshgrid(np.arange(step / 2, width, step), np.arange(step / 2, height, step))
        free = (s.sdf(np.stack([X.ravel(), Y.ravel()], axis=1)) >= 0).reshape(X.shape)
        cell = lambda p: (int(p[1] / step), int(p[0] / step))  # noqa: E731
        a, b = cell(s.start), cell(s.goal)
        seen, todo = {a}, deque([a])
        while todo:
            r, c = todo.popleft()
            for n in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
                if 0 <= n[0] < free.shape[0] and 0 <= n[1] < free.shape[1] and free[n] and n not in seen:
                    seen.add(n)
                    todo.append(n)
        assert b in seen, f"seed {seed}: no route"


def test_generated_maps_are_plannable():
    for seed in range(3):
        plan = riskplan.plan_aorrt(_scenario(seed), max_iterations=6000, time_limit=300.0, seed=1)
        assert plan.has_solution, f"seed {seed}"


def test_cli_writes_the_generated_map(tmp_path, capsys):
    out = tmp_path / "g.yaml"
    assert cli(["scenarios", "generate", "--seed", "4", "--out", str(out), "--density", "0.08",
                "--sigma-mix", "0.03:1", "0.2:1"]) == 0
    assert "wrote" in capsys.readouterr().out
    doc = yaml.safe_load(out.read_text())
    assert doc == generate_scenario(4, GeneratorOptions(density=0.08, sigma_mix=((0.03, 1.0), (0.2, 1.0))))
    assert out.read_text().startswith("# riskplan scenarios generate --seed 4")
    assert riskplan.load_scenario(out).name == "generated-4"
    assert cli(["scenarios"]) == 0 and "paper" in capsys.readouterr().out  # listing still works


@pytest.mark.parametrize("kw,match", [({"density": 0.7}, "density"), ({"sigma_mix": ((0.0, 1.0),)}, "sigma_mix"),
                                      ({"size": (0.5, 0.1)}, "size"), ({"workspace": (0.0, 3.0)}, "workspace")])
def test_bad_generator_options_are_refused(kw, match):
    with pytest.raises(RiskplanError, match=match):
        GeneratorOptions(**kw)


def test_bad_cli_values_are_one_line(tmp_path, capsys):
    assert cli(["scenarios", "generate", "--seed", "-2", "--out", str(tmp_path / "g.yaml")]) == 2
    assert capsys.readouterr().err == "error: scenario generator: seed must be an integer >= 0, got -2\n"
    assert cli(["scenarios", "generate", "--seed", "1", "--out", str(tmp_path / "g.yaml"), "--sigma-mix", "x"]) == 2
    assert "SIGMA:WEIGHT" in capsys.readouterr().err

"""Every bad input a user can hand riskplan gives one clear line and exit 2,
never a traceback or a crash: the CLI, the on-board tool and the readers
behind them. Each row is a file a user could really have (the rows of the
robustness issue, and their neighbours). Also the atomic writes, the
experiment's checkpoints and the refiner's acceptance rules."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import riskplan
from riskplan import _core
from riskplan.dynamics import default_conformal_path, default_model_path, load_conformal, load_model
from riskplan.errors import RiskplanError
from riskplan.files import read_json, write_files_atomic, write_json_atomic

ONBOARD = Path(_core.__file__).parent / "bin" / "riskplan_plan"


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "riskplan.cli.main", *map(str, args)], capture_output=True,
                          text=True)


def _one_line_error(proc, *needles):
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr
    lines = [l for l in proc.stderr.splitlines() if l.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    for n in needles:
        assert n in lines[0], (n, lines[0])


def _model_doc():
    return json.loads(default_model_path().read_text())


def _conformal_doc():
    return json.loads(default_conformal_path().read_text())


# ---- scenario files ---------------------------------------------------------------------------------------

def test_scenario_with_a_400_digit_integer(tmp_path, paper_dict):
    paper_dict["robot"]["radius"] = 10 ** 400
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(paper_dict))
    _one_line_error(_cli("check", f), str(f), "robot.radius", "out of range")


def test_scenario_that_is_binary_or_a_folder(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_bytes(b"\xff\xfe\x00binary")
    _one_line_error(_cli("check", f), str(f), "UTF-8")
    _one_line_error(_cli("check", tmp_path), str(tmp_path), "folder")


def test_obstacle_free_scenario_plans_and_writes_null_clearance(tmp_path, paper_dict):
    paper_dict["obstacles"] = []
    f = tmp_path / "free.yaml"
    f.write_text(yaml.safe_dump(paper_dict))
    proc = _cli("plan", f, "--refiner", "none", "--max-iterations", "1500", "--out", tmp_path / "o")
    assert proc.returncode == 0, proc.stderr
    doc = read_json(tmp_path / "o" / "trajectory.json")
    assert doc["metrics"]["min_clearance"] is None  # no obstacle: no finite clearance, JSON null
    assert "Infinity" not in (tmp_path / "o" / "trajectory.json").read_text()


# ---- model files ------------------------------------------------------------------------------------------

def _bad_models():
    nan_weight = _model_doc()
    nan_weight["layers"][0]["W"][0][0] = "NaN-MARKER"
    no_mean = _model_doc()
    del no_mean["input_normalization"]["mean"]
    bad_hidden = _model_doc()
    bad_hidden["architecture"]["hidden"] = ["a", 16]
    huge_scale = _model_doc()
    huge_scale["output_scale"] = "HUGE-MARKER"
    not_object = _model_doc()
    not_object["layers"][1] = 7
    return [("nan weight", nan_weight, "NaN"), ("missing mean", no_mean, "input_normalization.mean"),
            ("hidden a", bad_hidden, "hidden"), ("output_scale 1e999", huge_scale, "out of range"),
            ("layer not an object", not_object, "layers[1]")]


def _write_model(path: Path, doc) -> Path:
    text = json.dumps(doc).replace('"NaN-MARKER"', "NaN").replace('"HUGE-MARKER"', "1e999")
    path.write_text(text)
    return path


@pytest.mark.parametrize("name, doc, needle", _bad_models(), ids=[m[0] for m in _bad_models()])
def test_bad_model_files_give_one_line(tmp_path, name, doc, needle):
    f = _write_model(tmp_path / "m.json", doc)
    _one_line_error(_cli("model", "show", "--model", f), str(f), needle)
    with pytest.raises(RiskplanError, match=str(f)):
        load_model(f)


@pytest.mark.parametrize("name, doc, needle", _bad_models(), ids=[m[0] for m in _bad_models()])
def test_bad_model_files_in_the_onboard_tool(tmp_path, name, doc, needle):
    f = _write_model(tmp_path / "m.json", doc)
    scen = tmp_path / "s.json"
    assert _cli("check", "paper", "--write-json", scen).returncode == 0
    proc = subprocess.run([str(ONBOARD), "--scenario", scen, "--model", f, "--conformal", default_conformal_path(),
                           "--out", tmp_path / "t.json"], capture_output=True, text=True)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("error: ") and str(f) in proc.stderr and needle in proc.stderr, proc.stderr
    assert proc.stderr.count("\n") == 1  # one line
    assert not (tmp_path / "t.json").exists()


def test_the_c_core_names_the_problem_of_a_model_document():
    doc = _model_doc()
    doc["architecture"]["hidden"] = ["a", 16]
    with pytest.raises(ValueError, match="hidden"):
        _core.parse_model_json(json.dumps(doc))
    with pytest.raises(ValueError, match="not valid JSON"):
        _core.parse_model_json("{")


# ---- conformal files --------------------------------------------------------------------------------------

def _bad_conformals():
    rows = []
    d = _conformal_doc(); d["linear"][0] = "NaN-MARKER"; rows.append(("nan linear", d, "NaN"))
    d = _conformal_doc(); d["confidence"] = 5; rows.append(("confidence 5", d, "confidence"))
    d = _conformal_doc(); d["grid"] = [[50, 50]]; rows.append(("grid outside", d, "grid"))
    d = _conformal_doc(); d["grid"][3] = [0.0]; rows.append(("ragged grid", d, "grid[3]"))
    d = _conformal_doc(); d["linear"] = [1.0, -1.0]; rows.append(("unordered bounds", d, "linear"))
    d = _conformal_doc(); del d["format"]; rows.append(("no format", d, "format"))
    d = _conformal_doc(); d["resolution"] = [3, 10 ** 6]; rows.append(("huge resolution", d, "resolution"))
    return rows


@pytest.mark.parametrize("name, doc, needle", _bad_conformals(), ids=[c[0] for c in _bad_conformals()])
def test_bad_conformal_files_give_one_line(tmp_path, name, doc, needle):
    f = _write_model(tmp_path / "c.json", doc)
    _one_line_error(_cli("model", "show", "--conformal", f), str(f), needle)
    scen = tmp_path / "s.json"
    assert _cli("check", "paper", "--write-json", scen).returncode == 0
    proc = subprocess.run([str(ONBOARD), "--scenario", scen, "--model", default_model_path(), "--conformal", f,
                           "--out", tmp_path / "t.json"], capture_output=True, text=True)
    if name != "nan linear":  # NaN is not JSON: the C++ reader stops at the syntax
        assert proc.returncode == 2 and needle in proc.stderr, proc.stderr
    else:
        assert proc.returncode == 2 and "not valid JSON" in proc.stderr


def test_conformal_path_that_is_a_folder(tmp_path):
    _one_line_error(_cli("model", "show", "--conformal", tmp_path), str(tmp_path), "folder")


def test_the_bundled_conformal_set_passes_the_shared_validator():
    c = load_conformal()
    assert c.grid.shape == (9, 2) and c.resolution == (3, 3) and 0 < c.confidence < 1


# ---- logs -------------------------------------------------------------------------------------------------

def test_binary_log(tmp_path):
    f = tmp_path / "log.csv"
    f.write_bytes(bytes(range(256)) * 4)
    _one_line_error(_cli("model", "train", f, "--out", tmp_path / "m.json"), str(f), "UTF-8")


# ---- the on-board tool's options --------------------------------------------------------------------------

@pytest.mark.parametrize("options, needle", [({"max_substeps": 2 ** 31 - 1}, "max_substeps"),
                                             ({"seed": -1}, "seed"), ({"max_nodes": 1e20}, "max_nodes"),
                                             ({"extension_candidates": 10 ** 9}, "extension_candidates"),
                                             ({"time_limit": 1e300}, "time_limit")])
def test_onboard_options_out_of_range(tmp_path, options, needle):
    scen = tmp_path / "s.json"
    assert _cli("check", "paper", "--write-json", scen).returncode == 0
    o = tmp_path / "o.json"
    o.write_text(json.dumps(options))
    proc = subprocess.run([str(ONBOARD), "--scenario", scen, "--model", default_model_path(), "--conformal",
                           default_conformal_path(), "--options", o, "--out", tmp_path / "t.json"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stderr.startswith("error: ") and needle in proc.stderr, proc.stderr


def test_onboard_tool_reports_an_unwritable_output(tmp_path):
    scen = tmp_path / "s.json"
    assert _cli("check", "paper", "--write-json", scen).returncode == 0
    o = tmp_path / "o.json"
    o.write_text(json.dumps({"max_iterations": 200}))
    proc = subprocess.run([str(ONBOARD), "--scenario", scen, "--model", default_model_path(), "--conformal",
                           default_conformal_path(), "--options", o, "--out", tmp_path / "missing" / "t.json"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "cannot write" in proc.stderr, proc.stderr


def test_cli_internal_errors_are_one_line_unless_debug(tmp_path, monkeypatch):
    from riskplan.cli import main as cli_main

    def boom(args):
        raise KeyError("a bug")

    parser = cli_main.build_parser()
    args = parser.parse_args(["check", "paper"])
    monkeypatch.setattr(cli_main, "build_parser", lambda: _Fixed(parser, boom))
    assert cli_main.main(["check", "paper"]) == 1
    with pytest.raises(KeyError):
        cli_main.main(["--debug", "check", "paper"])
    del args


class _Fixed:
    """A parser whose command runs ``fn``."""

    def __init__(self, parser, fn):
        self.parser, self.fn = parser, fn

    def parse_args(self, argv):
        args = self.parser.parse_args(argv)
        args.run = self.fn
        return args


# ---- writes -----------------------------------------------------------------------------------------------

def test_atomic_write_keeps_the_old_file_when_the_new_one_cannot_be_written(tmp_path):
    target = tmp_path / "t.json"
    write_json_atomic(target, {"a": 1})
    with pytest.raises(RiskplanError, match="cannot write"):
        write_files_atomic({target: json.dumps({"a": 2}), tmp_path / "no" / "folder.json": "{}"})
    assert read_json(target) == {"a": 1}  # the pair is all or nothing
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.json"]  # no temporary left behind


def test_json_writes_null_for_non_finite_and_reads_refuse_nan(tmp_path):
    f = write_json_atomic(tmp_path / "x.json", {"inf": float("inf"), "arr": np.array([1.0, np.nan])})
    assert read_json(f) == {"inf": None, "arr": [1.0, None]}
    f.write_text('{"x": NaN}')
    with pytest.raises(RiskplanError, match="NaN"):
        read_json(f)


# ---- refiner acceptance -----------------------------------------------------------------------------------

class _Refined:
    """What accept_refined reads of a refiner's result."""

    def __init__(self, scenario, status="converged", end=None, through=None, deviation=0.0):
        goal = np.asarray(scenario.goal, dtype=float)
        start = np.asarray(scenario.start, dtype=float)
        end = goal if end is None else np.asarray(end, dtype=float)
        mid = (start + end) / 2 if through is None else np.asarray(through, dtype=float)
        self.status = status
        self.states = np.stack([start, mid, end])
        t = np.linspace(0, 1, 50)[:, None]
        path = np.concatenate([start[:2] + t * (mid[:2] - start[:2]), mid[:2] + t * (end[:2] - mid[:2])])
        self.dense = np.column_stack([np.arange(len(path)), path, np.zeros((len(path), 3))])
        self.metrics = {"resim_deviation": deviation}


@pytest.fixture
def open_field(paper_dict):
    paper_dict["obstacles"] = paper_dict["obstacles"][:1]
    return riskplan.scenario_from_dict(paper_dict)


def test_accept_refined_keeps_a_solution(open_field):
    from riskplan.refine.stage import accept_refined, refine_options
    through = [open_field.start[0], 0.5, 0, 0, 0]  # along the bottom, clear of the one obstacle
    ok = _Refined(open_field, through=through)
    assert open_field.is_valid(ok.dense[:, 1:3]).all()
    assert accept_refined(open_field, "scp", ok, refine_options()) == ""


@pytest.mark.parametrize("fault, needle", [("status", "not a solution"), ("goal", "goal region"),
                                           ("deviation", "drifts"), ("collision", "touches an obstacle")])
def test_accept_refined_refuses_each_failure(open_field, fault, needle):
    from riskplan.refine.stage import accept_refined, refine_options
    through = [open_field.start[0], 0.5, 0, 0, 0]
    kw = {"through": through}
    if fault == "status":
        kw["status"] = "trust_region_collapsed"
    elif fault == "goal":
        kw["end"] = np.asarray(open_field.goal) - [1.0, 0, 0, 0, 0]
    elif fault == "deviation":
        kw["deviation"] = 0.5
    else:
        o = open_field.obstacles[0]
        kw["through"] = [*np.asarray(o.center if hasattr(o, "center") else np.mean(o.vertices, axis=0)), 0, 0, 0]
    assert needle in accept_refined(open_field, "scp", _Refined(open_field, **kw), refine_options())


@pytest.mark.parametrize("flag, value, needle", [("--seed", "-1", "seed: must be >= 0"),
                                                 ("--max-iterations", str(10 ** 20), "max_iterations"),
                                                 ("--max-iterations", "-5", "max_iterations")])
def test_cli_plan_integer_options_out_of_range(tmp_path, flag, value, needle):
    _one_line_error(_cli("plan", "paper", "--refiner", "none", flag, value, "--out", tmp_path), needle)

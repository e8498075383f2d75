"""Training, the model file, the conformal set M and log checks."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from riskplan import RiskplanError, _core
from riskplan.dynamics import load_conformal, load_model
from riskplan.dynamics.conformal import calibrate, conformal_quantile, make_grid, min_calibration_size
from riskplan.dynamics.logs import COLUMNS, LogError, read_log, write_log
from riskplan.dynamics.model_file import parse_model
from riskplan.dynamics.workflow import calibrate_from_csv
from riskplan.dynamics.simulator import simulate_logs
from riskplan.dynamics.targets import residual_targets
from riskplan.dynamics.training import model_errors


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "riskplan.cli.main", *map(str, args)], capture_output=True, text=True)


# -- the model file --------------------------------------------------------------------------
def test_bundled_model_has_everything_the_format_promises():
    doc = json.loads(load_model().source and open(load_model().source).read())
    assert doc["format"] == "riskplan.residual/1"
    for key in ("architecture", "input_normalization", "layers", "lipschitz_bound", "rover", "metadata"):
        assert key in doc
    assert doc["metadata"]["build"]["command"] == "riskplan model build-default"


def test_lipschitz_bound_is_certified_and_agrees_across_languages():
    m = load_model()
    core = m.core()
    assert core.residual.lipschitz_bound() == pytest.approx(m.lipschitz_bound, rel=1e-9)
    rng = np.random.default_rng(3)
    a, b = rng.uniform([-0.3, -1.2], [0.6, 1.2], (2, 3000, 2))
    ratios = [np.linalg.norm(core.residual.phi(x) - core.residual.phi(y)) / np.linalg.norm(x - y) for x, y in zip(a, b)]
    assert 0 < max(ratios) <= m.lipschitz_bound


def test_spectral_normalisation_caps_every_layer():
    m = load_model()
    cap = m.metadata["options"]["layer_lipschitz"]
    for W, _ in m.weights:
        assert np.linalg.norm(W, ord=2) <= cap * (1 + 1e-9)


def test_model_refused_for_wrong_version_and_shape():
    doc = load_model().to_document()
    bad = dict(doc, format="riskplan.residual/9")
    with pytest.raises(RiskplanError, match="unsupported format"):
        parse_model(bad, "m.json")
    bad = json.loads(json.dumps(doc))
    bad["layers"][0]["W"] = [row[:1] for row in bad["layers"][0]["W"]]
    with pytest.raises(RiskplanError, match=r"m.json: .*expected 2 columns, got 1"):
        parse_model(bad, "m.json")
    bad = json.loads(json.dumps(doc))
    bad["layers"] = bad["layers"][:-1]
    with pytest.raises(RiskplanError, match="4 outputs"):
        parse_model(bad, "m.json")


def test_residual_improves_on_nominal_on_fresh_logs():
    """On logs the bundled model never saw (another seed of the ground-truth plant), recomputed here rather than
    read from the numbers stored in the model file: the learned residual takes the RMSE of the nominal model's
    acceleration error below 0.6 of itself on both axes (measured 0.44 and 0.37)."""
    model = load_model()
    data = residual_targets(simulate_logs(60.0, seed=12345), model.rover)
    nominal = np.sqrt(np.mean(data.d ** 2, axis=0))            # the nominal model's error: the whole residual
    learned = np.sqrt(np.mean(model_errors(model, data) ** 2, axis=0))
    assert np.all(learned < 0.6 * nominal), (learned, nominal)


# -- conformal ------------------------------------------------------------------------------
def _independent_quantile(scores, confidence):
    """Smallest score q with #{s <= q} >= (n + 1) * confidence (Vovk's rule, by enumeration)."""
    for q in sorted(scores):
        if sum(s <= q for s in scores) >= (len(scores) + 1) * confidence - 1e-12:
            return q
    return math.inf


@pytest.mark.parametrize("n", [19, 20, 39, 40, 57, 100, 1001])
@pytest.mark.parametrize("confidence", [0.9, 0.95])
def test_quantile_rule_matches_independent_computation(n, confidence):
    scores = np.random.default_rng(n).exponential(size=n)
    if n < min_calibration_size(confidence):
        with pytest.raises(RiskplanError, match="too few calibration samples"):
            conformal_quantile(scores, confidence)
    else:
        assert conformal_quantile(scores, confidence) == _independent_quantile(list(scores), confidence)


def test_too_few_samples_at_95_percent():
    assert min_calibration_size(0.95) == 19
    with pytest.raises(RiskplanError, match="at least 19"):
        conformal_quantile(np.ones(18), 0.95)


def test_grid_spans_the_box():
    g = make_grid((-1.0, 2.0), (-0.5, 0.5), (3, 3))
    assert g.shape == (9, 2)
    assert set(g[:, 0]) == {-1.0, 0.5, 2.0} and set(g[:, 1]) == {-0.5, 0.0, 0.5}
    assert make_grid((-1.0, 1.0), (-1.0, 1.0), (5, 4)).shape == (20, 2)


def test_bundled_conformal_set():
    c = load_conformal()
    assert c.confidence == 0.95 and len(c.grid) == 9
    assert c.linear[0] < 0 < c.linear[1] and c.angular[0] < 0 < c.angular[1]
    assert c.coverage["linear"] >= 0.93 and c.coverage["angular"] >= 0.93


def test_coverage_on_fresh_data_with_another_seed():
    """Per-axis coverage >= 95% minus a binomial tolerance on newly simulated logs."""
    m, c = load_model(), load_conformal()
    fresh = residual_targets(simulate_logs(240.0, seed=12345), m.rover)
    e = model_errors(m, fresh)
    inside = np.abs(e - np.asarray(c.center)) <= np.array([c.linear[1] - c.center[0], c.angular[1] - c.center[1]])
    # samples 10 ms apart are correlated (~0.2 s): count effective samples per 20 rows
    n_eff = len(e) / 20
    tol = 3 * math.sqrt(0.95 * 0.05 / n_eff)
    for axis in range(2):
        assert inside[:, axis].mean() >= 0.95 - tol, (axis, inside[:, axis].mean(), tol)


# -- logs -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def small_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("logs") / "logs.csv"
    write_log(path, simulate_logs(40.0, seed=3))
    return path


def _rewrite(src, dst, edit):
    lines = src.read_text().splitlines()
    dst.write_text("\n".join(edit(lines)) + "\n")
    return dst


def test_log_missing_column(small_log, tmp_path):
    def drop(lines):
        return [",".join(x.split(",")[:-1]) for x in lines]
    f = _rewrite(small_log, tmp_path / "a.csv", drop)
    with pytest.raises(LogError, match="missing column.*omega_cmd"):
        read_log(f)


def test_log_nan(small_log, tmp_path):
    def nan(lines):
        parts = lines[100].split(",")
        parts[4] = "nan"
        return lines[:100] + [",".join(parts)] + lines[101:]
    with pytest.raises(LogError, match="column v_x: 1 non-finite value"):
        read_log(_rewrite(small_log, tmp_path / "b.csv", nan))


def test_log_time_not_monotonic(small_log, tmp_path):
    def swap(lines):
        return lines[:50] + [lines[51], lines[50]] + lines[52:]
    with pytest.raises(LogError, match="time is not strictly increasing"):
        read_log(_rewrite(small_log, tmp_path / "c.csv", swap))


def test_log_too_few_rows_for_confidence(small_log, tmp_path):
    m = load_model()
    f = _rewrite(small_log, tmp_path / "d.csv", lambda lines: lines[:33])  # 32 rows -> 18 usable
    with pytest.raises(LogError, match="too few rows for confidence 0.95: .* 18 samples, at least 19"):
        calibrate_from_csv(f, m, confidence=0.95)
    f = _rewrite(small_log, tmp_path / "d2.csv", lambda lines: lines[:80])
    with pytest.raises(LogError, match="too few rows for confidence 0.99: .* at least 99"):
        calibrate_from_csv(f, m, confidence=0.99)


def test_bad_logs_via_cli_have_no_traceback(small_log, tmp_path):
    f = _rewrite(small_log, tmp_path / "e.csv", lambda lines: [lines[0].replace("theta", "heading")] + lines[1:])
    proc = _cli("model", "calibrate", f, "--model", load_model().source, "--out", tmp_path / "c.json")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "missing column(s) theta" in proc.stderr


# -- the pipeline ---------------------------------------------------------------------------
def test_default_build_command_reproduces_end_to_end(tmp_path):
    """The documented command (riskplan model build-default), at reduced size, twice: same model."""
    for sub in ("a", "b"):
        proc = _cli("model", "build-default", "--out-dir", tmp_path / sub, "--duration", "40", "--seed", "5",
                    "--max-steps", "100")
        assert proc.returncode == 0, proc.stderr
        assert "nominal + residual" in proc.stdout and "grid M: 9 points" in proc.stdout
    model_path, conf_path = tmp_path / "a" / "default_model.json", tmp_path / "a" / "default_conformal.json"
    m, c = load_model(model_path), load_conformal(conf_path)
    assert _core.load_model_file(str(model_path)).stored_lipschitz_bound == m.lipschitz_bound
    assert len(c.grid) == 9 and c.n_calibration >= 19 and c.coverage["n_test"] > 0
    assert m.metadata["build"]["command"] == "riskplan model build-default"
    again = json.loads((tmp_path / "b" / "default_model.json").read_text())
    assert again["layers"] == json.loads(model_path.read_text())["layers"]


def test_cli_simulate_train_calibrate(tmp_path):
    logs, model, conf = tmp_path / "logs.csv", tmp_path / "m.json", tmp_path / "c.json"
    assert _cli("data", "simulate", "--out", logs, "--duration", "50", "--seed", "4").returncode == 0
    assert read_log(logs)["t"].shape == (5000,)
    header = logs.read_text().splitlines()[0].split(",")
    assert tuple(header) == COLUMNS
    proc = _cli("model", "train", logs, "--out", model, "--max-steps", "100", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert "nominal + residual" in proc.stdout
    proc = _cli("model", "calibrate", logs, "--model", model, "--out", conf, "--resolution", "4", "3")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(conf.read_text())
    for key in ("confidence", "linear", "angular", "grid", "n_calibration", "coverage"):
        assert key in doc
    assert len(doc["grid"]) == 12
    # calibration on the training log used only its hold-out rows
    held = json.loads(model.read_text())["metadata"]["training"]["holdout_rows"]
    assert doc["n_calibration"] < held


def test_calibration_is_disjoint_from_training(small_log, monkeypatch):
    m = load_model()  # trained on another log: the whole log is calibration material
    c = calibrate_from_csv(small_log, m)
    assert c.n_calibration > 0.5 * 4000 * 0.6
    # the log the model was trained on (its SHA-256 in the split): only the hold-out blocks are calibrated on,
    # none of the rows training or validation saw
    from dataclasses import replace

    from riskplan.dynamics import workflow
    from riskplan.dynamics.targets import split_blocks
    from riskplan.dynamics.training import file_sha256

    split = {"log_sha256": file_sha256(small_log), "block_s": 2.0, "fractions": [0.6, 0.15, 0.25], "seed": 0}
    trained_here = replace(m, metadata={**m.metadata, "split": split})
    seen = {}
    real = workflow.calibrate
    monkeypatch.setattr(workflow, "calibrate", lambda *a, **k: seen.update(k) or real(*a, **k))
    own = calibrate_from_csv(small_log, trained_here)
    t = residual_targets(read_log(small_log), m.rover).t
    train, validation, holdout = split_blocks(t, 2.0, split["fractions"], 0)
    calibrated = set(np.round(seen["t_cal"], 9))
    assert calibrated and calibrated <= set(np.round(t[holdout], 9))
    assert not calibrated & set(np.round(t[np.concatenate([train, validation])], 9))
    assert own.n_calibration == len(calibrated) < c.n_calibration
    e = np.zeros((50, 2))
    assert calibrate(e, None).linear == (0.0, 0.0)

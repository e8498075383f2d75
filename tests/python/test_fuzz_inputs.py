"""Property-based search for bad inputs (Hypothesis): every reader, given a
mutated valid document or random bytes, either returns a valid object or
raises riskplan's own error (a ValueError naming the source); no other
exception, no crash. The C++ boundaries, through the bindings, take random
shapes and values and answer with ValueError or a result. Bounded (a few
dozen examples each, no deadline) so CI stays fast; the derandomised
profile makes a failure reproducible."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")  # the test extra installs it
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import riskplan  # noqa: E402
from riskplan import _core  # noqa: E402
from riskplan.dynamics import default_conformal_path, default_model_path  # noqa: E402
from riskplan.dynamics.conformal import parse_conformal  # noqa: E402
from riskplan.dynamics.logs import LogError, read_log  # noqa: E402
from riskplan.dynamics.model_file import parse_model  # noqa: E402
from riskplan.errors import RiskplanError  # noqa: E402
from riskplan.perception.cloud_io import read_cloud  # noqa: E402
from riskplan.planning import build_problem  # noqa: E402

FUZZ = settings(max_examples=40, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

# values a hand-edited or corrupted file can hold where a number, a list or a mapping belongs
LEAVES = st.one_of(st.none(), st.booleans(), st.integers(min_value=-(10 ** 30), max_value=10 ** 30),
                   st.just(10 ** 400), st.just(-(2 ** 64)),
                   st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=5),
                   st.lists(st.floats(allow_nan=False, width=32), max_size=3), st.just({}), st.just([]))


def _paths(doc, prefix=()):
    """Every path to a value in a nested dict/list document."""
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc[:4]):
            yield from _paths(v, prefix + (i,))


def _mutated(base):
    """A strategy of copies of ``base`` with one value replaced, or one key deleted."""
    paths = [p for p in _paths(base) if p]

    @st.composite
    def build(draw):
        doc = copy.deepcopy(base)
        path = draw(st.sampled_from(paths))
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        if draw(st.booleans()) and isinstance(parent, dict):
            del parent[path[-1]]
        else:
            parent[path[-1]] = draw(LEAVES)
        return doc

    return build()


def _json_safe(doc) -> bool:
    try:
        json.dumps(doc, allow_nan=False)
        return True
    except ValueError:
        return False


SCENARIO = riskplan.load_scenario("paper").to_dict()
MODEL = json.loads(default_model_path().read_text())
CONFORMAL = json.loads(default_conformal_path().read_text())


@FUZZ
@given(_mutated(SCENARIO))
def test_scenario_reader(doc):
    try:
        s = riskplan.scenario_from_dict(doc, source="fuzz.yaml")
    except RiskplanError as e:
        assert str(e).startswith("fuzz.yaml")
        return
    assert s.workspace.shape == (2,) and np.all(np.isfinite(s.start))


def _parsed_json_document(parse, doc):
    """``parse(doc, "fuzz.json")``, or None when it refuses with an error naming the source. A document
    with NaN / inf is skipped: it cannot be in a JSON file, the strict reader refuses it first."""
    if not _json_safe(doc):
        return None
    try:
        return parse(doc, "fuzz.json")
    except RiskplanError as e:
        assert "fuzz.json" in str(e)
        return None


@FUZZ
@given(_mutated(MODEL))
def test_model_reader(doc):
    m = _parsed_json_document(parse_model, doc)
    if m is not None:
        assert math.isfinite(m.output_scale) and all(np.all(np.isfinite(W)) for W, _ in m.weights)


@FUZZ
@given(_mutated(CONFORMAL))
def test_conformal_reader(doc):
    c = _parsed_json_document(parse_conformal, doc)
    if c is not None:
        assert 0 < c.confidence < 1 and c.grid.shape == (c.resolution[0] * c.resolution[1], 2)
        assert np.all(c.grid[:, 0] >= c.linear[0] - 1e-9) and np.all(c.grid[:, 0] <= c.linear[1] + 1e-9)


@FUZZ
@given(st.one_of(st.binary(max_size=300),
                 st.lists(st.lists(st.one_of(st.floats(width=32), st.just("x")), min_size=0, max_size=9),
                          max_size=6).map(lambda rows: ("t,x,y,theta,v_x,omega,v_cmd,omega_cmd\n" + "\n".join(
                              ",".join(str(v) for v in r) for r in rows)).encode())))
def test_log_reader(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("log") / "log.csv"
    path.write_bytes(data)
    try:
        cols = read_log(path)
    except LogError as e:
        assert str(path) in str(e)
        return
    assert all(np.all(np.isfinite(v)) for v in cols.values())


PCD_HEADER = b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 8\nHEIGHT 1\nPOINTS 8\n"


@FUZZ
@given(st.binary(max_size=400), st.sampled_from([".ply", ".npy", ".xyz", ".csv", ".pcd", "header.pcd"]))
def test_cloud_reader(tmp_path_factory, data, suffix):
    path = tmp_path_factory.mktemp("cloud") / f"cloud{suffix.replace('header', '')}"
    path.write_bytes(PCD_HEADER + b"DATA binary\n" + data if suffix == "header.pcd" else data)
    try:
        pts, _ = read_cloud(path)
    except RiskplanError as e:
        assert str(path) in str(e)
        return
    assert pts.ndim == 2 and pts.shape[1] == 3 and np.all(np.isfinite(pts))


@FUZZ
@given(st.binary(max_size=400), st.sampled_from([".bag", ".mcap", ".db3"]))
def test_bag_reader(tmp_path_factory, data, suffix):
    from riskplan.ros.bag_clouds import read_bag_cloud

    path = tmp_path_factory.mktemp("bag") / f"drive{suffix}"
    path.write_bytes(data)
    with pytest.raises(RiskplanError) as e:
        read_bag_cloud(path)
    assert str(path) in str(e.value) and "\n" not in str(e.value)


_PROBLEM = build_problem(riskplan.load_scenario("paper"))
_SHAPE = st.tuples(st.integers(0, 6), st.integers(0, 7))
_VALUE = st.floats(allow_nan=True, allow_infinity=True, width=64)


@FUZZ
@given(_SHAPE, st.lists(_VALUE, min_size=2, max_size=2), st.integers(-3, 40))
def test_edge_evaluator_boundary(shape, u, n):
    """Any shape and value in, one of two outcomes: a ValueError/TypeError, or finite numbers out (a NaN or an
    infinite control is refused at the boundary, never passed on silently)."""
    ev = _core.EdgeEvaluator(_PROBLEM)
    reference = np.zeros(shape)
    try:
        out = ev.track(reference, np.array(u))
        assert np.all(np.isfinite(out.violation)) and np.isfinite(out.cvar)
    except (ValueError, TypeError):
        pass
    try:
        ok, ref = ev.reference(np.zeros(5), np.array(u), n)
        assert np.all(np.isfinite(ref))
    except (ValueError, TypeError):
        pass
    if not np.all(np.isfinite(u)):
        with pytest.raises(ValueError, match="expected finite values"):
            ev.reference(np.zeros(5), np.array(u), 3)


@FUZZ
@given(st.integers(-5, 5), st.integers(0, 7), st.lists(_VALUE, min_size=0, max_size=8))
def test_rover_model_boundary(n, m, values):
    rover = riskplan.dynamics.load_model().rover_model()
    try:
        rover.rollout(np.zeros(5), np.array([0.1, 0.0]), n, np.zeros(2))
    except (ValueError, TypeError):
        pass
    controls = np.resize(np.array(values or [0.0]), (m, 2))
    try:
        out = rover.rollout_controls(np.zeros(5), controls, np.zeros((1, 2)))
        assert np.all(np.isfinite(out)), "a rollout returned non-finite states without saying so"
    except (ValueError, TypeError):
        pass
    if not np.all(np.isfinite(controls)):
        with pytest.raises(ValueError, match="controls: expected finite values"):
            rover.rollout_controls(np.zeros(5), controls, np.zeros((1, 2)))


@FUZZ
@given(st.lists(st.tuples(_VALUE, _VALUE), min_size=0, max_size=6), st.floats(0.001, 0.999))
def test_risk_fields_boundary(points, alpha):
    field = riskplan.load_scenario("paper").field
    pts = np.array(points, dtype=float).reshape(-1, 2)
    for fn in (field.risk_map, field.min_clearance):
        try:
            out = np.asarray(fn(pts))
            assert out.shape == (len(pts),)
        except (ValueError, TypeError):
            pass

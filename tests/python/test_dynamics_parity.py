"""C++ and JAX hold the same rover model to 1e-9: derivative, RK4 step,
residual Phi, and multi-step rollouts over a disturbance ensemble, with the
model loaded from the same file. And the one definition of the rover
parameters reaches both."""

from __future__ import annotations

import numpy as np
import pytest

from riskplan import _core
from riskplan.dynamics import load_model
from riskplan.dynamics import model_jax as mj


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def cpp(model):
    return _core.RoverModel(_core.load_model_file(str(model.source)))


@pytest.fixture(scope="module")
def jrover(model):
    return mj.JaxRover.from_model(model)


def _random(rng, n):
    x = np.column_stack([rng.uniform(0, 8, n), rng.uniform(0, 6, n), rng.uniform(-np.pi, np.pi, n),
                         rng.uniform(-0.3, 0.6, n), rng.uniform(-1.2, 1.2, n)])
    u = np.column_stack([rng.uniform(-0.2, 0.5, n), rng.uniform(-1, 1, n)])
    w = np.column_stack([rng.uniform(-0.2, 0.2, n), rng.uniform(-0.6, 0.6, n)])
    return x, u, w


def test_phi_parity(model, cpp, jrover):
    net = _core.load_model_file(str(model.source)).residual
    rng = np.random.default_rng(0)
    for v in rng.uniform([-0.3, -1.2], [0.6, 1.2], (200, 2)):
        np.testing.assert_allclose(np.asarray(jrover.phi(v)), net.phi(v), rtol=0, atol=1e-12)


def test_derivative_and_step_parity(cpp, jrover):
    import jax

    rng = np.random.default_rng(1)
    x, u, w = _random(rng, 500)
    jd = np.asarray(jax.vmap(lambda a, b, c: mj.derivative(jrover, a, b, c))(x, u, w))
    js = np.asarray(jax.vmap(lambda a, b, c: mj.step(jrover, a, b, c))(x, u, w))
    for i in range(len(x)):
        np.testing.assert_allclose(jd[i], cpp.derivative(x[i], u[i], w[i]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(js[i], cpp.step(x[i], u[i], w[i]), rtol=0, atol=1e-12)


def test_multistep_ensemble_rollout_parity(cpp, jrover):
    rng = np.random.default_rng(2)
    roll = mj.ensemble_rollout(jrover)
    for trial in range(5):
        x0, _, _ = _random(rng, 1)
        controls = np.column_stack([rng.uniform(-0.2, 0.5, 60), rng.uniform(-1, 1, 60)])
        W = np.column_stack([rng.uniform(-0.2, 0.2, 9), rng.uniform(-0.6, 0.6, 9)])
        jx = np.asarray(roll(x0[0], controls, W))  # (M, n+1, 5)
        cx = cpp.rollout_controls(x0[0], controls, W).reshape(9, 61, 5)
        np.testing.assert_allclose(jx, cx, rtol=0, atol=1e-9)
        assert np.abs(cx[:, -1, :2] - cx[0, -1, :2]).max() > 1e-3  # the disturbances really differ


def test_residual_changes_the_dynamics(model, cpp):
    nominal = _core.RoverModel(model.rover, _core.ResidualNetwork.zero())
    x = np.array([1.0, 1.0, 0.3, 0.3, 0.2])
    u = np.array([0.45, 0.6])
    assert np.abs(nominal.derivative(x, u, np.zeros(2)) - cpp.derivative(x, u, np.zeros(2)))[3:].max() > 1e-3


def test_rover_params_are_one_definition(model, jrover):
    p = _core.RoverParams()
    names = [f[0] for f in _core.RoverParams.fields()]
    assert names == list(p.to_dict())
    for name, default, domain, unit, doc in _core.RoverParams.fields():
        assert getattr(p, name) == default and unit and doc and domain
    assert repr(p).startswith("RoverParams(") and all(n in repr(p) for n in names)
    q = _core.RoverParams(tau_v=0.5)
    assert q.tau_v == 0.5
    with pytest.raises(ValueError, match="unknown field 'wheelbase'"):
        _core.RoverParams(wheelbase=0.3)
    with pytest.raises(ValueError, match="tau_v"):
        _core.RoverParams(tau_v=-1.0)
    # The model file carries the parameters; JAX reads them from the same object.
    assert jrover.tau_v == model.rover.tau_v and jrover.dt == model.rover.dt
    import pickle
    assert pickle.loads(pickle.dumps(q)).tau_v == 0.5

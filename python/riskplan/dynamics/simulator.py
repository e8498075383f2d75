"""A ground-truth rover simulator for granular terrain, independent of the
learned model: the stand-in for the paper's motion-capture logs.

The true plant (integrated with RK4 at ``sim_dt``, sampled at ``sample_rate``):

    v_eff     = v_cmd (1 - s_v(|v_cmd|)) (1 - c_turn |omega_cmd|)        longitudinal slip
    omega_eff = omega_cmd (1 - s_w(|omega_cmd|))                          yaw slip
    s_v(a)    = slip_v0 + slip_v1 * a / v_ref      (grows with commanded speed)
    s_w(a)    = slip_w0 + slip_w1 * a / omega_ref  (grows with commanded turn rate)
    v_x_dot   = sat_a((v_eff - v_x) / tau_v + n_v)    omega_dot = sat_alpha((omega_eff - omega) / tau_w + n_w + yaw_bias)
    v_x, omega saturated at v_max, omega_max
    x_dot     = v_x cos(theta) - lateral_drift sin(theta),  y_dot = v_x sin(theta) + lateral_drift cos(theta)

with coloured (Ornstein-Uhlenbeck) process noise n on the accelerations and
white measurement noise on every logged channel. All parameters documented
in :class:`SlipTerrain`; every run is seeded. ``TERRAINS`` names the plants
the project validates on: the training terrain the bundled model learned
from, and two it never saw (sand that slips more, a side slope that pulls
sideways and turns the rover).

:func:`plant_step` integrates N rovers at once (the Monte Carlo, the drive
loop); :func:`true_acceleration` is its scalar twin, which :func:`simulate`
uses for the logs (tests/python/test_montecarlo.py holds the two equal).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from riskplan import _core


@dataclass(frozen=True)
class SlipTerrain:
    """Ground-truth parameters (units in the names' comments)."""

    tau_v: float = 0.30          # s, true linear-velocity time constant
    tau_omega: float = 0.20      # s, true yaw-rate time constant
    slip_v0: float = 0.04        # longitudinal slip at zero command
    slip_v1: float = 0.16        # extra longitudinal slip at v_ref
    v_ref: float = 0.5           # m/s
    slip_w0: float = 0.08        # yaw slip at zero command
    slip_w1: float = 0.20        # extra yaw slip at omega_ref
    omega_ref: float = 1.0       # rad/s
    turn_drag: float = 0.10      # fraction of forward speed lost per rad/s of commanded turn
    v_max: float = 0.48          # m/s, speed saturation
    omega_max: float = 0.95      # rad/s, yaw-rate saturation
    accel_max: float = 1.5       # m/s^2
    alpha_max: float = 4.0       # rad/s^2
    noise_v: float = 0.03        # m/s^2, stationary std of the coloured acceleration noise
    noise_omega: float = 0.06    # rad/s^2
    noise_corr_time: float = 0.2  # s
    meas_pos: float = 0.002      # m, motion-capture position noise (std)
    meas_theta: float = 0.003    # rad
    meas_v: float = 0.004        # m/s
    meas_omega: float = 0.008    # rad/s
    sim_dt: float = 0.005        # s, integration step (RK4)
    sample_rate: float = 100.0   # Hz, motion-capture rate
    lateral_drift: float = 0.0   # m/s, sideways creep of a side slope (to the rover's left when > 0)
    yaw_bias: float = 0.0        # rad/s^2, the yaw acceleration a side slope exerts

    def to_dict(self) -> dict:
        return asdict(self)


#: The ground-truth plants by name (``riskplan plan --terrain``, ``riskplan drive --terrain``): the training terrain
#: the bundled model learned from, sand (longitudinal slip 1.5x, yaw slip 1.3x) and a side slope (a constant
#: 3 cm/s sideways creep and a 0.1 rad/s^2 yaw pull).
TERRAINS = {
    "training": SlipTerrain(),
    "sand": SlipTerrain(slip_v0=1.5 * 0.04, slip_v1=1.5 * 0.16, slip_w0=1.3 * 0.08, slip_w1=1.3 * 0.20),
    "side-slope": SlipTerrain(lateral_drift=0.03, yaw_bias=0.1),
}


def terrain(name: str) -> SlipTerrain:
    """The named plant of :data:`TERRAINS`; RiskplanError for another name."""
    from riskplan.errors import RiskplanError

    if name not in TERRAINS:
        raise RiskplanError(f"terrain: expected one of {', '.join(TERRAINS)}, got {name!r}")
    return TERRAINS[name]


def plant_acceleration(t: SlipTerrain, v, w, u, n):
    """:func:`true_acceleration` for N rovers at once: v (N,), w (N,) the velocity states, u (N, 2) commands,
    n (N, 2) noise; (v_x_dot (N,), omega_dot (N,))."""
    s_v = t.slip_v0 + t.slip_v1 * np.abs(u[:, 0]) / t.v_ref
    s_w = t.slip_w0 + t.slip_w1 * np.abs(u[:, 1]) / t.omega_ref
    v_eff = u[:, 0] * (1 - s_v) * (1 - t.turn_drag * np.abs(u[:, 1]))
    w_eff = u[:, 1] * (1 - s_w)
    a = np.clip((v_eff - v) / t.tau_v + n[:, 0], -t.accel_max, t.accel_max)
    al = np.clip((w_eff - w) / t.tau_omega + n[:, 1] + t.yaw_bias, -t.alpha_max, t.alpha_max)
    return a, al


def plant_step(terrain: SlipTerrain, x, u, noise, h: float):
    """One RK4 step of h s of the true plant for N rovers at once: x (N, 5), u (N, 2), noise (N, 2); (N, 5)."""
    d = terrain.lateral_drift

    def f(z):
        a, al = plant_acceleration(terrain, z[:, 3], z[:, 4], u, noise)
        c, s = np.cos(z[:, 2]), np.sin(z[:, 2])
        return np.stack([z[:, 3] * c - d * s, z[:, 3] * s + d * c, z[:, 4], a, al], axis=1)

    k1 = f(x)
    k2 = f(x + 0.5 * h * k1)
    k3 = f(x + 0.5 * h * k2)
    k4 = f(x + h * k3)
    x = x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
    x[:, 3] = np.clip(x[:, 3], -terrain.v_max, terrain.v_max)
    x[:, 4] = np.clip(x[:, 4], -terrain.omega_max, terrain.omega_max)
    return x


class PlantNoise:
    """The plant's coloured (Ornstein-Uhlenbeck) acceleration noise for N rovers, stepped every h s (seeded by
    the caller's generator): stationary std (noise_v, noise_omega), correlation time noise_corr_time."""

    def __init__(self, terrain: SlipTerrain, n: int, h: float, rng: np.random.Generator):
        self.decay = float(np.exp(-h / terrain.noise_corr_time))
        self.kick = np.array([terrain.noise_v, terrain.noise_omega]) * np.sqrt(1 - self.decay ** 2)
        self.value = np.zeros((n, 2))
        self.rng = rng

    def step(self) -> np.ndarray:
        self.value = self.decay * self.value + self.kick * self.rng.standard_normal(self.value.shape)
        return self.value


def excitation(duration: float, rate: float, params: "_core.RoverParams", rng: np.random.Generator) -> np.ndarray:
    """Command sequence (n, 2) at `rate` Hz: thirds of steps, chirps and random commands."""
    n = int(round(duration * rate))
    t = np.arange(n) / rate
    lo = np.array([params.v_cmd_min, params.omega_cmd_min])
    hi = np.array([params.v_cmd_max, params.omega_cmd_max])
    u = np.zeros((n, 2))
    third = n // 3
    # steps: levels held 1-3 s
    i = 0
    while i < third:
        hold = int(rng.uniform(1.0, 3.0) * rate)
        u[i:min(i + hold, third)] = rng.uniform(lo, hi)
        i += hold
    # chirps: frequency sweeps 0.05 -> 1.5 Hz around an offset, v and omega out of phase
    tc = t[third:2 * third] - t[third]
    T = max(tc[-1], 1e-9) if len(tc) else 1.0
    f0, f1 = 0.05, 1.5
    phase = 2 * np.pi * (f0 * tc + 0.5 * (f1 - f0) * tc ** 2 / T)
    mid, amp = 0.5 * (lo + hi), 0.5 * (hi - lo)
    u[third:2 * third, 0] = mid[0] + 0.9 * amp[0] * np.sin(phase)
    u[third:2 * third, 1] = mid[1] + 0.9 * amp[1] * np.sin(1.3 * phase + 0.7)
    # random: piecewise-constant commands held 0.1-0.8 s
    i = 2 * third
    while i < n:
        hold = max(1, int(rng.uniform(0.1, 0.8) * rate))
        u[i:i + hold] = rng.uniform(lo, hi)
        i += hold
    return np.clip(u, lo, hi)


def true_acceleration(terrain: SlipTerrain, v, u, noise):
    """(v_x_dot, omega_dot) of the true plant for velocity state v (2,), command u (2,), noise (2,)."""
    s_v = terrain.slip_v0 + terrain.slip_v1 * abs(u[0]) / terrain.v_ref
    s_w = terrain.slip_w0 + terrain.slip_w1 * abs(u[1]) / terrain.omega_ref
    v_eff = u[0] * (1.0 - s_v) * (1.0 - terrain.turn_drag * abs(u[1]))
    w_eff = u[1] * (1.0 - s_w)
    a = (v_eff - v[0]) / terrain.tau_v + noise[0]
    al = (w_eff - v[1]) / terrain.tau_omega + noise[1] + terrain.yaw_bias
    return (min(max(a, -terrain.accel_max), terrain.accel_max),
            min(max(al, -terrain.alpha_max), terrain.alpha_max))


def simulate(commands: np.ndarray, terrain: SlipTerrain, rng: np.random.Generator,
             x0=None, progress=None) -> dict:
    """Drive the true plant with `commands` (n, 2), one per sample period.

    Returns a dict of columns (n,) each: t, x, y, theta, v_x, omega (measured,
    with noise), v_cmd, omega_cmd; plus the noiseless ``true_state`` (n, 5).
    """
    n = len(commands)
    sub = max(1, int(round(1.0 / (terrain.sample_rate * terrain.sim_dt))))
    h = 1.0 / (terrain.sample_rate * sub)
    px, py, th, vx, om = (0.0,) * 5 if x0 is None else map(float, x0)
    decay = float(np.exp(-h / terrain.noise_corr_time))
    kick_v = terrain.noise_v * float(np.sqrt(1.0 - decay ** 2))
    kick_w = terrain.noise_omega * float(np.sqrt(1.0 - decay ** 2))
    kicks = rng.standard_normal((n, sub, 2))
    nv = nw = 0.0
    truth = np.zeros((n, 5))
    cos, sin = np.cos, np.sin
    acc = true_acceleration

    drift = terrain.lateral_drift

    def f(s, u, nz):
        a = acc(terrain, (s[3], s[4]), u, nz)
        c, sn = float(cos(s[2])), float(sin(s[2]))
        return (s[3] * c - drift * sn, s[3] * sn + drift * c, s[4], a[0], a[1])

    for k in range(n):
        truth[k] = (px, py, th, vx, om)
        u = (float(commands[k, 0]), float(commands[k, 1]))
        for j in range(sub):
            nv = decay * nv + kick_v * kicks[k, j, 0]
            nw = decay * nw + kick_w * kicks[k, j, 1]
            nz = (nv, nw)
            s0 = (px, py, th, vx, om)
            k1 = f(s0, u, nz)
            k2 = f(tuple(a + 0.5 * h * b for a, b in zip(s0, k1)), u, nz)
            k3 = f(tuple(a + 0.5 * h * b for a, b in zip(s0, k2)), u, nz)
            k4 = f(tuple(a + h * b for a, b in zip(s0, k3)), u, nz)
            px, py, th, vx, om = (a + (h / 6.0) * (b1 + 2 * b2 + 2 * b3 + b4)
                                  for a, b1, b2, b3, b4 in zip(s0, k1, k2, k3, k4))
            vx = min(max(vx, -terrain.v_max), terrain.v_max)
            om = min(max(om, -terrain.omega_max), terrain.omega_max)
        if progress is not None and k % 1000 == 999:
            progress(1000)
    meas = truth + rng.standard_normal((n, 5)) * np.array(
        [terrain.meas_pos, terrain.meas_pos, terrain.meas_theta, terrain.meas_v, terrain.meas_omega])
    t = np.arange(n) / terrain.sample_rate
    return {
        "t": t, "x": meas[:, 0], "y": meas[:, 1], "theta": meas[:, 2], "v_x": meas[:, 3], "omega": meas[:, 4],
        "v_cmd": commands[:, 0], "omega_cmd": commands[:, 1], "true_state": truth,
    }


def simulate_logs(duration: float, seed: int, params=None, terrain: SlipTerrain = SlipTerrain(),
                  progress=None) -> dict:
    """Excitation + simulation in one seeded call (what ``riskplan data simulate`` runs)."""
    params = params if params is not None else _core.RoverParams()
    rng = np.random.default_rng(seed)
    cmds = excitation(duration, terrain.sample_rate, params, rng)
    return simulate(cmds, terrain, rng, progress=progress)

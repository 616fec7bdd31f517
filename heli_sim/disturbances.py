"""Scenario disturbances and faults: Dryden turbulence, 1-cosine gusts, mean-wind steps
(one seeded wind table added to the wind of heli_sim/wind.py), and faults at a given time
(loss of effectiveness of a channel, a stuck servo, a payload change). docs/MODEL.md,
"Scenario disturbances and faults".

The extra wind d_x (body [x_b, y_b], like d_c + d_r) is precomputed per run on a grid of
``table_period`` and linearly interpolated at each RK4 substep (``extra_wind``); the plant
adds it to d_w = d_c + d_r + d_x.

Dryden turbulence (MIL-F-8785C, sec. 3.7.2.1, spectra of eq. form (Dryden); low altitude,
h < 1000 ft, as restated in MIL-HDBK-1797, sec. 4.9.1 / appendix; 20 ft wind W20 of
MIL-F-8785C fig. 10: light 15 kt, moderate 30 kt, severe 45 kt):

  Phi_u(W) = s_u^2 (2 L_u / pi) / (1 + (L_u W)^2)
  Phi_v(W) = s_v^2 (L_v / pi) (1 + 3 (L_v W)^2) / (1 + (L_v W)^2)^2      (W spatial frequency, rad/m;
                                                                          one-sided: its integral over W > 0 is s^2)
  L_u = L_v = h / (0.177 + 0.000823 h)^1.2 [ft],   s_w = 0.1 W20,
  s_u = s_v = s_w / (0.177 + 0.000823 h)^0.4

with h in ft (clamped to [10, 1000] ft). Time series follow from Taylor's frozen field
convected at speed V (``airspeed``: for a hovering helicopter the mean wind's speed): temporal
frequency w = W V, Phi(w) = Phi(W) / V. The shaping filters H_u(s) = s_u sqrt(2 L_u / (pi V)) /
(1 + (L_u/V) s) and H_v(s) = s_v sqrt(L_v / (pi V)) (1 + sqrt(3) (L_v/V) s) / (1 + (L_v/V) s)^2
are discretised exactly for continuous white noise (Van Loan, scipy.linalg.expm) on the table
grid, started from their stationary distribution. u lies along the mean wind's direction
(``direction``), v across it; the model has no vertical wind input, so w is not generated.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from heli_sim.jit import kernel

FT = 0.3048                     # m per ft
KT = 0.514444                   # m/s per knot
W20 = {"light": 15.0 * KT, "moderate": 30.0 * KT, "severe": 45.0 * KT}      # MIL-F-8785C fig. 10
MAX_EVENTS = 4                  # gusts and wind steps per run
CHANNELS = ("col", "lon", "lat", "ped")


@dataclass(frozen=True)
class TurbulenceConfig:
    enabled: bool = False
    intensity: str = "light"        # key of W20
    altitude: float = 7.0           # [m] above ground
    airspeed: float = 5.0           # convection speed V of the frozen field [m/s]
    direction: float = 45.0         # direction of u in body [x_b, y_b], deg from x_b

    def scales(self) -> tuple[float, float, float, float]:
        """(L_u, L_v [m], sigma_u, sigma_v [m/s]) of the low-altitude Dryden model."""
        h = min(max(self.altitude / FT, 10.0), 1000.0)
        d = 0.177 + 0.000823 * h
        L = h / d ** 1.2 * FT
        sw = 0.1 * W20[self.intensity]
        s = sw / d ** 0.4
        return L, L, s, s


@dataclass(frozen=True)
class DisturbanceConfig:
    """The extra wind of a scenario; all off by default."""

    turbulence: TurbulenceConfig = field(default_factory=TurbulenceConfig)
    # 1-cosine gusts: start time [s], length [s], peak [x_b, y_b] [m/s]; d = A/2 (1 - cos(2 pi (t - t0) / T))
    gusts: tuple = ()               # ((t0, T, ax, ay), ...)
    # mean-wind steps: from time t on, add [x_b, y_b] [m/s] (a true step: the plant integrates through it)
    wind_steps: tuple = ()          # ((t, dx, dy), ...)
    table_period: float = 0.01      # [s]

    @property
    def enabled(self) -> bool:
        return self.turbulence.enabled or bool(self.gusts) or bool(self.wind_steps)


@dataclass(frozen=True)
class FaultConfig:
    """Faults and changes at a given time (each off when its time is negative). Each takes
    effect at the first control period that starts at or after its time."""

    loe_time: float = -1.0          # loss of effectiveness from this time [s]
    loe_channel: int = 0            # index into CHANNELS
    loe_effectiveness: float = 0.5  # the channel's applied command is scaled by this [-]
    stuck_time: float = -1.0        # a servo sticks at its position of this time [s]
    stuck_channel: int = 1
    payload_time: float = -1.0      # the vehicle's mass and inertia change at this time [s]
    payload_mass: float = 0.0       # [kg] after the change (0 = unchanged)
    payload_inertia: tuple = (0.0, 0.0, 0.0, 0.0)  # [Jxx, Jyy, Jzz, Jxz] after the change (all 0 = unchanged)
    # or relative: the vehicle's own mass and inertia before the change times this factor
    # (0 or 1 = unchanged); exclusive with payload_mass and payload_inertia
    payload_scale: float = 0.0

    def __post_init__(self) -> None:
        if self.payload_scale not in (0.0, 1.0) and (self.payload_mass > 0.0 or any(self.payload_inertia)):
            raise ValueError("payload_scale and payload_mass / payload_inertia are exclusive: give the payload "
                             "relative (payload_scale) or absolute, not both")

    @property
    def enabled(self) -> bool:
        return self.loe_time >= 0.0 or self.stuck_time >= 0.0 or self.payload_time >= 0.0

    def as_array(self) -> np.ndarray:
        return np.array([self.loe_time, self.loe_channel, self.loe_effectiveness, self.stuck_time,
                         self.stuck_channel, self.payload_time], dtype=float)


def _van_loan(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(Ad, Qd) of dx = A x dt + B dW (unit white noise): x[k+1] = Ad x[k] + w, w ~ N(0, Qd)."""
    from scipy.linalg import expm
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = B @ B.T
    M[n:, n:] = A.T
    E = expm(M * dt)
    Ad = E[n:, n:].T
    Qd = Ad @ E[:n, n:]
    return Ad, 0.5 * (Qd + Qd.T)


def dryden_filters(cfg: TurbulenceConfig) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(A, B, C) of the u and v shaping filters driven by unit white noise (two-sided
    spectral density 1/(2 pi) * 2 pi = 1 per rad/s: E[dW^2] = dt)."""
    Lu, Lv, su, sv = cfg.scales()
    V = max(cfg.airspeed, 0.1)
    tu, tv = Lu / V, Lv / V
    # H_u: gain K / (1 + tu s); with unit white noise (two-sided density 1) its variance is
    # K^2 / (2 tu); the MIL form's K = s_u sqrt(2 L_u / (pi V)) belongs to noise of density pi
    Au, Bu, Cu = np.array([[-1.0 / tu]]), np.array([[1.0]]), np.array([[su * math.sqrt(2.0 * Lu / (math.pi * V)) / tu]])
    Bu = Bu * math.sqrt(math.pi)
    # H_v = K (1 + sqrt3 tv s) / (1 + tv s)^2 in controllable form
    K = sv * math.sqrt(Lv / (math.pi * V)) * math.sqrt(math.pi)
    a1, a0 = 2.0 / tv, 1.0 / tv ** 2
    Av = np.array([[0.0, 1.0], [-a0, -a1]])
    Bv = np.array([[0.0], [1.0]])
    Cv = np.array([[K / tv ** 2, K * math.sqrt(3.0) / tv]])
    return [(Au, Bu, Cu), (Av, Bv, Cv)]


def dryden_series(cfg: TurbulenceConfig, n: int, dt: float, rng: np.random.Generator) -> np.ndarray:
    """(n, 2) samples [u, v] [m/s] of the Dryden field at spacing dt, stationary from the start."""
    from scipy.linalg import solve_continuous_lyapunov
    out = np.zeros((n, 2))
    for j, (A, B, C) in enumerate(dryden_filters(cfg)):
        Ad, Qd = _van_loan(A, B, dt)
        P = solve_continuous_lyapunov(A, -B @ B.T)          # stationary covariance
        m = A.shape[0]
        Lq = np.linalg.cholesky(Qd + 1e-300 * np.eye(m))
        x = np.linalg.cholesky(P) @ rng.standard_normal(m)
        w = rng.standard_normal((n, m)) @ Lq.T
        for k in range(n):
            out[k, j] = (C @ x)[0]
            x = Ad @ x + w[k]
    return out


def wind_table(cfg: DisturbanceConfig, duration: float, rng: np.random.Generator) -> np.ndarray:
    """(n, 2) extra wind [x_b, y_b] on the grid k * table_period, k = 0..n-1, covering duration."""
    T = cfg.table_period
    n = int(math.ceil(duration / T)) + 2
    t = np.arange(n) * T
    d = np.zeros((n, 2))
    tb = cfg.turbulence
    if tb.enabled:
        uv = dryden_series(tb, n, T, rng)
        a = math.radians(tb.direction)
        d[:, 0] += uv[:, 0] * math.cos(a) - uv[:, 1] * math.sin(a)
        d[:, 1] += uv[:, 0] * math.sin(a) + uv[:, 1] * math.cos(a)
    for t0, length, ax, ay in cfg.gusts:
        inside = (t >= t0) & (t <= t0 + length)
        shape = 0.5 * (1.0 - np.cos(2.0 * math.pi * (t[inside] - t0) / length))
        d[inside, 0] += ax * shape
        d[inside, 1] += ay * shape
    for ts, dx, dy in cfg.wind_steps:
        d[t >= ts, 0] += dx
        d[t >= ts, 1] += dy
    return d


@kernel(inline=True)
def extra_wind(table, period, t):
    """(dx, dy, ddx/dt, ddy/dt): the wind table linearly interpolated at time t (held after its end)."""
    x = t / period
    i = int(math.floor(x + 1e-9))
    if i >= table.shape[0] - 1:
        i = table.shape[0] - 2
        x = float(i + 1)
    f = x - i
    if f < 0.0:
        f = 0.0
    s0 = (table[i + 1, 0] - table[i, 0]) / period
    s1 = (table[i + 1, 1] - table[i, 1]) / period
    return (table[i, 0] + f * (table[i + 1, 0] - table[i, 0]), table[i, 1] + f * (table[i + 1, 1] - table[i, 1]),
            s0, s1)


# fault state slots (PlantData.flt_state)
F_STUCK, F_STUCK_VALUE, F_PAYLOAD, F_FORCE_SCALE = 0, 1, 2, 3


@kernel
def apply_faults(flt, state, t, ua, Jp, Jpinv, S, after):
    """Faults of time t on the applied command ua (in place); the payload change switches
    Jp, J^-1 and J^-1 J_id to ``after`` (3, 3, 3) and the force scale (state) once."""
    eps = 1e-9
    if flt[0] >= 0.0 and t >= flt[0] - eps:
        ua[int(flt[1])] *= flt[2]
    if flt[3] >= 0.0 and t >= flt[3] - eps:
        ch = int(flt[4])
        if state[F_STUCK] == 0.0:
            state[F_STUCK] = 1.0
            state[F_STUCK_VALUE] = ua[ch]
        ua[ch] = state[F_STUCK_VALUE]
    if flt[5] >= 0.0 and t >= flt[5] - eps and state[F_PAYLOAD] == 0.0:
        state[F_PAYLOAD] = 1.0
        Jp[:, :] = after[0]
        Jpinv[:, :] = after[1]
        S[:, :] = after[2]

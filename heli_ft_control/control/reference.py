"""Climb-then-figure-8 reference of paper eq. (56), with analytic derivatives to 4th order.

t <= t_s: P_d = [0, 0, -h (1 - e^{-c t})]
t >  t_s: P_d = [A_x (1 - cos(w (t - t_s))), A_y sin(2 w (t - t_s)), -h (1 - e^{-c t})],
          w = 2 pi / T.  psi_d = 0.
The paper's reference has a velocity step of A_y 2w (5.46 m/s) in y at t_s. ``smooth_switch``
> 0 optionally blends the figure-8 in over that many seconds with a C4 ramp (not the
paper's setting; default 0). docs/MODEL.md, "Reference". ``reference_sample`` is the
compiled kernel; ``Reference`` wraps it for the reference node and the Python loop.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from heli_sim.jit import kernel

# C4 ramp b(s) = 126 s^5 - 420 s^6 + 540 s^7 - 315 s^8 + 70 s^9, coefficients of s^0..s^9
_RAMP = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0])
_BINOMIAL = np.array([[1, 0, 0, 0, 0], [1, 1, 0, 0, 0], [1, 2, 1, 0, 0], [1, 3, 3, 1, 0], [1, 4, 6, 4, 1]],
                     dtype=np.float64)


@dataclass(frozen=True)
class ReferenceConfig:
    switch_time: float = 7.0        # t_s [s]
    climb_height: float = 7.0       # h [m] (z is down: P_d,z -> -h)
    climb_rate: float = 0.3         # c [1/s]
    x_amplitude: float = 20.0       # A_x [m]
    y_amplitude: float = 10.0       # A_y [m]
    period: float = 23.0            # T [s]
    smooth_switch: float = 0.0      # blend time [s]; 0 = the paper's step

    def as_array(self) -> NDArray[np.float64]:
        """The parameters in the order ``reference_sample`` takes them."""
        return np.array([self.switch_time, self.climb_height, self.climb_rate, self.x_amplitude,
                         self.y_amplitude, self.period, self.smooth_switch], dtype=float)


@dataclass
class ReferenceSample:
    """P_d and its derivatives (rows 0..4), earth NED; yaw and its derivatives."""

    t: float
    pos: NDArray[np.float64]        # shape (5, 3): P_d, dP_d, d2P_d, d3P_d, d4P_d
    yaw: float = 0.0
    yaw_rate: float = 0.0
    yaw_accel: float = 0.0


@kernel
def _ramp(t, T, b):
    """b(t / T) and its time derivatives 0..4 into b (0 before the blend, 1 after)."""
    b[:] = 0.0
    if t <= 0.0:
        return
    if t >= T:
        b[0] = 1.0
        return
    s = t / T
    c = _RAMP.copy()
    for k in range(5):
        val = 0.0
        for i in range(10):
            if c[i] != 0.0:
                val += c[i] * s ** float(i)
        b[k] = val / T ** float(k)
        for i in range(9):          # differentiate the polynomial once
            c[i] = (i + 1) * c[i + 1]
        c[9] = 0.0


@kernel
def _blend_in(b, f):
    """f <- derivatives 0..4 of the product b f (Leibniz rule)."""
    g = f.copy()
    for n in range(5):
        acc = 0.0
        for k in range(n + 1):
            acc += _BINOMIAL[n, k] * b[k] * g[n - k]
        f[n] = acc


@kernel
def reference_sample(t, c, out):
    """P_d(t) and derivatives 0..4 into out (5, 3) for parameters c = ReferenceConfig.as_array()."""
    switch_time, h, k, ax, ay, period, smooth = c[0], c[1], c[2], c[3], c[4], c[5], c[6]
    out[:, :] = 0.0
    e = math.exp(-k * t)
    out[0, 2] = -h * (1.0 - e)
    for n in range(1, 5):
        # d^n/dt^n [-h (1 - e^{-k t})] = -h * (-(-k)^n e^{-k t})
        out[n, 2] = h * (-k) ** float(n) * e       # float powers: libm pow, as in CPython
    if t > switch_time:
        tau = t - switch_time
        w = 2.0 * math.pi / period
        cx, sx = math.cos(w * tau), math.sin(w * tau)
        cy, sy = math.cos(2 * w * tau), math.sin(2 * w * tau)
        w2 = 2.0 * w
        fx = np.array([ax * (1 - cx), ax * w * sx, ax * w ** 2.0 * cx, -ax * w ** 3.0 * sx, -ax * w ** 4.0 * cx])
        fy = np.array([ay * sy, ay * w2 * cy, -ay * w2 ** 2.0 * sy, -ay * w2 ** 3.0 * cy, ay * w2 ** 4.0 * sy])
        if smooth > 0.0:
            b = np.zeros(5)
            _ramp(tau, smooth, b)
            _blend_in(b, fx)
            _blend_in(b, fy)
        out[:, 0] = fx
        out[:, 1] = fy


class Reference:
    def __init__(self, config: ReferenceConfig = ReferenceConfig()) -> None:
        self.config = config
        self._c = config.as_array()

    def sample(self, t: float) -> ReferenceSample:
        out = np.zeros((5, 3))
        reference_sample(float(t), self._c, out)
        return ReferenceSample(t=t, pos=out)

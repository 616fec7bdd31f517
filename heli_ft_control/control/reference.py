"""Climb-then-figure-8 reference of paper eq. (56), with analytic derivatives to 4th order.

t <= t_s: P_d = [0, 0, -h (1 - e^{-c t})]
t >  t_s: P_d = [A_x (1 - cos(w (t - t_s))), A_y sin(2 w (t - t_s)), -h (1 - e^{-c t})],
          w = 2 pi / T.  psi_d = 0.
The paper's reference has a velocity step of A_y 2w (5.46 m/s) in y at t_s. ``smooth_switch``
> 0 optionally blends the figure-8 in over that many seconds with a C4 ramp (not the
paper's setting; default 0).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class ReferenceConfig:
    switch_time: float = 7.0        # t_s [s]
    climb_height: float = 7.0       # h [m] (z is down: P_d,z -> -h)
    climb_rate: float = 0.3         # c [1/s]
    x_amplitude: float = 20.0       # A_x [m]
    y_amplitude: float = 10.0       # A_y [m]
    period: float = 23.0            # T [s]
    smooth_switch: float = 0.0      # blend time [s]; 0 = the paper's step


@dataclass
class ReferenceSample:
    """P_d and its derivatives (rows 0..4), earth NED; yaw and its derivatives."""

    t: float
    pos: NDArray[np.float64]        # shape (5, 3): P_d, dP_d, d2P_d, d3P_d, d4P_d
    yaw: float = 0.0
    yaw_rate: float = 0.0
    yaw_accel: float = 0.0


def _blend(t: float, T: float) -> list[float]:
    """C4 ramp b(s) = 126 s^5 - 420 s^6 + 540 s^7 - 315 s^8 + 70 s^9 on [0, T], derivatives 0..4."""
    if t <= 0.0:
        return [0.0] * 5
    if t >= T:
        return [1.0, 0.0, 0.0, 0.0, 0.0]
    s = t / T
    c = [0, 0, 0, 0, 0, 126.0, -420.0, 540.0, -315.0, 70.0]
    out = []
    coeffs = c
    for k in range(5):
        val = sum(a * s ** (i - 0) for i, a in enumerate(coeffs) if a != 0.0)
        out.append(val / T ** k)
        coeffs = [i * a for i, a in enumerate(coeffs)][1:] + [0.0]
    return out


class Reference:
    def __init__(self, config: ReferenceConfig = ReferenceConfig()) -> None:
        self.config = config

    def sample(self, t: float) -> ReferenceSample:
        c = self.config
        out = np.zeros((5, 3))
        e = math.exp(-c.climb_rate * t)
        h, k = c.climb_height, c.climb_rate
        out[0, 2] = -h * (1.0 - e)
        for n in range(1, 5):
            # d^n/dt^n [-h (1 - e^{-k t})] = -h * (-(-k)^n e^{-k t})
            out[n, 2] = h * (-k) ** n * e
        if t > c.switch_time:
            tau = t - c.switch_time
            w = 2.0 * math.pi / c.period
            cx, sx = math.cos(w * tau), math.sin(w * tau)
            cy, sy = math.cos(2 * w * tau), math.sin(2 * w * tau)
            ax, ay, w2 = c.x_amplitude, c.y_amplitude, 2.0 * w
            fx = [ax * (1 - cx), ax * w * sx, ax * w ** 2 * cx, -ax * w ** 3 * sx, -ax * w ** 4 * cx]
            fy = [ay * sy, ay * w2 * cy, -ay * w2 ** 2 * sy, -ay * w2 ** 3 * cy, ay * w2 ** 4 * sy]
            if c.smooth_switch > 0.0:
                b = _blend(tau, c.smooth_switch)
                fx = _leibniz(b, fx)
                fy = _leibniz(b, fy)
            out[:, 0] = fx
            out[:, 1] = fy
        return ReferenceSample(t=t, pos=out)


def _leibniz(b: list[float], f: list[float]) -> list[float]:
    """Derivatives 0..4 of the product b f from those of b and f."""
    binom = [[1], [1, 1], [1, 2, 1], [1, 3, 3, 1], [1, 4, 6, 4, 1]]
    return [sum(binom[n][k] * b[k] * f[n - k] for k in range(n + 1)) for n in range(5)]

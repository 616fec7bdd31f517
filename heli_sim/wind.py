"""Gusty wind along body [x_b, y_b]: constant part plus a first-order Gauss-Markov part.

d_w = d_c + d_r,   dd_r/dt = -d_r / tau_c + rho q_w     (paper eq. 55 and ref. [6])

q_w is zero-mean Gaussian, std sigma per component, held for one noise period (default
0.1 s) independent of the integration step, so a run does not change when the step does.
With a held input the exact discrete recursion is
d_r[n+1] = a d_r[n] + rho tau_c (1 - a) q[n], a = exp(-T_n / tau_c), whose stationary std is
sigma rho tau_c (1 - a) / sqrt(1 - a^2) (0.731 m/s for the paper's numbers, T_n = 0.1 s).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from heli_sim.jit import kernel


@dataclass(frozen=True)
class WindConfig:
    enabled: bool = True
    mean: tuple[float, float] = (5.0, 5.0)      # d_c along body x_b, y_b [m/s]
    tau_c: float = 3.2                          # [s]
    rho: float = 0.5                            # [-]
    sigma: float = 3.6576                       # std of q_w per component [m/s]
    noise_period: float = 0.1                   # hold time of each q_w sample [s]

    def stationary_std(self) -> float:
        """Stationary std of d_r per component for the held-noise process [m/s]."""
        a = math.exp(-self.noise_period / self.tau_c)
        return self.sigma * self.rho * self.tau_c * (1.0 - a) / math.sqrt(1.0 - a * a)


@kernel(inline=True)
def held_noise(q, noise_period, t):
    """q_w held at time t [m/s]: row floor(t / T_n) of q (robust to rounding; the last row after the end)."""
    i = int(math.floor(t / noise_period + 1e-9))
    if i >= q.shape[0]:
        i = q.shape[0] - 1
    return (q[i, 0], q[i, 1])


class WindNoise:
    """The seeded, held white-noise samples q_w of one run (array ``q``, one row a noise period)."""

    def __init__(self, config: WindConfig, duration: float, rng: np.random.Generator) -> None:
        self.config = config
        n = int(math.ceil(duration / config.noise_period)) + 2
        self.q = rng.normal(0.0, config.sigma, size=(n, 2)) if config.enabled else np.zeros((n, 2))

    def sample(self, t: float) -> tuple[float, float]:
        """q_w held at time t [m/s]."""
        return held_noise(self.q, self.config.noise_period, float(t))

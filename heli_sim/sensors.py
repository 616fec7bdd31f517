"""A measurement model between the plant and the controller/observer: what they read of the state.

Channels (12): position (3, earth) [m], velocity (3, earth) [m/s], Euler angles (3) [rad],
body rates (3) [rad/s]. At control step k, with the true state x_k:
  y_k = x_{k-L} + bias + sigma * n_{k-L}     when k is a multiple of the output period R,
  y_k = y_{k-1}                             otherwise (sample and hold),
with latency L whole control steps (x_j = x_0 for j < 0: the vehicle at rest before the run)
and n_j ~ N(0, 1) per channel, drawn up front from the run's seed (a third generator of
``SeedSequence(seed)``, independent of the Delta and wind ones), so a run is the same bit for
bit in every runner. ``sensor_update`` is the compiled kernel the plant calls once per step
when the sensors are on (heli_sim/plant.py ``Plant.measured``, the compiled loop and the plant
node). The truth is unchanged; the flapping states are not measured (published as they are).

Presets (docs/MODEL.md, "Sensors"): ``ideal`` (the default: the exact state, no model at all),
``ins`` and ``gps_imu``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from heli_sim.jit import kernel

N_MEAS = 12

# preset: (sigma of position, velocity, attitude, rate), (bias of the same), latency, output period
PRESETS = {
    "ideal": ((0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0), 0, 1),
    # a good INS (the figures issue 22 quotes): 2 cm, 2 cm/s, 0.1 deg, 0.005 rad/s; no bias, no delay
    "ins": ((0.02, 0.02, math.radians(0.1), 0.005), (0.0, 0.0, 0.0, 0.0), 0, 1),
    # consumer GPS + MEMS IMU (typical, unsourced): 0.5 m, 0.1 m/s, 0.5 deg, 0.02 rad/s; biases
    # 0.2 m (position), 0.5 deg (attitude), 0.005 rad/s (rates); 10 ms latency; 50 Hz output
    "gps_imu": ((0.5, 0.1, math.radians(0.5), 0.02), (0.2, 0.0, math.radians(0.5), 0.005), 2, 4),
}


@dataclass(frozen=True)
class SensorConfig:
    preset: str = "ideal"
    sigma: tuple = (0.0,) * N_MEAS          # per channel [m, m/s, rad, rad/s]
    bias: tuple = (0.0,) * N_MEAS
    latency: int = 0                        # whole control steps
    period: int = 1                         # output every this many control steps

    @property
    def enabled(self) -> bool:
        return any(self.sigma) or any(self.bias) or self.latency > 0 or self.period > 1

    @staticmethod
    def from_preset(name: str) -> "SensorConfig":
        sig, bias, latency, period = PRESETS[name]
        return SensorConfig(preset=name, sigma=tuple(v for v in sig for _ in range(3)),
                            bias=tuple(v for v in bias for _ in range(3)), latency=latency, period=period)


def sensor_noise(seed: int, rows: int) -> np.ndarray:
    """The run's standard-normal draws, (rows, 12), from the third child of SeedSequence(seed)."""
    ss = np.random.SeedSequence(int(seed)).spawn(3)[2]
    return np.random.default_rng(ss).standard_normal((rows, N_MEAS))


@kernel
def sensor_update(s, k, sigma, bias, latency, period, noise, ring, y):
    """The measurement of step k into y (12) from the true state s (P, V, Theta, omega = s[0:12]);
    ``ring`` ((latency + 1), 12) keeps the last true states (row j % (latency + 1) = x_j)."""
    m = latency + 1
    row = k % m
    for i in range(N_MEAS):
        ring[row, i] = s[i]
    if k % period != 0:
        return
    j = k - latency
    if j < 0:
        j = 0
    src = j % m
    nrow = min(j, noise.shape[0] - 1)
    for i in range(N_MEAS):
        y[i] = ring[src, i] + bias[i] + sigma[i] * noise[nrow, i]

"""Typed records of what crosses the layers: vehicle state, run results, campaign rows.

``VehicleState`` is what a controller or observer plugin reads at a step; ``RunResult`` is
one run, whether it came from ``simulate`` (``heli_ft_control.sim.closed_loop.run``) or a
study; ``RunSummary`` is one row of a campaign (metrics, divergence, timing, and the
``RunResult`` only when trajectories were asked for). Metrics are the nested dict of
``heli_ft_control.metrics.tracking_metrics``: {axis: {metric: value}} (type ``Metrics``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from heli_sim.errors import Diverged

Vec = NDArray[np.float64]
Metrics = dict[str, dict[str, float]]


@dataclass(frozen=True)
class VehicleState:
    """The measured state at one step: P, V (earth NED) [m, m/s], Theta = [phi, theta, psi] [rad], omega (body) [rad/s]."""

    position: Vec
    velocity: Vec
    euler: Vec
    omega: Vec

    @staticmethod
    def from_array(s: Vec) -> "VehicleState":
        """From the first 12 entries of the plant state vector."""
        s = np.asarray(s, dtype=float)
        return VehicleState(s[0:3].copy(), s[3:6].copy(), s[6:9].copy(), s[9:12].copy())


@dataclass
class RunResult:
    """One closed-loop run. Sample k is at t[k] = k T_c; ``command`` row k is u_k applied over
    [t_k, t_k+1]. Without ``record`` only t, position and reference are filled (the others
    have no rows)."""

    mode: str
    seed: int
    t: Vec
    position: Vec
    reference: Vec
    velocity: Vec
    euler: Vec
    omega: Vec
    command: Vec
    estimate_force: Vec
    truth_force: Vec
    estimate_moment: Vec
    truth_moment: Vec
    diverged: Diverged | None = None
    metrics: Metrics = field(default_factory=dict)

    @property
    def status(self) -> str:
        return "ok" if self.diverged is None else f"diverged at t = {self.diverged.time:.3f} s ({self.diverged.reason})"


@dataclass
class RunSummary:
    """One run of a campaign: its metrics and how it ended, without the trajectory unless kept."""

    seed: int
    controller: str
    config: str
    metrics: Metrics
    sim_time: float                     # simulated seconds actually flown [s]
    wall_time: float                    # [s]
    cpu_time: float = 0.0               # CPU time of the run's process [s]
    diverged_time: float | None = None  # [s]
    diverged_reason: str | None = None
    result: RunResult | None = None     # only with keep_trajectories

    @property
    def diverged(self) -> bool:
        return self.diverged_time is not None

    def as_dict(self) -> dict:
        """The JSON row ``simulate --json`` writes."""
        return {"seed": self.seed, "controller": self.controller, "config": self.config, "metrics": self.metrics,
                "wall_time": self.wall_time, "sim_time": self.sim_time,
                "diverged": None if self.diverged_time is None else {"time": self.diverged_time,
                                                                     "reason": self.diverged_reason}}

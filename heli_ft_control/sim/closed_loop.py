"""In-process closed loop: the very classes the ROS nodes wrap, wired at the graph's rates.

Step k (t_k = k T_c), the same order as the lockstep graph:
  plant publishes state_k and truth_k; reference gives ref_k;
  observer: estimate_k from state_k and u_{k-1};
  controller: u_k from state_k, ref_k, estimate_k; plant integrates [t_k, t_k+1] with u_k.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from heli_sim.errors import Diverged
from heli_sim.plant import Plant

from heli_ft_control.config import RunConfig
from heli_ft_control.control.controllers import TrackingController
from heli_ft_control.metrics import tracking_metrics
from heli_ft_control.control.observer import DisturbanceObserver
from heli_ft_control.control.reference import Reference


@dataclass
class RunResult:
    mode: str
    seed: int
    t: NDArray[np.float64]
    position: NDArray[np.float64]
    reference: NDArray[np.float64]
    velocity: NDArray[np.float64]
    euler: NDArray[np.float64]
    omega: NDArray[np.float64]
    command: NDArray[np.float64]            # u_k applied over [t_k, t_k+1]; last row = u_{N-1}
    estimate_force: NDArray[np.float64]
    truth_force: NDArray[np.float64]
    estimate_moment: NDArray[np.float64]
    truth_moment: NDArray[np.float64]
    diverged: Diverged | None = None
    metrics: dict = field(default_factory=dict)

    @property
    def status(self) -> str:
        return "ok" if self.diverged is None else f"diverged at t = {self.diverged.time:.3f} s ({self.diverged.reason})"


class Components:
    """Plant, reference, observer and controller of one run, built from a RunConfig."""

    def __init__(self, cfg: RunConfig, mode: str | None = None) -> None:
        cfg = cfg if mode is None else cfg.with_mode(mode)
        self.cfg = cfg
        self.plant = Plant(cfg.plant, cfg.seed, cfg.duration)
        self.reference = Reference(cfg.reference)
        self.observer = DisturbanceObserver(cfg.model, cfg.observer)
        self.controller = TrackingController(cfg.model, cfg.controller)


def run(cfg: RunConfig, mode: str | None = None, record: bool = True) -> RunResult:
    """One closed-loop run; stops early (result.diverged set) when a guard fires."""
    c = Components(cfg, mode)
    c.plant.track_truth = record
    cfg = c.cfg
    dt = cfg.control_period
    n = cfg.steps
    rows: dict[str, list] = {k: [] for k in ("t", "P", "Pd", "V", "E", "W", "U", "zF", "dF", "zM", "dM")}
    u_prev = np.zeros(4)
    diverged = None
    for k in range(n + 1):
        t = k * dt
        s = c.plant.state_arrays()
        ref = c.reference.sample(t)
        est = c.observer.update(s["velocity"], s["euler"], s["angular_velocity"], u_prev, dt)
        rows["t"].append(t)
        rows["P"].append(s["position"])
        rows["Pd"].append(ref.pos[0])
        if record:
            truth = c.plant.truth()
            rows["V"].append(s["velocity"])
            rows["E"].append(s["euler"])
            rows["W"].append(s["angular_velocity"])
            rows["zF"].append(est.force)
            rows["dF"].append(truth["force"])
            rows["zM"].append(est.moment)
            rows["dM"].append(truth["moment"])
        if k == n:
            break
        try:
            out = c.controller.compute(t, s["position"], s["velocity"], s["euler"], s["angular_velocity"],
                                       ref, est, dt)
            if record:
                rows["U"].append(out.command)
            c.plant.step(out.command, dt)
        except Diverged as exc:
            diverged = exc
            break
        u_prev = out.command

    def arr(key, width):
        return np.array(rows[key]) if rows[key] else np.zeros((0, width))

    res = RunResult(
        mode=cfg.controller.mode, seed=cfg.seed, t=np.array(rows["t"]), position=arr("P", 3),
        reference=arr("Pd", 3), velocity=arr("V", 3), euler=arr("E", 3), omega=arr("W", 3),
        command=arr("U", 4), estimate_force=arr("zF", 3), truth_force=arr("dF", 3),
        estimate_moment=arr("zM", 3), truth_moment=arr("dM", 3), diverged=diverged,
    )
    res.metrics = tracking_metrics(res.t, res.position, res.reference)
    return res

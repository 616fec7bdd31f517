"""Small-signal stability of the implemented closed loop at hover, per controller, versus tau_f.

python tools/repro_linearise.py [--out docs/img]          (docs/REPRODUCTION.md, "Stability")

The closed loop is sampled once per control period T: the state is the plant state
s[0:14] (P, V, Theta, omega, flapping; the wind states are off) and the controller's
dynamic extension [T_m, dT_m]. The map x_k -> x_k+1 is the code itself: the controller's
``compute`` (the compiled ``control_step``) and ``Plant.step`` (RK4 of ``derivative``,
including the -tau_f q term of the flapping equation and the controller's cancellation of
A). Wind and uncertainty are off, the reference is hover at the origin. For each tau_f the
hover fixed point x* is found (scipy fsolve, continuation in tau_f) and the Jacobian of the
map is taken by central differences; the loop is small-signal stable when its spectral
radius is < 1. The limit is bisected.

BS is smooth: its Jacobian is the classical linearisation (step 1e-6). FT's fractional
powers |e|^r (r = 1 - 2k/31) have no derivative at e = 0, so FT is linearised at a finite
amplitude: central differences with step a (the secant gain at amplitude a), for
a = 1e-2 and 1e-4; the limit depends on a and does not exist as a -> 0. FT+DO adds the
HOSMDO (sign functions): no classical linearisation; only the empirical boundary
(studies/repro_tau_boundary.yaml) is reported for it.

Also prints, at tau_f = 0.1 s for BS, the unstable modes and their largest state components.
"""
from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.optimize import fsolve

from heli_ft_control.config import load_run_config
from heli_ft_control.control.plugins import load_controller
from heli_ft_control.control.reference import ReferenceSample
from heli_ft_control.records import VehicleState
from heli_sim.plant import Plant

ROOT = Path(__file__).resolve().parent.parent
NAMES = ["x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "p", "q", "r", "flap_lon", "flap_lat", "T", "dT"]
N = 16


class LoopMap:
    """x_k -> x_k+1 of the closed loop at hover, for one controller and tau_f (and optionally
    the model uncertainty Delta of one seed; wind stays off)."""

    def __init__(self, mode: str, tau_f: float, seed: int = 0, uncertainty: float = 0.0):
        cfg = load_run_config(ROOT / "config" / "scenario.yaml")
        plant_cfg = replace(cfg.plant, servo_lag=float(tau_f), uncertainty=float(uncertainty),
                            wind=replace(cfg.plant.wind, enabled=False),
                            guard_angle=np.radians(89.9), guard_position=1e9)
        self.cfg = replace(cfg, plant=plant_cfg, controller=replace(cfg.controller, guard_angle=np.radians(89.9)))
        self.dt = self.cfg.control_period
        self.plant = Plant(self.cfg.plant, seed, 1.0)   # the seed draws Delta (none when uncertainty is 0)
        self.plant.track_truth = False
        self.ctrl = load_controller(mode)
        self.ctrl.reset(self.cfg.model, self.cfg.controller, self.dt)
        self.ref = ReferenceSample(0.0, np.zeros((5, 3)))
        self.hover_thrust = self.cfg.model.m * self.cfg.model.g

    def __call__(self, x: np.ndarray) -> np.ndarray:
        self.plant.s[:] = 0.0
        self.plant.s[:14] = x[:14]
        self.plant.t = 0.0
        self.ctrl.thrust[:] = x[14:16]
        u = self.ctrl.compute(0.0, VehicleState.from_array(self.plant.s), self.ref, None)
        self.plant.step(u, self.dt)
        return np.concatenate([self.plant.s[:14], self.ctrl.thrust])

    def x0(self) -> np.ndarray:
        x = np.zeros(N)
        x[14] = self.hover_thrust
        return x


def fixed_point(f: LoopMap, guess: np.ndarray) -> np.ndarray:
    x, info, ier, msg = fsolve(lambda x: f(x) - x, guess, full_output=True, xtol=1e-13)
    if ier != 1 and np.max(np.abs(f(x) - x)) > 1e-9:
        raise RuntimeError(f"no hover fixed point: {msg}")
    return x


def jacobian(f: LoopMap, x: np.ndarray, step: float) -> np.ndarray:
    J = np.zeros((N, N))
    for j in range(N):
        h = step * max(1.0, abs(x[j])) if j >= 14 else step
        e = np.zeros(N)
        e[j] = h
        J[:, j] = (f(x + e) - f(x - e)) / (2 * h)
    return J


def spectral_radius(mode: str, tau_f: float, step: float, guess: np.ndarray | None = None):
    f = LoopMap(mode, tau_f)
    x = fixed_point(f, f.x0() if guess is None else guess)
    ev, vec = np.linalg.eig(jacobian(f, x, step))
    return float(np.max(np.abs(ev))), x, ev, vec


def boundary(mode: str, step: float, lo: float = 0.005, hi: float = 0.2) -> float:
    """Smallest tau_f in [lo, hi] with spectral radius >= 1 (scan then bisect); nan if none."""
    grid = np.linspace(lo, hi, 40)
    prev = None
    for tf in grid:
        rho = spectral_radius(mode, tf, step)[0]
        if rho >= 1.0:
            if prev is None:
                return float("nan")
            a, b = prev, tf
            for _ in range(30):
                m = 0.5 * (a + b)
                a, b = (m, b) if spectral_radius(mode, m, step)[0] < 1.0 else (a, m)
            return 0.5 * (a + b)
        prev = tf
    return float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "img"))
    args = ap.parse_args()
    cases = [("bs", 1e-6, "BS (classical)"), ("ft", 1e-2, "FT, amplitude 1e-2"), ("ft", 1e-4, "FT, amplitude 1e-4")]
    taus = np.linspace(0.005, 0.15, 59)
    curves = {}
    for mode, step, label in cases:
        curves[label] = [spectral_radius(mode, tf, step)[0] for tf in taus]
        lim = boundary(mode, step)
        print(f"{label:<22} small-signal limit tau_f < {lim:.4f} s   (spectral radius at 0.01 s: "
              f"{spectral_radius(mode, 0.01, step)[0]:.5f}, at 0.1 s: {spectral_radius(mode, 0.1, step)[0]:.5f})")
    rho, x, ev, vec = spectral_radius("bs", 0.1, 1e-6)
    print("BS at tau_f = 0.1 s, eigenvalues of the one-period map outside the unit circle:")
    for k in np.argsort(-np.abs(ev)):
        if abs(ev[k]) < 1.0:
            break
        s = np.log(ev[k]) / LoopMap("bs", 0.1).dt
        v = np.abs(vec[:, k])
        top = np.argsort(-v)[:4]
        print(f"  |z| = {abs(ev[k]):.4f}  s = {s.real:+.2f} {s.imag:+.2f}j rad/s  ({abs(s.imag) / (2 * np.pi):.2f} Hz)"
              f"  largest components: {', '.join(f'{NAMES[i]} {v[i] / v[top[0]]:.2f}' for i in top)}")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for label, c in curves.items():
        ax.plot(taus, c, label=label)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axvline(0.0454, color="grey", ls=":", label="old Routh bound 0.0454 s")
    ax.set_xlabel("servo/flapping lag tau_f [s]")
    ax.set_ylabel("spectral radius of the one-period map")
    ax.set_title("Hover, wind and uncertainty off (tools/repro_linearise.py)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    Path(args.out).mkdir(parents=True, exist_ok=True)
    fig.savefig(Path(args.out) / "repro_linear_stability.png", dpi=120)
    print(f"wrote {Path(args.out) / 'repro_linear_stability.png'}")


if __name__ == "__main__":
    main()

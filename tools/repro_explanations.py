"""Tests of the three explanations in docs/REPRODUCTION.md ("Explanations, tested").

python tools/repro_explanations.py finite_time [--img docs/img]
    5(a): no wind, no uncertainty, no servo lag, hover reference with a 1 m step on every
    axis at t = 0: log10 ||e|| against t for FT, BS (and FT+DO). Finite-time convergence
    means FT reaches the numerical floor at a finite time; BS decays exponentially.
python tools/repro_explanations.py oracle [--seeds 100:200]
    5(b): FT+DO with ground truth fed forward instead of the HOSMDO estimate (default
    scenario): the full lumped disturbance (dF, dF', dF'' and dM of the plant's truth) versus
    only its external part (wind B_wind d_w and the Delta_V V term, with their derivatives;
    the Theta- and omega-dependent part of Delta left out), on the hard seeds 26, 38, 47, 65
    and the given seeds.
python tools/repro_explanations.py zeros [--gains studies/out/repro_gains]
    5(c): per seed 0-599, the transmission zeros of the plant linearised at hover (code's own
    derivative, central differences; inputs col, lon, lat, ped; outputs x, y, z, psi; wind
    off, Delta of the seed, tau_f of the scenario), and whether right-half-plane zeros predict
    the FT+DO divergences of studies/repro_gains.yaml at the paper's L_force = 10 (cells 1, 2).
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import scipy.linalg

from heli_ft_control.config import load_run_config
from heli_ft_control.control.observer import DisturbanceEstimateValue
from heli_ft_control.control.plugins import load_controller
from heli_ft_control.control.reference import ReferenceSample
from heli_ft_control.records import VehicleState
from heli_ft_control.sim.closed_loop import Components
from heli_sim.errors import Diverged
from heli_sim.plant import Plant
from heli_sim.wind import held_noise

ROOT = Path(__file__).resolve().parent.parent
HARD = (26, 38, 47, 65)


def base_cfg():
    return load_run_config(ROOT / "config" / "scenario.yaml")


# ---------------------------------------------------------------------- 5(a)
def finite_time(img: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cfg = base_cfg()
    cfg = replace(cfg, duration=10.0, plant=replace(cfg.plant, servo_lag=0.0, uncertainty=0.0,
                                                    wind=replace(cfg.plant.wind, enabled=False)))
    dt = cfg.control_period
    ref = ReferenceSample(0.0, np.zeros((5, 3)))
    ref.pos[0] = (1.0, 1.0, 1.0)
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    for mode in ("ft", "bs", "ft_do"):
        c = Components(cfg, mode)
        t_all, e_all = [], []
        u_prev = np.zeros(4)
        for k in range(cfg.steps):
            t = k * dt
            st = VehicleState.from_array(c.plant.s)
            est = c.observer.update(st, u_prev)
            e = np.linalg.norm(st.position - ref.pos[0])
            t_all.append(t)
            e_all.append(e)
            u_prev = c.controller.compute(t, st, ref, est if c.controller.uses_estimate else None)
            c.plant.step(u_prev, dt)
        e_all = np.maximum(np.array(e_all), 1e-300)
        floor = float(np.median(e_all[-200:]))
        hit = next((t_all[i] for i in range(len(e_all)) if np.all(e_all[i:] <= 10 * floor)), float("nan"))
        # slope of log10 e over 3-6 s (a straight line = exponential decay)
        sel = (np.array(t_all) >= 3.0) & (np.array(t_all) <= 6.0)
        slope = np.polyfit(np.array(t_all)[sel], np.log10(e_all[sel]), 1)[0]
        print(f"{mode:<6} ||e|| at t = 2, 4, 6, 8 s: " + ", ".join(f"{e_all[int(round(s / dt))]:.2e}" for s in (2, 4, 6, 8))
              + f" m; floor (median of the last 1 s) {floor:.2e} m, within 10x of it from t = {hit:.2f} s; "
              f"slope of log10||e|| over 3-6 s {slope:.2f} /s")
        ax.semilogy(t_all, e_all, label={"ft": "FT", "bs": "BS", "ft_do": "FT+DO"}[mode])
    ax.set_xlabel("t [s]")
    ax.set_ylabel("||e|| [m]")
    ax.set_title("1 m step on x, y, z; no wind, no uncertainty, no servo lag (5 ms control)", fontsize=9)
    ax.legend()
    fig.tight_layout()
    fig.savefig(img / "repro_finite_time.png", dpi=120)
    print(f"wrote {img / 'repro_finite_time.png'}")


# ---------------------------------------------------------------------- 5(b)
def external_part(plant: Plant, s: np.ndarray, u: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """(value, rate) of Delta[:, V] V + B_wind d_w, rows 0-5 (dF, dM)."""
    p = plant.data
    ds = plant.derivative(s, u, held_noise(p.q, p.noise_period, t))
    d_w = p.wind_mean + s[14:16]
    val = p.delta[:, 0:3] @ s[3:6] + p.B_wind @ d_w
    rate = p.delta[:, 0:3] @ ds[3:6] + p.B_wind @ ds[14:16]
    return val, rate


def run_oracle(seed: int, variant: str, part=None) -> str:
    """FT+DO with the truth fed forward: "full" (the plant's lumped truth) or, for any other
    variant, ``part(plant, s, u, t)`` -> (value, rate) of rows 0-5 (default: the external part)."""
    part = part or external_part
    cfg = base_cfg().with_seed(seed)
    c = Components(cfg, "ft_do")
    dt = cfg.control_period
    prev_rate = None
    zero = np.zeros(3)
    for k in range(cfg.steps):
        t = k * dt
        st = VehicleState.from_array(c.plant.s)
        if variant == "full":
            tr = c.plant.truth()
            est = DisturbanceEstimateValue(tr["force"], tr["force_rate"], tr["force_accel"], tr["moment"], zero, zero)
        else:
            val, rate = part(c.plant, c.plant.s, c.plant.last_u, t)
            acc = np.zeros(6) if prev_rate is None else (rate - prev_rate) / dt
            prev_rate = rate
            est = DisturbanceEstimateValue(val[0:3], rate[0:3], acc[0:3], val[3:6], zero, zero)
        try:
            c.plant.step(c.controller.compute(t, st, c.reference.sample(t), est), dt)
        except Diverged as exc:
            return f"diverged at t = {exc.time:.3f} s"
    return "ok"


def oracle(seeds: list[int]) -> None:
    for variant in ("full", "external"):
        res = {s: run_oracle(s, variant) for s in HARD}
        print(f"{variant:<9} hard seeds: " + "; ".join(f"{s}: {r}" for s, r in res.items()))
        res = {s: run_oracle(s, variant) for s in seeds}
        bad = [s for s, r in res.items() if r != "ok"]
        print(f"{variant:<9} seeds {seeds[0]}-{seeds[-1]}: diverged {len(bad)}/{len(seeds)} "
              f"(first: {', '.join(f'{s} ({res[s][12:]})' for s in bad[:8])})")


# ---------------------------------------------------------------------- 5(c)
def plant_zeros(seed: int) -> np.ndarray:
    cfg = base_cfg()
    pc = replace(cfg.plant, wind=replace(cfg.plant.wind, enabled=False))
    plant = Plant(pc, seed, 1.0)
    m = cfg.model
    col = -(m.m * m.g / m.m - m.g + 0.0) / m.Z_col     # hover: T/m = g, w = 0 -> col = 0
    law = load_controller("bs")
    law.reset(cfg.model, cfg.controller, cfg.control_period)
    u0 = law.compute(0.0, VehicleState.from_array(np.zeros(16)), ReferenceSample(0.0, np.zeros((5, 3))), None)
    u0 = np.array([u0[0] if np.isfinite(u0[0]) else col, 0.0, 0.0, 0.0])
    n = 14
    s0 = np.zeros(16)
    f = lambda s, u: plant.derivative(s, u, (0.0, 0.0))[:n]   # noqa: E731
    A = np.zeros((n, n))
    B = np.zeros((n, 4))
    h = 1e-6
    for j in range(n):
        e = np.zeros(16)
        e[j] = h
        A[:, j] = (f(s0 + e, u0) - f(s0 - e, u0)) / (2 * h)
    for j in range(4):
        e = np.zeros(4)
        e[j] = h
        B[:, j] = (f(s0, u0 + e) - f(s0, u0 - e)) / (2 * h)
    C = np.zeros((4, n))
    C[0, 0] = C[1, 1] = C[2, 2] = C[3, 8] = 1.0
    M = np.block([[A, B], [C, np.zeros((4, 4))]])
    N = np.block([[np.eye(n), np.zeros((n, 4))], [np.zeros((4, n + 4))]])
    z = scipy.linalg.eigvals(M, N)
    return z[np.isfinite(z) & (np.abs(z) < 1e6)]


def auc(pos: list[float], neg: list[float]) -> float:
    """Probability that a random positive scores above a random negative (ties count 1/2)."""
    if not pos or not neg:
        return float("nan")
    p, q = np.array(pos)[:, None], np.array(neg)[None, :]
    return float(np.mean((p > q) + 0.5 * (p == q)))


def zeros(gains: Path) -> None:
    import pyarrow.parquet as pq
    t = pq.read_table(gains / "runs.parquet").to_pylist()
    maxre = {}
    rhp = {}
    for s in range(600):
        z = plant_zeros(s)
        rz = z[z.real > 1e-6]
        maxre[s] = float(np.max(z.real)) if len(z) else float("nan")
        rhp[s] = rz
    with_rhp = [s for s in range(600) if len(rhp[s])]
    allr = np.concatenate([np.abs(rhp[s]) for s in with_rhp]) if with_rhp else np.zeros(0)
    print(f"seeds 0-599 with right-half-plane transmission zeros: {len(with_rhp)}/600; |z| of those zeros: "
          f"median {np.median(allr):.1f}, 5-95 % {np.percentile(allr, 5):.1f}-{np.percentile(allr, 95):.1f} rad/s"
          if len(allr) else "no right-half-plane zeros")
    print(f"seed 0 zeros (rad/s): {np.array2string(np.sort_complex(plant_zeros(0)), precision=1, max_line_width=200)}")
    for cell, name in ((1, "L_force 10, L_moment (10, 10, 20)"), (2, "L_force 10, L_moment (1, 1, 20)"), (0, "today")):
        div = {r["seed"]: r["diverged"] for r in t if r["cell"] == cell and r["controller"] == "ft_do"}
        fail = [s for s in div if div[s]]
        ok = [s for s in div if not div[s]]
        a = auc([maxre[s] for s in fail], [maxre[s] for s in ok])
        n_rhp_fail = sum(1 for s in fail if len(rhp[s]))
        n_rhp_ok = sum(1 for s in ok if len(rhp[s]))
        print(f"FT+DO at {name}: {len(fail)} of {len(div)} seeds diverged; with RHP zeros: {n_rhp_fail}/{len(fail)} "
              f"of the failing, {n_rhp_ok}/{len(ok)} of the others; AUC of max Re(zero) as a predictor of failure: {a:.3f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=["finite_time", "oracle", "zeros"])
    ap.add_argument("--img", default=str(ROOT / "docs" / "img"))
    ap.add_argument("--seeds", default="100:200", help="A:B, the non-hard seeds of the oracle test")
    ap.add_argument("--gains", default=str(ROOT / "studies" / "out" / "repro_gains"))
    args = ap.parse_args()
    if args.what == "finite_time":
        Path(args.img).mkdir(parents=True, exist_ok=True)
        finite_time(Path(args.img))
    elif args.what == "oracle":
        try:
            a, b = (int(x) for x in args.seeds.split(":"))
        except ValueError:
            sys.exit(f"--seeds must be A:B, got {args.seeds!r}")
        oracle(list(range(a, b)))
    else:
        if not (Path(args.gains) / "runs.parquet").exists():
            sys.exit(f"{args.gains}/runs.parquet is missing: run `study studies/repro_gains.yaml --jobs 1` first")
        zeros(Path(args.gains))


if __name__ == "__main__":
    main()

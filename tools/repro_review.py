"""The review's explanations of the second edition, re-measured (docs/REPRODUCTION.md, items 6 and 7).

python tools/repro_review.py windows [--seeds 100:300]
    FT/BS mean ||e|| per time window (before the 7 s switch, 7-9 s, 9-12 s, after 12 s), the
    default scenario, per seed; median of the per-seed ratios (diverged runs left out, counted).
python tools/repro_review.py oracle_parts [--seeds 100:112]
    FT+DO with one part of the plant's true lumped disturbance fed forward exactly instead of the
    HOSMDO estimate: the omega columns of Delta (Delta[:, omega] omega), the attitude columns
    (Delta[:, Theta] Theta), the velocity columns with the wind (Delta[:, V] V + B_wind d_w), or
    the servo-lag mismatch B (delta_bar - delta) of the moment. Value, analytic rate and the
    backward difference of the rate for the force; value for the moment (as the "full" oracle
    of tools/repro_explanations.py).
python tools/repro_review.py zeros_oracle [--seeds 100:200]
    Right-half-plane transmission zeros of the hover linearisation (tools/repro_explanations.py
    zeros) against the outcome of the full oracle and the omega-columns oracle, seed by seed.
python tools/repro_review.py floor
    The FT+DO error floor without any disturbance (no wind, no uncertainty, no servo lag, a 1 m
    step on every axis at t = 0, 20 s): median ||e|| of the last 2 s against the observer gain
    L_force and the control period.
python tools/repro_review.py bs_boundary [--seeds 100:140]
    BS per seed: the small-signal limit in tau_f of the hover linearisation with the seed's Delta
    (tools/repro_linearise.py, wind off), against the empirical boundary (the smallest tau_f of a
    0.005 s grid at which BS diverges, smoothed switch 2 s), with wind and without; Spearman rank
    correlation (scipy.stats).
python tools/repro_review.py ft_cycle
    FT at hover without wind or uncertainty, tau_f > 0: the amplitude of the residual oscillation
    (the closed-loop map iterated for 60 s from a 1e-3 offset; max |deviation| over the plant
    states in the last 10 s) against the amplitude a* at which the secant linearisation of the
    same map has spectral radius 1 (bisected in log a) and against the homogeneity estimate, a
    power law in tau_f fitted on the secant limits.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import scipy.stats

sys.path.insert(0, str(Path(__file__).resolve().parent))
import repro_explanations as rx  # noqa: E402
import repro_linearise as rl  # noqa: E402

from heli_ft_control.control.reference import ReferenceSample  # noqa: E402
from heli_ft_control.records import VehicleState  # noqa: E402
from heli_ft_control.sim import closed_loop  # noqa: E402
from heli_ft_control.sim.closed_loop import Components  # noqa: E402
from heli_sim.wind import held_noise  # noqa: E402

COLUMNS = {"omega": slice(6, 9), "attitude": slice(3, 6), "v_wind": slice(0, 3)}


def seed_range(text: str) -> list[int]:
    try:
        a, b = (int(x) for x in text.split(":"))
    except ValueError:
        sys.exit(f"--seeds must be A:B, got {text!r}")
    return list(range(a, b))


# ---------------------------------------------------------------------- item 6: time windows
WINDOWS = ((0.0, 7.0, "before 7 s"), (7.0, 9.0, "7-9 s"), (9.0, 12.0, "9-12 s"), (12.0, 30.01, "after 12 s"))


def windows(seeds: list[int]) -> None:
    cfg = rx.base_cfg()
    ratios = {w[2]: [] for w in WINDOWS}
    lost = 0
    for s in seeds:
        res = {m: closed_loop.run(cfg.with_seed(s), m, record=False) for m in ("ft", "bs")}
        if any(r.diverged is not None for r in res.values()):
            lost += 1
            continue
        e = {m: np.linalg.norm(r.position - r.reference, axis=1) for m, r in res.items()}
        t = res["ft"].t
        for a, b, name in WINDOWS:
            sel = (t >= a) & (t < b)
            ratios[name].append(float(np.mean(e["ft"][sel]) / np.mean(e["bs"][sel])))
    print(f"FT/BS mean ||e|| by time window, seeds {seeds[0]}-{seeds[-1]} ({len(seeds) - lost} with both "
          f"laws flying, {lost} left out):")
    for _, _, name in WINDOWS:
        r = np.array(ratios[name])
        print(f"  {name:<11} median {np.median(r):.3f}  (quartiles {np.percentile(r, 25):.3f}-{np.percentile(r, 75):.3f}; "
              f"FT better on {int(np.sum(r < 1))}/{len(r)})")


# ---------------------------------------------------------------------- item 7: oracle parts
def part(plant, s: np.ndarray, u: np.ndarray, t: float, which: str) -> tuple[np.ndarray, np.ndarray]:
    """(value, analytic rate) of one part of the lumped disturbance, rows 0-5 (dF earth, dM body)."""
    p = plant.data
    ds = plant.derivative(s, u, held_noise(p.q, p.noise_period, t))
    if which == "servo":
        val, rate = np.zeros(6), np.zeros(6)
        B = np.asarray(p.air.B)
        for r in range(3):
            val[3 + r] = B[r, 1] * (s[12] - u[1]) + B[r, 2] * (s[13] - u[2])
            rate[3 + r] = B[r, 1] * ds[12] + B[r, 2] * ds[13]
        return val, rate
    cols = COLUMNS[which]
    idx = np.arange(3, 12)[cols]
    val = p.delta[:, cols] @ s[idx]
    rate = p.delta[:, cols] @ ds[idx]
    if which == "v_wind":
        val = val + p.B_wind @ (p.wind_mean + s[14:16])
        rate = rate + p.B_wind @ ds[14:16]
    return val, rate


def run_part(seed: int, which: str) -> str:
    """The oracle of tools/repro_explanations.py with one part (or "full") fed forward."""
    return rx.run_oracle(seed, which, part=lambda plant, s, u, t: part(plant, s, u, t, which))


def oracle_parts(seeds: list[int]) -> dict[str, dict[int, str]]:
    out = {}
    for which in ("omega", "attitude", "v_wind", "servo"):
        res = {s: run_part(s, which) for s in seeds}
        bad = [s for s, r in res.items() if r != "ok"]
        times = [float(res[s].split("= ")[1].split()[0]) for s in bad]
        when = f"; t = {min(times):.2f}-{max(times):.2f} s" if times else ""
        first = seeds[:12]
        print(f"{which:<9} fed forward alone, seeds {seeds[0]}-{seeds[-1]}: diverged {len(bad)}/{len(seeds)}{when}"
              f" (seeds {first[0]}-{first[-1]}: {sum(res[s] != 'ok' for s in first)}/{len(first)})")
        out[which] = res
    return out


def zeros_oracle(seeds: list[int]) -> None:
    rhp = {s: bool(np.any(rx.plant_zeros(s).real > 1e-6)) for s in seeds}
    for which in ("full", "omega"):
        res = {s: run_part(s, which) != "ok" for s in seeds}
        for has in (True, False):
            grp = [s for s in seeds if rhp[s] == has]
            print(f"oracle {which:<5}: seeds {'with' if has else 'without'} RHP zeros: {len(grp)}, of which diverged "
                  f"{sum(res[s] for s in grp)}")


# ---------------------------------------------------------------------- item 7: FT+DO error floor
def floor_run(L: float, dt: float, duration: float = 20.0) -> float:
    cfg = rx.base_cfg()
    cfg = replace(cfg, duration=duration, control_period=dt,
                  plant=replace(cfg.plant, servo_lag=0.0, uncertainty=0.0, integration_step=min(cfg.plant.integration_step, dt),
                                wind=replace(cfg.plant.wind, enabled=False)),
                  observer=replace(cfg.observer, L_force=(L, L, L)))
    c = Components(cfg, "ft_do")
    ref = ReferenceSample(0.0, np.zeros((5, 3)))
    ref.pos[0] = (1.0, 1.0, 1.0)
    u = np.zeros(4)
    tail = int(round(2.0 / dt))
    e = np.zeros(cfg.steps)
    for k in range(cfg.steps):
        st = VehicleState.from_array(c.plant.s)
        est = c.observer.update(st, u)
        e[k] = np.linalg.norm(st.position - ref.pos[0])
        u = c.controller.compute(k * dt, st, ref, est)
        c.plant.step(u, dt)
    return float(np.median(e[-tail:]))


def floor() -> None:
    Ls = (0.1, 1.0, 10.0, 100.0)
    dts = (0.01, 0.005, 0.002, 0.001)
    table = {(L, dt): floor_run(L, dt) for L in Ls for dt in dts}
    print("FT+DO error floor, median ||e|| of the last 2 s [m] (no wind, no uncertainty, no servo lag, 1 m step at t = 0):")
    print("| L_force | " + " | ".join(f"T = {dt * 1e3:g} ms" for dt in dts) + " | slope d log floor / d log T |")
    print("|---|" + "---|" * (len(dts) + 1))
    for L in Ls:
        f = np.array([table[L, dt] for dt in dts])
        slope = np.polyfit(np.log(dts), np.log(f), 1)[0]
        print(f"| {L:g} | " + " | ".join(f"{v:.2e}" for v in f) + f" | {slope:.2f} |")
    for dt in dts:
        f = np.array([table[L, dt] for L in Ls])
        print(f"  T = {dt * 1e3:g} ms: slope d log floor / d log L_force {np.polyfit(np.log(Ls), np.log(f), 1)[0]:.2f}")


# ---------------------------------------------------------------------- item 7: BS boundary per seed
def linear_limit(seed: int, uncertainty: float) -> float:
    def rho(tf: float) -> float:
        f = rl.LoopMap("bs", tf, seed=seed, uncertainty=uncertainty)
        x = rl.fixed_point(f, f.x0())
        return float(np.max(np.abs(np.linalg.eigvals(rl.jacobian(f, x, 1e-6)))))
    grid = np.linspace(0.005, 0.2, 40)
    prev = None
    for tf in grid:
        if rho(tf) >= 1.0:
            if prev is None:
                return float("nan")
            a, b = prev, tf
            for _ in range(12):
                m = 0.5 * (a + b)
                a, b = (m, b) if rho(m) < 1.0 else (a, m)
            return 0.5 * (a + b)
        prev = tf
    return float("nan")


def empirical_limit(seed: int, wind: bool, grid: np.ndarray) -> float:
    cfg = rx.base_cfg().with_seed(seed)
    cfg = replace(cfg, reference=replace(cfg.reference, smooth_switch=2.0))
    for tf in grid:
        c = replace(cfg, plant=replace(cfg.plant, servo_lag=float(tf), wind=replace(cfg.plant.wind, enabled=wind)))
        if closed_loop.run(c, "bs", record=False).diverged is not None:
            return float(tf)
    return float("nan")


def bs_boundary(seeds: list[int]) -> None:
    unc = rx.base_cfg().plant.uncertainty
    grid = np.round(np.arange(0.02, 0.2001, 0.005), 4)
    lin = np.array([linear_limit(s, unc) for s in seeds])
    for wind in (False, True):
        emp = np.array([empirical_limit(s, wind, grid) for s in seeds])
        ok = np.isfinite(lin) & np.isfinite(emp)
        rho, p = scipy.stats.spearmanr(lin[ok], emp[ok])
        print(f"BS, wind {'on ' if wind else 'off'}: seeds {seeds[0]}-{seeds[-1]}: Spearman rho {rho:.3f} (p {p:.1e}, "
              f"{int(ok.sum())} seeds); linear limit median {np.nanmedian(lin):.4f} s "
              f"({np.nanmin(lin):.4f}-{np.nanmax(lin):.4f}), empirical median {np.nanmedian(emp):.4f} s "
              f"({np.nanmin(emp):.4f}-{np.nanmax(emp):.4f}); empirical - linear median {np.nanmedian(emp - lin):+.4f} s")
    print("  seed  linear  empirical(wind off)")
    emp0 = [empirical_limit(s, False, grid) for s in seeds[:8]]
    for s, a, b in zip(seeds[:8], lin[:8], emp0):
        print(f"  {s:>4}  {a:.4f}  {b:.3f}")


# ---------------------------------------------------------------------- item 7: FT limit cycle
def secant_amplitude(tf: float) -> float:
    """a at which the secant-linearised FT map at tau_f has spectral radius 1 (bisection in log a)."""
    f = rl.LoopMap("ft", tf)
    x = rl.fixed_point(f, f.x0())

    def rho(a: float) -> float:
        return float(np.max(np.abs(np.linalg.eigvals(rl.jacobian(f, x, a)))))
    lo, hi = -15.0, -1.5           # log10 a: unstable (rho > 1) at small a, stable at large a
    if rho(10 ** lo) < 1.0:
        return float("nan")
    if rho(10 ** hi) >= 1.0:
        return float("inf")
    for _ in range(40):
        m = 0.5 * (lo + hi)
        lo, hi = (m, hi) if rho(10 ** m) >= 1.0 else (lo, m)
    return 10 ** (0.5 * (lo + hi))


def cycle_amplitude(tf: float, seconds: float = 60.0) -> tuple[float, float, str]:
    """(max |x - x*| over the 14 plant states, max |P - P*| [m], the state with the largest
    deviation) over the last 10 s of the map iterated from a 1e-3 m offset on x, y, z."""
    f = rl.LoopMap("ft", tf)
    x_star = rl.fixed_point(f, f.x0())
    x = x_star.copy()
    x[0:3] += 1e-3
    n = int(round(seconds / f.dt))
    tail = int(round(10.0 / f.dt))
    dev = np.zeros(14)
    for k in range(n):
        x = f(x)
        if not np.all(np.isfinite(x)) or np.max(np.abs(x[:14])) > 10.0:
            return float("inf"), float("inf"), "-"
        if k >= n - tail:
            dev = np.maximum(dev, np.abs(x[:14] - x_star[:14]))
    return float(dev.max()), float(dev[:3].max()), rl.NAMES[int(np.argmax(dev))]


def ft_cycle() -> None:
    taus = (0.005, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06)
    pred = np.array([secant_amplitude(tf) for tf in taus])
    sims = [cycle_amplitude(tf) for tf in taus]
    fit = lambda y: np.polyfit(np.log(taus), np.log(y), 1)[0]   # noqa: E731
    print(f"power law in tau_f: secant a* ~ tau_f^{fit(pred):.2f}; simulated max state deviation ~ tau_f^"
          f"{fit([a for a, _, _ in sims]):.2f}; simulated position amplitude ~ tau_f^{fit([p for _, p, _ in sims]):.2f}")
    print("| tau_f [s] | a* (secant, spectral radius 1) | simulated max state deviation (state) | ratio | simulated position amplitude [m] |")
    print("|---|---|---|---|---|")
    for tf, a, (amp, pos, name) in zip(taus, pred, sims):
        print(f"| {tf:g} | {a:.2e} | {amp:.2e} ({name}) | {amp / a:.0f} | {pos:.2e} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=["windows", "oracle_parts", "zeros_oracle", "floor", "bs_boundary", "ft_cycle"])
    ap.add_argument("--seeds", default=None, help="A:B (default depends on the test)")
    args = ap.parse_args()
    default = {"windows": "100:300", "oracle_parts": "100:112", "zeros_oracle": "100:200", "bs_boundary": "100:140"}
    seeds = seed_range(args.seeds or default.get(args.what, "0:1"))
    if args.what == "windows":
        windows(seeds)
    elif args.what == "oracle_parts":
        oracle_parts(seeds)
    elif args.what == "zeros_oracle":
        zeros_oracle(seeds)
    elif args.what == "floor":
        floor()
    elif args.what == "bs_boundary":
        bs_boundary(seeds)
    else:
        ft_cycle()


if __name__ == "__main__":
    main()

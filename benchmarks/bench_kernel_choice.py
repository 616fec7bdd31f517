"""Why the fast core is numba and not numpy over a batch of seeds: the plant's RK4 both ways.

python benchmarks/bench_kernel_choice.py
Times one RK4 step of the plant (4 derivative evaluations) per seed: the compiled scalar
kernel (heli_sim.plant.rk4_step, one seed at a time) against the same equations written
with numpy arrays of shape (N,) per state component, stepping N seeds at once. CPU time
of this process (less sensitive to a loaded machine than wall time).
"""
from __future__ import annotations

import time

import numpy as np

from heli_sim.dynamics import N_STATE, rk4_step
from heli_sim.plant import Plant, PlantConfig


def numpy_derivative(s, u, qw, delta, Bw, dc, m, tau_f, tau_c, rho):
    """The plant derivative (heli_sim.plant docstring) for N seeds at once: s (16, N), delta (N, 6, 9)."""
    phi, th, psi = s[6], s[7], s[8]
    p, q, r = s[9], s[10], s[11]
    sf, cf, st, ct, sp, cp = np.sin(phi), np.cos(phi), np.sin(th), np.cos(th), np.sin(psi), np.cos(psi)
    Re3 = np.array([cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct])
    w = (Re3 * s[3:6]).sum(axis=0)
    thrust = -m.g + m.Z_w * w + m.Z_col * u[0]
    d = np.einsum("nij,jn->in", delta, s[3:12]) + Bw @ (dc[:, None] + s[14:16])
    omega = s[9:12]
    Jw = m.J @ omega
    gy = m.Jinv @ np.cross(omega, Jw, axis=0)
    ubar = np.array([np.broadcast_to(u[0], p.shape), s[12], s[13], np.broadcast_to(u[3], p.shape)])
    ds = np.empty_like(s)
    ds[0:3] = s[3:6]
    ds[3:6] = Re3 * thrust + d[0:3]
    ds[5] += m.g
    sq = sf * q + cf * r
    ds[6], ds[7], ds[8] = p + sq * st / ct, cf * q - sf * r, sq / ct
    ds[9:12] = -gy + m.A @ omega + m.B @ ubar + d[3:6]
    ds[12] = -q + (u[1] - s[12]) / tau_f
    ds[13] = -p + (u[2] - s[13]) / tau_f
    ds[14:16] = -s[14:16] / tau_c + rho * qw
    return ds


def main() -> None:
    cfg = PlantConfig(servo_lag=0.01)
    plant = Plant(cfg, 0, 2.0)
    m, h, steps = cfg.model, cfg.integration_step, 200
    u = np.array([0.001, 0.0, 0.0, 0.0])
    s, work = np.zeros(N_STATE), np.zeros((5, N_STATE))
    rk4_step(s, u, 0.0, 1, plant.data, work)
    t0 = time.process_time()
    for _ in range(50):
        s[:] = 0.0
        rk4_step(s, u, 0.0, steps, plant.data, work)
    scalar = (time.process_time() - t0) / (50 * steps)
    print(f"numba, one seed at a time:      {scalar * 1e9:8.0f} ns per seed-step")
    for n in (1, 10, 100, 1000):
        delta = np.random.default_rng(0).uniform(-0.5, 0.5, size=(n, 6, 9))
        Bw, dc = np.asarray(m.B_wind), np.array(cfg.wind.mean)
        x = np.zeros((N_STATE, n))
        qw = np.zeros((2, 1))
        args = (delta, Bw, dc, m, cfg.servo_lag, cfg.wind.tau_c, cfg.wind.rho)
        reps = max(2, 2000 // n)
        t0 = time.process_time()
        for _ in range(reps):
            k1 = numpy_derivative(x, u, qw, *args)
            k2 = numpy_derivative(x + 0.5 * h * k1, u, qw, *args)
            k3 = numpy_derivative(x + 0.5 * h * k2, u, qw, *args)
            k4 = numpy_derivative(x + h * k3, u, qw, *args)
            x = x + h / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)
        per = (time.process_time() - t0) / (reps * n)
        print(f"numpy, batch of {n:>4} seeds:     {per * 1e9:8.0f} ns per seed-step  ({per / scalar:5.1f}x numba)")


if __name__ == "__main__":
    main()

"""The environment's compiled step: the plant kernels, the guard, the sensors and the
reference of the closed loop (heli_ft_control.sim.kernel), in the same order, one call per
control period."""
from __future__ import annotations

from heli_ft_control.control.reference import reference_eval
from heli_sim.dynamics import OK, guard, measure, rk4_step
from heli_sim.jit import kernel

N_OBS = 30          # measured P, V, Theta, omega (12); P_d and 4 derivatives (15); psi_d and 2 derivatives (3)


@kernel
def observe(s, k, dt, p, ref_params, ref, yaw, obs):
    """obs <- [measurement of step k (12), P_d(k dt) rows 0..4 (15), yaw reference (3)]."""
    y = measure(s, k, p)
    reference_eval(k * dt, ref_params, ref, yaw)
    for i in range(12):
        obs[i] = y[i]
    for d in range(5):
        for i in range(3):
            obs[12 + 3 * d + i] = ref[d, i]
    for i in range(3):
        obs[27 + i] = yaw[i]


@kernel
def env_step(plant, k, dt, ref_params, ref, yaw, obs, out):
    """Hold plant.u over control period k (a CompiledPlant: Plant.compiled; its clock
    advanced), then observe step k + 1.

    out <- [new plant time, guard code, ||P - P_d|| at step k + 1 (true position)]."""
    s, p = plant.s, plant.data
    t_new = rk4_step(s, plant.u, plant.clock[0], plant.n, p, plant.work)
    plant.clock[0] = t_new
    code = guard(s, p)
    out[0] = t_new
    out[1] = code
    if code != OK:
        out[2] = 0.0
        return
    observe(s, k + 1, dt, p, ref_params, ref, yaw, obs)
    e = 0.0
    for i in range(3):
        d = s[i] - ref[0, i]
        e += d * d
    out[2] = e ** 0.5

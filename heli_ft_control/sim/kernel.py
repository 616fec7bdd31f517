"""The compiled closed loop of the built-in laws: the same kernels, in the same order, as
the ROS graph and the Python loop of ``closed_loop`` (docs/MODEL.md, "Fast core").

Step k (t_k = k T_c):
  reference ref_k; observer estimate_k from state_k and u_{k-1};
  controller u_k from state_k, ref_k, estimate_k; plant integrates [t_k, t_k+1] with u_k.
"""
from __future__ import annotations

import numpy as np

from heli_ft_control.control.controllers import D_SAT, control_step
from heli_ft_control.control.observer import observer_step
from heli_ft_control.control.reference import reference_eval
from heli_sim.dynamics import N_TRUTH, OK, disturbance_truth, guard, measure, rk4_step
from heli_sim.jit import kernel

# who ended a run early
FINISHED, CONTROLLER_GUARD, PLANT_GUARD = 0, 1, 2


@kernel
def closed_loop(plant, obs, law, ref_params, n_steps, record, out):
    """Run n_steps control periods of the CompiledPlant ``plant`` (Plant.compiled, for the
    law's period), the CompiledObserver ``obs`` (DisturbanceObserver.compiled) and the
    CompiledLaw ``law`` (TrackingLaw.compiled), fresh from their reset, in place: at the end
    plant.s is the state the run ended in and plant.clock the plant's time. ``out`` is a
    tuple of arrays with n_steps + 1 rows: t, P, P_d, V, Theta, omega, u, zF, dF, zM, dM, y
    (the last nine only written if record; y: the 12 numbers the laws read, the sensors'
    measurement or the state).

    Returns (samples written, commands written, who ended the run, guard code, guard value,
    time of the end, steps whose command the law clipped)."""
    t_out, P_out, Pd_out, V_out, E_out, W_out, U_out, zF_out, dF_out, zM_out, dM_out, Y_out = out
    s, work, data, substeps = plant.s, plant.work, plant.data, plant.n
    air, dt = obs.air, law.dt
    z, obs_gains, prev = obs.z, obs.gains, obs.prev
    t_plant = plant.clock[0]
    started = obs.started[0]
    u_prev = np.zeros(4)
    u = np.zeros(4)
    ref = np.zeros((5, 3))
    yaw_ref = np.zeros(3)
    est = np.zeros((6, 3))
    diag = law.diag
    truth = np.zeros(N_TRUTH)
    clipped = 0
    for k in range(n_steps + 1):
        t = k * dt
        reference_eval(t, ref_params, ref, yaw_ref)
        y = measure(s, k, data)          # what observer and controller read (s itself without sensors)
        started = observer_step(z, obs_gains, prev, started, y[3:6], y[6:9], y[9:12], u_prev, dt, air)
        obs.started[0] = started
        for i in range(3):
            for j in range(3):
                est[j, i] = z[1 + j, i]
                est[3 + j, i] = z[1 + j, 3 + i]
        t_out[k] = t
        P_out[k] = s[0:3]
        Pd_out[k] = ref[0]
        if record:
            if k == 0:
                disturbance_truth(s, u_prev, t_plant, data, truth, work[0])
            V_out[k], E_out[k], W_out[k] = s[3:6], s[6:9], s[9:12]
            zF_out[k], zM_out[k] = est[0], est[3]
            dF_out[k], dM_out[k] = truth[0:3], truth[3:6]
            Y_out[k] = y[0:12]
        if k == n_steps:
            return k + 1, k, FINISHED, 0, 0.0, t, clipped
        code, value = control_step(law, t, y[0:3], y[3:6], y[6:9], y[9:12], ref, yaw_ref, est, u)
        if code != OK:
            return k + 1, k, CONTROLLER_GUARD, code, value, t, clipped
        if diag[D_SAT] > 0.0:
            clipped += 1
        if record:
            U_out[k] = u
        t_plant = rk4_step(s, u, t_plant, substeps, data, work)
        plant.clock[0] = t_plant
        code = guard(s, data)
        if code != OK:
            return k + 1, k + 1, PLANT_GUARD, code, 0.0, t_plant, clipped
        if record:
            disturbance_truth(s, u, t_plant, data, truth, work[0])
        u_prev[:] = u
    return 0, 0, FINISHED, 0, 0.0, 0.0, clipped

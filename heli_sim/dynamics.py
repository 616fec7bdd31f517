"""The plant's compiled kernels: its dynamics, the RK4 step, the measurement, the guard and
the ground-truth disturbance (heli_sim.plant's ``Plant`` and both closed loops call them).

State s (16): P (3, earth NED) [m], V (3, earth) [m/s], Theta = [phi, theta, psi] [rad],
omega = [p, q, r] (body) [rad/s], flapping [lon, lat] [rad], wind d_r (2, body) [m/s].

Dynamics (docs/MODEL.md, "Plant"; paper eqs. 1-11, 54, 55):
  dP = V
  dV = g e3 + R e3 (-g + Z_w w + Z_col d_col) + dF,     w = (R^T V)_z
  dTheta = Psi omega
  domega = -J^-1 (omega x J omega) + A omega + B u_bar + dM,   u_bar = [col, f_lon, f_lat, ped]
  tau_f df_lon = -tau_f q - f_lon + d_lon ,  tau_f df_lat = -tau_f p - f_lat + d_lat
  [dF; dM] = Delta [V; Theta; omega] + B_wind (d_c + d_r)
integrated by fixed-step RK4 with the command held: ``derivative``, ``rk4_step``,
``measure``, ``guard``, ``disturbance_truth`` and ``truth_update`` work on one run's
``PlantData``.
"""
from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from heli_sim.actuators import actuator_step
from heli_sim.disturbances import F_FORCE_SCALE, F_PAYLOAD, apply_faults, extra_wind
from heli_sim.jit import kernel
from heli_sim.kinematics import euler_rates, gyroscopic, rotation
from heli_sim.model import angular_accel, translational_accel
from heli_sim.sensors import sensor_update
from heli_sim.wind import held_noise

N_STATE = 16
N_TRUTH = 14      # dF (3), dM (3), dF' (3), dM' (3), wind d_w (2)

# guard codes returned by ``guard``
OK, NOT_FINITE, ROLL, PITCH, POSITION = 0, 1, 2, 3, 4

# Everything the plant kernels need of one run.
PlantData = namedtuple("PlantData", "air delta B_wind wind_mean servo_lag wind_on tau_c rho noise_period q h "
                                    "guard_angle guard_position scaled force_scale Jp Jpinv moment_scale "
                                    "act_on act_pos act_rate act_bw act_state act_u act_count "
                                    "sens_on sens_sigma sens_bias sens_latency sens_period sens_noise sens_ring sens_y "
                                    "dist_on dist_table dist_period dist_now flt_on flt flt_state flt_after")

# The plant as a compiled caller works on it (Plant.compiled): the state s, the held command
# u (both written in place), the RK4 substeps n of one control period, the plant data, the
# RK4 scratch, and clock (float64[1]): the plant's time, which the caller advances in place.
CompiledPlant = namedtuple("CompiledPlant", "s u n data work clock")


@kernel(inline=True)
def lumped_disturbance(delta, B_wind, i, s, d_w):
    """Row i of Delta [V; Theta; omega] + B_wind d_w: dF (i < 3, earth) or dM (body); d_w = d_c + d_r."""
    acc = 0.0
    for j in range(9):
        acc += delta[i, j] * s[3 + j]
    return acc + B_wind[i, 0] * d_w[0] + B_wind[i, 1] * d_w[1]


@kernel(inline=True)
def derivative(s, u, qw, p, ds):
    """ds/dt (into ds) for state s, command u = [col, lon, lat, ped] held, wind noise qw."""
    V = (s[3], s[4], s[5])
    phi, theta, psi = s[6], s[7], s[8]
    omega = (s[9], s[10], s[11])
    if p.servo_lag > 0.0:
        f_lon, f_lat = s[12], s[13]
    else:
        f_lon, f_lat = u[1], u[2]
    # the lumped disturbances first, into the dV and domega slots (reading s before ds is written)
    delta, B_wind = p.delta, p.B_wind
    if p.dist_on:
        d_w = (p.wind_mean[0] + s[14] + p.dist_now[0], p.wind_mean[1] + s[15] + p.dist_now[1])
    else:
        d_w = (p.wind_mean[0] + s[14], p.wind_mean[1] + s[15])
    for i in range(3):
        ds[3 + i] = lumped_disturbance(delta, B_wind, i, s, d_w)
        ds[9 + i] = lumped_disturbance(delta, B_wind, 3 + i, s, d_w)
    a = translational_accel(p.air, rotation(phi, theta, psi), V, u[0])
    dTheta = euler_rates(phi, theta, omega[0], omega[1], omega[2])
    dw = angular_accel(p.air, omega, (u[0], f_lon, f_lat, u[3]))
    if p.scaled:
        # payload: the identified force and moment act on the vehicle's own m and J
        ms, S = p.force_scale, p.moment_scale
        if p.flt_on and p.flt_state[F_PAYLOAD] > 0.0:
            ms = p.flt_state[F_FORCE_SCALE]
        a = (ms * a[0], ms * a[1], p.air.g + ms * (a[2] - p.air.g))
        gi = gyroscopic(p.air.J, p.air.Jinv, omega)
        gp = gyroscopic(p.Jp, p.Jpinv, omega)
        r0, r1, r2 = dw[0] + gi[0], dw[1] + gi[1], dw[2] + gi[2]
        dw = (-gp[0] + S[0, 0] * r0 + S[0, 1] * r1 + S[0, 2] * r2,
              -gp[1] + S[1, 0] * r0 + S[1, 1] * r1 + S[1, 2] * r2,
              -gp[2] + S[2, 0] * r0 + S[2, 1] * r1 + S[2, 2] * r2)
    for i in range(3):
        ds[i] = V[i]
        ds[3 + i] = a[i] + ds[3 + i]
        ds[6 + i] = dTheta[i]
        ds[9 + i] = dw[i] + ds[9 + i]
    if p.servo_lag > 0.0:
        ds[12] = -omega[1] + (u[1] - f_lon) * (1.0 / p.servo_lag)
        ds[13] = -omega[0] + (u[2] - f_lat) * (1.0 / p.servo_lag)
    else:
        ds[12] = 0.0
        ds[13] = 0.0
    if p.wind_on:
        ds[14] = -s[14] * (1.0 / p.tau_c) + p.rho * qw[0]
        ds[15] = -s[15] * (1.0 / p.tau_c) + p.rho * qw[1]
    else:
        ds[14] = 0.0
        ds[15] = 0.0


@kernel
def rk4_step(s, u, t, n, p, work):
    """Integrate s in place over n RK4 steps of p.h from time t, u held; returns the new time.

    ``work`` is a (5, 16) scratch array (k1..k4 and the stage state). With the actuators on,
    the servos advance once from u (heli_sim/actuators.py) and their positions are held."""
    h = p.h
    ua = p.act_u
    if p.act_on:
        actuator_step(p.act_pos, p.act_rate, p.act_bw, p.act_state, u, n * h, ua, p.act_count)
    else:
        for j in range(4):
            ua[j] = u[j]
    if p.flt_on:
        apply_faults(p.flt, p.flt_state, t, ua, p.Jp, p.Jpinv, p.moment_scale, p.flt_after)
    k1, k2, k3, k4, x = work[0], work[1], work[2], work[3], work[4]
    for i in range(n):
        qw = held_noise(p.q, p.noise_period, t + i * h)
        if p.dist_on:
            p.dist_now[0], p.dist_now[1], p.dist_now[2], p.dist_now[3] = extra_wind(p.dist_table, p.dist_period,
                                                                                    t + i * h)
        derivative(s, ua, qw, p, k1)
        for j in range(N_STATE):
            x[j] = s[j] + 0.5 * h * k1[j]
        derivative(x, ua, qw, p, k2)
        for j in range(N_STATE):
            x[j] = s[j] + 0.5 * h * k2[j]
        derivative(x, ua, qw, p, k3)
        for j in range(N_STATE):
            x[j] = s[j] + h * k3[j]
        derivative(x, ua, qw, p, k4)
        for j in range(N_STATE):
            s[j] = s[j] + h / 6.0 * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j])
    if p.servo_lag <= 0.0:
        s[12], s[13] = ua[1], ua[2]
    return np.rint((t + n * h) / h) * h


@kernel
def measure(s, k, p):
    """What the controller and the observer read at step k: p.sens_y (14: the measured position,
    velocity, Euler angles, rates, then the true flapping) when the sensors are on, else s."""
    if not p.sens_on:
        return s
    sensor_update(s, k, p.sens_sigma, p.sens_bias, p.sens_latency, p.sens_period, p.sens_noise, p.sens_ring, p.sens_y)
    p.sens_y[12] = s[12]
    p.sens_y[13] = s[13]
    return p.sens_y


@kernel
def guard(s, p):
    """OK, or the first guard the state violates (NOT_FINITE, ROLL, PITCH, POSITION)."""
    for j in range(N_STATE):
        if not math.isfinite(s[j]):
            return NOT_FINITE
    if abs(s[6]) > p.guard_angle:
        return ROLL
    if abs(s[7]) > p.guard_angle:
        return PITCH
    if max(abs(s[0]), abs(s[1]), abs(s[2])) > p.guard_position:
        return POSITION
    return OK


@kernel
def disturbance_truth(s, u, t, p, out, ds):
    """The disturbances an observer with the nominal model and the commanded u sees (into out).

    dF, and dM + B (u_bar - u) (servo-lag mismatch), their analytic time derivatives, and
    the wind d_w; layout of N_TRUTH. ``ds`` is scratch for the state derivative."""
    ex0, ex1, sx0, sx1 = 0.0, 0.0, 0.0, 0.0
    if p.dist_on:
        ex0, ex1, sx0, sx1 = extra_wind(p.dist_table, p.dist_period, t)
        p.dist_now[0], p.dist_now[1], p.dist_now[2], p.dist_now[3] = ex0, ex1, sx0, sx1
    derivative(s, u, held_noise(p.q, p.noise_period, t), p, ds)
    B = p.air.B
    lag = p.servo_lag > 0.0
    for i in range(6):
        rate = 0.0
        for j in range(9):
            rate += p.delta[i, j] * ds[3 + j]
        rate += p.B_wind[i, 0] * ds[14] + p.B_wind[i, 1] * ds[15]
        if p.dist_on:
            rate += p.B_wind[i, 0] * sx0 + p.B_wind[i, 1] * sx1
            d = lumped_disturbance(p.delta, p.B_wind, i, s, (p.wind_mean[0] + s[14] + ex0, p.wind_mean[1] + s[15] + ex1))
        else:
            d = lumped_disturbance(p.delta, p.B_wind, i, s, (p.wind_mean[0] + s[14], p.wind_mean[1] + s[15]))
        if i >= 3 and lag:
            r = i - 3
            d += B[r, 1] * (s[12] - u[1]) + B[r, 2] * (s[13] - u[2])
            rate += B[r, 1] * ds[12] + B[r, 2] * ds[13]
        out[i] = d
        out[6 + i] = rate
    out[12] = p.wind_mean[0] + s[14] + ex0
    out[13] = p.wind_mean[1] + s[15] + ex1


@kernel
def truth_update(s, u, t, p, out, ds, prev_rate, accel, have_prev, dt):
    """disturbance_truth into out, then the second derivatives (accel, 6) as the backward
    difference of the analytic first derivative over dt (when a previous rate is known);
    prev_rate takes the new rate. Plant.update_truth in one call."""
    disturbance_truth(s, u, t, p, out, ds)
    if have_prev:
        for i in range(6):
            accel[i] = (out[6 + i] - prev_rate[i]) / dt
    for i in range(6):
        prev_rate[i] = out[6 + i]


def guard_reason(code: int, s) -> str:
    """The message of a plant guard code."""
    if code == NOT_FINITE:
        return "state is not finite"
    if code == ROLL:
        return f"|roll| = {math.degrees(abs(s[6])):.1f} deg beyond the guard"
    if code == PITCH:
        return f"|pitch| = {math.degrees(abs(s[7])):.1f} deg beyond the guard"
    return "position beyond the guard"

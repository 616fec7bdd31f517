"""A cascaded PD tracking law for the heli_ft_control helicopter, in plain Python (math only).

Outer loop (earth NED): desired acceleration = reference acceleration (feed-forward)
+ PD on the position and velocity errors, tilt-limited. Minus gravity it is the specific
force the rotor must produce: its direction gives the desired roll and pitch, its
projection on the body z axis the collective (gravity compensated, heave damping
cancelled). Inner loop: PD on roll, pitch and yaw (yaw with the reference's rate and
acceleration fed forward), turned into body angular accelerations and inverted through
the nominal moment model (A omega + B u) into the cyclic and pedal commands.

Nothing here knows ROS or the testbed: the node (node.py) and the in-process plugin
(plugin.py) call the very same ``CascadedPD.command`` with the same numbers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

# Nominal model of the testbed's helicopter (its defaults; the parameter file may override
# them under /** as model.*). Units: docs/PARAMETERS.md of heli_ft_control.
MODEL_DEFAULTS = {
    "g": 9.81, "Z_w": -0.7, "Z_col": -49.0, "tau": 0.1,
    "L_b": 100.0, "L_a": 10.0, "M_b": 5.0, "M_a": 60.0, "N_r": -2.0,
    "L_lon": 20.0, "L_lat": 200.0, "M_lon": 120.0, "M_lat": 10.0, "N_col": 15.0, "N_ped": 100.0,
}


@dataclass
class Gains:
    kp_pos: tuple = (4.0, 4.0, 4.0)
    kd_pos: tuple = (4.0, 4.0, 4.0)
    kp_att: float = 100.0                # roll/pitch [1/s^2]
    kd_att: float = 20.0                 # [1/s]
    kp_yaw: float = 25.0
    kd_yaw: float = 10.0
    max_tilt_accel: float = 12.0          # |horizontal desired acceleration| limit [m/s^2]
    command_limit: float = 1.0           # |u| clip [rad]


def _clip(x: float, lim: float) -> float:
    return lim if x > lim else -lim if x < -lim else x


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class CascadedPD:
    """u = command(state, reference): [collective, longitudinal, lateral, pedal] in rad."""

    def __init__(self, model: dict | None = None, gains: Gains | None = None) -> None:
        m = dict(MODEL_DEFAULTS)
        m.update(model or {})
        self.m = m
        self.gains = gains or Gains()
        det = m["L_lon"] * m["M_lat"] - m["L_lat"] * m["M_lon"]
        # inverse of the cyclic block [[L_lon, L_lat], [M_lon, M_lat]]
        self.b2inv = (m["M_lat"] / det, -m["L_lat"] / det, -m["M_lon"] / det, m["L_lon"] / det)

    def command(self, position, velocity, euler, omega, ref_pos, ref_vel, ref_acc,
                yaw_d: float, yaw_rate_d: float, yaw_acc_d: float) -> tuple[float, float, float, float]:
        # plain floats whatever the caller passes (numpy arrays, message fields): the same
        # arithmetic, bit for bit, in the node and in the plugin
        position, velocity, euler, omega = ([float(v) for v in x] for x in (position, velocity, euler, omega))
        ref_pos, ref_vel, ref_acc = ([float(v) for v in x] for x in (ref_pos, ref_vel, ref_acc))
        yaw_d, yaw_rate_d, yaw_acc_d = float(yaw_d), float(yaw_rate_d), float(yaw_acc_d)
        m, k = self.m, self.gains
        g = m["g"]
        # outer loop: desired earth acceleration (feed-forward + PD)
        a = [ref_acc[i] + k.kp_pos[i] * (ref_pos[i] - position[i]) + k.kd_pos[i] * (ref_vel[i] - velocity[i])
             for i in range(3)]
        h = math.hypot(a[0], a[1])
        if h > k.max_tilt_accel:
            a[0], a[1] = a[0] * k.max_tilt_accel / h, a[1] * k.max_tilt_accel / h
        f = (a[0], a[1], a[2] - g)                      # specific force the rotor must give (gravity)
        n = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
        b = (-f[0] / n, -f[1] / n, -f[2] / n)           # desired body z axis in earth
        phi, theta, psi = euler
        cps, sps = math.cos(psi), math.sin(psi)
        bx = cps * b[0] + sps * b[1]                     # in the heading frame
        by = -sps * b[0] + cps * b[1]
        phi_d = math.asin(_clip(-by, 0.9))
        theta_d = math.atan2(bx, b[2])
        # collective: the thrust along the actual body z axis (R e3)
        sf, cf, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
        re3 = (cf * st * cps + sf * sps, cf * st * sps - sf * cps, cf * ct)
        x = re3[0] * f[0] + re3[1] * f[1] + re3[2] * f[2]
        w = re3[0] * velocity[0] + re3[1] * velocity[1] + re3[2] * velocity[2]
        col = (x + g - m["Z_w"] * w) / m["Z_col"]
        # inner loop: Euler-angle PD -> Euler accelerations -> body angular accelerations
        p, q, r = omega
        tt = st / ct
        phi_dot = p + sf * tt * q + cf * tt * r
        theta_dot = cf * q - sf * r
        psi_dot = (sf * q + cf * r) / ct
        dd_phi = k.kp_att * (phi_d - phi) - k.kd_att * phi_dot
        dd_theta = k.kp_att * (theta_d - theta) - k.kd_att * theta_dot
        dd_psi = yaw_acc_d + k.kp_yaw * _wrap(yaw_d - psi) + k.kd_yaw * (yaw_rate_d - psi_dot)
        al = (dd_phi - st * dd_psi, cf * dd_theta + sf * ct * dd_psi, -sf * dd_theta + cf * ct * dd_psi)
        # invert the nominal moment model: omega_dot = A omega + B u
        tau = m["tau"]
        rhs0 = al[0] - (-tau * m["L_b"] * p - tau * m["L_a"] * q)
        rhs1 = al[1] - (-tau * m["M_b"] * p - tau * m["M_a"] * q)
        rhs2 = al[2] - m["N_r"] * r - m["N_col"] * col
        lon = self.b2inv[0] * rhs0 + self.b2inv[1] * rhs1
        lat = self.b2inv[2] * rhs0 + self.b2inv[3] * rhs1
        ped = rhs2 / m["N_ped"]
        lim = k.command_limit
        return (_clip(col, lim), _clip(lon, lim), _clip(lat, lim), _clip(ped, lim))

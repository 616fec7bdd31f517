"""Trajectory-tracking controllers FT+DO, FT and BS on the dynamically extended model.

Error coordinates (spec section 4, paper eqs. 12-18), earth NED:
  e1 = P - P_d, e2 = V - dP_d, e3 = g e3 - (T_m/m) R e3 - d2P_d,
  e4 = -(T_m/m) R S(w) e3 - (dT_m/m) R e3 - d3P_d,   de4 = f_Pe + u_P + dM_P.
Laws (spec section 5): FT+DO eqs. (26)-(48), FT (every estimate zero), BS. Input mapping
eqs. (50)-(53) with the corrections of the spec (B2 inverse, M_psi = (c_theta/c_phi) u_psi).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from heli_sim.errors import Diverged
from heli_sim.model import HeliModel

from heli_ft_control.control.observer import DisturbanceEstimateValue
from heli_ft_control.control.reference import ReferenceSample

Vec = NDArray[np.float64]
MODES = ("ft_do", "ft", "bs")
MODE_CODES = {"ft_do": 0, "ft": 1, "bs": 2}


def _sp(x: float, a: float) -> float:
    """Scalar [x]^a = sign(x) |x|^a."""
    return math.copysign(abs(x) ** a, x)


@dataclass(frozen=True)
class ControllerConfig:
    mode: str = "ft_do"
    beta: tuple[float, float, float, float] = (2.0, 5.0, 20.0, 50.0)   # FT position gains
    beta_yaw: tuple[float, float] = (20.0, 50.0)                      # FT yaw gains
    k: tuple[float, float, float, float] = (2.0, 5.0, 20.0, 50.0)      # BS position gains
    k_yaw: tuple[float, float] = (20.0, 50.0)                         # BS yaw gains
    tau_exp: float = -2.0 / 31.0        # tau of r_{k+1} = r_k + tau, in (-1/4, 0)
    guard_angle: float = math.radians(85.0)   # |phi|, |theta| limit of the mapping [rad]
    thrust_min: float = 1.0             # T_m below this ends the run [N]
    command_limit: tuple[float, float, float, float] = (10.0, 10.0, 10.0, 10.0)  # |u| clip [rad]
    # FT+DO: clip of the fed-forward estimates |dF|, |dF'|, |dF''| [m/s^2, m/s^3, m/s^4], |dM| [rad/s^2]
    estimate_limit: tuple[float, float, float, float] = (1e6, 1e6, 1e6, 1e6)
    feedforward_order: int = 2          # FT+DO: derivatives of dF fed forward (0, 1 or 2)


@dataclass
class ControlOutput:
    command: Vec                         # [col, lon, lat, ped] [rad]
    diagnostics: dict = field(default_factory=dict)


class TrackingController:
    """One class for the three laws; ``mode`` picks FT+DO, FT or BS."""

    def __init__(self, model: HeliModel, config: ControllerConfig = ControllerConfig()) -> None:
        if config.mode not in MODES:
            raise ValueError(f"controller mode {config.mode!r} is not one of {MODES}")
        self.model = model
        self.config = config
        tau = config.tau_exp
        self.r = (1.0, 1.0 + tau, 1.0 + 2 * tau, 1.0 + 3 * tau, 1.0 + 4 * tau)
        self._J = tuple(model.J.ravel().tolist())
        self._Jinv = tuple(model.Jinv.ravel().tolist())
        self._A = tuple(model.A.ravel().tolist())
        self._B = (float(model.B[0, 0]), 0.0, 0.0, 0.0, float(model.B[1, 0]), 0.0, 0.0, 0.0, float(model.B[2, 0]))
        self._B2inv = tuple(model.B2inv.ravel().tolist())
        self.reset()

    def reset(self) -> None:
        self.T = self.model.m * self.model.g     # T_m [N]
        self.Td = 0.0                            # dT_m/dt [N/s]

    # ------------------------------------------------------------------ laws
    def _ft_position(self, e1, e2, e3b, e4b):
        """Added-power-integrator chain, eqs. (26), (31), (36), (40), per axis (scalar math)."""
        b1, b2, b3, b4 = self.config.beta
        _, r2, r3, r4, r5 = self.r
        i2, i3, i4 = 1.0 / r2, 1.0 / r3, 1.0 / r4
        v, xi2, xi3, xi4 = [0.0] * 3, [0.0] * 3, [0.0] * 3, [0.0] * 3
        for i in range(3):
            e2s = -b1 * _sp(e1[i], r2)
            x2 = _sp(e2[i], i2) - _sp(e2s, i2)
            e3s = -b2 * _sp(x2, r3)
            x3 = _sp(e3b[i], i3) - _sp(e3s, i3)
            e4s = -b3 * _sp(x3, r4)
            x4 = _sp(e4b[i], i4) - _sp(e4s, i4)
            v[i], xi2[i], xi3[i], xi4[i] = -b4 * _sp(x4, r5), x2, x3, x4
        return v, xi2, xi3, xi4

    # ------------------------------------------------------------------ step
    def compute(self, t: float, position: Vec, velocity: Vec, euler: Vec, omega: Vec,
                ref: ReferenceSample, est: DisturbanceEstimateValue | None, dt: float) -> ControlOutput:
        """Commands for [t, t + dt] from the state at t; advances T_m, dT_m to t + dt.

        Written with scalar floats (this runs once per control step in every runner).
        """
        mdl = self.model
        m, g = mdl.m, mdl.g
        cfg = self.config
        phi, theta, psi = float(euler[0]), float(euler[1]), float(euler[2])
        if abs(phi) > cfg.guard_angle or abs(theta) > cfg.guard_angle:
            raise Diverged(t, f"attitude beyond the controller guard (roll {math.degrees(phi):.1f} deg, "
                              f"pitch {math.degrees(theta):.1f} deg)")
        sf, cf = math.sin(phi), math.cos(phi)
        st, ct = math.sin(theta), math.cos(theta)
        sp, cp = math.sin(psi), math.cos(psi)
        R = ((ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp),
             (ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp),
             (-st, sf * ct, cf * ct))
        p, q, r = float(omega[0]), float(omega[1]), float(omega[2])
        we3 = (q, -p, 0.0)                                   # S(w) e3 = w x e3
        wwe3 = (r * p, r * q, -(p * p + q * q))               # S(w)^2 e3 = w x (w x e3)
        Rwe3 = [R[i][0] * we3[0] + R[i][1] * we3[1] for i in range(3)]
        Rwwe3 = [R[i][0] * wwe3[0] + R[i][1] * wwe3[1] + R[i][2] * wwe3[2] for i in range(3)]
        Re3 = (R[0][2], R[1][2], R[2][2])
        T, Td = self.T, self.Td
        Tm, Tdm = T / m, Td / m
        Pd = ref.pos.tolist()
        e1 = [float(position[i]) - Pd[0][i] for i in range(3)]
        e2 = [float(velocity[i]) - Pd[1][i] for i in range(3)]
        e3 = [(g if i == 2 else 0.0) - Tm * Re3[i] - Pd[2][i] for i in range(3)]
        e4 = [-Tm * Rwe3[i] - Tdm * Re3[i] - Pd[3][i] for i in range(3)]
        f_pe = [-Tm * Rwwe3[i] - 2.0 * Tdm * Rwe3[i] - Pd[4][i] for i in range(3)]

        use_do = cfg.mode == "ft_do" and est is not None
        if use_do:
            lf, lfd, lfdd, lm = cfg.estimate_limit
            order = cfg.feedforward_order
            zF = [min(lf, max(-lf, v)) for v in est.force.tolist()]
            zFd = [min(lfd, max(-lfd, v)) for v in est.force_rate.tolist()] if order >= 1 else [0.0] * 3
            zFdd = [min(lfdd, max(-lfdd, v)) for v in est.force_accel.tolist()] if order >= 2 else [0.0] * 3
            zM = [min(lm, max(-lm, v)) for v in est.moment.tolist()]
            a1, a2 = T * zM[1], -T * zM[0]
            zMP = [-(R[i][0] * a1 + R[i][1] * a2) / m for i in range(3)]
        else:
            zF = zFd = zFdd = zMP = zM = (0.0, 0.0, 0.0)
        if cfg.mode == "bs":
            k1, k2, k3, k4 = cfg.k
            xi2 = [e2[i] + k1 * e1[i] for i in range(3)]
            xi3 = [e3[i] + k2 * xi2[i] for i in range(3)]
            xi4 = [e4[i] + k3 * xi3[i] for i in range(3)]
            uP = [-k4 * xi4[i] - f_pe[i] for i in range(3)]
        else:
            v, xi2, xi3, xi4 = self._ft_position(e1, e2, [e3[i] + zF[i] for i in range(3)],
                                                 [e4[i] + zFd[i] for i in range(3)])
            uP = [v[i] - f_pe[i] - zMP[i] - zFdd[i] for i in range(3)]

        # input mapping, eqs. (50)-(52): w = -m R^T u_P = [T M_theta, -T M_phi, dd T]
        wv = [-m * (R[0][j] * uP[0] + R[1][j] * uP[1] + R[2][j] * uP[2]) for j in range(3)]
        M_theta = wv[0] / T
        M_phi = -wv[1] / T
        Tdd = wv[2]

        # yaw subsystem (needs M_theta from the position loop)
        dphi = p + (sf * q + cf * r) * st / ct
        dtheta = cf * q - sf * r
        dpsi = (sf * q + cf * r) / ct
        e_psi1 = (psi - ref.yaw + math.pi) % (2.0 * math.pi) - math.pi
        e_psi2 = dpsi - ref.yaw_rate
        f_psi = ((cf * q - sf * r) * dphi / ct + (sf * q + cf * r) * st * dtheta / (ct * ct)
                 + (sf / ct) * M_theta - ref.yaw_accel)
        if cfg.mode == "bs":
            k1y, k2y = cfg.k_yaw
            xi2y = e_psi2 + k1y * e_psi1
            u_psi = -k2y * xi2y - f_psi
        else:
            b1y, b2y = cfg.beta_yaw
            _, r2, r3, _, _ = self.r
            zMpsi = (sf * zM[1] + cf * zM[2]) / ct if use_do else 0.0
            xi2y = _sp(e_psi2, 1 / r2) - _sp(-b1y * _sp(e_psi1, r2), 1 / r2)
            u_psi = -b2y * _sp(xi2y, r3) - f_psi - zMpsi
        M_psi = (ct / cf) * u_psi

        # dynamic extension: T_m, dT_m over the period; the collective uses mid-period thrust
        T_mid = T + 0.5 * dt * Td + 0.125 * dt * dt * Tdd
        T_next = T + dt * Td + 0.5 * dt * dt * Tdd
        Td_next = Td + dt * Tdd
        if not (T_next > cfg.thrust_min and T_mid > cfg.thrust_min):
            raise Diverged(t, f"thrust T_m = {min(T_next, T_mid):.2f} N below the guard {cfg.thrust_min} N")
        w_heave = Re3[0] * float(velocity[0]) + Re3[1] * float(velocity[1]) + Re3[2] * float(velocity[2])
        col = -(T_mid / m - g + mdl.Z_w * w_heave) / mdl.Z_col
        # [lon, lat, ped] = B2^-1 (M + J^-1 (w x J w) - A w - B1 col), eq. (53) corrected
        gy = self._gyro(p, q, r)
        A, B, B2i = self._A, self._B, self._B2inv
        rest = (M_phi + gy[0] - A[0] * p - A[1] * q - B[0] * col,
                M_theta + gy[1] - A[3] * p - A[4] * q - B[4] * col,
                M_psi + gy[2] - A[8] * r - B[8] * col)
        lon = B2i[0] * rest[0] + B2i[1] * rest[1] + B2i[2] * rest[2]
        lat = B2i[3] * rest[0] + B2i[4] * rest[1] + B2i[5] * rest[2]
        ped = B2i[6] * rest[0] + B2i[7] * rest[1] + B2i[8] * rest[2]
        u = [col, lon, lat, ped]
        if not all(math.isfinite(x) for x in u):
            raise Diverged(t, "controller output is not finite")
        saturated = False
        for i, lim in enumerate(cfg.command_limit):
            if abs(u[i]) > lim:
                u[i] = math.copysign(lim, u[i])
                saturated = True
        self.T, self.Td = T_next, Td_next
        diag = {
            "mode": MODE_CODES[cfg.mode], "thrust": T, "thrust_rate": Td, "thrust_accel": Tdd,
            "e1": e1, "e2": e2, "e3": e3, "e4": e4, "e_yaw": e_psi1, "e_yaw_rate": e_psi2,
            "xi2": list(xi2), "xi3": list(xi3), "xi4": list(xi4), "xi2_yaw": xi2y,
            "transition_moment": [M_phi, M_theta, M_psi], "saturated": saturated,
        }
        return ControlOutput(np.array(u), diag)

    def _gyro(self, p: float, q: float, r: float) -> tuple[float, float, float]:
        """J^-1 (w x J w) [rad/s^2] (HeliModel.gyroscopic is minus this)."""
        J, Ji = self._J, self._Jinv
        h1 = J[0] * p + J[2] * r
        h2 = J[4] * q
        h3 = J[6] * p + J[8] * r
        c1, c2, c3 = q * h3 - r * h2, r * h1 - p * h3, p * h2 - q * h1
        return (Ji[0] * c1 + Ji[1] * c2 + Ji[2] * c3, Ji[3] * c1 + Ji[4] * c2 + Ji[5] * c3,
                Ji[6] * c1 + Ji[7] * c2 + Ji[8] * c3)

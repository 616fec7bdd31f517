"""Helicopter model parameters and the nominal-model pieces shared by plant and controller.

Model of Song et al. (2019) eqs. (1)-(11), corrected as in docs/MODEL.md. Frames: earth NED,
body FRD, Euler ZYX. All functions here take and return plain floats or numpy arrays; no
ROS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

Vec = NDArray[np.float64]


@dataclass(frozen=True)
class HeliModel:
    """Representative 8 kg-class small-scale helicopter (NOT the paper's lost Table 1)."""

    m: float = 8.2                  # mass [kg]
    g: float = 9.81                 # gravity [m/s^2]
    Jxx: float = 0.18               # inertia [kg m^2]
    Jyy: float = 0.34
    Jzz: float = 0.28
    Jxz: float = 0.01
    Z_w: float = -0.7               # heave damping [1/s]
    Z_col: float = -49.0            # collective effectiveness [m/s^2 per rad]
    tau: float = 0.1                # rotor time constant in A [s]
    L_b: float = 100.0              # [1/s^2]
    L_a: float = 10.0
    M_b: float = 5.0
    M_a: float = 60.0
    L_lon: float = 20.0             # [rad/s^2 per rad]
    L_lat: float = 200.0
    M_lon: float = 120.0
    M_lat: float = 10.0
    N_col: float = 15.0             # [rad/s^2 per rad]
    N_r: float = -2.0               # yaw damping [1/s]
    N_ped: float = 100.0            # [rad/s^2 per rad]
    # rows dF_x, dF_y, dF_z, dM_x, dM_y, dM_z; columns wind along body x_b, y_b [per m/s]
    B_wind: tuple = ((0.1, 0.0), (0.0, 0.15), (0.0, 0.0), (0.0, 0.1), (0.1, 0.0), (0.0, 0.0))

    J: Vec = field(init=False, repr=False, compare=False)
    Jinv: Vec = field(init=False, repr=False, compare=False)
    A: Vec = field(init=False, repr=False, compare=False)
    B: Vec = field(init=False, repr=False, compare=False)
    B2inv: Vec = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        J = np.array([[self.Jxx, 0.0, -self.Jxz], [0.0, self.Jyy, 0.0], [-self.Jxz, 0.0, self.Jzz]])
        A = np.array([[-self.tau * self.L_b, -self.tau * self.L_a, 0.0],
                      [-self.tau * self.M_b, -self.tau * self.M_a, 0.0],
                      [0.0, 0.0, self.N_r]])
        B = np.array([[0.0, self.L_lon, self.L_lat, 0.0],
                      [0.0, self.M_lon, self.M_lat, 0.0],
                      [self.N_col, 0.0, 0.0, self.N_ped]])
        object.__setattr__(self, "J", J)
        object.__setattr__(self, "Jinv", np.linalg.inv(J))
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "B", B)
        object.__setattr__(self, "B2inv", np.linalg.inv(B[:, 1:]))

    def gyroscopic(self, omega: Vec) -> Vec:
        """-J^-1 (omega x J omega) [rad/s^2]."""
        return -self.Jinv @ cross(omega, self.J @ omega)

    def angular_accel(self, omega: Vec, u: Vec) -> Vec:
        """Nominal body angular acceleration -J^-1(w x Jw) + A w + B u [rad/s^2]."""
        return self.gyroscopic(omega) + self.A @ omega + self.B @ u

    def translational_accel(self, R: Vec, velocity: Vec, collective: float) -> Vec:
        """Nominal earth acceleration g e3 + R e3 (-g + Z_w w + Z_col d_col) [m/s^2]."""
        Re3 = R[:, 2]
        w = float(Re3 @ velocity)
        return np.array([0.0, 0.0, self.g]) + Re3 * (-self.g + self.Z_w * w + self.Z_col * collective)


def rotation(euler: Vec) -> Vec:
    """Body-to-earth rotation R = Rz(psi) Ry(theta) Rx(phi), paper eq. (6)."""
    phi, theta, psi = euler
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    sp, cp = math.sin(psi), math.cos(psi)
    return np.array([
        [ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
        [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
        [-st, sf * ct, cf * ct],
    ])


def euler_rate_matrix(euler: Vec) -> Vec:
    """Psi with dTheta/dt = Psi omega (standard ZYX form; the paper's eq. 7 row 1 is a typo)."""
    phi, theta, _ = euler
    sf, cf = math.sin(phi), math.cos(phi)
    ct, tt = math.cos(theta), math.tan(theta)
    return np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


def cross(a: Vec, b: Vec) -> Vec:
    """a x b for 3-vectors (numpy.cross is slow for single small vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def skew(v: Vec) -> Vec:
    """S(v) with S(v) w = v x w."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def spow(x, a: float):
    """[x]^a = sign(x) |x|^a, element-wise."""
    return np.copysign(np.abs(x) ** a, x)


def hover_trim(model: HeliModel) -> Vec:
    """Commands [col, lon, lat, ped] that hold hover at rest (all deviations from trim)."""
    # B u = 0 and Z_col col = 0 at rest: col = 0, lon = lat = 0, ped = -N_col col / N_ped = 0.
    return np.zeros(4)

"""Helicopter model parameters and the nominal model shared by plant, observer and laws.

Song et al. (2019) eqs. (1)-(11), corrected as in docs/MODEL.md ("Plant"). Frames: earth
NED, body FRD, Euler ZYX. ``HeliModel`` holds the parameters; ``HeliModel.airframe`` is
the same data as the named tuple the kernels take; ``translational_accel`` and
``angular_accel`` are the nominal model (compiled kernels).
"""
from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from heli_sim.jit import kernel
from heli_sim.kinematics import gyroscopic, matvec

Vec = NDArray[np.float64]

# What the kernels need of the model: scalars and the 3x3 / 3x4 matrices of eq. (8).
Airframe = namedtuple("Airframe", "m g Z_w Z_col J Jinv A B B2inv")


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
    airframe: Airframe = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        J = np.array([[self.Jxx, 0.0, -self.Jxz], [0.0, self.Jyy, 0.0], [-self.Jxz, 0.0, self.Jzz]])
        A = np.array([[-self.tau * self.L_b, -self.tau * self.L_a, 0.0],
                      [-self.tau * self.M_b, -self.tau * self.M_a, 0.0],
                      [0.0, 0.0, self.N_r]])
        B = np.array([[0.0, self.L_lon, self.L_lat, 0.0],
                      [0.0, self.M_lon, self.M_lat, 0.0],
                      [self.N_col, 0.0, 0.0, self.N_ped]])
        values = {"J": J, "Jinv": np.linalg.inv(J), "A": A, "B": B, "B2inv": np.linalg.inv(B[:, 1:])}
        for name, value in values.items():
            object.__setattr__(self, name, value)
        object.__setattr__(self, "airframe", Airframe(float(self.m), float(self.g), float(self.Z_w),
                                                      float(self.Z_col), **values))


@kernel(inline=True)
def translational_accel(air, R, V, collective):
    """Nominal earth acceleration g e3 + R e3 (-g + Z_w w + Z_col d_col), w = (R^T V)_z [m/s^2]."""
    Re3 = (R[0][2], R[1][2], R[2][2])
    w = Re3[0] * V[0] + Re3[1] * V[1] + Re3[2] * V[2]
    thrust = -air.g + air.Z_w * w + air.Z_col * collective
    return (Re3[0] * thrust, Re3[1] * thrust, air.g + Re3[2] * thrust)


@kernel(inline=True)
def angular_accel(air, omega, u):
    """Nominal body angular acceleration -J^-1 (w x J w) + A w + B u, u = [col, lon, lat, ped] [rad/s^2]."""
    gy = gyroscopic(air.J, air.Jinv, omega)
    Aw = matvec(air.A, omega)
    B = air.B
    return (-gy[0] + Aw[0] + B[0, 0] * u[0] + B[0, 1] * u[1] + B[0, 2] * u[2] + B[0, 3] * u[3],
            -gy[1] + Aw[1] + B[1, 0] * u[0] + B[1, 1] * u[1] + B[1, 2] * u[2] + B[1, 3] * u[3],
            -gy[2] + Aw[2] + B[2, 0] * u[0] + B[2, 1] * u[1] + B[2, 2] * u[2] + B[2, 3] * u[3])

"""Rigid-body kinematics shared by the plant, the observer and the control laws.

docs/MODEL.md, "Kinematics". Frames: earth NED, body FRD, Euler angles ZYX
Theta = [phi, theta, psi]. Vectors are 3-tuples of floats (no allocation in the kernels);
matrices are 3x3 numpy arrays. Every function is a compiled kernel and may also be called
from Python.
"""
from __future__ import annotations

import math

from heli_sim.jit import kernel


@kernel(inline=True)
def spow(x, a):
    """[x]^a = sign(x) |x|^a."""
    return math.copysign(abs(x) ** a, x)


@kernel(inline=True)
def sign(x):
    """sign(x) in {-1, 0, 1}."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@kernel(inline=True)
def rotation(phi, theta, psi):
    """Body-to-earth rotation R = Rz(psi) Ry(theta) Rx(phi) (paper eq. 6), as rows."""
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    sp, cp = math.sin(psi), math.cos(psi)
    return ((ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp),
            (ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp),
            (-st, sf * ct, cf * ct))


@kernel(inline=True)
def euler_rates(phi, theta, p, q, r):
    """dTheta/dt = Psi(Theta) omega (standard ZYX form; the paper's eq. 7 row 1 is a typo)."""
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    sq = sf * q + cf * r
    return (p + sq * st / ct, cf * q - sf * r, sq / ct)


@kernel(inline=True)
def cross(a, b):
    """a x b."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@kernel(inline=True)
def matvec(M, x):
    """M x for a 3x3 array M and a 3-tuple x."""
    return (M[0, 0] * x[0] + M[0, 1] * x[1] + M[0, 2] * x[2],
            M[1, 0] * x[0] + M[1, 1] * x[1] + M[1, 2] * x[2],
            M[2, 0] * x[0] + M[2, 1] * x[1] + M[2, 2] * x[2])


@kernel(inline=True)
def gyroscopic(J, Jinv, omega):
    """J^-1 (omega x J omega) [rad/s^2]; the rigid body's omega_dot contains minus this."""
    return matvec(Jinv, cross(omega, matvec(J, omega)))

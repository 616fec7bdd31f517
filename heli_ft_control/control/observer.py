"""High-order sliding-mode disturbance observer (HOSMDO), paper eq. (20) with r = 3.

For each scalar channel  dx/dt = f(t) + d(t), x measured, f known:
  v0 = z1 - l0 L^(1/4) [z0 - x]^(3/4),   dz0 = f + v0
  v1 = z2 - l1 L^(1/3) [z1 - v0]^(2/3),  dz1 = v1
  v2 = z3 - l2 L^(1/2) [z2 - v1]^(1/2),  dz2 = v2
  dz3 = -l3 L sign(z3 - v2)
so z1 -> d, z2 -> d', z3 -> d''. L bounds |d'''|. Discretised with explicit Euler at the
control period.

Channels (physical coordinates, spec section 6): force x = V (earth), f = nominal
translational acceleration with the applied collective; moment x = omega (body), f =
nominal angular acceleration with the applied command. Six independent scalar channels.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from heli_sim.model import HeliModel, rotation

Vec = NDArray[np.float64]


@dataclass(frozen=True)
class ObserverConfig:
    lambdas: tuple[float, float, float, float] = (3.0, 2.0, 1.5, 1.1)  # Levant's, z0 equation first
    L_force: tuple[float, float, float] = (10.0, 10.0, 10.0)       # bound on |dF'''| [m/s^5]
    L_moment: tuple[float, float, float] = (10.0, 10.0, 20.0)      # bound on |dM'''| [rad/s^5]


class Hosmdo:
    """Vector HOSMDO over n independent channels; ``update(x, f, dt)`` is one Euler step."""

    def __init__(self, L: Vec, lambdas=(3.0, 2.0, 1.5, 1.1)) -> None:
        self.L = np.asarray(L, dtype=float)
        l0, l1, l2, l3 = lambdas
        self.k0 = l0 * self.L ** 0.25
        self.k1 = l1 * self.L ** (1.0 / 3.0)
        self.k2 = l2 * self.L ** 0.5
        self.k3 = l3 * self.L
        self.z = np.zeros((4, self.L.size))
        self.initialised = False

    def reset(self, x0: Vec | None = None) -> None:
        self.z[:] = 0.0
        if x0 is not None:
            self.z[0] = x0
            self.initialised = True
        else:
            self.initialised = False

    def update(self, x: Vec, f: Vec, dt: float) -> None:
        """Advance z by dt using the measurement x and the known part f over that interval."""
        if not self.initialised:
            self.reset(np.asarray(x, dtype=float))
        z0, z1, z2, z3 = self.z
        e0 = z0 - x
        v0 = z1 - self.k0 * np.sign(e0) * np.abs(e0) ** 0.75
        e1 = z1 - v0
        v1 = z2 - self.k1 * np.sign(e1) * np.abs(e1) ** (2.0 / 3.0)
        e2 = z2 - v1
        v2 = z3 - self.k2 * np.sign(e2) * np.sqrt(np.abs(e2))
        dz3 = -self.k3 * np.sign(z3 - v2)
        self.z = np.array([z0 + dt * (f + v0), z1 + dt * v1, z2 + dt * v2, z3 + dt * dz3])

    @property
    def estimate(self) -> Vec:
        """[d, d', d''] per channel, shape (3, n)."""
        return self.z[1:4]


@dataclass
class DisturbanceEstimateValue:
    """Estimated lumped disturbances and two derivatives (the DisturbanceEstimate layout)."""

    force: Vec          # dF, earth [m/s^2]
    force_rate: Vec     # [m/s^3]
    force_accel: Vec    # [m/s^4]
    moment: Vec         # dM, body [rad/s^2]
    moment_rate: Vec    # [rad/s^3]
    moment_accel: Vec   # [rad/s^4]

    @staticmethod
    def zero() -> "DisturbanceEstimateValue":
        z = np.zeros(3)
        return DisturbanceEstimateValue(z, z, z, z, z, z)


class DisturbanceObserver:
    """Force and moment HOSMDOs fed with measured V, omega and the applied command."""

    def __init__(self, model: HeliModel, config: ObserverConfig = ObserverConfig()) -> None:
        self.model = model
        self.config = config
        # channels 0-2: force (earth), 3-5: moment (body)
        self.hosmdo = Hosmdo(np.concatenate([config.L_force, config.L_moment]), config.lambdas)
        self._prev: tuple[Vec, Vec, Vec, Vec] | None = None

    def reset(self) -> None:
        self.hosmdo.reset()
        self._prev = None

    def update(self, velocity: Vec, euler: Vec, omega: Vec, u_prev: Vec, dt: float) -> DisturbanceEstimateValue:
        """Step k: state_k measured; u_prev = u_{k-1} was applied over [t_{k-1}, t_k].

        Integrates the observer over that interval with the (state_{k-1}, u_{k-1}) model and
        the measurement at t_{k-1}, then returns the estimate at t_k.
        """
        velocity = np.asarray(velocity, dtype=float)
        omega = np.asarray(omega, dtype=float)
        if self._prev is None:
            self.hosmdo.reset(np.concatenate([velocity, omega]))
        else:
            v_prev, e_prev, w_prev, _ = self._prev
            R = rotation(e_prev)
            f_force = self.model.translational_accel(R, v_prev, float(u_prev[0]))
            f_moment = self.model.angular_accel(w_prev, np.asarray(u_prev, dtype=float))
            self.hosmdo.update(np.concatenate([v_prev, w_prev]), np.concatenate([f_force, f_moment]), dt)
        self._prev = (velocity, np.asarray(euler, dtype=float), omega, np.asarray(u_prev, dtype=float))
        z = self.hosmdo.estimate
        return DisturbanceEstimateValue(z[0, 0:3].copy(), z[1, 0:3].copy(), z[2, 0:3].copy(),
                                        z[0, 3:6].copy(), z[1, 3:6].copy(), z[2, 3:6].copy())

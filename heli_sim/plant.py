"""The 6-DOF helicopter plant with servo/flapping lag, model uncertainty and gusty wind.

State s (16): P (3, earth NED) [m], V (3, earth) [m/s], Theta = [phi, theta, psi] [rad],
omega = [p, q, r] (body) [rad/s], flapping [lon, lat] [rad], wind d_r (2, body) [m/s].

Dynamics (spec section 2, paper eqs. 1-11, 54, 55):
  dP = V
  dV = g e3 + R e3 (-g + Z_w w + Z_col d_col) + dF,     w = (R^T V)_z
  dTheta = Psi omega
  domega = -J^-1 (omega x J omega) + A omega + B u_bar + dM,   u_bar = [col, f_lon, f_lat, ped]
  tau_f df_lon = -tau_f q - f_lon + d_lon ,  tau_f df_lat = -tau_f p - f_lat + d_lat
  [dF; dM] = Delta [V; Theta; omega] + B_wind (d_c + d_r)
The derivative is generated as scalar Python with the run's constants inlined: it is the hot
path (4 calls per 1 ms step).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .errors import Diverged
from .model import HeliModel
from .wind import WindConfig, WindNoise

N_STATE = 16


@dataclass(frozen=True)
class PlantConfig:
    model: HeliModel = field(default_factory=HeliModel)
    integration_step: float = 0.001         # RK4 step [s]
    servo_lag: float = 0.1                  # tau_f [s]; 0 = no lag (u_bar = u)
    uncertainty: float = 0.5                # entries of Delta ~ U(-a, a) [-]; 0 = none
    wind: WindConfig = field(default_factory=WindConfig)
    guard_angle: float = math.radians(85.0)  # |phi| or |theta| beyond this ends the run [rad]
    guard_position: float = 1000.0          # |P| beyond this ends the run [m]


def seeded_generators(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """Independent generators for Delta and for the wind, both fixed by the run seed."""
    ss_delta, ss_wind = np.random.SeedSequence(int(seed)).spawn(2)
    return np.random.default_rng(ss_delta), np.random.default_rng(ss_wind)


class Plant:
    """Fixed-step RK4 plant. ``step(u, dt)`` holds command u over dt (a multiple of h)."""

    def __init__(self, config: PlantConfig, seed: int, duration: float) -> None:
        self.config = config
        self.seed = int(seed)
        rng_delta, rng_wind = seeded_generators(seed)
        a = config.uncertainty
        self.delta = rng_delta.uniform(-a, a, size=(6, 9)) if a > 0 else np.zeros((6, 9))
        self.wind_noise = WindNoise(config.wind, duration + 1.0, rng_wind)
        m = config.model
        self._delta_rows = tuple(tuple(r) for r in self.delta.tolist())
        self._bw = tuple(tuple(r) for r in np.asarray(m.B_wind, dtype=float).tolist())
        self._dc = tuple(float(v) for v in config.wind.mean) if config.wind.enabled else (0.0, 0.0)
        self.derivative = self._build_derivative()
        self.track_truth = True     # keep the truth's second-derivative estimate up to date
        self.reset()

    def reset(self) -> None:
        """Hover at the origin, at rest, level, wind process at zero."""
        self.t = 0.0
        self.s = [0.0] * N_STATE
        self._last_u = (0.0, 0.0, 0.0, 0.0)
        self._prev_truth_rate: NDArray[np.float64] | None = None
        self._truth_cache = None
        self._truth_accel = np.zeros(12)

    # ------------------------------------------------------------------ dynamics
    def _disturbance(self, s):
        """(dF earth [m/s^2] + dM body [rad/s^2]) as 6 floats, and the wind d_w [m/s]."""
        dw1 = self._dc[0] + s[14]
        dw2 = self._dc[1] + s[15]
        xs = s[3:12]
        out = [bw[0] * dw1 + bw[1] * dw2 + sum(d * x for d, x in zip(row, xs))
               for row, bw in zip(self._delta_rows, self._bw)]
        return out, dw1, dw2

    def _build_derivative(self):
        """Compile ds/dt with this run's constants (model, Delta, B_wind, wind) inlined.

        The generated code is the closed form written out in the module docstring; inlining
        the 54 entries of Delta keeps one evaluation at a few microseconds in CPython.
        """
        m = self.config.model
        c = {
            "g": m.g, "Zw": m.Z_w, "Zcol": m.Z_col, "Jxx": float(m.J[0, 0]), "Jyy": float(m.J[1, 1]), "Jzz": float(m.J[2, 2]),
            "Jxz": float(-m.J[0, 2]),
        }
        Ji, A, B = m.Jinv, m.A, m.B
        tau_f = self.config.servo_lag
        wind = self.config.wind

        def lin(row, bw):
            terms = [f"({row[i]!r})*{x}" for i, x in enumerate(("vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r"))
                     if row[i] != 0.0]
            terms += [f"({bw[0]!r})*dw1" if bw[0] != 0.0 else "", f"({bw[1]!r})*dw2" if bw[1] != 0.0 else ""]
            terms = [t for t in terms if t]
            return " + ".join(terms) if terms else "0.0"

        rows = [lin(self._delta_rows[i], self._bw[i]) for i in range(6)]
        flap = ("    fl = s[12]; ft = s[13]\n" if tau_f > 0.0 else "    fl = lon; ft = lat\n")
        if tau_f > 0.0:
            dflap = f"    dfl = -q + (lon - fl) * {1.0 / tau_f!r}\n    dft = -p + (lat - ft) * {1.0 / tau_f!r}\n"
        else:
            dflap = "    dfl = 0.0; dft = 0.0\n"
        if wind.enabled:
            dwind = (f"    dr1 = -s14 * {1.0 / wind.tau_c!r} + {wind.rho!r} * qw0\n"
                     f"    dr2 = -s15 * {1.0 / wind.tau_c!r} + {wind.rho!r} * qw1\n")
        else:
            dwind = "    dr1 = 0.0; dr2 = 0.0\n"
        src = (
            "def deriv(x, y, z, vx, vy, vz, phi, theta, psi, p, q, r, s12, s13, s14, s15, col, lon, lat, ped, qw0, qw1):\n"
            + flap.replace("s[12]", "s12").replace("s[13]", "s13") +
            f"    dw1 = {self._dc[0]!r} + s14\n"
            f"    dw2 = {self._dc[1]!r} + s15\n"
            "    sf = sin(phi); cf = cos(phi); st = sin(theta); ct = cos(theta); sp = sin(psi); cp = cos(psi)\n"
            "    r13 = cf * st * cp + sf * sp\n"
            "    r23 = cf * st * sp - sf * cp\n"
            "    r33 = cf * ct\n"
            f"    aT = -{c['g']!r} + ({c['Zw']!r}) * (r13 * vx + r23 * vy + r33 * vz) + ({c['Zcol']!r}) * col\n"
            f"    ax = r13 * aT + {rows[0]}\n"
            f"    ay = r23 * aT + {rows[1]}\n"
            f"    az = {c['g']!r} + r33 * aT + {rows[2]}\n"
            "    sq = sf * q + cf * r\n"
            "    dphi = p + sq * st / ct\n"
            "    dtheta = cf * q - sf * r\n"
            "    dpsi = sq / ct\n"
            f"    h1 = {c['Jxx']!r} * p - ({c['Jxz']!r}) * r\n"
            f"    h2 = {c['Jyy']!r} * q\n"
            f"    h3 = -({c['Jxz']!r}) * p + {c['Jzz']!r} * r\n"
            "    c1 = q * h3 - r * h2\n"
            "    c2 = r * h1 - p * h3\n"
            "    c3 = p * h2 - q * h1\n"
            f"    dp = -(({float(Ji[0,0])!r}) * c1 + ({float(Ji[0,1])!r}) * c2 + ({float(Ji[0,2])!r}) * c3) + ({float(A[0,0])!r}) * p + ({float(A[0,1])!r}) * q"
            f" + ({float(B[0,1])!r}) * fl + ({float(B[0,2])!r}) * ft + {rows[3]}\n"
            f"    dq = -(({float(Ji[1,0])!r}) * c1 + ({float(Ji[1,1])!r}) * c2 + ({float(Ji[1,2])!r}) * c3) + ({float(A[1,0])!r}) * p + ({float(A[1,1])!r}) * q"
            f" + ({float(B[1,1])!r}) * fl + ({float(B[1,2])!r}) * ft + {rows[4]}\n"
            f"    dr = -(({float(Ji[2,0])!r}) * c1 + ({float(Ji[2,1])!r}) * c2 + ({float(Ji[2,2])!r}) * c3) + ({float(A[2,2])!r}) * r"
            f" + ({float(B[2,0])!r}) * col + ({float(B[2,3])!r}) * ped + {rows[5]}\n"
            + dflap + dwind +
            "    return (vx, vy, vz, ax, ay, az, dphi, dtheta, dpsi, dp, dq, dr, dfl, dft, dr1, dr2)\n"
        )
        xs = [f"x{i}" for i in range(N_STATE)]
        ks = [[f"k{j}_{i}" for i in range(N_STATE)] for j in range(4)]
        args = "col, lon, lat, ped, qw0, qw1"
        lines = ["def rk4(s, u, qw, h):",
                 f"    {', '.join(xs)} = s",
                 "    col, lon, lat, ped = u",
                 "    qw0, qw1 = qw",
                 "    hh = 0.5 * h",
                 "    h6 = h / 6.0",
                 f"    {', '.join(ks[0])} = deriv({', '.join(xs)}, {args})"]
        for j, c_ in ((1, "hh"), (2, "hh"), (3, "h")):
            stage = ", ".join(f"{x} + {c_} * {k}" for x, k in zip(xs, ks[j - 1]))
            lines.append(f"    {', '.join(ks[j])} = deriv({stage}, {args})")
        lines.append("    return [" + ", ".join(
            f"{x} + h6 * ({a} + 2.0 * ({b} + {c}) + {d})" for x, a, b, c, d in zip(xs, *ks)) + "]")
        src += "\n\n" + "\n".join(lines) + "\n"
        src += ("\n\ndef derivative(s, u, qw):\n"
                "    return list(deriv(*s, *u, *qw))\n")
        namespace = {"sin": math.sin, "cos": math.cos}
        exec(compile(src, f"<heli_sim derivative seed={self.seed}>", "exec"), namespace)  # noqa: S102
        self.derivative_source = src
        self._rk4 = namespace["rk4"]
        return namespace["derivative"]

    def step(self, u, dt: float) -> None:
        """Integrate from t to t + dt with RK4 substeps, command u held. Raises Diverged."""
        h = self.config.integration_step
        n = int(round(dt / h))
        if n < 1 or abs(n * h - dt) > 1e-9:
            raise ValueError(f"control period {dt} s is not a multiple of the integration step {h} s")
        u = tuple(float(v) for v in u)
        self._last_u = u
        s = self.s
        rk4 = self._rk4
        sample = self.wind_noise.sample
        for i in range(n):
            s = rk4(s, u, sample(self.t + i * h), h)
        if self.config.servo_lag <= 0.0:
            s[12], s[13] = u[1], u[2]
        self.s = s
        self.t = round((self.t + n * h) / h) * h
        self._check()
        if self.track_truth:
            self._update_truth_accel(dt)

    def _check(self) -> None:
        s = self.s
        if not all(math.isfinite(v) for v in s):
            raise Diverged(self.t, "state is not finite")
        lim = self.config.guard_angle
        if abs(s[6]) > lim:
            raise Diverged(self.t, f"|roll| = {math.degrees(abs(s[6])):.1f} deg beyond the guard")
        if abs(s[7]) > lim:
            raise Diverged(self.t, f"|pitch| = {math.degrees(abs(s[7])):.1f} deg beyond the guard")
        if max(abs(s[0]), abs(s[1]), abs(s[2])) > self.config.guard_position:
            raise Diverged(self.t, "position beyond the guard")

    # ------------------------------------------------------------------ outputs
    @property
    def position(self) -> NDArray[np.float64]:
        return np.array(self.s[0:3])

    def state_arrays(self) -> dict[str, NDArray[np.float64]]:
        s = self.s
        return {
            "position": np.array(s[0:3]), "velocity": np.array(s[3:6]),
            "euler": np.array(s[6:9]), "angular_velocity": np.array(s[9:12]),
            "flapping": np.array(s[12:14]),
        }

    def _truth_now(self):
        """Lumped disturbances as the observer's model sees them, and their time derivative."""
        s = self.s
        u = self._last_u
        qw = self.wind_noise.sample(self.t)
        ds = self.derivative(s, u, qw)
        d, dw1, dw2 = self._disturbance(s)
        B = self.config.model.B
        # moment as seen by a model that uses the commanded u: dM + B (u_bar - u)
        mis = np.array([s[12] - u[1], s[13] - u[2]]) if self.config.servo_lag > 0 else np.zeros(2)
        dF = np.array(d[0:3])
        dM = np.array(d[3:6]) + B[:, 1:3] @ mis
        xdot = np.array(ds[3:12])
        dwdot = np.array(ds[14:16])
        bw = np.asarray(self.config.model.B_wind, dtype=float)
        rate = self.delta @ xdot + bw @ dwdot
        dF_rate = rate[0:3]
        dM_rate = rate[3:6] + (B[:, 1:3] @ np.array(ds[12:14]) if self.config.servo_lag > 0 else 0.0)
        return dF, dM, np.concatenate([dF_rate, dM_rate]), np.array([dw1, dw2])

    def _update_truth_accel(self, dt: float) -> None:
        now = self._truth_now()
        rate = now[2]
        if self._prev_truth_rate is not None:
            self._truth_accel = (rate - self._prev_truth_rate) / dt
        self._prev_truth_rate = rate
        self._truth_cache = (self.t, now)

    def truth(self) -> dict[str, NDArray[np.float64]]:
        """Ground truth disturbance (DisturbanceEstimate layout). Second derivatives are a
        backward difference of the analytic first derivative over the last control period."""
        cache = getattr(self, "_truth_cache", None)
        dF, dM, rate, wind = cache[1] if cache is not None and cache[0] == self.t else self._truth_now()
        return {
            "force": dF, "force_rate": rate[0:3], "force_accel": self._truth_accel[0:3].copy(),
            "moment": dM, "moment_rate": rate[3:6], "moment_accel": self._truth_accel[3:6].copy(),
            "wind": wind,
        }

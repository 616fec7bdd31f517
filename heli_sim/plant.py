"""The 6-DOF helicopter plant with servo/flapping lag, model uncertainty and gusty wind:
its configuration (``PlantConfig``) and the object the plant node and the Python loop use
(``Plant``), over the compiled kernels of heli_sim.dynamics (the equations are there), which
the compiled closed loop calls too.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from heli_sim.actuators import ActuatorConfig
from heli_sim.disturbances import F_FORCE_SCALE, DisturbanceConfig, FaultConfig, wind_table
from heli_sim.dynamics import (
    N_STATE,
    N_TRUTH,
    OK,
    CompiledPlant,
    PlantData,
    derivative,
    disturbance_truth,
    guard,
    guard_reason,
    measure,
    rk4_step,
    truth_update,
)
from heli_sim.errors import Diverged
from heli_sim.jit import entry_point
from heli_sim.model import HeliModel
from heli_sim.sensors import SensorConfig, sensor_noise
from heli_sim.wind import WindConfig, WindNoise


@dataclass(frozen=True)
class PlantConfig:
    model: HeliModel = field(default_factory=HeliModel)
    integration_step: float = 0.001         # RK4 step [s]
    servo_lag: float = 0.1                  # tau_f [s]; 0 = no lag (u_bar = u)
    uncertainty: float = 0.5                # entries of Delta ~ U(-a, a) [-]; 0 = none
    wind: WindConfig = field(default_factory=WindConfig)
    guard_angle: float = math.radians(85.0)  # |phi| or |theta| beyond this ends the run [rad]
    guard_position: float = 1000.0          # |P| beyond this ends the run [m]
    # The vehicle's own mass and inertia when they differ from those the derivatives of
    # ``model`` were identified for (a payload); None = the model's. Plant only: the
    # controllers' and observer's nominal model keeps ``model``'s (docs/MODEL.md, "Payload").
    actuators: ActuatorConfig = field(default_factory=ActuatorConfig)   # servos (heli_sim/actuators.py)
    sensors: SensorConfig = field(default_factory=SensorConfig)         # measurement model (heli_sim/sensors.py)
    control_period: float = 0.005           # [s]: the sensors' step (their latency and output period count it)
    mass: float | None = None               # [kg]
    inertia: tuple | None = None            # [Jxx, Jyy, Jzz, Jxz] [kg m^2]
    disturbances: DisturbanceConfig = field(default_factory=DisturbanceConfig)   # heli_sim/disturbances.py
    faults: FaultConfig = field(default_factory=FaultConfig)

    def payload(self) -> tuple[bool, float, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(scaled, m_id/m, J, J^-1, J^-1 J_id): the plant's mass and inertia against the model's.

        The identified forces and moments (per unit mass / inertia of the identified vehicle)
        act on the heavier vehicle: accelerations scale by m_id/m, angular ones by J^-1 J_id;
        the gyroscopic term uses the vehicle's own J."""
        model = self.model
        m = model.m if self.mass is None else float(self.mass)
        if self.inertia is None:
            J = model.J
        else:
            jxx, jyy, jzz, jxz = (float(v) for v in self.inertia)
            J = np.array([[jxx, 0.0, -jxz], [0.0, jyy, 0.0], [-jxz, 0.0, jzz]])
        scaled = m != model.m or not np.array_equal(J, model.J) or self.faults.payload_time >= 0.0
        Jinv = np.linalg.inv(J)
        return scaled, float(model.m / m), J, Jinv, Jinv @ model.J

    def payload_after(self) -> tuple[float, NDArray[np.float64]]:
        """(m_id/m, (3, 3, 3) [J, J^-1, J^-1 J_id]) after the payload change of ``faults``
        (the values before it where the change leaves one unchanged). A relative change
        (``payload_scale``) multiplies the vehicle's own mass and inertia before it."""
        f, model = self.faults, self.model
        _, ms, J, Jinv, S = self.payload()
        if f.payload_scale not in (0.0, 1.0):
            m = model.m if self.mass is None else float(self.mass)
            ms = float(model.m / (m * f.payload_scale))
            J = J * f.payload_scale
            Jinv = np.linalg.inv(J)
            S = Jinv @ model.J
        if f.payload_mass > 0.0:
            ms = float(model.m / f.payload_mass)
        if any(f.payload_inertia):
            jxx, jyy, jzz, jxz = (float(v) for v in f.payload_inertia)
            J = np.array([[jxx, 0.0, -jxz], [0.0, jyy, 0.0], [-jxz, 0.0, jzz]])
            Jinv = np.linalg.inv(J)
            S = Jinv @ model.J
        return ms, np.stack([J, Jinv, S])


def seeded_generators(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """Independent generators for Delta and for the wind, both fixed by the run seed."""
    ss_delta, ss_wind = np.random.SeedSequence(int(seed)).spawn(2)
    return np.random.default_rng(ss_delta), np.random.default_rng(ss_wind)


# ---------------------------------------------------------------------- the plant object
class Plant:
    """Fixed-step RK4 plant. ``step(u, dt)`` holds command u over dt (a multiple of h)."""

    def __init__(self, config: PlantConfig, seed: int, duration: float) -> None:
        self.config = config
        self.seed = int(seed)
        rng_delta, rng_wind = seeded_generators(seed)
        a = config.uncertainty
        self.delta = rng_delta.uniform(-a, a, size=(6, 9)) if a > 0 else np.zeros((6, 9))
        self.wind_noise = WindNoise(config.wind, duration + 1.0, rng_wind)
        wind = config.wind
        scaled, force_scale, Jp, Jpinv, moment_scale = config.payload()
        act = config.actuators
        sens = config.sensors
        dist, flt = config.disturbances, config.faults
        # the disturbances' own stream (the run's seed, a third child: Delta and wind noise unchanged)
        rng_dist = np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(3)[2])
        force_after, after = config.payload_after() if flt.payload_time >= 0.0 else (force_scale, np.zeros((3, 3, 3)))
        self.data = PlantData(
            air=config.model.airframe, delta=self.delta, B_wind=np.asarray(config.model.B_wind, dtype=float),
            wind_mean=np.array(wind.mean if wind.enabled else (0.0, 0.0), dtype=float),
            servo_lag=float(config.servo_lag), wind_on=bool(wind.enabled), tau_c=float(wind.tau_c),
            rho=float(wind.rho), noise_period=float(wind.noise_period), q=self.wind_noise.q,
            h=float(config.integration_step), guard_angle=float(config.guard_angle),
            guard_position=float(config.guard_position), scaled=bool(scaled), force_scale=force_scale,
            Jp=np.array(Jp, dtype=float), Jpinv=np.array(Jpinv, dtype=float),
            moment_scale=np.array(moment_scale, dtype=float), act_on=bool(act.enabled),
            act_pos=np.array(act.position_limit, dtype=float), act_rate=np.array(act.rate_limit, dtype=float),
            act_bw=np.array(act.bandwidth, dtype=float), act_state=np.zeros(4), act_u=np.zeros(4),
            act_count=np.zeros(2, dtype=np.int64), sens_on=bool(sens.enabled),
            sens_sigma=np.array(sens.sigma, dtype=float), sens_bias=np.array(sens.bias, dtype=float),
            sens_latency=int(sens.latency), sens_period=int(sens.period),
            sens_noise=(sensor_noise(seed, int(round((duration + 1.0) / config.control_period)) + 1) if sens.enabled
                        else np.zeros((1, 12))),
            sens_ring=np.zeros((int(sens.latency) + 1, 12)), sens_y=np.zeros(14),
            dist_on=bool(dist.enabled), dist_period=float(dist.table_period),
            dist_table=(wind_table(dist, duration + 1.0, rng_dist) if dist.enabled else np.zeros((2, 2))),
            dist_now=np.zeros(4), flt_on=bool(flt.enabled), flt=flt.as_array(), flt_state=np.zeros(4),
            flt_after=after)
        self._payload0 = (Jp.copy(), Jpinv.copy(), np.array(moment_scale, dtype=float).copy())
        self._force_after = force_after
        self._work = np.zeros((5, N_STATE))
        self._clock = np.zeros(1)               # t, shared with the compiled handle
        self._compiled = None
        self._entries = None
        self.track_truth = True     # keep the truth's second-derivative estimate up to date
        self.reset()

    def reset(self) -> None:
        """Hover at the origin, at rest, level, wind process at zero."""
        self.t = 0.0
        self.s = np.zeros(N_STATE)
        self.data.act_state[:] = 0.0
        self.data.act_count[:] = 0
        self.data.sens_ring[:] = 0.0
        self.data.sens_y[:] = 0.0
        self.data.dist_now[:] = 0.0
        self.data.flt_state[:] = 0.0
        self.data.flt_state[F_FORCE_SCALE] = self._force_after
        self.data.Jp[:, :], self.data.Jpinv[:, :], self.data.moment_scale[:, :] = self._payload0
        self.last_u = np.zeros(4)
        self._truth = np.zeros(N_TRUTH)
        self._truth_t = None
        self._prev_rate = np.zeros(6)
        self._have_prev_rate = False
        self._truth_accel = np.zeros(6)
        self._truth_entry = None

    def substeps(self, dt: float) -> int:
        """RK4 steps per control period dt; ValueError if dt is not a multiple of h."""
        h = self.config.integration_step
        n = int(round(dt / h))
        if n < 1 or abs(n * h - dt) > 1e-9:
            raise ValueError(f"control period {dt} s is not a multiple of the integration step {h} s")
        return n

    def derivative(self, s, u, qw) -> NDArray[np.float64]:
        """ds/dt at state s, command u, wind noise qw."""
        ds = np.zeros(N_STATE)
        derivative(np.asarray(s, dtype=float), np.asarray(u, dtype=float), (float(qw[0]), float(qw[1])),
                   self.data, ds)
        return ds

    def step(self, u, dt: float, truth: bool = True) -> None:
        """Integrate from t to t + dt with RK4 substeps, command u held. Raises Diverged.

        ``truth=False`` leaves the truth's update to the caller, who then calls
        :meth:`update_truth` (same ``dt``) before the next step: the plant node publishes the
        state first and updates the truth after (docs/GRAPH.md, "Speed of the graph")."""
        n = self.substeps(dt)
        self.last_u = np.array(u, dtype=float)
        if self.last_u.shape == (4,) and self.s.shape == (N_STATE,) and self.s.dtype == np.float64:
            # the compiled functions for exactly these types, without numba's per-call type
            # dispatch (heli_sim/jit.py entry_point; same machine code as a dispatched call)
            if self._entries is None:
                self._entries = (entry_point(rk4_step, self.s, self.last_u, self.t, n, self.data, self._work),
                                 entry_point(guard, self.s, self.data))
            rk4, guard_ = self._entries[:2]
        else:
            rk4, guard_ = rk4_step, guard
        self.t = float(rk4(self.s, self.last_u, float(self.t), int(n), self.data, self._work))
        code = guard_(self.s, self.data)
        if code != OK:
            raise Diverged(self.t, guard_reason(code, self.s))
        if self.track_truth and truth:
            self.update_truth(dt)

    # ------------------------------------------------------------------ outputs
    def measured(self, k: int) -> NDArray[np.float64]:
        """The state the controller and observer read at step k (16 numbers, the layout of s:
        the sensors' measurement in s[0:12] when they are on, else the state itself). Call it
        once per step, in step order: the sensors keep their latency buffer and hold."""
        if not self.data.sens_on:
            return self.s
        m = self.s.copy()
        m[0:14] = measure(self.s, int(k), self.data)
        return m

    def limit_counts(self) -> tuple[int, int]:
        """(saturated steps, rate-limited steps) of the actuators so far (0, 0 with them off)."""
        c = self.data.act_count
        return int(c[0]), int(c[1])

    def applied(self) -> NDArray[np.float64]:
        """The actuator positions the plant integrated with over the last step (= the command with them off)."""
        return self.data.act_u.copy()

    def state_values(self) -> list[float]:
        """position, velocity, euler, angular_velocity, flapping as one list: HeliState's values
        1..14 (wire.kernels.check_layouts checks that order against the message definition)."""
        return self.s[0:14].tolist()

    def state_arrays(self) -> dict[str, NDArray[np.float64]]:
        s = self.s
        return {"position": s[0:3].copy(), "velocity": s[3:6].copy(), "euler": s[6:9].copy(),
                "angular_velocity": s[9:12].copy(), "flapping": s[12:14].copy()}

    def update_truth(self, dt: float) -> None:
        """The truth at the state just reached (after ``step(u, dt, truth=False)``)."""
        args = (self.s, self.last_u, float(self.t), self.data, self._truth, self._work[0], self._prev_rate,
                self._truth_accel, self._have_prev_rate, float(dt))
        if self.last_u.shape == (4,) and self.last_u.dtype == np.float64:
            if self._truth_entry is None:       # without numba's per-call dispatch (step())
                self._truth_entry = entry_point(truth_update, *args)
            self._truth_entry(*args)
        else:
            truth_update(*args)
        self._have_prev_rate = True
        self._truth_t = self.t

    @property
    def t(self) -> float:
        """The plant's time [s]."""
        return float(self._clock[0])

    @t.setter
    def t(self, value: float) -> None:
        self._clock[0] = value

    # ------------------------------------------------------------------ compiled callers
    def compiled(self, dt: float) -> CompiledPlant:
        """The plant as a compiled caller works on it, for control period dt: the plant
        node's one call per step (heli_ft_control/wire/kernels.py ``plant_step``, the same
        rk4_step and guard as :meth:`step`) and the environment's (env/kernel.py) integrate
        its state, hold its command and advance its clock in place; the truth is then
        brought up to date by :meth:`truth_arrays`. The handle is rebuilt when :meth:`step`
        or :meth:`reset` rebound the arrays, so take it anew before each call."""
        h = self._compiled
        if h is None or h.s is not self.s or h.u is not self.last_u or self._compiled_dt != dt:
            h = self._compiled = CompiledPlant(self.s, self.last_u, self.substeps(dt), self.data, self._work,
                                               self._clock)
            self._compiled_dt = dt
        return h

    def truth_arrays(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(truth N_TRUTH, second derivatives 6) at the current state, without copies (valid
        until the next step): what :meth:`truth` returns, as its two arrays."""
        if self._truth_t != self.t:
            disturbance_truth(self.s, self.last_u, self.t, self.data, self._truth, self._work[0])
        return self._truth, self._truth_accel

    def truth(self) -> dict[str, NDArray[np.float64]]:
        """Ground truth disturbance (DisturbanceEstimate layout). Second derivatives are a
        backward difference of the analytic first derivative over the last control period."""
        if self._truth_t != self.t:
            disturbance_truth(self.s, self.last_u, self.t, self.data, self._truth, self._work[0])
        d = self._truth
        return {"force": d[0:3].copy(), "force_rate": d[6:9].copy(), "force_accel": self._truth_accel[0:3].copy(),
                "moment": d[3:6].copy(), "moment_rate": d[9:12].copy(), "moment_accel": self._truth_accel[3:6].copy(),
                "wind": d[12:14].copy()}

"""One parameter format for every runner: ROS 2 parameter YAML (``node: ros__parameters:``).

The same file feeds ``simulate`` (in process) and the ROS nodes (``--params-file``).
Parameters common to every node sit under ``/**``; node-specific ones under the node's
name. ``SCHEMA`` is the single declaration of every parameter: type (from the default),
unit, range and description. The ROS nodes declare exactly these, with descriptors.
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from heli_ft_control.control.controllers import MODES, ControllerConfig
from heli_ft_control.control.laws import observer_kind
from heli_ft_control.control.observer import KINDS as OBSERVER_KINDS
from heli_ft_control.control.observer import ObserverConfig
from heli_ft_control.control.reference import KINDS, MAX_WAYPOINTS, ReferenceConfig
from heli_ft_control.errors import ConfigError
from heli_ft_control.topics import NODES
from heli_sim.actuators import ActuatorConfig
from heli_sim.disturbances import CHANNELS, MAX_EVENTS, W20, DisturbanceConfig, FaultConfig, TurbulenceConfig
from heli_sim.model import HeliModel
from heli_sim.plant import PlantConfig
from heli_sim.sensors import SensorConfig
from heli_sim.wind import WindConfig

COMMON = "/**"
ROS_BUILTIN = {"use_sim_time", "start_type_description_service"}


@dataclass(frozen=True)
class Param:
    name: str
    default: Any
    unit: str
    description: str
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] | None = None
    length: int | None = None          # for list parameters

    @property
    def kind(self) -> str:
        d = self.default
        if isinstance(d, bool):
            return "bool"
        if isinstance(d, int):
            return "int"
        if isinstance(d, float):
            return "float"
        if isinstance(d, str):
            return "str"
        return "float_list"


def _p(name, default, unit, description, lo=None, hi=None, choices=None):
    length = len(default) if isinstance(default, (list, tuple)) else None
    if length is not None:
        default = [float(v) for v in default]
    return Param(name, default, unit, description, lo, hi, choices, length)


_M = HeliModel()

def _scheduling() -> list[Param]:
    """The scheduling parameters every lockstep node has (real-time policy and CPU affinity)."""
    return [
        _p("rt_priority", 0, "-", "real time: run this node under a real-time scheduling policy (rt_policy) at this "
           "priority, 1..99, set by the node itself at start-up (0 = the normal scheduler; needs CAP_SYS_NICE or root; "
           "sil --rt-priority; docs/GRAPH.md, \"Real-time runs\")", 0, 99),
        _p("rt_policy", "fifo", "-", "the real-time policy of rt_priority: SCHED_FIFO or SCHED_RR", choices=("fifo", "rr")),
        _p("cpus", "", "-", "CPU affinity of this node's process: comma-separated CPU numbers or ranges, e.g. '1' or "
           "'0-1' (empty = any; sil --cpus; docs/GRAPH.md, \"Real-time runs\")"),
    ]


SCHEMA: dict[str, list[Param]] = {
    COMMON: [
        _p("seed", 0, "-", "run seed: fixes the model uncertainty Delta and the wind noise", 0, 2**31 - 1),
        _p("duration", 30.0, "s", "simulated flight time", 0.01, 3600.0),
        _p("control_period", 0.005, "s", "lockstep step: control, observer and state publishing period", 0.0005, 0.1),
        _p("realtime", False, "-", "pace the plant by the wall clock instead of lockstep (late commands are held)"),
        _p("plant.airframe", "", "-", "airframe: a name under config/airframes/ (representative, r50) or a parameter file; "
           "its values are defaults the file's own values override (empty = the schema defaults, i.e. representative; "
           "docs/MODEL.md, \"Airframes\")"),
        _p("model.m", _M.m, "kg", "mass the derivatives were identified for (the nominal model's); the flying vehicle's "
           "own mass is the plant's 'mass'", 0.1, 1000.0),
        _p("model.g", _M.g, "m/s^2", "gravity", 0.0, 20.0),
        _p("model.inertia", [_M.Jxx, _M.Jyy, _M.Jzz, _M.Jxz], "kg m^2", "[Jxx, Jyy, Jzz, Jxz] the derivatives were "
           "identified for (gyroscopic term of the nominal model and of the plant)", -100.0, 100.0),
        _p("model.Z_w", _M.Z_w, "1/s", "heave damping", -100.0, 0.0),
        _p("model.Z_col", _M.Z_col, "m/s^2/rad", "collective effectiveness (nonzero)", -1000.0, -1e-6),
        _p("model.tau", _M.tau, "s", "rotor time constant in A", 0.0, 10.0),
        _p("model.L_b_L_a", [_M.L_b, _M.L_a], "1/s^2", "[L_b, L_a]", -1e4, 1e4),
        _p("model.M_b_M_a", [_M.M_b, _M.M_a], "1/s^2", "[M_b, M_a]", -1e4, 1e4),
        _p("model.L_lon_L_lat", [_M.L_lon, _M.L_lat], "rad/s^2/rad", "[L_lon, L_lat]", -1e4, 1e4),
        _p("model.M_lon_M_lat", [_M.M_lon, _M.M_lat], "rad/s^2/rad", "[M_lon, M_lat]", -1e4, 1e4),
        _p("model.N_col_N_r_N_ped", [_M.N_col, _M.N_r, _M.N_ped], "mixed", "[N_col rad/s^2/rad, N_r 1/s, N_ped rad/s^2/rad]", -1e4, 1e4),
        _p("model.B_wind", [v for row in _M.B_wind for v in row], "per m/s", "6x2 row-major, rows dF_xyz, dM_xyz; columns wind x_b, y_b", -100.0, 100.0),
    ],
    "plant": [
        _p("integration_step", 0.001, "s", "fixed RK4 step; must divide the control period", 1e-5, 0.01),
        _p("servo_lag", 0.1, "s", "servo/flapping time constant tau_f (0 = no lag)", 0.0, 1.0),
        _p("uncertainty", 0.5, "-", "entries of Delta drawn from U(-a, a) (0 = none)", 0.0, 5.0),
        _p("actuator.enabled", False, "-", "servo model between command and rotor: position and rate limit, bandwidth "
           "(heli_sim/actuators.py); every limited step is counted and reported"),
        _p("actuator.position_limit", [10.0, 10.0, 10.0, 10.0], "rad", "|[col, lon, lat, ped]| limit of the servos",
           1e-6, 1e3),
        _p("actuator.rate_limit", [1e3, 1e3, 1e3, 1e3], "rad/s", "|rate| limit of the servos [col, lon, lat, ped]",
           1e-6, 1e6),
        _p("actuator.bandwidth", [0.0, 0.0, 0.0, 0.0], "rad/s", "first-order servo bandwidth [col, lon, lat, ped] "
           "(0 = ideal)", 0.0, 1e5),
        _p("sensors.preset", "ideal", "-", "measurement model between plant and controller/observer "
           "(heli_sim/sensors.py; docs/MODEL.md, \"Sensors\"): ideal = the exact state; custom = the sensors.* values below",
           choices=("ideal", "ins", "gps_imu", "custom")),
        _p("sensors.sigma", [0.0] * 12, "m, m/s, rad, rad/s", "custom: white-noise std of [P(3), V(3), Theta(3), omega(3)]",
           0.0, 100.0),
        _p("sensors.bias", [0.0] * 12, "m, m/s, rad, rad/s", "custom: constant bias of the same 12 channels", -100.0, 100.0),
        _p("sensors.latency", 0, "steps", "custom: latency in whole control periods", 0, 1000),
        _p("sensors.period", 1, "steps", "custom: output every this many control periods (held between)", 1, 1000),
        _p("mass", 0.0, "kg", "the vehicle's own mass, e.g. with a payload (0 = model.m); plant only: the identified "
           "forces act on it, the controllers keep model.m", 0.0, 1000.0),
        _p("inertia", [0.0, 0.0, 0.0, 0.0], "kg m^2", "the vehicle's own [Jxx, Jyy, Jzz, Jxz] (all 0 = model.inertia); "
           "plant only", -100.0, 100.0),
        _p("wind.enabled", True, "-", "gusty wind on/off"),
        _p("wind.mean", [5.0, 5.0], "m/s", "constant wind d_c along body [x_b, y_b]", -100.0, 100.0),
        _p("wind.tau_c", 3.2, "s", "Gauss-Markov time constant", 1e-3, 1e3),
        _p("wind.rho", 0.5, "-", "noise gain", 0.0, 100.0),
        _p("wind.sigma", 3.6576, "m/s", "std of the white noise q_w per component", 0.0, 100.0),
        _p("wind.noise_period", 0.1, "s", "hold time of each noise sample; must be a multiple of integration_step", 1e-4, 10.0),
        _p("turbulence.enabled", False, "-", "Dryden turbulence (MIL-F-8785C low-altitude forms, seeded) added to the "
           "wind (heli_sim/disturbances.py; docs/MODEL.md, \"Scenario disturbances and faults\")"),
        _p("turbulence.intensity", "light", "-", "20 ft wind W20 of MIL-F-8785C fig. 10: light 15 kt, moderate 30 kt, "
           "severe 45 kt", choices=tuple(W20)),
        _p("turbulence.altitude", 7.0, "m", "altitude h of the scale lengths and intensities (clamped to 10-1000 ft)",
           0.0, 1000.0),
        _p("turbulence.airspeed", 5.0, "m/s", "speed V the frozen field passes the rotor with (hover: the mean wind's)",
           0.1, 100.0),
        _p("turbulence.direction", 45.0, "deg", "direction of the longitudinal component u, from body x_b towards y_b",
           -360.0, 360.0),
        _p("gust.count", 0, "-", f"1-cosine gusts used (of {MAX_EVENTS})", 0, MAX_EVENTS),
        _p("gust.start", [0.0] * MAX_EVENTS, "s", "start time of each gust", 0.0, 3600.0),
        _p("gust.length", [1.0] * MAX_EVENTS, "s", "duration of each gust", 1e-3, 3600.0),
        _p("gust.amplitude", [0.0] * (2 * MAX_EVENTS), "m/s", "peak of each gust along [x_b, y_b], flattened "
           "(d = A/2 (1 - cos(2 pi (t - t0) / T)))", -100.0, 100.0),
        _p("wind_step.count", 0, "-", f"mean-wind steps used (of {MAX_EVENTS})", 0, MAX_EVENTS),
        _p("wind_step.time", [0.0] * MAX_EVENTS, "s", "time of each step", 0.0, 3600.0),
        _p("wind_step.change", [0.0] * (2 * MAX_EVENTS), "m/s", "change of the mean wind along [x_b, y_b] at each step, "
           "flattened", -100.0, 100.0),
        _p("fault.loe_time", -1.0, "s", "loss of effectiveness of one channel from this time (< 0 = none)", -1.0, 3600.0),
        _p("fault.loe_channel", "col", "-", "channel of the loss of effectiveness", choices=CHANNELS),
        _p("fault.loe_effectiveness", 0.5, "-", "the channel's applied command is scaled by this", 0.0, 1.0),
        _p("fault.stuck_time", -1.0, "s", "a servo sticks at its position of this time (< 0 = none)", -1.0, 3600.0),
        _p("fault.stuck_channel", "lon", "-", "channel of the stuck servo", choices=CHANNELS),
        _p("fault.payload_time", -1.0, "s", "the vehicle's mass and inertia change at this time (< 0 = none); the "
           "controllers keep model.m", -1.0, 3600.0),
        _p("fault.payload_mass", 0.0, "kg", "the vehicle's mass after the change (0 = unchanged; exclusive with "
           "fault.payload_scale)", 0.0, 1000.0),
        _p("fault.payload_inertia", [0.0, 0.0, 0.0, 0.0], "kg m^2", "[Jxx, Jyy, Jzz, Jxz] after the change "
           "(all 0 = unchanged; exclusive with fault.payload_scale)", -100.0, 100.0),
        _p("fault.payload_scale", 0.0, "-", "relative payload: the vehicle's own mass and inertia are multiplied by "
           "this at the change, on any airframe (0 or 1 = unchanged; exclusive with fault.payload_mass and "
           "fault.payload_inertia)", 0.0, 10.0),
        _p("guard_angle", 85.0, "deg", "|roll| or |pitch| beyond this ends the run as diverged", 1.0, 89.9),
        _p("guard_position", 1000.0, "m", "|position| beyond this ends the run as diverged", 1.0, 1e6),
        _p("command_timeout", 10.0, "s", "wall time to wait for a step's command before failing the run", 0.1, 3600.0),
        _p("start_delay", 0.2, "s", "settle time after every peer reported ready, before the first step", 0.0, 60.0),
        _p("command_range", 10.0, "rad", "a command with |value| beyond this is rejected", 0.0, 1e3),
        _p("wait_for", "reference,observer,controller,recorder", "-",
           "comma-separated nodes whose /heli/ready report the first step waits for"),
        _p("realtime_max_late_fraction", 0.01, "-", "real time: a run with more than this fraction of its steps' commands "
           "late or missing (not there by the step's deadline) is marked timing-invalid (cause TIMING), not counted as "
           "the controller's result (docs/GRAPH.md, \"Real-time runs\")", 0.0, 1.0),
        *_scheduling(),
    ],
    "reference": [
        _p("switch_time", 7.0, "s", "end of the climb, start of the figure-8", 0.0, 3600.0),
        _p("climb_height", 7.0, "m", "final climb height h", -1e3, 1e3),
        _p("climb_rate", 0.3, "1/s", "climb exponent c", 1e-3, 100.0),
        _p("x_amplitude", 20.0, "m", "figure-8 x amplitude", -1e3, 1e3),
        _p("y_amplitude", 10.0, "m", "figure-8 y amplitude", -1e3, 1e3),
        _p("period", 23.0, "s", "figure-8 period", 0.1, 3600.0),
        _p("smooth_switch", 0.0, "s", "C4 blend-in time of the figure-8 (0 = the paper's step)", 0.0, 100.0),
        _p("kind", "paper", "-", "reference: paper (eq. 56, the values above), hover, step, lissajous, waypoints "
           "(control/reference.py; docs/MODEL.md, \"Scenario references\")", choices=KINDS),
        _p("target", [0.0, 0.0, 0.0], "m", "hover / step: target position P (NED, z down)", -1e4, 1e4),
        _p("target_yaw", 0.0, "deg", "step: final yaw", -180.0, 180.0),
        _p("step_time", 1.0, "s", "step: start of the C4 ramp", 0.0, 3600.0),
        _p("step_duration", 2.0, "s", "step: duration of the C4 ramp (10-90 % rise 0.41 of it)", 0.01, 3600.0),
        _p("liss_amplitude", [10.0, 5.0, 0.0], "m", "lissajous: amplitudes A (NED)", -1e3, 1e3),
        _p("liss_harmonics", [1.0, 2.0, 0.0], "-", "lissajous: harmonics n of w = 2 pi / liss_period (1, 2, 0: figure-8)",
           0.0, 100.0),
        _p("liss_period", 20.0, "s", "lissajous: base period", 0.1, 3600.0),
        _p("blend", 5.0, "s", "lissajous: C4 blend-in time from rest", 0.01, 3600.0),
        _p("waypoint_count", 1, "-", "waypoints: how many of the waypoints below are used", 1, MAX_WAYPOINTS),
        _p("waypoints", [0.0] * (3 * MAX_WAYPOINTS), "m", f"waypoints: up to {MAX_WAYPOINTS} points (x, y, z NED) "
           "after the origin at t = 0, flattened", -1e4, 1e4),
        _p("waypoint_times", [float(i + 1) for i in range(MAX_WAYPOINTS)], "s", "waypoints: their times (increasing)",
           0.0, 3600.0),
        _p("nice", 10, "-", "CPU niceness this node adds to itself once it has reported ready: it is off the lockstep's critical "
           "path and yields the CPU to plant, observer and controller (0 = none; docs/GRAPH.md, \"Speed of the graph\")",
           0, 19),
        *_scheduling(),
    ],
    "observer": [
        _p("lambdas", [3.0, 2.0, 1.5, 1.1], "-", "HOSMDO coefficients lambda_0..lambda_3", 0.0, 100.0),
        _p("L_force", [10.0, 10.0, 10.0], "m/s^5", "bound on |d^3 dF/dt^3| per earth axis", 1e-6, 1e6),
        _p("L_moment", [10.0, 10.0, 20.0], "rad/s^5", "bound on |d^3 dM/dt^3| per body axis", 1e-6, 1e6),
        *_scheduling(),
        _p("kind", "hosmdo", "-", "estimator: the HOSMDO or the linear extended-state observer 'eso' (a law that "
           "names its observer, e.g. ft_eso, sets it; docs/MODEL.md, \"Baseline ladder\")", choices=OBSERVER_KINDS),
        _p("eso_bandwidth", [5.0, 5.0], "rad/s", "ESO bandwidth w of the [force, moment] channels "
           "(all four error poles at -w; unsourced: chosen, see docs/MODEL.md)", 1e-3, 1e3),
    ],
    "controller": [
        _p("mode", "ft_do", "-", "control law", choices=MODES),
        _p("beta", [2.0, 5.0, 20.0, 50.0], "-", "FT position gains beta_1..beta_4", 1e-6, 1e6),
        _p("beta_yaw", [20.0, 50.0], "-", "FT yaw gains", 1e-6, 1e6),
        _p("k", [2.0, 5.0, 20.0, 50.0], "-", "BS position gains k_1..k_4", 1e-6, 1e6),
        _p("k_yaw", [20.0, 50.0], "-", "BS yaw gains", 1e-6, 1e6),
        _p("tau_exp", -2.0 / 31.0, "-", "FT power increment tau (r_{k+1} = r_k + tau)", -0.2499, 0.0),
        _p("guard_angle", 85.0, "deg", "attitude limit of the input mapping (Assumption 2)", 1.0, 89.9),
        _p("thrust_min", 1.0, "N", "T_m at or below this ends the run as diverged", 0.0, 1e4),
        _p("command_limit", [10.0, 10.0, 10.0, 10.0], "rad", "clip of [col, lon, lat, ped] in the law; a clipped step "
           "is counted (diagnostics 'saturated', simulate, evaluate, the study row 'command_clipped_steps')", 1e-6, 1e3),
        _p("estimate_limit", [1e6, 1e6, 1e6, 1e6], "mixed",
           "FT+DO: clip of the fed-forward |dF| m/s^2, |dF'| m/s^3, |dF''| m/s^4, |dM| rad/s^2", 1e-6, 1e9),
        _p("feedforward_order", 2, "-", "FT+DO: derivatives of dF fed forward (0, 1, 2)", 0, 2),
        _p("pid.position", [9.0, 3.0, 4.8], "-", "PID: position [kp 1/s^2, ki 1/s^3, kd 1/s] (unsourced: "
           "chosen, docs/MODEL.md)", 0.0, 1e4),
        _p("pid.attitude", [400.0, 40.0], "-", "PID: attitude [kp 1/s^2, kd 1/s]", 0.0, 1e5),
        _p("pid.yaw", [100.0, 20.0], "-", "PID: yaw [kp 1/s^2, kd 1/s]", 0.0, 1e5),
        _p("pid.integral_limit", 2.0, "m s", "PID: clamp of each integral of the position error (anti-windup)", 0.0, 1e3),
        _p("pid.tilt_limit", 45.0, "deg", "PID: limit of the commanded roll and pitch", 1.0, 80.0),
        _p("lqr.state_max", [0.5, 1.0, 0.2, 1.0, 2.0], "mixed", "LQR/LQI Bryson maxima [position m, velocity m/s, "
           "attitude rad, rate rad/s, integral m s] (Q = diag 1/max^2)", 1e-6, 1e6),
        _p("lqr.input_max", [0.1, 0.05, 0.1], "rad", "LQR/LQI Bryson maxima of [collective, cyclic, pedal] "
           "(R = diag 1/max^2)", 1e-6, 1e3),
        _p("lqr.integral_limit", 5.0, "m s", "LQI: clamp of each integral of the position error (anti-windup)", 0.0, 1e3),
        _p("plugin", "", "-", "controller plugin 'pkg.module:Class' or a registered law run instead of 'mode' "
           "(empty = the built-in law of 'mode'; docs/CONTRACT.md)"),
        *_scheduling(),
        _p("test_late_step", -1, "-", "test only: the controller sleeps 3 control periods before it publishes the "
           "command of this step, so that in a real-time run that command is late by construction (-1 = never)",
           -1, 2**31 - 1),
    ],
    "recorder": [
        _p("output_dir", "bags", "-", "folder the run folder is created in"),
        _p("run_id", "", "-", "run folder name (empty = <mode>-seed<seed>-<utc time>)"),
        _p("chunk_size", 262144, "bytes", "MCAP chunk size; each full chunk is flushed to disk", 1024, 64 * 2**20),
        _p("config_file", "", "-", "parameter file of the run, embedded in the bag (set by sil)"),
        _p("controller_mode", "", "-", "controller mode of the run, embedded in the bag (set by sil)"),
        _p("git_commit", "", "-", "source commit of the run if known, embedded in the bag (set by sil)"),
        _p("idle_timeout", 1.0, "s", "after the plant's final status, close once no message came for this long", 0.05, 60.0),
        _p("live_feed", "", "-", "Unix socket of the live view to send samples of the lockstep topics to "
           "(empty = none; set by sil --foxglove; docs/GRAPH.md, \"Live view\")"),
        _p("live_rate", 50.0, "Hz", "at most this many live-view samples of each topic per second of wall time",
           0.1, 1000.0),
        _p("nice", 5, "-", "CPU niceness this node adds to itself once it has reported ready: it is off the lockstep's critical "
           "path and yields the CPU to plant, observer and controller; 5, not 10 as the reference: it must keep up "
           "(0 = none; docs/GRAPH.md, \"Speed of the graph\")",
           0, 19),
    ],
}

SCHEMA_BY_NAME = {node: {p.name: p for p in params} for node, params in SCHEMA.items()}


def node_params(node: str) -> list[Param]:
    """Every parameter a node declares: the common ones, then its own."""
    return SCHEMA[COMMON] + SCHEMA[node]


def _flatten(d: dict, prefix: str = "") -> dict[str, Any]:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def check_value(p: Param, value: Any, where: str) -> Any:
    """Coerce and check one value; ConfigError naming the parameter (``where`` is a prefix)."""
    name = p.name
    kind = p.kind
    if kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{where}parameter '{name}': expected true/false, got {value!r}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise ConfigError(f"{where}parameter '{name}': expected a string, got {value!r}")
        if p.choices and value not in p.choices:
            raise ConfigError(f"{where}parameter '{name}': {value!r} is not one of {list(p.choices)}")
        return value
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}parameter '{name}': expected an integer, got {value!r}")
        vals = [value]
    elif kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}parameter '{name}': expected a number, got {value!r}")
        value = float(value)
        vals = [value]
    else:
        if not isinstance(value, (list, tuple)) or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
            raise ConfigError(f"{where}parameter '{name}': expected a list of {p.length} numbers, got {value!r}")
        if len(value) != p.length:
            raise ConfigError(f"{where}parameter '{name}': expected {p.length} numbers, got {len(value)}")
        value = [float(v) for v in value]
        vals = value
    for v in vals:
        if not math.isfinite(v):
            raise ConfigError(f"{where}parameter '{name}': {v!r} is not finite")
        if (p.lo is not None and v < p.lo) or (p.hi is not None and v > p.hi):
            raise ConfigError(f"{where}parameter '{name}': {v!r} out of range [{p.lo}, {p.hi}] {p.unit}")
    return value


AIRFRAME = "plant.airframe"


def airframe_path(value: str, base: Path | None = None) -> Path:
    """The parameter file of an airframe: a name under config/airframes/, or a path
    (relative to ``base``, the folder of the file naming it, then to the working directory)."""
    if value and "/" not in value and not value.endswith((".yaml", ".yml")):
        folder = default_config_path("scenario.yaml").parent / "airframes"
        path = folder / f"{value}.yaml"
        if not path.is_file():
            known = sorted(p.stem for p in folder.glob("*.yaml"))
            raise ConfigError(f"parameter '{AIRFRAME}': no airframe '{value}' (known: {', '.join(known)})")
        return path
    path = Path(value)
    if not path.is_absolute() and base is not None and (base / path).is_file():
        path = base / path
    if not path.is_file():
        raise ConfigError(f"parameter '{AIRFRAME}': airframe file {value} does not exist")
    return path


def expand_airframe(sections: dict[str, dict[str, Any]], base: Path | None = None,
                    seen: tuple[Path, ...] = ()) -> dict[str, dict[str, Any]]:
    """``sections`` over the airframe file it names (``plant.airframe`` in ``/**``): the
    airframe's values are defaults, the sections' own values win; the name stays recorded."""
    value = sections.get(COMMON, {}).get(AIRFRAME, "")
    if not value:
        return sections
    if not isinstance(value, str):
        raise ConfigError(f"parameter '{AIRFRAME}': expected a string, got {value!r}")
    path = airframe_path(value, base).resolve()
    if path in seen:
        return sections
    frame = expand_airframe(read_param_file(path, expand=False), path.parent, seen + (path,))
    merged = {k: dict(v) for k, v in frame.items()}
    for section, values in sections.items():
        merged.setdefault(section, {}).update(values)
    return merged


def read_text(path: str | Path, what: str) -> str:
    """The text of a UTF-8 file; ConfigError naming ``what`` and the path if it is missing, a
    directory, unreadable or not UTF-8 text."""
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{what} {path} does not exist") from None
    except IsADirectoryError:
        raise ConfigError(f"{what} {path} is a directory, not a file") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{what} {path} is not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    except OSError as exc:
        raise ConfigError(f"{what} {path} cannot be read: {exc.strerror or exc}") from None


# A plain scalar such as 1e9 or -2.5E-3 is a float for rcl's parameter parser (it tries
# strtod) but a string for YAML 1.1 (which wants a dot): read it as the nodes do.
FLOAT_EXP = re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$")


class ParamLoader(yaml.SafeLoader):
    """yaml.SafeLoader that also reads exponent floats without a dot (``1e9``) as numbers."""


ParamLoader.add_implicit_resolver("tag:yaml.org,2002:float", FLOAT_EXP, list("-+0123456789"))


class _ParamDumper(yaml.SafeDumper):
    """Quotes every string that rcl would read as a number or a boolean (a run label "nan",
    "inf" or "1e3" must reach the node as a string)."""


def _looks_typed(text: str) -> bool:
    if text.strip().lower() in ("true", "false", "yes", "no", "on", "off", "null", "~", ""):
        return True
    try:
        float(text)
        return True
    except ValueError:
        return False


def _represent_str(dumper: yaml.SafeDumper, value: str):
    style = '"' if _looks_typed(value) else None
    return dumper.represent_scalar("tag:yaml.org,2002:str", value, style=style)


_ParamDumper.add_representer(str, _represent_str)


def read_param_file(path: str | Path, expand: bool = True) -> dict[str, dict[str, Any]]:
    """Parse a ROS 2 parameter YAML into {section: {flat name: value}}; check structure.

    With ``expand`` the airframe the file names (``plant.airframe``) is merged in underneath.
    A file without any parameter, or with a section whose ``ros__parameters`` is empty (a
    file cut off after that line), is refused; parameters a file does not set take the
    schema defaults (docs/PARAMETERS.md), not those of config/scenario.yaml."""
    path = Path(path)
    text = read_text(path, "parameter file")
    try:
        doc = yaml.load(text, Loader=ParamLoader)
    except yaml.YAMLError as exc:
        raise ConfigError(f"parameter file {path} is not valid YAML: {' '.join(str(exc).split())}") from None
    if doc is None:
        raise ConfigError(f"parameter file {path} is empty (no parameters at all)")
    if not isinstance(doc, dict):
        raise ConfigError(f"parameter file {path}: expected a mapping of node names")
    sections: dict[str, dict[str, Any]] = {}
    for node, body in doc.items():
        key = str(node).lstrip("/") if str(node) != COMMON else COMMON
        if key not in NODES and key != COMMON:
            raise ConfigError(f"parameter file {path}: unknown node section '{node}' (known: {COMMON}, {', '.join(NODES)})")
        if not isinstance(body, dict) or set(body) != {"ros__parameters"}:
            raise ConfigError(f"parameter file {path}: section '{node}' must hold exactly 'ros__parameters'")
        params = body["ros__parameters"]
        if params is None or params == {}:
            raise ConfigError(f"parameter file {path}: '{node}.ros__parameters' is empty (is the file cut off?)")
        if not isinstance(params, dict):
            raise ConfigError(f"parameter file {path}: '{node}.ros__parameters' must be a mapping")
        for name, value in _flatten(params).items():
            if value is None:
                raise ConfigError(f"parameter file {path}: parameter '{node}.{name}' has no value")
        sections[key] = _flatten(params)
    if expand:
        sections = expand_airframe(sections, path.resolve().parent, (path.resolve(),))
    return sections


def _nest(flat: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, value in flat.items():
        d = out
        *parents, leaf = name.split(".")
        for part in parents:
            d = d.setdefault(part, {})
        d[leaf] = value
    return out


def write_param_file(sections: dict[str, dict[str, Any]], overrides: dict[str, dict[str, Any]], path: str | Path) -> None:
    """Write a ROS 2 parameter YAML: ``sections`` (as read_param_file returns) updated by ``overrides``."""
    merged = {k: dict(v) for k, v in sections.items()}
    for section, values in overrides.items():
        merged.setdefault(section, {}).update(values)
    doc = {section: {"ros__parameters": _nest(values)} for section, values in merged.items()}
    Path(path).write_text(yaml.dump(doc, Dumper=_ParamDumper, sort_keys=False, default_flow_style=None))


def resolve(sections: dict[str, dict[str, Any]], node: str, where: str = "") -> dict[str, Any]:
    """Values for one node: schema defaults, then ``/**``, then the node's section; checked."""
    known = {p.name: p for p in node_params(node)}
    values = {name: p.default for name, p in known.items()}
    for section in (COMMON, node):
        for name, value in sections.get(section, {}).items():
            if name in ROS_BUILTIN:
                continue
            if name not in known:
                if section == COMMON and any(name in SCHEMA_BY_NAME[n] for n in NODES):
                    continue   # a node-specific parameter given for all nodes
                raise ConfigError(f"{where}unknown parameter '{section}.{name}' for node '{node}'")
            values[name] = check_value(known[name], value, f"{where}{section}: ")
    return values


@dataclass(frozen=True)
class RunConfig:
    """Everything one closed-loop run needs, built from the parameter file."""

    seed: int = 0
    duration: float = 30.0
    control_period: float = 0.005
    model: HeliModel = field(default_factory=HeliModel)
    plant: PlantConfig = field(default_factory=PlantConfig)
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)
    observer: ObserverConfig = field(default_factory=ObserverConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    source: str = "<defaults>"
    airframe: str = ""                  # plant.airframe as given ("" = the schema defaults: representative)

    @property
    def steps(self) -> int:
        return int(round(self.duration / self.control_period))

    def with_mode(self, mode: str) -> "RunConfig":
        """The same run with another controller: a registered name or "pkg.module:Class". A law
        that names its observer (heli_ft_control.control.laws) also sets the observer's kind."""
        kind = observer_kind(mode)
        observer = self.observer if kind is None else replace(self.observer, kind=kind)
        return replace(self, controller=replace(self.controller, mode=mode), observer=observer)

    def with_seed(self, seed: int) -> "RunConfig":
        return replace(self, seed=int(seed))


def mode_overrides(mode: str) -> dict[str, dict[str, Any]]:
    """The parameter-file overrides of a run of ``mode`` (the graph's form of ``with_mode``)."""
    kind = observer_kind(mode)
    return {"controller": {"mode": mode}, **({"observer": {"kind": kind}} if kind else {})}


def model_from(v: dict[str, Any]) -> HeliModel:
    J = v["model.inertia"]
    bw = v["model.B_wind"]
    return HeliModel(
        m=v["model.m"], g=v["model.g"], Jxx=J[0], Jyy=J[1], Jzz=J[2], Jxz=J[3],
        Z_w=v["model.Z_w"], Z_col=v["model.Z_col"], tau=v["model.tau"],
        L_b=v["model.L_b_L_a"][0], L_a=v["model.L_b_L_a"][1],
        M_b=v["model.M_b_M_a"][0], M_a=v["model.M_b_M_a"][1],
        L_lon=v["model.L_lon_L_lat"][0], L_lat=v["model.L_lon_L_lat"][1],
        M_lon=v["model.M_lon_M_lat"][0], M_lat=v["model.M_lon_M_lat"][1],
        N_col=v["model.N_col_N_r_N_ped"][0], N_r=v["model.N_col_N_r_N_ped"][1], N_ped=v["model.N_col_N_r_N_ped"][2],
        B_wind=tuple((bw[2 * i], bw[2 * i + 1]) for i in range(6)),
    )


def _check_model(v: dict[str, Any], where: str) -> None:
    J = v["model.inertia"]
    Jm = np.array([[J[0], 0, -J[3]], [0, J[1], 0], [-J[3], 0, J[2]]])
    if np.any(np.linalg.eigvalsh(Jm) <= 0):
        raise ConfigError(f"{where}parameter 'model.inertia': {J} is not positive definite")
    a, b = v["model.L_lon_L_lat"]
    c, d = v["model.M_lon_M_lat"]
    if abs(a * d - b * c) < 1e-9 or abs(v["model.N_col_N_r_N_ped"][2]) < 1e-9:
        raise ConfigError(f"{where}parameters 'model.L_lon_L_lat', 'model.M_lon_M_lat', 'model.N_col_N_r_N_ped': "
                          "the cyclic/pedal input matrix B2 is singular")


def parse_cpus(text: str) -> set[int]:
    """'0,2-3' -> {0, 2, 3} (the ``cpus`` parameter, sil --cpus); ConfigError naming the problem, also for CPUs
    this process may not use."""
    cpus: set[int] = set()
    for part in (p.strip() for p in text.split(",")):
        lo, sep, hi = part.partition("-")
        try:
            first, last = int(lo), int(hi) if sep else int(lo)
        except ValueError:
            raise ConfigError(f"parameter 'cpus': {text!r} is not a list of CPU numbers or ranges (e.g. '1' or '0-1')") from None
        if first < 0 or last < first:
            raise ConfigError(f"parameter 'cpus': {part!r} is not a CPU number or an increasing range")
        cpus.update(range(first, last + 1))
    have = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else set(range(os.cpu_count() or 1))
    if not cpus <= have:
        raise ConfigError(f"parameter 'cpus': CPU(s) {sorted(cpus - have)} not available to this process "
                          f"(it may use {sorted(have)})")
    return cpus


def common_check(v: dict[str, Any], where: str = "") -> None:
    _check_model(v, where)
    n = v["duration"] / v["control_period"]
    if abs(n - round(n)) > 1e-6:
        raise ConfigError(f"{where}parameter 'duration': {v['duration']} s is not a whole number of control periods "
                          f"({v['control_period']} s)")


def plant_config_from(v: dict[str, Any], where: str = "") -> PlantConfig:
    h = v["integration_step"]
    for name, period in (("control_period", v["control_period"]), ("wind.noise_period", v["wind.noise_period"])):
        n = period / h
        if abs(n - round(n)) > 1e-6:
            raise ConfigError(f"{where}parameter '{name}': {period} s is not a multiple of integration_step = {h} s")
    for name in ("inertia", "fault.payload_inertia"):
        J = v[name]
        if any(J):
            Jm = np.array([[J[0], 0, -J[3]], [0, J[1], 0], [-J[3], 0, J[2]]])
            if np.any(np.linalg.eigvalsh(Jm) <= 0):
                raise ConfigError(f"{where}parameter '{name}': {J} is not positive definite")
    if v["fault.payload_scale"] not in (0.0, 1.0) and (v["fault.payload_mass"] > 0.0 or any(v["fault.payload_inertia"])):
        raise ConfigError(f"{where}parameters 'fault.payload_scale' and 'fault.payload_mass' / 'fault.payload_inertia' "
                          "are exclusive: give the payload relative (a factor) or absolute (kg, kg m^2), not both")
    J = v["inertia"]
    ng, nw = v["gust.count"], v["wind_step.count"]
    dist = DisturbanceConfig(
        turbulence=TurbulenceConfig(enabled=v["turbulence.enabled"], intensity=v["turbulence.intensity"],
                                    altitude=v["turbulence.altitude"], airspeed=v["turbulence.airspeed"],
                                    direction=v["turbulence.direction"]),
        gusts=tuple((v["gust.start"][i], v["gust.length"][i], v["gust.amplitude"][2 * i], v["gust.amplitude"][2 * i + 1])
                    for i in range(ng)),
        wind_steps=tuple((v["wind_step.time"][i], v["wind_step.change"][2 * i], v["wind_step.change"][2 * i + 1])
                         for i in range(nw)))
    faults = FaultConfig(loe_time=v["fault.loe_time"], loe_channel=CHANNELS.index(v["fault.loe_channel"]),
                         loe_effectiveness=v["fault.loe_effectiveness"], stuck_time=v["fault.stuck_time"],
                         stuck_channel=CHANNELS.index(v["fault.stuck_channel"]), payload_time=v["fault.payload_time"],
                         payload_mass=v["fault.payload_mass"], payload_inertia=tuple(v["fault.payload_inertia"]),
                         payload_scale=v["fault.payload_scale"])
    return PlantConfig(
        disturbances=dist, faults=faults,
        model=model_from(v), integration_step=h, servo_lag=v["servo_lag"], uncertainty=v["uncertainty"],
        mass=v["mass"] if v["mass"] > 0 else None, inertia=tuple(J) if any(J) else None,
        sensors=(SensorConfig(preset="custom", sigma=tuple(v["sensors.sigma"]), bias=tuple(v["sensors.bias"]),
                              latency=v["sensors.latency"], period=v["sensors.period"])
                 if v["sensors.preset"] == "custom" else SensorConfig.from_preset(v["sensors.preset"])),
        control_period=v["control_period"],
        actuators=ActuatorConfig(enabled=v["actuator.enabled"], position_limit=tuple(v["actuator.position_limit"]),
                                 rate_limit=tuple(v["actuator.rate_limit"]), bandwidth=tuple(v["actuator.bandwidth"])),
        wind=WindConfig(enabled=v["wind.enabled"], mean=tuple(v["wind.mean"]), tau_c=v["wind.tau_c"],
                        rho=v["wind.rho"], sigma=v["wind.sigma"], noise_period=v["wind.noise_period"]),
        guard_angle=math.radians(v["guard_angle"]), guard_position=v["guard_position"],
    )


def reference_config_from(v: dict[str, Any], where: str = "") -> ReferenceConfig:
    n = v["waypoint_count"]
    pts = tuple(tuple(v["waypoints"][3 * i:3 * i + 3]) for i in range(n))
    times = tuple(v["waypoint_times"][:n])
    if v["kind"] == "waypoints" and any(b <= a for a, b in zip((0.0,) + times, times)):
        raise ConfigError(f"{where}parameter 'waypoint_times': the first {n} must be increasing and after 0, got "
                          f"{list(times)}")
    return ReferenceConfig(switch_time=v["switch_time"], climb_height=v["climb_height"], climb_rate=v["climb_rate"],
                           x_amplitude=v["x_amplitude"], y_amplitude=v["y_amplitude"], period=v["period"],
                           smooth_switch=v["smooth_switch"], kind=v["kind"], target=tuple(v["target"]),
                           target_yaw=math.radians(v["target_yaw"]), step_time=v["step_time"],
                           step_duration=v["step_duration"], liss_amplitude=tuple(v["liss_amplitude"]),
                           liss_harmonics=tuple(v["liss_harmonics"]), liss_period=v["liss_period"], blend=v["blend"],
                           waypoints=pts, waypoint_times=times)


def observer_config_from(v: dict[str, Any]) -> ObserverConfig:
    return ObserverConfig(lambdas=tuple(v["lambdas"]), L_force=tuple(v["L_force"]), L_moment=tuple(v["L_moment"]),
                          kind=v["kind"], eso_bandwidth=tuple(v["eso_bandwidth"]))


def controller_config_from(v: dict[str, Any]) -> ControllerConfig:
    # a plugin replaces the law of 'mode' (docs/CONTRACT.md): the run's controller is the plugin
    return ControllerConfig(mode=v["plugin"] or v["mode"], beta=tuple(v["beta"]), beta_yaw=tuple(v["beta_yaw"]), k=tuple(v["k"]),
                            k_yaw=tuple(v["k_yaw"]), tau_exp=v["tau_exp"], guard_angle=math.radians(v["guard_angle"]),
                            thrust_min=v["thrust_min"], command_limit=tuple(v["command_limit"]),
                            estimate_limit=tuple(v["estimate_limit"]), feedforward_order=v["feedforward_order"],
                            pid_position=tuple(v["pid.position"]), pid_attitude=tuple(v["pid.attitude"]),
                            pid_yaw=tuple(v["pid.yaw"]), pid_integral_limit=v["pid.integral_limit"],
                            pid_tilt_limit=math.radians(v["pid.tilt_limit"]), lqr_state_max=tuple(v["lqr.state_max"]),
                            lqr_input_max=tuple(v["lqr.input_max"]), lqr_integral_limit=v["lqr.integral_limit"])


def run_config_from_sections(sections: dict[str, dict[str, Any]], source: str = "<defaults>") -> RunConfig:
    where = f"{source}: " if source != "<defaults>" else ""
    vals = {node: resolve(sections, node, where) for node in NODES}
    common = vals["plant"]
    for node in NODES:
        common_check(vals[node], where)
    # the controllers' and observer's nominal model is their own sections' (the plant's may
    # differ: a 'model.*' value in the plant section sets the plant's only, as in the graph)
    nominal = model_from(vals["controller"])
    if model_from(vals["observer"]) != nominal:
        raise ConfigError(f"{where}the observer's and the controller's nominal models differ (a 'model.*' parameter "
                          "in only one of their sections); the in-process loop has one nominal model")
    return RunConfig(
        seed=common["seed"], duration=common["duration"], control_period=common["control_period"],
        model=nominal, plant=plant_config_from(vals["plant"], where),
        reference=reference_config_from(vals["reference"], where), observer=observer_config_from(vals["observer"]),
        controller=controller_config_from(vals["controller"]), source=source,
        airframe=common["plant.airframe"],
    )


def load_run_config(path: str | Path | None = None) -> RunConfig:
    """The run configuration of a parameter file (None: the packaged paper scenario)."""
    if path is None:
        path = default_config_path()
    return run_config_from_sections(read_param_file(path), str(path))


def default_config_path(name: str = "scenario.yaml") -> Path:
    """config/<name> (default scenario.yaml): from the source tree, else the installed share directory."""
    here = Path(__file__).resolve().parent.parent / "config" / name
    if here.is_file():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory("heli_ft_control")) / "config" / name
    except Exception:  # noqa: BLE001 - no ament index: plain venv
        return here

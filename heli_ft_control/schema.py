"""The parameter schema: every parameter of every node, declared once.

``SCHEMA`` holds each parameter's name, default (its type), unit, range and description, by
node section; ``/**`` (``COMMON``) are the parameters every node has. The ROS nodes declare
exactly these, with descriptors; parameter files (heli_ft_control.param_files), scenarios
and studies are checked against them (``check_value``), and docs/PARAMETERS.md is generated
from them (tools/gen_params_doc.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from heli_ft_control.control.controllers import MODES
from heli_ft_control.control.observer import KINDS as OBSERVER_KINDS
from heli_ft_control.control.reference import KINDS, MAX_WAYPOINTS
from heli_ft_control.errors import ConfigError
from heli_sim.disturbances import CHANNELS, MAX_EVENTS, W20
from heli_sim.model import HeliModel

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


AIRFRAME = "plant.airframe"          # the parameter naming the airframe file (param_files.expand_airframe)

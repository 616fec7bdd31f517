"""The only place that knows the heli_msgs layouts: messages (or their raw-decoded dicts) <-> core values."""
from __future__ import annotations

import numpy as np
from heli_msgs.msg import ActuatorCommand, ControllerDiagnostics, DisturbanceEstimate, HeliState, TrajectoryReference

from heli_ft_control.control.observer import DisturbanceEstimateValue
from heli_ft_control.control.reference import ReferenceSample


def state_to_msg(msg: HeliState, s: dict, step: int) -> HeliState:
    msg.header.frame_id = "ned"
    msg.step = step
    msg.position = s["position"]
    msg.velocity = s["velocity"]
    msg.euler = s["euler"]
    msg.angular_velocity = s["angular_velocity"]
    msg.flapping = s["flapping"]
    return msg


def state_from_dict(d: dict) -> dict:
    """From a raw-decoded HeliState (fastcdr dict)."""
    return {"position": np.array(d["position"]), "velocity": np.array(d["velocity"]),
            "euler": np.array(d["euler"]), "angular_velocity": np.array(d["angular_velocity"])}


def state_values(d: dict):
    return d["position"] + d["velocity"] + d["euler"] + d["angular_velocity"]


def reference_to_msg(msg: TrajectoryReference, ref: ReferenceSample) -> TrajectoryReference:
    msg.header.frame_id = "ned"
    p = ref.pos
    msg.position, msg.velocity, msg.acceleration, msg.jerk, msg.snap = p[0], p[1], p[2], p[3], p[4]
    msg.yaw, msg.yaw_rate, msg.yaw_acceleration = float(ref.yaw), float(ref.yaw_rate), float(ref.yaw_accel)
    return msg


def reference_from_dict(d: dict, t: float) -> ReferenceSample:
    pos = np.array([d["position"], d["velocity"], d["acceleration"], d["jerk"], d["snap"]], dtype=float)
    return ReferenceSample(t=t, pos=pos, yaw=d["yaw"], yaw_rate=d["yaw_rate"], yaw_accel=d["yaw_acceleration"])


def reference_values(d: dict):
    return (d["position"] + d["velocity"] + d["acceleration"] + d["jerk"] + d["snap"]
            + (d["yaw"], d["yaw_rate"], d["yaw_acceleration"]))


def estimate_to_msg(msg: DisturbanceEstimate, est) -> DisturbanceEstimate:
    """From a DisturbanceEstimateValue or the plant's truth dict."""
    get = (lambda k: est[k]) if isinstance(est, dict) else (lambda k: getattr(est, k))
    msg.header.frame_id = "ned"
    msg.force, msg.force_rate, msg.force_accel = get("force"), get("force_rate"), get("force_accel")
    msg.moment, msg.moment_rate, msg.moment_accel = get("moment"), get("moment_rate"), get("moment_accel")
    if isinstance(est, dict) and "wind" in est:
        msg.wind = est["wind"]
    return msg


def estimate_from_dict(d: dict) -> DisturbanceEstimateValue:
    a = np.array
    return DisturbanceEstimateValue(a(d["force"]), a(d["force_rate"]), a(d["force_accel"]),
                                    a(d["moment"]), a(d["moment_rate"]), a(d["moment_accel"]))


def estimate_values(d: dict):
    return d["force"] + d["force_rate"] + d["force_accel"] + d["moment"] + d["moment_rate"] + d["moment_accel"]


def command_to_msg(msg: ActuatorCommand, u) -> ActuatorCommand:
    msg.header.frame_id = "body"
    msg.collective, msg.longitudinal, msg.lateral, msg.pedal = (float(v) for v in u)
    return msg


def command_from_msg(msg: ActuatorCommand) -> tuple[float, float, float, float]:
    return (msg.collective, msg.longitudinal, msg.lateral, msg.pedal)


def command_from_dict(d: dict) -> tuple[float, float, float, float]:
    return (d["collective"], d["longitudinal"], d["lateral"], d["pedal"])


def diagnostics_to_msg(msg: ControllerDiagnostics, d: dict) -> ControllerDiagnostics:
    msg.header.frame_id = "ned"
    msg.mode = d["mode"]
    msg.thrust, msg.thrust_rate, msg.thrust_accel = float(d["thrust"]), float(d["thrust_rate"]), float(d["thrust_accel"])
    msg.e1, msg.e2, msg.e3, msg.e4 = d["e1"], d["e2"], d["e3"], d["e4"]
    msg.e_yaw, msg.e_yaw_rate = float(d["e_yaw"]), float(d["e_yaw_rate"])
    msg.xi2, msg.xi3, msg.xi4, msg.xi2_yaw = d["xi2"], d["xi3"], d["xi4"], float(d["xi2_yaw"])
    msg.transition_moment = d["transition_moment"]
    msg.saturated = bool(d["saturated"])
    return msg

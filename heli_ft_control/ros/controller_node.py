"""``controller`` node: FT+DO / FT / BS (parameter ``mode``), or a controller plugin
(parameter ``plugin`` = "pkg.module:Class", docs/CONTRACT.md) -> /heli/actuator_cmd.

Step k uses state_k, ref_k and (ft_do only) estimate_k, matched by stamp, in step order.
A guard that fires (attitude, thrust) publishes diagnostics with guard_tripped and the
reason, a RunStatus DIVERGED on /heli/controller/guard, and no command: the plant ends
the run as diverged.
"""
from __future__ import annotations

import sys

from heli_msgs.msg import (ActuatorCommand, ControllerDiagnostics, DisturbanceEstimate, HeliState, RunStatus,
                           TrajectoryReference)

from heli_sim.errors import Diverged

from heli_ft_control import topics
from heli_ft_control.config import controller_config_from, model_from
from heli_ft_control.errors import ConfigError
from heli_ft_control.control.controllers import MODE_CODES, TrackingController
from heli_ft_control.ros.common import HeliNode, raw_decoder, run_node
from heli_ft_control.ros.qos import LATCHED_QOS, LOCKSTEP_QOS, LOCKSTEP_SUB_QOS
from heli_ft_control.ros.conversions import (command_to_msg, diagnostics_to_msg, estimate_from_dict, estimate_values,
                          reference_from_dict, reference_values, state_from_dict, state_values)


class ControllerNode(HeliNode):
    def __init__(self) -> None:
        super().__init__("controller")
        self.controller = TrackingController(model_from(self.values), controller_config_from(self.values))
        self.mode = self.values["mode"]
        self.plugin = load_plugin(self.values, self.dt)      # None: the built-in law of mode
        self.states: dict[int, dict] = {}
        self.refs: dict[int, TrajectoryReference] = {}
        self.ests: dict[int, DisturbanceEstimate] = {}
        self.next_k = 0
        self.tripped = False
        self.cmd_pub = self.create_publisher(ActuatorCommand, topics.COMMAND, LOCKSTEP_QOS)
        self.diag_pub = self.create_publisher(ControllerDiagnostics, topics.DIAGNOSTICS, LOCKSTEP_QOS)
        self.guard_pub = self.create_publisher(RunStatus, topics.GUARD, LATCHED_QOS)
        self.decode_state = raw_decoder("heli_msgs/msg/HeliState")
        self.decode_ref = raw_decoder("heli_msgs/msg/TrajectoryReference")
        self.decode_est = raw_decoder("heli_msgs/msg/DisturbanceEstimate")
        self.create_subscription(HeliState, topics.STATE, self.on_state, LOCKSTEP_SUB_QOS, raw=True)
        self.create_subscription(TrajectoryReference, topics.REFERENCE, self.on_ref, LOCKSTEP_SUB_QOS, raw=True)
        self.create_subscription(DisturbanceEstimate, topics.ESTIMATE, self.on_est, LOCKSTEP_SUB_QOS, raw=True)
        self.ready_when([self.cmd_pub], [topics.STATE, topics.REFERENCE]
                        + ([topics.ESTIMATE] if self.needs_estimate() else []))

    def needs_estimate(self) -> bool:
        if self.plugin is not None:
            return bool(getattr(self.plugin, "uses_estimate", True))
        return self.mode == "ft_do"

    def on_state(self, raw: bytes) -> None:
        k, d = self.decode_checked(self.decode_state, raw, state_values, "state")
        if k is not None and k >= self.next_k and k not in self.states:
            self.states[k] = state_from_dict(d)
            self.process()

    def on_ref(self, raw: bytes) -> None:
        k, d = self.decode_checked(self.decode_ref, raw, reference_values, "reference")
        if k is not None and k >= self.next_k:
            self.refs.setdefault(k, d)
            self.process()

    def on_est(self, raw: bytes) -> None:
        k, d = self.decode_checked(self.decode_est, raw, estimate_values, "disturbance estimate")
        if k is not None and k >= self.next_k:
            self.ests.setdefault(k, d)
            self.process()

    def process(self) -> None:
        need_est = self.needs_estimate()
        while (not self.tripped and self.next_k in self.states and self.next_k in self.refs
               and (not need_est or self.next_k in self.ests)):
            k = self.next_k
            t = k * self.dt
            s = self.states.pop(k)
            ref = reference_from_dict(self.refs.pop(k), t)
            est_d = self.ests.pop(k, None)
            est = estimate_from_dict(est_d) if (need_est and est_d is not None) else None
            diag = ControllerDiagnostics()
            self.stamp_of(k, diag.header.stamp)
            diag.mode = MODE_CODES[self.mode] if self.plugin is None else PLUGIN_MODE_CODE
            try:
                if self.plugin is not None:
                    out = plugin_compute(self.plugin, t, s, ref, est)
                else:
                    out = self.controller.compute(t, s["position"], s["velocity"], s["euler"], s["angular_velocity"],
                                                  ref, est, self.dt)
            except Diverged as exc:
                self.tripped = True
                diag.guard_tripped = True
                diag.guard_reason = exc.reason
                diag.rejected_inputs = self.rejected
                self.diag_pub.publish(diag)
                guard = RunStatus(state=RunStatus.DIVERGED, reason=exc.reason, step=k, sim_time=t)
                self.stamp_of(k, guard.header.stamp)
                self.guard_pub.publish(guard)
                self.get_logger().error(str(exc))
                return
            cmd = ActuatorCommand()
            self.stamp_of(k, cmd.header.stamp)
            command_to_msg(cmd, out.command)
            self.cmd_pub.publish(cmd)
            if out.diagnostics is not None:
                diagnostics_to_msg(diag, out.diagnostics)
            diag.rejected_inputs = self.rejected
            self.diag_pub.publish(diag)
            self.next_k += 1
            self.ests.pop(k - 1, None)


# ---------------------------------------------------------------- controller plugins (docs/CONTRACT.md)
PLUGIN_MODE_CODE = 255      # ControllerDiagnostics.mode of a plugin's run (not one of MODE_*)


class PluginOutput:
    """A plugin's answer in the shape of TrackingController's output (command, diagnostics or None)."""

    def __init__(self, command, diagnostics) -> None:
        self.command = command
        self.diagnostics = diagnostics


def _plugin_state(s: dict):
    """The state a plugin reads: position, velocity, euler, omega (heli_ft_control.records.VehicleState)."""
    try:
        from heli_ft_control.records import VehicleState
    except ImportError:          # before the plugin layer is there: the same four fields
        from collections import namedtuple
        VehicleState = namedtuple("VehicleState", "position velocity euler omega")
    return VehicleState(s["position"], s["velocity"], s["euler"], s["angular_velocity"])


def load_plugin(values: dict, dt: float):
    """The reset plugin of parameter 'plugin' (ConfigError naming it if it cannot be loaded), or None."""
    spec = values.get("plugin", "")
    if not spec:
        return None
    try:
        from heli_ft_control.control.plugins import load_controller
    except ImportError:
        load_controller = _load_class_instance
    try:
        plugin = load_controller(spec)
        plugin.reset(model_from(values), controller_config_from(values), dt)
    except ConfigError as exc:
        raise ConfigError(f"parameter 'plugin': {exc}") from None
    except Exception as exc:  # noqa: BLE001 - the user's code: say whose and what
        raise ConfigError(f"parameter 'plugin': {spec!r} failed to load or reset: {type(exc).__name__}: {exc}") from None
    return plugin


def _load_class_instance(spec: str):
    import importlib
    module_name, sep, attr = spec.partition(":")
    if not sep or not module_name or not attr:
        raise ConfigError(f"{spec!r} is not of the form 'pkg.module:Class'")
    try:
        cls = getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError) as exc:
        raise ConfigError(f"cannot load {spec!r}: {exc}") from None
    return cls()


def plugin_compute(plugin, t: float, s: dict, ref, est) -> PluginOutput:
    """One step of a plugin: its command, and its ``diagnostics`` dict when it has a complete one."""
    command = plugin.compute(t, _plugin_state(s), ref, est)
    diag = getattr(plugin, "diagnostics", None)
    if not isinstance(diag, dict) or "e1" not in diag:
        diag = None
    return PluginOutput(tuple(float(v) for v in command), diag)


def main(args=None) -> int:
    return run_node(ControllerNode, "controller", args)


if __name__ == "__main__":
    sys.exit(main())

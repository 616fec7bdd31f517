"""One run's configuration, built from parameter files: every value checked against the
schema, the cross-parameter checks, and the runtime objects (RunConfig and the plant's,
reference's, observer's and controller's configurations).

The schema is heli_ft_control.schema, the files heli_ft_control.param_files; their public
names are importable from here too (this module is the one most callers import).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from heli_ft_control.control.controllers import ControllerConfig
from heli_ft_control.control.laws import observer_kind
from heli_ft_control.control.observer import ObserverConfig
from heli_ft_control.control.reference import ReferenceConfig
from heli_ft_control.errors import ConfigError
from heli_ft_control.param_files import (  # noqa: F401 - re-exported: the names callers import from here
    FLOAT_EXP,
    ParamLoader,
    airframe_path,
    default_config_path,
    expand_airframe,
    read_param_file,
    read_text,
    write_param_file,
)
from heli_ft_control.schema import (  # noqa: F401 - re-exported: the names callers import from here
    AIRFRAME,
    COMMON,
    ROS_BUILTIN,
    SCHEMA,
    SCHEMA_BY_NAME,
    Param,
    check_value,
    node_params,
)
from heli_ft_control.topics import NODES
from heli_sim.actuators import ActuatorConfig
from heli_sim.disturbances import CHANNELS, DisturbanceConfig, FaultConfig, TurbulenceConfig
from heli_sim.model import HeliModel
from heli_sim.plant import PlantConfig
from heli_sim.sensors import SensorConfig
from heli_sim.wind import WindConfig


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

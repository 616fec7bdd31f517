"""Start the heli_ft_control graph the ROS 2 way (one controller), as ``sil`` does.

ros2 launch heli_ft_control sil.launch.py [controller:=ft_do|ft|bs] [seed:=N] [params_file:=FILE]
    [scenario:=NAME] [duration:=S] [realtime:=true|false] [rt_priority:=N] [rt_policy:=fifo|rr] [cpus:=LIST]
    [out:=DIR]

``scenario:=NAME`` flies a scenario (docs/SCENARIOS.md) instead of ``params_file``, as
``sil --scenario NAME`` does.

The five nodes of ``heli_ft_control.topics.NODES`` get the parameter file that
``heli_ft_control.ros.launcher.plan.run_params`` writes (the config with the same overrides as
``sil``), in ``<out>/sil-<time>-seed<N>/logs/<controller>/params.yaml``; the bag goes to
``<out>/sil-<time>-seed<N>/<controller>/``. The graph gets a free ROS_DOMAIN_ID (unless
ROS_DOMAIN_ID is set) and loopback discovery (unless ROS_AUTOMATIC_DISCOVERY_RANGE is
set). When the plant exits (the run finished, diverged or failed), the launch shuts down:
every other node gets SIGINT and the recorder closes the bag. Written to launch_ros' Jazzy
API; ``sil`` remains the tool that also checks the bags and prints the table.
"""
import os
from datetime import datetime, timezone
from pathlib import Path
from types import SimpleNamespace

from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from heli_ft_control.config import load_run_config
from heli_ft_control.param_files import default_config_path
from heli_ft_control.ros.domain import lease_domain
from heli_ft_control.ros.launcher.plan import run_params, scenario_params
from heli_ft_control.topics import NODES
from launch import LaunchDescription

ARGUMENTS = {   # name: (default, description, choices)
    "controller": ("ft_do", "the controller", ["ft_do", "ft", "bs"]),
    "seed": ("", "run seed (default: the parameter file's)", None),
    "params_file": ("", "ROS 2 parameter YAML (default: the installed config/scenario.yaml)", None),
    "scenario": ("", "a scenario name under scenarios/ or a scenario file (instead of params_file)", None),
    "duration": ("", "simulated seconds (default: the parameter file's)", None),
    "realtime": ("false", "pace the plant by the wall clock", ["true", "false"]),
    "rt_priority": ("0", "real-time priority of plant, observer, controller, reference (0 = normal scheduler; sil --rt-priority)", None),
    "rt_policy": ("fifo", "the policy of rt_priority", ["fifo", "rr"]),
    "cpus": ("", "CPUs to pin plant, observer, controller, reference to, e.g. 1 or 0-1 (sil --cpus)", None),
    "out": ("bags", "output folder", None),
}
_LEASES = []   # the domain lease lives as long as the launch process


def _setup(context):
    a = {k: LaunchConfiguration(k).perform(context) for k in ARGUMENTS}
    args = SimpleNamespace(seed=int(a["seed"]) if a["seed"] else None,
                           duration=float(a["duration"]) if a["duration"] else None,
                           realtime=a["realtime"] == "true", timeout=None,
                           rt_priority=int(a["rt_priority"] or 0), rt_policy=a["rt_policy"], cpus=a["cpus"])
    cfg = Path(a["params_file"]).resolve() if a["params_file"] else default_config_path()
    if a["scenario"]:
        cfg = scenario_params(a["scenario"], Path(a["out"]).resolve())
    seed = args.seed if args.seed is not None else load_run_config(cfg).seed
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    batch = Path(a["out"]).resolve() / f"sil-{stamp}-seed{seed}"
    params = run_params(a["controller"], args, cfg, batch, batch / "logs" / a["controller"])
    env = {"ROS_AUTOMATIC_DISCOVERY_RANGE": os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")}
    if not os.environ.get("ROS_DOMAIN_ID"):
        _LEASES.append(lease_domain())
        env["ROS_DOMAIN_ID"] = str(_LEASES[-1].domain_id)
    nodes = {name: Node(package="heli_ft_control", executable=name, name=name, output="screen",
                        parameters=[str(params)], additional_env=env)
             for name in NODES}
    end = RegisterEventHandler(OnProcessExit(target_action=nodes["plant"],
                                             on_exit=[EmitEvent(event=Shutdown(reason="the plant ended the run"))]))
    return list(nodes.values()) + [end]


def generate_launch_description():
    return LaunchDescription([DeclareLaunchArgument(k, default_value=v, description=d, **({"choices": c} if c else {}))
                              for k, (v, d, c) in ARGUMENTS.items()] + [OpaqueFunction(function=_setup)])

"""launch/sil.launch.py: installed with the package, parses, and starts what `sil` starts.

launch_ros is not installable here, so the file is checked as source (ast), never imported.
"""
from __future__ import annotations

import ast
from pathlib import Path
from types import SimpleNamespace

import yaml
from ament_index_python.packages import get_package_share_directory

from heli_ft_control.param_files import default_config_path
from heli_ft_control.ros.launcher.plan import run_params
from heli_ft_control.topics import NODES

from support.paths import REPO as REPO_ROOT

REPO = REPO_ROOT
SOURCE = REPO / "launch" / "sil.launch.py"


def _tree() -> ast.Module:
    return ast.parse(SOURCE.read_text(), filename=str(SOURCE))


def _calls(tree, name: str) -> list[ast.Call]:
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call)
            and (getattr(n.func, "id", None) == name or getattr(n.func, "attr", None) == name)]


def _kw(call: ast.Call, name: str):
    return next((k.value for k in call.keywords if k.arg == name), None)


def test_launch_file_is_installed_with_the_package():
    installed = Path(get_package_share_directory("heli_ft_control")) / "launch" / "sil.launch.py"
    assert installed.is_file(), "setup.py data_files must install launch/*.launch.py"
    assert installed.read_text() == SOURCE.read_text()


def test_launch_file_uses_only_launch_and_launch_ros_and_the_package():
    tree = _tree()
    modules = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert {"launch", "launch.actions", "launch.event_handlers", "launch.events", "launch_ros.actions"} <= modules
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names}
    assert {"Node", "OnProcessExit", "Shutdown", "EmitEvent", "RegisterEventHandler", "DeclareLaunchArgument",
            "LaunchConfiguration", "NODES", "run_params"} <= imported
    assert any(isinstance(n, ast.FunctionDef) and n.name == "generate_launch_description" for n in tree.body)


def test_launch_starts_the_five_nodes_of_the_graph_with_sils_parameter_file():
    tree = _tree()
    (node,) = _calls(tree, "Node")
    assert ast.literal_eval(_kw(node, "package")) == "heli_ft_control"
    # one Node per name of topics.NODES, as executable and node name
    comp = next(n for n in ast.walk(tree) if isinstance(n, ast.DictComp) and n.value is node)
    (gen,) = comp.generators
    assert isinstance(gen.iter, ast.Name) and gen.iter.id == "NODES"
    loop_var = gen.target.id
    assert _kw(node, "executable").id == loop_var and _kw(node, "name").id == loop_var
    assert set(NODES) == {"plant", "reference", "observer", "controller", "recorder"}
    # the only parameter file is the one the launcher's run_params writes (as sil's runs do)
    (params,) = _kw(node, "parameters").elts
    (rp,) = _calls(tree, "run_params")
    assign = next(n for n in ast.walk(tree) if isinstance(n, ast.Assign) and n.value is rp)
    assert ast.unparse(params) == f"str({assign.targets[0].id})"
    # every field of sil's arguments that the run's overrides read is given by the launch file
    plan_tree = ast.parse((REPO / "heli_ft_control" / "ros" / "launcher" / "plan.py").read_text())
    fn = next(n for n in ast.walk(plan_tree) if isinstance(n, ast.FunctionDef) and n.name == "run_overrides")
    read = {n.attr for n in ast.walk(fn) if isinstance(n, ast.Attribute) and getattr(n.value, "id", "") == "args"}
    (ns,) = _calls(tree, "SimpleNamespace")
    assert read == {k.arg for k in ns.keywords}, f"run_overrides reads {sorted(read)}"


def test_plant_exit_shuts_the_launch_down():
    tree = _tree()
    (handler,) = _calls(tree, "OnProcessExit")
    assert ast.unparse(_kw(handler, "target_action")) == "nodes['plant']"
    (emit,) = _kw(handler, "on_exit").elts
    assert getattr(emit.func, "id", None) == "EmitEvent"
    assert getattr(_kw(emit, "event").func, "id", None) == "Shutdown"
    (reg,) = _calls(tree, "RegisterEventHandler")
    assert reg.args[0] is handler


def test_launch_arguments_of_the_readme_command():
    tree = _tree()
    args = next(n.value for n in ast.walk(tree) if isinstance(n, ast.Assign)
                and getattr(n.targets[0], "id", "") == "ARGUMENTS")
    declared = ast.literal_eval(args)
    assert {"controller", "seed", "params_file"} <= set(declared)
    assert declared["controller"][0] == "ft_do" and declared["controller"][2] == ["ft_do", "ft", "bs"]


def test_run_params_for_the_launch_command_match_sil(tmp_path):
    """`controller:=ft seed:=4` gives the file that `sil --controller ft --seed 4` writes."""
    launch_args = SimpleNamespace(seed=4, duration=None, realtime=False, timeout=None, rt_priority=0, rt_policy="fifo",
                                  cpus="")
    sil_args = SimpleNamespace(seed=4, duration=None, realtime=False, timeout=None, rt_priority=0, rt_policy="fifo",
                               cpus="", foxglove=None,
                               foxglove_host="127.0.0.1", controller="ft", config=None, out=str(tmp_path),
                               progress="never")
    a = yaml.safe_load(run_params("ft", launch_args, default_config_path(), tmp_path / "a", tmp_path / "a" / "logs")
                       .read_text())
    b = yaml.safe_load(run_params("ft", sil_args, default_config_path(), tmp_path / "a", tmp_path / "b" / "logs")
                       .read_text())
    a["recorder"]["ros__parameters"].pop("config_file")
    b["recorder"]["ros__parameters"].pop("config_file")
    assert a == b
    assert a["controller"]["ros__parameters"]["mode"] == "ft" and a["/**"]["ros__parameters"]["seed"] == 4

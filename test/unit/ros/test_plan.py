"""The run plan (ros/launcher/plan.py): built without writing, its parameter file written once, by the launcher.

The launcher's run_graph writes the plan's file with its status watcher among the plant's
peers; sil builds the plan and never writes or rewrites the file itself.
"""
from __future__ import annotations

import signal
from types import SimpleNamespace

import pytest
import yaml

from heli_ft_control.config import default_config_path, read_param_file, resolve
from heli_ft_control.ros.launcher import plan as plan_module
from heli_ft_control.ros.launcher import processes, run
from heli_ft_control.ros.launcher.external import ExternalNode
from heli_ft_control.ros.launcher.plan import plan_run
from heli_ft_control.ros.launcher.watcher import WATCHER

ARGS = dict(seed=None, duration=None, realtime=False, timeout=None, rt_priority=0, rt_policy="fifo", cpus="",
            foxglove=None, foxglove_host="127.0.0.1")
BASE_PEERS = resolve(read_param_file(default_config_path()), "plant")["wait_for"]


@pytest.fixture
def writes(monkeypatch):
    """The parameter files the plan module writes, in order."""
    out = []
    real = plan_module.write_param_file

    def counting(sections, overrides, path):
        out.append(path)
        real(sections, overrides, path)
    monkeypatch.setattr(plan_module, "write_param_file", counting)
    return out


def _plan(tmp_path, **kw):
    return plan_run("ft", SimpleNamespace(**{**ARGS, **kw}), default_config_path(), tmp_path, tmp_path / "logs" / "ft")


def test_a_plan_is_written_once_with_its_peers_and_live_feed(tmp_path, writes):
    plan = _plan(tmp_path, seed=4, duration=0.5)
    assert not writes and not plan.params.exists()
    assert plan.steps == 101 and plan.bag == tmp_path / "ft"
    plan.peers, plan.live_feed = ("foxglove_bridge",), "/tmp/x/feed"
    assert plan.write(peers=(WATCHER,)) == plan.params and writes == [plan.params]
    doc = yaml.safe_load(plan.params.read_text())
    assert doc["plant"]["ros__parameters"]["wait_for"] == f"{BASE_PEERS},{WATCHER},foxglove_bridge"
    assert doc["recorder"]["ros__parameters"]["live_feed"] == "/tmp/x/feed"
    assert doc["recorder"]["ros__parameters"]["config_file"] == str(plan.params)
    assert doc["/**"]["ros__parameters"]["seed"] == 4
    with pytest.raises(RuntimeError, match="written once"):
        plan.write()
    assert len(writes) == 1


def test_run_graph_writes_the_plan_once_with_the_status_watcher_among_the_plants_peers(tmp_path, writes,
                                                                                        monkeypatch):
    started = []
    monkeypatch.setattr(processes.NodeProcesses, "start", lambda self, name, params, command=None:
                        started.append((name, params)))
    plan = _plan(tmp_path)
    plan.external = ExternalNode(role="controller", command="'unbalanced", label="ext")   # cannot be split: not started
    out = run.run_graph(plan, {}, 0, [])
    assert out.status == "failed" and "could not be started" in out.message
    assert writes == [plan.params]
    assert started == [("reference", plan.params), ("observer", plan.params)]    # the nodes before the controller
    assert resolve(read_param_file(plan.params), "plant")["wait_for"] == f"{BASE_PEERS},{WATCHER}"


def test_sil_leaves_writing_the_plan_to_the_launcher(tmp_path, writes, monkeypatch):
    from heli_ft_control.cli import sil
    plans = []

    def fake_run_graph(plan, env, domain, interrupted, on_progress=None):
        assert not plan.written and len(writes) == len(plans), "sil wrote the run's parameter file"
        plans.append(plan)
        plan.write(peers=(WATCHER,))
        return run.RunOutcome(mode=plan.label, folder=plan.bag, status="failed", message="no graph in this test")
    monkeypatch.setattr(sil, "run_graph", fake_run_graph)
    monkeypatch.setattr(sil, "dds_defaults", lambda env: None)
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        code = sil._main(["--controller", "all", "--duration", "0.5", "--progress", "never", "--out", str(tmp_path)])
    finally:
        for s, h in handlers.items():
            signal.signal(s, h)
    assert code == 1
    assert [p.label for p in plans] == ["ft_do", "ft", "bs"]
    assert writes == [p.params for p in plans]           # one file per run, each written once

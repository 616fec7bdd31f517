"""Offline evaluation and replay on bags written by the tests themselves."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from heli_ft_control import topics
from heli_ft_control.analysis.figures import FIGURES
from heli_ft_control.bag.read import read_run
from heli_ft_control.bag.write import BagWriter
from heli_ft_control.cli.evaluate import main as evaluate_main
from heli_ft_control.config import load_run_config
from heli_ft_control.metrics import AXES, METRICS
from heli_ft_control.sim.closed_loop import run
from heli_ft_control.wire.msgdefs import full_msgdef

from graph_util import communicate, exe, installed_typestore, sil_in_own_domain
from inprocess import run_main
from support.paths import SUPPORT


def _typestore():
    return installed_typestore()


def test_synthetic_run_with_known_errors_gives_known_metrics(tmp_path):
    """Position error e_x = 0.1, e_y = 0.02 t, e_z = 0 over 10 s at 100 Hz, written as a bag."""
    store = _typestore()
    State = store.types["heli_msgs/msg/HeliState"]
    Ref = store.types["heli_msgs/msg/TrajectoryReference"]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    w = BagWriter(tmp_path / "synthetic")
    for topic in (topics.STATE, topics.REFERENCE):
        w.add_topic(topic, topics.RECORDED[topic], full_msgdef(topics.RECORDED[topic]))
    w.add_metadata("heli_ft_control", {"control_period": "0.01", "controller_mode": "ft", "seed": "0"})
    z3 = np.zeros(3)
    for k in range(1001):
        t = k * 0.01
        sec, ns = divmod(k * 10_000_000, 1_000_000_000)
        hdr = Header(stamp=Time(sec=sec, nanosec=ns), frame_id="ned")
        pd = np.array([1.0, 2.0, -3.0])
        st = State(header=hdr, step=k, position=pd + np.array([0.1, 0.02 * t, 0.0]), velocity=z3, euler=z3,
                   angular_velocity=z3, flapping=np.zeros(2), rejected_commands=0, late_commands=0)
        rf = Ref(header=hdr, position=pd, velocity=z3, acceleration=z3, jerk=z3, snap=z3, yaw=0.0, yaw_rate=0.0,
                 yaw_acceleration=0.0)
        w.write(topics.STATE, store.serialize_cdr(st, "heli_msgs/msg/HeliState"), k * 10_000_000)
        w.write(topics.REFERENCE, store.serialize_cdr(rf, "heli_msgs/msg/TrajectoryReference"), k * 10_000_000)
    w.close()
    res = run_main(evaluate_main, [str(tmp_path / "synthetic"), "--out", str(tmp_path / "ev"), "--no-figures"])
    assert res.returncode == 0, res.stderr
    m = json.loads((tmp_path / "ev" / "table.json").read_text())["ft"]["metrics"]
    assert m["x"]["mean_abs"] == pytest.approx(0.1) and m["x"]["rms"] == pytest.approx(0.1)
    assert m["x"]["iae"] == pytest.approx(1.0) and m["x"]["itae"] == pytest.approx(0.1 * 100 / 2)
    assert m["y"]["iae"] == pytest.approx(0.02 * 100 / 2, rel=1e-9)
    assert m["y"]["itae"] == pytest.approx(0.02 * 1000 / 3, rel=1e-4)           # trapezoid on t^2
    assert m["y"]["rms"] == pytest.approx(0.02 * np.sqrt(np.mean(np.linspace(0, 10, 1001) ** 2)))
    assert m["y"]["max_abs"] == pytest.approx(0.2) and m["z"]["max_abs"] == 0.0


@pytest.fixture(scope="module")
def sil_bag(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("evalsil")
    res, batch, cfg = sil_in_own_domain(tmp, "ft_do", seed=2, duration=2.0)
    assert res.returncode == 0, res.stdout + res.stderr
    return batch / "ft_do", cfg, tmp


def test_recorded_sil_run_evaluates_to_simulates_numbers_with_every_figure(sil_bag):
    bag, cfg, tmp = sil_bag
    out = tmp / "evaluation"
    res = subprocess.run([exe("evaluate"), str(bag), "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    got = json.loads((out / "table.json").read_text())["ft_do"]["metrics"]
    sim = run(load_run_config(cfg), "ft_do").metrics
    for ax in AXES:
        for m in METRICS:
            assert got[ax][m] == pytest.approx(sim[ax][m], rel=1e-12), (ax, m)
    for name in FIGURES:
        for ext in ("png", "svg"):
            f = out / f"{name}.{ext}"
            assert f.is_file() and f.stat().st_size > 2000, f
    for f in ("table.md", "table.csv", "observer.json"):
        assert (out / f).stat().st_size > 100
    acc = json.loads((out / "observer.json").read_text())["ft_do"]
    assert set(acc) == {"dF_x", "dF_y", "dF_z", "dM_x", "dM_y", "dM_z"}
    assert all(np.isfinite(v["rms"]) for v in acc.values())


def test_evaluate_needs_only_rosbags_numpy_and_matplotlib(sil_bag):
    """evaluate with rclpy, mcap, yaml and the ROS packages made unimportable still gives simulate's numbers."""
    bag, cfg, tmp = sil_bag
    blocked = ["rclpy", "mcap", "mcap_ros2", "yaml", "heli_msgs", "ament_index_python", "rosgraph_msgs"]
    code = ("import sys\n"
            f"for name in {blocked!r}: sys.modules[name] = None\n"
            "from heli_ft_control.cli.evaluate import main\n"
            f"sys.exit(main([{str(bag)!r}, '--out', {str(tmp / 'plain')!r}, '--jobs', '1']))\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    got = json.loads((tmp / "plain" / "table.json").read_text())
    label = next(iter(got))
    sim = run(load_run_config(cfg), "ft_do").metrics
    assert got[label]["metrics"]["y"]["itae"] == pytest.approx(sim["y"]["itae"], rel=1e-12)
    assert (tmp / "plain" / "fig4_position.png").stat().st_size > 2000


def _foreign_bag(tmp_path: Path) -> Path:
    """A closed MCAP bag of std_msgs/String on /chatter: readable, but not a run bag."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    String = store.types["std_msgs/msg/String"]
    foreign = tmp_path / "foreign"
    with Writer(foreign, version=8, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
        for i in range(5):
            w.write(conn, i * 1000, store.serialize_cdr(String(data=f"hi {i}"), "std_msgs/msg/String"))
    return foreign


def test_evaluate_explains_a_foreign_or_truncated_bag(tmp_path):
    foreign = _foreign_bag(tmp_path)
    res = run_main(evaluate_main, [str(foreign), "--no-figures"])
    assert res.returncode == 2
    assert "not a heli_ft_control run bag" in res.stderr and "/heli/state" in res.stderr

    src = next(foreign.glob("*.mcap")).read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(src[: len(src) // 3])
    res = run_main(evaluate_main, [str(cut), "--no-figures"])
    assert res.returncode == 2
    assert "cannot read the bag" in res.stderr or "not a heli_ft_control run bag" in res.stderr
    res = run_main(evaluate_main, [str(tmp_path / "nothing-here")])
    assert res.returncode == 2 and "no such bag" in res.stderr


@pytest.mark.slow
def test_the_evaluate_executable_exits_2_without_a_traceback_on_a_foreign_bag(tmp_path):
    """The installed executable as a process (the test above calls its main in this process)."""
    res = subprocess.run([exe("evaluate"), str(_foreign_bag(tmp_path)), "--no-figures"], capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert "not a heli_ft_control run bag" in res.stderr and "/heli/state" in res.stderr


def test_replay_delivers_selected_topics_in_order_with_clock(sil_bag, graph_env):
    bag, _, _ = sil_bag
    listener = subprocess.Popen([sys.executable, str((SUPPORT / "replay_listener.py")), "401",
                                 "/heli/state", "/replayed/cmd"], env=graph_env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
    try:
        replay = subprocess.Popen([exe("replay"), str(bag), "--topics", "/heli/state", "/heli/actuator_cmd",
                                   "--remap", "/heli/actuator_cmd:=/replayed/cmd", "--rate", "10",
                                   "--wait-for-subscribers"], env=graph_env, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True)
        r_out, r_err = communicate(replay, "replay", 120)
        res = subprocess.CompletedProcess(replay.args, replay.returncode, r_out, r_err)
        out, err = communicate(listener, "replay_listener", 60)
    finally:
        if listener.poll() is None:
            listener.kill()
    assert listener.returncode == 0, err
    assert res.returncode == 0, res.stderr
    got = json.loads(out)
    expected = [k * 5_000_000 for k in range(401)]
    assert got["/heli/state"] == expected
    assert got["/replayed/cmd"] == expected
    assert got["/clock"] > 0


def test_observer_re_evaluation_with_identical_parameters_reproduces_the_estimates(sil_bag, tmp_path):
    bag, _, _ = sil_bag
    res = subprocess.run([exe("replay"), str(bag), "--observer-eval", "--out", str(tmp_path)], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "401 of 401 estimates identical" in res.stdout
    new = read_run(tmp_path / "ft_do-observer-eval")
    old = read_run(bag)
    for f in ("force", "force_rate", "force_accel", "moment", "moment_rate", "moment_accel"):
        assert np.array_equal(new.series[topics.ESTIMATE][f], old.series[topics.ESTIMATE][f])
    # a different observer on the same data gives different estimates, and evaluate compares both
    from heli_ft_control.param_files import read_param_file, write_param_file
    same = tmp_path / "same.yaml"
    same.write_text(new.meta["config_yaml"])
    params = tmp_path / "other.yaml"
    write_param_file(read_param_file(same), {"observer": {"L_force": [40.0, 40.0, 40.0]}}, params)
    res = subprocess.run([exe("replay"), str(bag), "--observer-eval", "--params-file", str(params), "--out",
                          str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "401 of 401" not in res.stdout
    ev = subprocess.run([exe("evaluate"), str(tmp_path / "ft_do-observer-eval"), str(tmp_path / "ft_do-observer-eval-2"),
                         "--out", str(tmp_path / "cmp"), "--no-figures"], capture_output=True, text=True, timeout=120)
    assert ev.returncode == 0, ev.stderr
    acc = json.loads((tmp_path / "cmp" / "observer.json").read_text())
    assert len(acc) == 2
    a, b = acc.values()
    assert a["dF_x"]["rms"] != b["dF_x"]["rms"]

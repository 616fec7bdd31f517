"""The baseline ladder (BS+DO, FT+ESO, BS+ESO, PID, LQR): registered like any law, each holds
hover and tracks a slow reference in process and in the graph, bit for bit the same."""
from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from paths import REPO

from heli_ft_control.config import load_run_config, mode_overrides
from heli_ft_control.control import laws
from heli_ft_control.control.plugins import CONTROLLERS, load_controller
from heli_ft_control.sim.closed_loop import run

BASELINES = ("bs_do", "ft_eso", "bs_eso", "pid", "lqr")

# the scenario's plant (uncertainty 0.5, gusty wind, servo lag 0.01 s) with a slow reference:
# a 2 m climb, then a figure-8 of 2 m x 1 m in 60 s blended in over 2 s (no velocity step)
SLOW = """
reference:
  ros__parameters:
    switch_time: 4.0
    climb_height: 2.0
    x_amplitude: 2.0
    y_amplitude: 1.0
    period: 60.0
    smooth_switch: 2.0
"""
HOVER = """
reference:
  ros__parameters:
    climb_height: 0.0
    x_amplitude: 0.0
    y_amplitude: 0.0
"""


def _config(tmp: Path, name: str, reference: str, duration: float) -> Path:
    from heli_ft_control.param_files import default_config_path
    base = default_config_path().read_text()
    base = base.replace("    duration: 30.0", f"    duration: {duration}")
    # the base's reference section is replaced by the test's
    head, _, rest = base.partition("reference:\n")
    _, _, tail = rest.partition("observer:\n")
    path = tmp / f"{name}.yaml"
    path.write_text(head + reference.lstrip("\n") + "observer:\n" + tail)
    return path


def test_the_registry_is_the_one_list_of_laws():
    assert set(laws.MODES) == set(CONTROLLERS) and len(set(laws.MODE_CODES.values())) == len(laws.LAWS)
    assert laws.PAPER == ("ft_do", "ft", "bs")
    assert set(BASELINES) <= set(laws.MODES)
    for law in laws.LAWS:
        obj = load_controller(law.name)
        assert obj.name == law.name
        assert laws.MODE_OF_CODE[laws.code(law.name)] == law.name
    assert laws.code("pkg.mod:Cls") == laws.PLUGIN_CODE
    assert laws.pairs(["ft_do", "ft", "bs"]) == [("ft_do", "ft"), ("ft", "bs")]
    assert ("bs_do", "ft_do") in laws.pairs(laws.MODES)
    # a law that names its observer sets it in process and in the graph's parameter file
    cfg = load_run_config()
    assert cfg.with_mode("ft_eso").observer.kind == "eso" and cfg.with_mode("ft_do").observer.kind == "hosmdo"
    assert mode_overrides("bs_eso") == {"controller": {"mode": "bs_eso"}, "observer": {"kind": "eso"}}


def test_the_diagnostics_message_names_every_mode_code_of_the_registry():
    # ControllerDiagnostics.msg's MODE_* constants are what a bag reader without this package
    # sees: one per law, with the registry's code, and MODE_PLUGIN for a user's plugin
    text = (REPO / "msg_defs" / "msg" / "ControllerDiagnostics.msg").read_text()
    consts = {name: int(value) for name, value in re.findall(r"^uint8 MODE_(\w+) = (\d+)", text, re.M)}
    assert consts.pop("PLUGIN") == laws.PLUGIN_CODE
    assert consts == {law.name.upper(): law.code for law in laws.LAWS}


@pytest.mark.parametrize("mode", BASELINES)
def test_baseline_holds_hover_and_tracks_a_slow_reference_in_process(mode, tmp_path):
    hover = load_run_config(_config(tmp_path, "hover", HOVER, 10.0))
    slow = load_run_config(_config(tmp_path, "slow", SLOW, 20.0))
    for seed in (0, 1):
        r = run(hover.with_seed(seed), mode, record=True)
        assert r.status == "finished", (mode, seed, r.status_reason)
        e = np.linalg.norm(r.position - r.reference, axis=1)
        assert e[r.t >= 5.0].max() < 0.5, (mode, seed, e.max())
        r = run(slow.with_seed(seed), mode, record=True)
        assert r.status == "finished", (mode, seed, r.status_reason)
        e = np.linalg.norm(r.position - r.reference, axis=1)
        assert e[r.t >= 8.0].max() < 1.0, (mode, seed, e.max())
        assert np.abs(r.reference[-1] - r.reference[r.t.searchsorted(8.0)]).max() > 0.3   # the reference moved


def test_bs_do_is_bs_with_the_ft_do_feed_forward():
    """BS+DO differs from BS only through the estimate; with the estimate zero it is BS."""
    cfg = load_run_config().with_seed(3)
    cfg = replace(cfg, duration=2.0)
    bs, bs_do = run(cfg, "bs"), run(cfg, "bs_do")
    assert not np.array_equal(bs.position, bs_do.position)
    zero_gain = replace(cfg, controller=replace(cfg.controller, estimate_limit=(1e-300,) * 4))
    assert np.allclose(run(zero_gain, "bs_do").position, bs.position, atol=1e-9)


def test_the_eso_is_the_linear_observer_with_its_bandwidth():
    from heli_ft_control.control.observer import ObserverConfig, eso_gains, observer_gains
    g = observer_gains(ObserverConfig(kind="eso", eso_bandwidth=(2.0, 3.0)))
    assert g.shape == (5, 6)
    assert np.allclose(g[:, 0], [8.0, 24.0, 32.0, 16.0, 2.0]) and np.allclose(g[:, 5], eso_gains([3.0])[:, 0])
    assert observer_gains(ObserverConfig()).shape == (4, 6)


def test_lqr_gain_comes_from_the_riccati_solution_of_the_hover_model():
    import control

    from heli_ft_control.control.lqr import hover_linearisation, lqi_gain
    cfg = load_run_config()
    A, B = hover_linearisation(cfg.model)
    g = cfg.model.g
    assert A[3, 7] == pytest.approx(-g, rel=1e-6) and A[4, 6] == pytest.approx(g, rel=1e-6)   # V' = [-g theta, g phi]
    assert B[5, 0] == pytest.approx(cfg.model.Z_col, rel=1e-6)
    K = lqi_gain(cfg.model, cfg.controller.lqr_state_max, cfg.controller.lqr_input_max)
    Aa = np.zeros((15, 15))
    Aa[:12, :12] = A
    Aa[12:, :3] = np.eye(3)
    Ba = np.vstack([B, np.zeros((3, 4))])
    assert np.all(np.linalg.eigvals(Aa - Ba @ K).real < 0)
    assert K.shape == (4, 15) and np.all(np.isfinite(K))
    assert control.__version__


@pytest.mark.graph
@pytest.mark.parametrize("mode", BASELINES)
def test_baseline_in_the_graph_equals_simulate_and_tracks(mode, tmp_path, graph_env):
    from heli_ft_control import topics
    from heli_ft_control.bag.read import read_run

    from graph_util import batch_of, run_sil
    cfg_path = _config(tmp_path, "slow", SLOW, 10.0)
    res = run_sil(["--controller", mode, "--config", str(cfg_path), "--seed", "1", "--out", str(tmp_path / "bags")],
                  graph_env)
    assert res.returncode == 0, res.stdout + res.stderr
    bag = read_run(batch_of(tmp_path / "bags") / mode)
    sim = run(load_run_config(cfg_path).with_seed(1), mode)
    assert bag.status == "finished" and sim.status == "finished"
    assert np.array_equal(bag.t, sim.t)
    assert np.array_equal(bag.position, sim.position)          # bit for bit
    n = len(sim.command)
    assert np.array_equal(bag.series[topics.COMMAND]["collective"][:n], sim.command[:, 0])
    from rosbags.highlevel import AnyReader  # an independent reader: the law's code at every step
    with AnyReader([batch_of(tmp_path / "bags") / mode]) as reader:
        cons = [c for c in reader.connections if c.topic == topics.DIAGNOSTICS]
        codes = {reader.deserialize(raw, c.msgtype).mode for c, _, raw in reader.messages(connections=cons)}
    assert codes == {laws.code(mode)}
    e = np.linalg.norm(bag.position - bag.reference, axis=1)
    assert e[bag.t >= 8.0].max() < 1.0

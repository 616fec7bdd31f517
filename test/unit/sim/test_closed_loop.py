"""The in-process closed loop: the paper's comparison, nominal convergence, and the config."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from heli_ft_control.config import RunConfig, load_run_config, run_config_from_sections
from heli_ft_control.errors import ConfigError
from heli_ft_control.metrics import AXES, axis_metrics, ordering_holds
from heli_ft_control.param_files import read_param_file
from heli_ft_control.sim.closed_loop import run
from heli_sim.wind import WindConfig


def test_paper_ordering_on_every_axis_and_no_divergence_seed0(repo):
    cfg = load_run_config(repo / "config" / "scenario.yaml")
    results = {mode: run(cfg, mode, record=False) for mode in ("ft_do", "ft", "bs")}
    for mode, res in results.items():
        assert res.diverged is None, (mode, res.status)
        assert res.t[-1] == pytest.approx(30.0)
    holds = ordering_holds({m: r.metrics for m, r in results.items()})
    assert holds == {ax: True for ax in AXES}, {m: r.metrics for m, r in results.items()}


@pytest.mark.parametrize("mode", ["ft", "bs", "ft_do"])
def test_nominal_tracking_converges_without_disturbance_or_lag(mode):
    cfg = RunConfig(duration=6.0)
    cfg = replace(cfg, plant=replace(cfg.plant, servo_lag=0.0, uncertainty=0.0, wind=WindConfig(enabled=False)))
    res = run(cfg, mode)
    err = np.abs(res.position - res.reference)
    assert res.diverged is None
    assert err[-1].max() < 2e-3, err[-1]
    assert err[-200:].max() < err[:200].max() / 20


def test_paper_literal_servo_lag_diverges_after_the_switch(repo):
    cfg = replace(load_run_config(repo / "config" / "paper_literal.yaml"), duration=9.0)
    for mode in ("ft_do", "ft", "bs"):
        res = run(cfg, mode, record=False)
        assert res.diverged is not None and 7.0 < res.diverged.time < 8.0, (mode, res.status)
        assert np.all(np.isfinite(res.position))


def test_metrics_of_a_known_error():
    t = np.linspace(0.0, 2.0, 2001)
    m = axis_metrics(t, np.full_like(t, -0.5))
    assert m["mean_abs"] == pytest.approx(0.5) and m["rms"] == pytest.approx(0.5) and m["max_abs"] == 0.5
    assert m["iae"] == pytest.approx(1.0) and m["itae"] == pytest.approx(0.5 * 2.0 ** 2 / 2)
    m = axis_metrics(t, t)                       # e = t: ITAE = int t^2 = 8/3, IAE = 2
    assert m["itae"] == pytest.approx(8 / 3, rel=1e-6) and m["iae"] == pytest.approx(2.0)


def _cfg(tmp_path, text):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    return p


def test_config_defaults_are_the_scenario_and_errors_name_the_parameter(tmp_path, repo):
    cfg = load_run_config(repo / "config" / "scenario.yaml")
    assert cfg.control_period == 0.005 and cfg.plant.integration_step == 0.001 and cfg.steps == 6000
    with pytest.raises(ConfigError, match="'beta'"):
        load_run_config(_cfg(tmp_path, "controller:\n  ros__parameters:\n    beta: [1.0, 2.0]\n"))
    with pytest.raises(ConfigError, match="unknown parameter 'plant.gain'"):
        load_run_config(_cfg(tmp_path, "plant:\n  ros__parameters:\n    gain: 1.0\n"))
    with pytest.raises(ConfigError, match="unknown node section 'plnat'"):
        load_run_config(_cfg(tmp_path, "plnat:\n  ros__parameters:\n    servo_lag: 1.0\n"))
    with pytest.raises(ConfigError, match="'duration'.*control periods"):
        load_run_config(_cfg(tmp_path, "/**:\n  ros__parameters:\n    control_period: 0.0055\n"))
    with pytest.raises(ConfigError, match="'mode'"):
        load_run_config(_cfg(tmp_path, "controller:\n  ros__parameters:\n    mode: lqg\n"))
    with pytest.raises(ConfigError, match="does not exist"):
        load_run_config(tmp_path / "nope.yaml")
    # ints are accepted where floats are expected, as ROS users write them
    cfg = run_config_from_sections(read_param_file(_cfg(tmp_path, "/**:\n  ros__parameters:\n    duration: 2\n")))
    assert cfg.duration == 2.0


def test_parameter_reference_doc_matches_the_schema(repo):
    """docs/PARAMETERS.md lists every parameter with its current default (`make docs` regenerates it)."""
    from heli_ft_control.schema import SCHEMA
    text = (repo / "docs" / "PARAMETERS.md").read_text()
    for section, params in SCHEMA.items():
        assert f"## `{section}`" in text
        for p in params:
            assert f"| `{p.name}` | `{p.default}` |" in text, f"docs/PARAMETERS.md is stale for {section}.{p.name}"


@pytest.mark.parametrize("seed", [26, 38])
def test_ft_do_flies_the_seeds_that_diverged_with_the_papers_observer_gain(repo, seed):
    """Regression for docs/REPRODUCTION.md: with L_force = 10 these seeds diverged (13.0 s, 7.08 s)."""
    cfg = load_run_config(repo / "config" / "scenario.yaml").with_seed(seed)
    assert cfg.observer.L_force == (1.0, 1.0, 1.0)
    res = run(cfg, "ft_do", record=False)
    assert res.diverged is None, res.status
    paper_gain = replace(cfg, observer=replace(cfg.observer, L_force=(10.0, 10.0, 10.0)))
    assert run(paper_gain, "ft_do", record=False).diverged is not None

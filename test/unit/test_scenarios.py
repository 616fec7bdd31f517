"""Scenarios as data: every scenario builds and flies; references are smooth; Dryden turbulence
matches the MIL-F-8785C spectra; faults take effect at their time."""
from __future__ import annotations

import math
import os
from dataclasses import replace

import numpy as np
import pytest
from paths import REPO

from heli_ft_control.config import load_run_config
from heli_ft_control.control.reference import Reference, ReferenceConfig
from heli_ft_control.errors import ConfigError
from heli_ft_control.scenarios import list_scenarios, load_scenario, load_suite
from heli_ft_control.sim.closed_loop import run
from heli_sim.disturbances import DisturbanceConfig, FaultConfig, TurbulenceConfig, dryden_series, wind_table
from heli_sim.plant import Plant


@pytest.mark.parametrize("name", list_scenarios())
def test_scenario_builds_and_flies_one_second(name):
    scn = load_scenario(name)
    cfg = replace(scn.config(seed=3), duration=1.0)
    res = run(cfg, "ft_do")
    assert res.status == "finished", res.status_reason
    assert len(res.t) == 201 and np.all(np.isfinite(res.position))


def test_standard_suite_lists_existing_scenarios_with_rationale():
    suite = load_suite("standard")
    assert len(suite.scenarios) >= 10
    assert all(suite.rationale[s.name] for s in suite.scenarios)
    kinds = {s.config().reference.kind for s in suite.scenarios}
    assert kinds == {"paper", "hover", "step", "lissajous", "waypoints"}


def test_a_suite_base_puts_every_scenario_on_another_airframe(tmp_path):
    # benchmark --base / a suite's `base:`: the base of each scenario that names none; the
    # scenario's own values still hold over it
    r50 = REPO / "config" / "r50_scenario.yaml"
    std = {s.name: s.config() for s in load_suite("standard").scenarios}
    moved = load_suite("standard", r50)
    assert moved.base == r50.resolve()
    for scn in moved.scenarios:
        cfg = scn.config()
        assert (cfg.airframe, cfg.plant.servo_lag, cfg.plant.sensors.preset) == ("r50", 0.046, "ins"), scn.name
        assert cfg.plant.actuators.enabled and cfg.model.L_b == 166.1
        assert cfg.duration == std[scn.name].duration and cfg.reference == std[scn.name].reference
    assert {s.name: s.config().airframe for s in load_suite("standard").scenarios} == dict.fromkeys(std, "representative")
    # the same from the suite file, relative to it; a scenario that names its own base keeps it
    (tmp_path / "own.yaml").write_text(f"name: own\nbase: {REPO / 'config' / 'scenario.yaml'}\nreference: {{kind: hover}}\n")
    suite = tmp_path / "s.yaml"
    suite.write_text(f"name: s\nbase: {os.path.relpath(r50, tmp_path)}\n"
                     "scenarios:\n  - {name: hover_wind, rationale: r}\n  - {name: own.yaml, rationale: r}\n")
    got = {s.name: s.config().airframe for s in load_suite(suite).scenarios}
    assert got == {"hover_wind": "r50", "own": "representative"}
    suite.write_text("name: s\nbase: nowhere.yaml\nscenarios:\n  - {name: hover_wind, rationale: r}\n")
    with pytest.raises(ConfigError, match="base parameter file .*nowhere.yaml does not exist"):
        load_suite(suite)
    suite.write_text("name: s\nbaes: x.yaml\nscenarios:\n  - {name: hover_wind, rationale: r}\n")
    with pytest.raises(ConfigError, match="unknown key 'baes'"):
        load_suite(suite)


def test_a_scenario_airframe_replaces_the_base_airframe(tmp_path):
    # `airframe: r50` over config/scenario.yaml: the R-50's rotor lag, servos and model, not the
    # base's 0.01 s lag under the R-50's name; the scenario's own values still win
    p = tmp_path / "r50hover.yaml"
    p.write_text("name: r50hover\nairframe: r50\nreference: {kind: hover}\n")
    cfg = load_scenario(p).config()
    assert (cfg.airframe, cfg.plant.servo_lag, cfg.plant.actuators.enabled, cfg.model.L_b) == ("r50", 0.046, True, 166.1)
    assert cfg.plant.uncertainty == load_run_config().plant.uncertainty        # the rest of the base holds
    p.write_text("name: r50hover\nairframe: r50\nreference: {kind: hover}\nparams: {plant.servo_lag: 0.02}\n")
    assert load_scenario(p).config().plant.servo_lag == 0.02
    p.write_text("name: r50hover\nairframe: representative\nreference: {kind: hover}\n")
    assert load_scenario(p).config().plant.servo_lag == 0.01


def test_bad_scenario_names_the_problem(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("name: bad\nreference: {kind: circle}\n")
    with pytest.raises(ConfigError, match="reference.kind.*circle"):
        load_scenario(p)
    p.write_text("name: bad\nfaults: {stuck_chanel: ped}\n")
    with pytest.raises(ConfigError, match="unknown parameter 'plant.fault.stuck_chanel'"):
        load_scenario(p)
    with pytest.raises(ConfigError, match="no scenario 'nope'"):
        load_scenario("nope")


REFS = {
    "hover": ReferenceConfig(kind="hover", target=(1.0, -2.0, -3.0)),
    "step": ReferenceConfig(kind="step", target=(5.0, 5.0, -3.0), target_yaw=math.radians(45.0), step_time=1.0,
                            step_duration=3.0),
    "lissajous": ReferenceConfig(kind="lissajous", liss_amplitude=(10.0, 5.0, 1.0), liss_harmonics=(1.0, 2.0, 1.0),
                                 liss_period=12.0, blend=4.0),
    "waypoints": ReferenceConfig(kind="waypoints", waypoints=((5.0, 0.0, -3.0), (5.0, 5.0, -5.0), (0.0, 0.0, -3.0)),
                                 waypoint_times=(4.0, 8.0, 12.0)),
}


@pytest.mark.parametrize("kind", sorted(REFS))
def test_reference_derivatives_are_consistent_and_continuous(kind):
    """Each derivative row is the time derivative of the row above (central differences), and
    no row jumps anywhere (the P_d to 4th derivative the laws need, and the yaw to 2nd)."""
    ref = Reference(REFS[kind])
    h = 1e-5
    ts = np.linspace(0.0, 16.0, 16001)
    samples = [ref.sample(t) for t in ts]
    pos = np.array([s.pos for s in samples])
    yaw = np.array([[s.yaw, s.yaw_rate, s.yaw_accel] for s in samples])
    for t in ts[1:-1:70]:
        a, b = ref.sample(t - h), ref.sample(t + h)
        fd = (b.pos[:4] - a.pos[:4]) / (2 * h)
        np.testing.assert_allclose(fd, ref.sample(t).pos[1:], atol=2e-4 * max(1.0, np.abs(ref.sample(t).pos).max()))
        np.testing.assert_allclose((b.yaw - a.yaw) / (2 * h), ref.sample(t).yaw_rate, atol=1e-5)
    # continuity: steps between neighbours 1 ms apart stay below 2 % of the row's range
    jumps = np.abs(np.diff(pos, axis=0)).max(axis=(0, 2))
    scale = np.abs(pos).max(axis=(0, 2)) + 1e-12
    assert np.all(jumps <= 0.02 * scale + 1e-9), (jumps, scale)
    assert np.all(np.abs(np.diff(yaw, axis=0)).max(axis=0) <= 0.02 * (np.abs(yaw).max(axis=0) + 1e-12) + 1e-9)
    if kind == "hover":
        assert np.all(pos[:, 0] == [1.0, -2.0, -3.0]) and np.all(pos[:, 1:] == 0.0)
    if kind == "step":
        np.testing.assert_allclose(pos[-1, 0], [5.0, 5.0, -3.0])
        np.testing.assert_allclose(yaw[-1, 0], math.radians(45.0))
        assert np.all(pos[ts <= 1.0] == 0.0)
    if kind == "waypoints":
        for (t, p) in zip((4.0, 8.0, 12.0), ((5.0, 0.0, -3.0), (5.0, 5.0, -5.0), (0.0, 0.0, -3.0))):
            np.testing.assert_allclose(ref.sample(t).pos[0], p, atol=1e-9)
        assert np.all(np.abs(ref.sample(12.0).pos[1:]) < 1e-6)       # at rest at the end


def test_paper_kind_is_the_paper_kernel():
    from heli_ft_control.control.reference import reference_sample
    cfg = ReferenceConfig()
    ref = Reference(cfg)
    for t in (0.0, 3.3, 7.0, 7.005, 19.1):
        out = np.zeros((5, 3))
        reference_sample(t, cfg.as_array(), out)
        assert np.array_equal(ref.sample(t).pos, out)


# ----------------------------------------------------------------- turbulence against the standard
def _dryden_psd_hz(f, L, sigma, V, lateral):
    """One-sided PSD in (m/s)^2/Hz of the MIL-F-8785C Dryden forms at temporal frequency f [Hz]."""
    W = 2 * math.pi * f / V
    if lateral:
        phi = sigma ** 2 * (L / math.pi) * (1 + 3 * (L * W) ** 2) / (1 + (L * W) ** 2) ** 2
    else:
        phi = sigma ** 2 * (2 * L / math.pi) / (1 + (L * W) ** 2)
    return 2 * math.pi * phi / V


def test_dryden_turbulence_matches_the_standard_spectrum():
    """Tolerance: over 4000 s (about 4000 correlation times L/V) the sample variance is within
    8 % of sigma^2, and the Welch PSD averaged over each of 8 log-spaced bands between 0.03 and
    5 Hz within 20 % of the MIL-F-8785C form, for u and v (whose shapes differ: v has half u's
    low-frequency level and a 1 + 3 (L W)^2 numerator)."""
    from scipy.signal import welch
    cfg = TurbulenceConfig(enabled=True, intensity="moderate", altitude=7.0, airspeed=50.0)
    L, _, sigma, _ = cfg.scales()
    # the scale length and intensity of MIL-F-8785C at h = 7 m (22.97 ft)
    h = 7.0 / 0.3048
    assert L == pytest.approx(h / (0.177 + 0.000823 * h) ** 1.2 * 0.3048)
    assert sigma == pytest.approx(0.1 * 30 * 0.514444 / (0.177 + 0.000823 * h) ** 0.4)
    dt = 0.01
    x = dryden_series(cfg, 400_000, dt, np.random.default_rng(7))
    edges = np.geomspace(0.03, 5.0, 9)
    for j, lateral in enumerate((False, True)):
        assert np.var(x[:, j]) == pytest.approx(sigma ** 2, rel=0.08)
        f, p = welch(x[:, j], fs=1 / dt, nperseg=2 ** 14)
        for lo, hi in zip(edges[:-1], edges[1:]):
            band = (f >= lo) & (f < hi)
            want = np.mean([_dryden_psd_hz(fi, L, sigma, cfg.airspeed, lateral) for fi in f[band]])
            assert np.mean(p[band]) == pytest.approx(want, rel=0.20), (lateral, lo, hi)


def test_extra_wind_reaches_the_plant_and_is_seeded():
    dist = DisturbanceConfig(turbulence=TurbulenceConfig(enabled=True), gusts=((1.0, 2.0, 4.0, 0.0),),
                             wind_steps=((2.5, 0.0, -3.0),))
    base = load_run_config().plant
    pc = replace(base, disturbances=dist, wind=replace(base.wind, enabled=False), uncertainty=0.0)
    a, b = Plant(pc, 5, 5.0), Plant(pc, 5, 5.0)
    assert np.array_equal(a.data.dist_table, b.data.dist_table)
    assert not np.array_equal(a.data.dist_table, Plant(pc, 6, 5.0).data.dist_table)
    # the 1-cosine gust and the step are in the table at their times
    calm = wind_table(replace(dist, turbulence=TurbulenceConfig()), 5.0, np.random.default_rng(0))
    assert calm[200, 0] == pytest.approx(4.0) and calm[100, 0] == 0.0 and calm[300, 0] == 0.0
    assert calm[249, 1] == 0.0 and calm[250, 1] == -3.0
    # the plant's wind truth at step k is the table's value
    u = np.array([0.0, 0.0, 0.0, 0.0])
    for k in range(400):
        a.step(u, 0.01)
    assert a.truth()["wind"] == pytest.approx(a.data.dist_table[400], abs=1e-9)


# ----------------------------------------------------------------- faults at their time
def _applied_history(faults: FaultConfig, n=200, dt=0.005):
    pc = replace(load_run_config().plant, faults=faults, uncertainty=0.0)
    plant = Plant(pc, 0, n * dt)
    rng = np.random.default_rng(1)
    rows = []
    for k in range(n):
        u = rng.uniform(-0.05, 0.05, 4)
        plant.step(u, dt)
        rows.append((k * dt, u, plant.applied(), plant.s.copy()))
    return rows


def test_loss_of_effectiveness_and_stuck_servo_take_effect_at_their_time():
    rows = _applied_history(FaultConfig(loe_time=0.5, loe_channel=2, loe_effectiveness=0.25,
                                        stuck_time=0.7, stuck_channel=3))
    for t, u, ua, _ in rows:
        if t < 0.5 - 1e-9:
            assert np.array_equal(ua, u)
        else:
            assert ua[2] == u[2] * 0.25
        if t < 0.7 - 1e-9:
            assert ua[3] == u[3]
        else:
            assert ua[3] == rows[140][1][3]          # stuck at the command of t = 0.7 s
    assert [t for t, u, ua, _ in rows if ua[2] != u[2]][0] == pytest.approx(0.5)


def test_payload_change_takes_effect_at_its_time():
    calm = _applied_history(FaultConfig())
    heavy = _applied_history(FaultConfig(payload_time=0.4, payload_mass=12.0,
                                         payload_inertia=(0.3, 0.5, 0.4, 0.01)))
    # before the change the same vehicle (up to the rounding of a unit scale), from t = 0.4 s on a heavier one
    diff = np.array([np.abs(a[3] - b[3]).max() for a, b in zip(calm, heavy)])
    assert diff[:80].max() < 1e-12
    assert np.all(diff[80:] > 1e-9)


def test_a_relative_payload_is_the_absolute_one_on_the_representative_airframe():
    # payload_pickup's payload_scale 1.2 = its former absolute 9.84 kg and +20 % inertia on the
    # 8.2 kg airframe, up to the rounding of 8.2 * 1.2 (9.839999999999998, not 9.84)
    rel = load_scenario("payload_pickup").config().plant
    assert rel.faults.payload_scale == 1.2 and rel.faults.payload_mass == 0.0
    absolute = replace(rel, faults=replace(rel.faults, payload_scale=0.0, payload_mass=9.84,
                                           payload_inertia=(0.216, 0.408, 0.336, 0.012)))
    ms, after = rel.payload_after()
    ms_abs, after_abs = absolute.payload_after()
    assert ms == pytest.approx(ms_abs, rel=1e-15) and ms == rel.model.m / (rel.model.m * 1.2)
    np.testing.assert_allclose(after, after_abs, rtol=1e-14, atol=1e-15)
    # on the R-50 (67 kg) the same scenario is +20 % of its own mass and inertia
    r50 = load_suite("standard", REPO / "config" / "r50_scenario.yaml")
    plant = next(s for s in r50.scenarios if s.name == "payload_pickup").config().plant
    ms, after = plant.payload_after()
    assert plant.model.m == 67.0 and ms == pytest.approx(1 / 1.2, rel=1e-15)
    np.testing.assert_allclose(after[0], 1.2 * plant.model.J, rtol=1e-15)
    # 1 or 0: no change
    for scale in (0.0, 1.0):
        same = replace(rel, faults=replace(rel.faults, payload_scale=scale))
        ms, after = same.payload_after()
        assert ms == 1.0 and np.array_equal(after[0], rel.model.J)


def test_a_relative_and_an_absolute_payload_together_are_refused(tmp_path):
    p = tmp_path / "both.yaml"
    for extra in ("payload_mass: 10.0", "payload_inertia: [0.2, 0.4, 0.3, 0.01]"):
        p.write_text(f"name: both\nreference: {{kind: hover}}\nfaults: {{payload_time: 1.0, payload_scale: 1.2, {extra}}}\n")
        with pytest.raises(ConfigError, match="'fault.payload_scale' and 'fault.payload_mass' / 'fault.payload_inertia'"):
            load_scenario(p).config()
    with pytest.raises(ValueError, match="payload_scale and payload_mass / payload_inertia are exclusive"):
        FaultConfig(payload_time=1.0, payload_scale=1.2, payload_mass=10.0)
    p.write_text("name: both\nreference: {kind: hover}\nfaults: {payload_time: 1.0, payload_scale: 1.0, payload_mass: 10.0}\n")
    assert load_scenario(p).config().plant.faults.payload_mass == 10.0       # a unit scale is no payload


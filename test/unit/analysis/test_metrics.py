"""The extended metrics (error norm, settling, effort, chattering) against closed-form answers."""
from __future__ import annotations

import math

import numpy as np
import pytest

from heli_ft_control.metrics import (
    LIMIT_COUNTS,
    control_effort,
    flat_metrics,
    high_frequency_share,
    metric_columns,
    norm_metrics,
    row_columns,
    run_metrics,
    settling_time,
    total_variation_rate,
)

DT = 0.005
N = 400                      # 2 s of commands held over 5 ms each
T = N * DT
TK = np.arange(N) * DT


def test_effort_of_a_sine_over_whole_periods_is_a_squared_t_over_two():
    a, f = 0.3, 2.0
    assert control_effort(a * np.sin(2 * np.pi * f * TK), DT) == pytest.approx(a * a * T / 2, rel=1e-12)
    assert control_effort(np.full(N, 0.5), DT) == pytest.approx(0.25 * T, rel=1e-12)


def test_total_variation_rate_of_a_cosine():
    """u_k = A cos(2 pi f k dt), k < N: 4 A f T minus the last, incomplete step, per second."""
    a, f = 0.7, 2.0
    u = a * np.cos(2 * np.pi * f * TK)
    expected = (4 * a * f * T - a * (1 - math.cos(2 * np.pi * f * DT))) / T
    assert total_variation_rate(u, DT) == pytest.approx(expected, rel=1e-12)
    assert total_variation_rate(np.full(N, 3.0), DT) == 0.0
    # a +-A square wave switching every step: 2A per step
    sq = 0.1 * (-1.0) ** np.arange(N)
    assert total_variation_rate(sq, DT) == pytest.approx(0.2 * (N - 1) / T, rel=1e-12)


def test_high_frequency_share_of_two_tones_and_of_a_constant():
    """sin(2 pi 2 t) + 0.5 sin(2 pi 30 t) + 3: power 1/2 at 2 Hz, 1/8 at 30 Hz, the offset removed -> 0.2."""
    u = np.sin(2 * np.pi * 2 * TK) + 0.5 * np.sin(2 * np.pi * 30 * TK) + 3.0
    assert high_frequency_share(u, DT, 10.0) == pytest.approx(0.2, abs=1e-12)
    assert high_frequency_share(u, DT, 40.0) == pytest.approx(0.0, abs=1e-12)
    assert high_frequency_share(u, DT, 1.0) == pytest.approx(1.0, abs=1e-12)
    assert high_frequency_share(np.full(N, 2.0), DT) == 0.0


def test_itae_of_the_error_norm():
    t = np.linspace(0.0, 10.0, 1001)
    err = np.tile([0.3, 0.4, 0.0], (len(t), 1))                    # ||e|| = 0.5
    m = norm_metrics(t, err)
    assert m["itae"] == pytest.approx(0.5 * 100 / 2, rel=1e-12)
    assert m["iae"] == pytest.approx(5.0, rel=1e-12) and m["mean_abs"] == pytest.approx(0.5)
    assert m["rms"] == pytest.approx(0.5) and m["max_abs"] == pytest.approx(0.5)


def test_settling_time_after_the_switch():
    t = np.arange(0, 2001) * DT                                     # 0..10 s
    e = np.where(t < 8.0, 1.0, 0.05)                                # inside the band from t = 8 s
    assert settling_time(t, e, 7.0, 0.1) == pytest.approx(1.0, abs=1e-12)
    assert settling_time(t, np.full(len(t), 0.01), 7.0, 0.1) == pytest.approx(0.0, abs=1e-12)
    e2 = e.copy()
    e2[-1] = 0.2                                                    # leaves the band at the end: never settled
    assert math.isnan(settling_time(t, e2, 7.0, 0.1))
    assert math.isnan(settling_time(t[t < 6.0], e[t < 6.0], 7.0, 0.1))   # ended before the switch


def test_run_metrics_row_and_divergence():
    t = np.arange(0, 2001) * DT
    ref = np.zeros((len(t), 3))
    pos = np.column_stack([np.where(t < 8.0, 1.0, 0.05), np.zeros(len(t)), np.zeros(len(t))])
    u = np.column_stack([np.sin(2 * np.pi * 2 * t[:-1]), np.zeros(len(t) - 1), np.ones(len(t) - 1), np.zeros(len(t) - 1)])
    row = flat_metrics(run_metrics(t, pos, ref, u, DT, 7.0))
    assert list(row) == metric_columns()
    assert row["x_settling_time"] == pytest.approx(1.0) and row["norm_settling_time"] == pytest.approx(1.0)
    assert row["lateral_effort"] == pytest.approx(10.0, rel=1e-12) and row["lateral_tv_rate"] == 0.0
    assert row["collective_effort"] == pytest.approx(5.0, rel=1e-12)
    assert row["diverged"] is False and math.isnan(row["divergence_time"]) and row["divergence_reason"] == ""
    div = flat_metrics(run_metrics(t, pos, ref, u, DT, 7.0, diverged_time=9.5, diverged_reason="roll 86 deg"))
    assert div["diverged"] is True and div["divergence_time"] == 9.5 and div["divergence_reason"] == "roll 86 deg"
    assert math.isnan(div["x_settling_time"]) and math.isnan(div["norm_settling_time"])


def test_evaluate_reports_the_study_metrics_of_a_bag(tmp_path, repo):
    """A closed-loop run written as a bag (states, references, commands, embedded parameter file with a
    non-default switch time): evaluate's extended metrics equal metrics.run_metrics of the run itself."""
    from dataclasses import replace

    from heli_ft_control import topics
    from heli_ft_control.analysis.report import comparison
    from heli_ft_control.bag.read import read_run
    from heli_ft_control.bag.write import BagWriter
    from heli_ft_control.config import load_run_config
    from heli_ft_control.param_files import read_param_file, write_param_file
    from heli_ft_control.sim.closed_loop import run
    from heli_ft_control.wire.msgdefs import full_msgdef

    from graph_util import installed_typestore

    params = tmp_path / "params.yaml"
    write_param_file(read_param_file(repo / "config" / "scenario.yaml"), {"reference": {"switch_time": 6.0}}, params)
    cfg = replace(load_run_config(params), duration=7.5)
    res = run(cfg, "ft", record=True)
    assert res.diverged is None and res.command.shape == (len(res.t) - 1, 4)

    store = installed_typestore()
    State, Ref, Cmd = (store.types[f"heli_msgs/msg/{n}"] for n in ("HeliState", "TrajectoryReference", "ActuatorCommand"))
    Header, Time = store.types["std_msgs/msg/Header"], store.types["builtin_interfaces/msg/Time"]
    w = BagWriter(tmp_path / "bag")
    for topic in (topics.STATE, topics.REFERENCE, topics.COMMAND):
        w.add_topic(topic, topics.RECORDED[topic], full_msgdef(topics.RECORDED[topic]))
    w.add_metadata("heli_ft_control", {"control_period": repr(cfg.control_period), "controller_mode": "ft",
                                       "seed": "0", "config_yaml": params.read_text()})
    z3 = np.zeros(3)
    dt_ns = int(round(cfg.control_period * 1e9))
    for k in range(len(res.t)):
        sec, ns = divmod(k * dt_ns, 1_000_000_000)
        hdr = Header(stamp=Time(sec=sec, nanosec=ns), frame_id="ned")
        st = State(header=hdr, step=k, position=res.position[k], velocity=z3, euler=z3, angular_velocity=z3,
                   flapping=np.zeros(2), rejected_commands=0, late_commands=0)
        rf = Ref(header=hdr, position=res.reference[k], velocity=z3, acceleration=z3, jerk=z3, snap=z3, yaw=0.0,
                 yaw_rate=0.0, yaw_acceleration=0.0)
        w.write(topics.STATE, store.serialize_cdr(st, "heli_msgs/msg/HeliState"), k * dt_ns)
        w.write(topics.REFERENCE, store.serialize_cdr(rf, "heli_msgs/msg/TrajectoryReference"), k * dt_ns)
        if k < len(res.command):
            u = res.command[k]
            cm = Cmd(header=hdr, collective=u[0], longitudinal=u[1], lateral=u[2], pedal=u[3])
            w.write(topics.COMMAND, store.serialize_cdr(cm, "heli_msgs/msg/ActuatorCommand"), k * dt_ns)
    w.close()

    bag = read_run(tmp_path / "bag")
    assert type(bag) is type(res) and bag.switch_time == 6.0 and np.array_equal(bag.command, res.command)
    assert bag.status == "unknown" and bag.diverged is None        # no /heli/status in this bag
    got = next(iter(comparison([bag]).values()))["extended"]
    want = flat_metrics(run_metrics(res.t, res.position, res.reference, res.command, cfg.control_period, 6.0))
    sim = res.extended_metrics()                                   # the same method on the simulated run
    assert list(got) == row_columns() and list(sim) == row_columns()     # Table metrics, then the limit counts
    assert {k: got[k] for k in LIMIT_COUNTS} == {k: sim[k] for k in LIMIT_COUNTS}
    for col in metric_columns():
        a, b = got[col], want[col]
        if not isinstance(b, float):
            assert a == b == sim[col], col
        elif math.isnan(b):
            assert math.isnan(a) and math.isnan(sim[col]), col
        else:
            assert a == pytest.approx(b, rel=1e-12, abs=1e-15) and sim[col] == b, col

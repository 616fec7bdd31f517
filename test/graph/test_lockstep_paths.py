"""The graph's fast paths compute exactly what the in-process simulation does.

The observer node publishes estimate_k as soon as u_{k-1} is in (``predict_values``) and
takes state_k in afterwards (``measure``); the plant node steps without the truth and
brings it up to date after the state is out; both pack their messages from flat values.
Each is checked here bit for bit against the one-call path the simulation uses."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from heli_ft_control.config import model_from, observer_config_from, plant_config_from
from heli_ft_control.control.observer import DisturbanceObserver
from heli_ft_control.live.feed import FEED_TOPICS, FeedReceiver, FeedSender
from heli_ft_control.schema import node_params
from heli_sim.plant import Plant

DT = 0.005


def _defaults(node: str) -> dict:
    return {p.name: p.default for p in node_params(node)}


def _flight(n: int = 400, seed: int = 4):
    """States and commands of a plant flown with a small wobbling command."""
    plant = Plant(plant_config_from(_defaults("plant"), ""), seed, n * DT + 1.0)
    rng = np.random.default_rng(seed)
    states, cmds = [], []
    for _ in range(n):
        states.append(plant.state_arrays())
        u = 0.02 * rng.normal(size=4)
        cmds.append(u)
        plant.step(u, DT)
    return states, cmds


def test_observer_split_in_two_halves_equals_the_one_call_update():
    v = _defaults("observer")
    one = DisturbanceObserver(model_from(v), observer_config_from(v))
    two = DisturbanceObserver(model_from(v), observer_config_from(v))
    states, cmds = _flight()
    u_prev = np.zeros(4)
    for k, s in enumerate(states):
        want = one.update_values(s["velocity"], s["euler"], s["angular_velocity"], u_prev, DT)
        if k == 0:
            two.measure(s["velocity"], s["euler"], s["angular_velocity"])
            got = two.values()
        else:
            got = two.predict_values(u_prev, DT)            # before state_k is known
            two.measure(s["velocity"], s["euler"], s["angular_velocity"])
        assert got == want, f"step {k}"
        assert want == [*one.z[1:4, 0:3].ravel(), *one.z[1:4, 3:6].ravel()]   # message order
        u_prev = cmds[k]
    assert any(abs(x) > 1e-6 for x in want)               # the estimates are not trivially zero


def test_observer_predict_before_the_first_measurement_is_an_error():
    v = _defaults("observer")
    with pytest.raises(RuntimeError, match="before the first measure"):
        DisturbanceObserver(model_from(v), observer_config_from(v)).predict_values(np.zeros(4), DT)


def test_plant_truth_updated_after_the_step_equals_the_truth_of_the_step():
    cfg = plant_config_from(_defaults("plant"), "")
    a, b = Plant(cfg, 2, 3.0), Plant(cfg, 2, 3.0)
    _, cmds = _flight(200, seed=2)
    for u in cmds:
        a.step(u, DT)
        b.step(u, DT, truth=False)
        assert b.state_values() == np.concatenate(list(b.state_arrays().values())).tolist()
        b.update_truth(DT)
        ta, tb = a.truth(), b.truth()
        assert all(np.array_equal(ta[key], tb[key]) for key in ta)
        assert a.state_values() == b.state_values()


def test_live_feed_carries_the_newest_samples_and_never_blocks(tmp_path):
    path = str(tmp_path / "feed")
    sender = FeedSender(path, rate=1000.0)
    ref = "/heli/reference"
    assert "/heli/state" in FEED_TOPICS and ref in FEED_TOPICS and "/clock" not in FEED_TOPICS
    batch = [(k, 0, "/heli/state", b"s%d" % k) for k in range(5)] + [(k, 1, ref, b"r%d" % k) for k in range(7)]
    sender.offer(batch)                                   # no bridge bound: dropped, counted, no error
    assert sender.dropped == 5 and sender.sent == 0           # the newest state and 4 references
    receiver = FeedReceiver(path)
    try:
        sender.next = 0.0
        sender.offer(batch)
        got = receiver.drain()
        assert ("/heli/state", b"s4") in got and len([g for g in got if g[0] == "/heli/state"]) == 1
        # the state's own reference first, then the rest of the newest 4, all before the state
        assert [g[1] for g in got if g[0] == ref] == [b"r4", b"r3", b"r5", b"r6"]
        assert got.index((ref, b"r4")) < got.index(("/heli/state", b"s4"))
        # the state's reference came in an earlier batch (the reference runs ahead): still sent first
        sender.offer([(k, 1, ref, b"r%d" % k) for k in range(7, 40)], force=True)
        receiver.drain()
        sender.offer([(k, 0, "/heli/state", b"s%d" % k) for k in range(10, 20)], force=True)
        assert receiver.drain() == [(ref, b"r19"), ("/heli/state", b"s19")]
        sender.offer(batch)                               # within the period: nothing sent
        assert receiver.drain() == []
        sender.offer(batch, force=True)                   # the run's last batches: always
        assert len(receiver.drain()) == 5
    finally:
        receiver.close()
        sender.close()
    assert not os.path.exists(path)


def test_renice_threads_lowers_every_thread():
    code = ("import os, threading, time\n"
            "from heli_ft_control.ros.node import renice_threads\n"
            "t = threading.Thread(target=time.sleep, args=(1,)); t.start()\n"
            "renice_threads(3)\n"
            "print(sorted({os.getpriority(os.PRIO_PROCESS, int(x)) for x in os.listdir('/proc/self/task')}))\n")
    base = os.getpriority(os.PRIO_PROCESS, 0)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == str([min(19, base + 3)])


def test_diagnostics_from_the_array_are_the_bytes_of_the_dict_path():
    pytest.importorskip("rclpy")
    from heli_ft_control.config import controller_config_from
    from heli_ft_control.control.plugins import load_controller
    from heli_ft_control.records import VehicleState
    from heli_ft_control.wire import codec as cv

    from support.wire_reference import diagnostics_array_cdr
    v = _defaults("controller")
    enc = cv.CdrEncoder("heli_msgs/msg/ControllerDiagnostics", "ned", {"guard_reason": ""})
    states, _ = _flight(60)
    for mode in ("ft_do", "ft", "bs"):
        law = load_controller(mode)
        law.reset(model_from(v), controller_config_from(v), DT)
        ref = cv.reference_from_values(tuple(np.linspace(0.1, 1.8, 18)), 0.0)
        est = cv.estimate_from_values(tuple(np.linspace(-0.3, 0.3, 18)))
        for k, s in enumerate(states):
            law.compute(k * DT, VehicleState(s["position"], s["velocity"], s["euler"], s["angular_velocity"]),
                        ref, est)
            assert (diagnostics_array_cdr(enc, k * 5_000_000, law.mode_code, law.diag, 3)
                    == cv.diagnostics_cdr(enc, k * 5_000_000, law.mode_code, law.diagnostics, 3))
        assert any(law.diag)                                        # not all zeros

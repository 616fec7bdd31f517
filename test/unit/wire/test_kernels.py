"""The nodes' compiled per-step calls (heli_ft_control/wire/kernels.py) against the general path.

Each wire is fed the raw CDR a node receives and must produce, byte for byte, the messages
that the general path (CdrEncoder over the core classes' results) produces, over a few
hundred steps of a real flight; the input checks must reject what conversions.check_values
rejects, read any frame_id and either byte order, and reject a short message."""
from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from heli_ft_control.config import controller_config_from, model_from, observer_config_from, plant_config_from
from heli_ft_control.control.controllers import MODE_CODES, guard_message
from heli_ft_control.control.observer import DisturbanceEstimateValue, DisturbanceObserver
from heli_ft_control.control.plugins import load_controller
from heli_ft_control.control.reference import ReferenceSample
from heli_ft_control.records import VehicleState
from heli_ft_control.schema import node_params
from heli_ft_control.stamps import period_ns
from heli_ft_control.wire import wires as ck
from heli_ft_control.wire.codec import CdrEncoder, check_values, command_cdr, estimate_values_cdr
from heli_sim.dynamics import OK
from heli_sim.errors import Diverged
from heli_sim.plant import Plant

from support.wire_reference import diagnostics_array_cdr, estimate_cdr, state_values_cdr

DT = 0.005
DT_NS = period_ns(DT)
STATE = CdrEncoder("heli_msgs/msg/HeliState", "ned")
REF = CdrEncoder("heli_msgs/msg/TrajectoryReference", "ned")
EST = CdrEncoder("heli_msgs/msg/DisturbanceEstimate", "ned")
CMD = CdrEncoder("heli_msgs/msg/ActuatorCommand", "body")


def _defaults(node: str) -> dict:
    return {p.name: p.default for p in node_params(node)}


def _big_endian(raw: bytes, fmt_tail: str) -> bytes:
    """``raw`` (little-endian, frame_id "ned" or "body") re-packed big-endian."""
    n = struct.unpack_from("<I", raw, 12)[0]
    sec, nsec = struct.unpack_from("<iI", raw, 4)
    head = b"\x00\x00\x00\x00" + struct.pack(">iII", sec, nsec, n) + raw[16:16 + n]
    pos = 16 + n
    pad = (-(pos - 4)) % 8
    vals = struct.unpack_from("<" + fmt_tail, raw, pos + pad)
    return head + b"\x00" * pad + struct.pack(">" + fmt_tail, *vals)


def test_plant_wire_steps_and_encodes_exactly_as_the_plant_and_the_encoders():
    cfg = plant_config_from(_defaults("plant"), "")
    general, compiled = Plant(cfg, 3, 5.0), Plant(cfg, 3, 5.0)
    wire = ck.PlantWire(compiled, DT, DT_NS, 0.6)
    wire.warm()                                 # a throwaway plant, then bound back to this one
    rng = np.random.default_rng(1)
    wire.encode_state(0, 0, 0)
    assert wire.state_out.bytes() == state_values_cdr(STATE, 0, 0, general.state_values(), 0, 0)
    assert wire.truth(0, 0) == estimate_cdr(EST, 0, general.truth(), 0)
    held = 0
    for k in range(300):
        u = tuple(0.02 * rng.standard_normal(4) + np.array([0.08, 0.0, 0.0, 0.0]))
        raw = CMD.encode(k * DT_NS, *u)
        if k % 50 in (0, 7):                     # a rejected command: the last one is held (zeros at k = 0)
            raw, u = ck.EMPTY, tuple(general.last_u)
            held += 1
        general.step(u, DT, truth=False)
        general.update_truth(DT)
        code, t = wire.advance(raw, k + 1, 2, 5)
        compiled.update_truth(DT)
        assert code == OK and t == general.t == compiled.t
        assert wire.state_out.bytes() == state_values_cdr(STATE, (k + 1) * DT_NS, k + 1, general.state_values(), 2, 5)
        assert wire.truth(k + 1, 2) == estimate_cdr(EST, (k + 1) * DT_NS, general.truth(), 2), f"step {k + 1}"
    assert held == 12
    assert np.array_equal(general.s, compiled.s)


def test_plant_wire_reports_the_guard_as_plant_step_does():
    """Both flown step by step on a command that tips the helicopter over: the same guard at
    the same step, the same time and state."""
    from heli_sim.dynamics import guard_reason
    cfg = plant_config_from(_defaults("plant"), "")
    general, compiled = Plant(cfg, 0, 20.0), Plant(cfg, 0, 20.0)
    wire = ck.PlantWire(compiled, DT, DT_NS, 10.0)
    u = (0.5, 0.3, 0.3, 0.0)
    for k in range(3000):
        try:
            general.step(u, DT)
            reason = None
        except Diverged as exc:
            reason = exc.reason
        code, t = wire.advance(CMD.encode(k * DT_NS, *u), k + 1, 0, 0)
        assert (code != OK) == (reason is not None), f"step {k}"
        assert t == general.t
        if reason is not None:
            assert guard_reason(code, compiled.s) == reason
            break
    assert reason is not None and k > 10
    assert np.array_equal(general.s, compiled.s, equal_nan=True)


def _flight(n: int):
    """Raw states, references and estimates of a plant flown on a wobbling command."""
    plant = Plant(plant_config_from(_defaults("plant"), ""), 4, n * DT + 1.0)
    rng = np.random.default_rng(4)
    out = []
    for k in range(n):
        s = plant.state_arrays()
        ref = rng.normal(size=18) * 0.01
        est = rng.normal(size=18) * 0.01
        out.append((s, ref, est))
        plant.step(0.01 * rng.normal(size=4) + np.array([0.08, 0, 0, 0]), DT)
    return out


@pytest.mark.parametrize("mode", ["ft_do", "ft", "bs"])
def test_controller_wire_equals_compute_and_the_encoders(mode):
    """In closed loop (the general law flies the plant) to a small wobbling reference."""
    v = _defaults("controller")
    general, compiled = load_controller(mode), load_controller(mode)
    for law in (general, compiled):
        law.reset(model_from(v), controller_config_from(v), DT)
    wire = ck.ControllerWire(compiled, DT, DT_NS, MODE_CODES[mode], 1e6)
    plant = Plant(plant_config_from(_defaults("plant"), ""), 4, 3.0)
    diag_enc = CdrEncoder("heli_msgs/msg/ControllerDiagnostics", "ned", {"guard_reason": ""})
    rng = np.random.default_rng(4)
    for k in range(300):
        s = plant.state_arrays()
        ref = rng.normal(size=18) * 0.002
        est = rng.normal(size=18) * 0.01
        state = VehicleState(s["position"], s["velocity"], s["euler"], s["angular_velocity"])
        sample = ReferenceSample(t=k * DT, pos=ref[:15].reshape(5, 3), yaw=ref[15], yaw_rate=ref[16],
                                 yaw_accel=ref[17])
        u = general.compute(k * DT, state, sample, DisturbanceEstimateValue.from_array(est.reshape(6, 3).copy()))
        vals = np.concatenate([s[n] for n in ("position", "velocity", "euler", "angular_velocity", "flapping")])
        raw_est = estimate_values_cdr(EST, k * DT_NS, est.tolist(), 0) if compiled.uses_estimate else ck.EMPTY
        code, _ = wire.step(k, state_values_cdr(STATE, k * DT_NS, k, vals.tolist(), 0, 0),
                            REF.encode(k * DT_NS, *ref.tolist()), raw_est, 3)
        assert code == 0, f"step {k}"
        assert wire.cmd_out.bytes() == command_cdr(CMD, k * DT_NS, u), f"step {k}"
        assert wire.diag_out.bytes() == diagnostics_array_cdr(diag_enc, k * DT_NS, MODE_CODES[mode], general.diag, 3)
        plant.step(u, DT)
    assert np.array_equal(general.thrust, compiled.thrust)
    assert np.abs(general.diag).max() > 1e-3                    # the diagnostics are not trivially zero


def test_controller_wire_reports_the_guard_as_compute_does():
    v = _defaults("controller")
    general, compiled = load_controller("ft"), load_controller("ft")
    for law in (general, compiled):
        law.reset(model_from(v), controller_config_from(v), DT)
    wire = ck.ControllerWire(compiled, DT, DT_NS, MODE_CODES["ft"], 1e6)
    z = np.zeros(3)
    tilted = [0.0] * 6 + [1.5, 0.0, 0.0] + [0.0] * 5           # roll 86 deg: the attitude guard
    with pytest.raises(Diverged) as exc:
        general.compute(0.0, VehicleState(z, z, np.array(tilted[6:9]), z), ReferenceSample(t=0.0, pos=np.zeros((5, 3))))
    code, value = wire.step(0, STATE.encode(0, 0, *tilted, 0, 0), REF.encode(0, *([0.0] * 18)), ck.EMPTY, 0)
    assert code != 0
    assert guard_message(code, value, wire.euler(), compiled.config.thrust_min) == exc.value.reason


def test_observer_wire_equals_the_observer_and_the_encoder():
    v = _defaults("observer")
    general = DisturbanceObserver(model_from(v), observer_config_from(v))
    compiled = DisturbanceObserver(model_from(v), observer_config_from(v))
    wire = ck.ObserverWire(compiled, DT, DT_NS, 1e6)
    rng = np.random.default_rng(2)
    u_prev = np.zeros(4)
    for k, (s, _, _) in enumerate(_flight(300)):
        vals = np.concatenate([s[n] for n in ("position", "velocity", "euler", "angular_velocity", "flapping")])
        raw_state = state_values_cdr(STATE, k * DT_NS, k, vals.tolist(), 0, 0)
        if k == 0:
            general.measure(s["velocity"], s["euler"], s["angular_velocity"])
            wire.measure(raw_state)
            got, want = wire.estimate(0, 1), general.values()
        else:
            want = general.predict_values(u_prev, DT)
            got = wire.predict(CMD.encode((k - 1) * DT_NS, *u_prev.tolist()), k, 1)
            general.measure(s["velocity"], s["euler"], s["angular_velocity"])
            wire.measure(raw_state)
        assert got == estimate_values_cdr(EST, k * DT_NS, want, 1), f"step {k}"
        u_prev = 0.01 * rng.normal(size=4) + np.array([0.08, 0, 0, 0])
    assert np.array_equal(general.z, compiled.z)
    assert any(abs(x) > 1e-6 for x in want)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 2e6, -2e6, 1e6, 0.5])
def test_peek_rejects_what_check_values_rejects(bad):
    inputs = ck.Inputs(ck.Buffers(), DT_NS, 1e6)
    ref = [0.1] * 18
    ref[7] = bad
    code, k, _ = inputs.take(REF.encode(37 * DT_NS, *ref), ck.REFERENCE_IN)
    want = check_values(ref, 1e6)
    assert k == 37
    assert (code == ck.VALID) == (want is None)
    if want is not None:
        assert inputs.why(code, b"") == want
    state = [0.0] * 14
    state[5] = bad
    code, k, _ = inputs.take(STATE.encode(0, 912, *state, 0, 0), ck.STATE_IN)
    assert k == 912 and (code == ck.VALID) == (check_values(state[:12], 1e6) is None)
    state[12] = math.nan                                   # flapping is not checked
    state[5] = 0.0
    assert inputs.take(STATE.encode(0, 912, *state, 0, 0), ck.STATE_IN)[0] == ck.VALID


def test_peek_reads_any_frame_id_and_either_byte_order_and_rejects_short_messages():
    inputs = ck.Inputs(ck.Buffers(), DT_NS, 0.6)
    for frame in ("", "b", "body", "a_longer_frame_name"):
        raw = CdrEncoder("heli_msgs/msg/ActuatorCommand", frame).encode(12 * DT_NS, 0.1, 0.2, 0.3, 0.4)
        code, k, le = inputs.take(raw, ck.COMMAND_IN)
        assert (code, k) == (ck.VALID, 12) and le == raw, frame
        code, k, _ = inputs.take(raw[:-1], ck.COMMAND_IN)
        assert code == ck.MALFORMED
    raw = CMD.encode(12 * DT_NS, 0.1, 0.2, 0.3, 0.4)
    big = _big_endian(raw, "4d")
    code, k, le = inputs.take(big, ck.COMMAND_IN)
    assert (code, k) == (ck.VALID, 12) and le == raw       # re-encoded little-endian, frame "body"
    code, k, _ = inputs.take(_big_endian(CMD.encode(12 * DT_NS, 0.1, 0.9, 0.3, 0.4), "4d"), ck.COMMAND_IN)
    assert (code, k) == (ck.OUT_OF_RANGE, 12)
    for short in (b"", b"\x00\x01\x00\x00", raw[:20], big[:16], big[:20], big[:-1]):
        assert inputs.take(short, ck.COMMAND_IN)[0] == ck.MALFORMED
    assert inputs.take(raw[:20], ck.COMMAND_IN)[1] == 12          # the stamp is there: its step
    garbled = bytearray(big)
    for length in (b"\xff\xff\xff\xf0", b"\x00\x00\x00\x30"):      # a frame_id longer than the message
        garbled[12:16] = length
        assert inputs.take(bytes(garbled), ck.COMMAND_IN)[0] == ck.MALFORMED
        assert inputs.take(bytes(garbled[:1]) + b"\x01" + bytes(garbled[2:]), ck.COMMAND_IN)[0] == ck.MALFORMED
    for enc in (b"\x00\x07", b"\x00\x03", b"\x01\x01"):             # XCDR2, PL_CDR, not CDR
        assert inputs.take(enc + raw[2:], ck.COMMAND_IN)[0] == ck.MALFORMED
    code, k, _ = inputs.take(CMD.encode(-3 * DT_NS, 0.1, 0.2, 0.3, 0.4), ck.COMMAND_IN)
    assert (code, k) == (ck.VALID, -3)                                  # a negative stamp, as step_of_ns
    # a stamp that is not a multiple of the period rounds to the nearest step, as stamps.step_of_ns
    assert inputs.take(CMD.encode(12 * DT_NS + DT_NS // 2 - 1, 0.1, 0.2, 0.3, 0.4), ck.COMMAND_IN)[1] == 12
    assert inputs.take(CMD.encode(12 * DT_NS + DT_NS // 2 + 1, 0.1, 0.2, 0.3, 0.4), ck.COMMAND_IN)[1] == 13


def test_encode_plan_covers_every_byte_but_padding_and_the_template():
    """Every non-padding byte after the header is written by the plan or fixed by the template."""
    for ros_type, frame, strings in (("heli_msgs/msg/HeliState", "ned", None),
                                     ("heli_msgs/msg/DisturbanceEstimate", "ned", None),
                                     ("heli_msgs/msg/ActuatorCommand", "body", None),
                                     ("heli_msgs/msg/ControllerDiagnostics", "ned", {"guard_reason": ""})):
        plan, size = ck.encode_plan(ros_type, frame, strings)
        enc = CdrEncoder(ros_type, frame, strings)
        assert size == enc.size
        width = {ck.F64: 8, ck.U8: 1, ck.BOOL: 1, ck.U32: 4, ck.U64: 8}
        written = {int(off) + j for off, kind, _ in plan for j in range(width[int(kind)])}
        assert not written & set(enc.padding)
        fixed = 16 + len(frame) + 1 + sum(4 + len(v) + 1 for v in (strings or {}).values())
        assert len(written) + len(enc.padding) + fixed == size, ros_type


def test_the_general_path_rejects_a_malformed_message_instead_of_raising():
    """A plugin controller's and the real-time observer's inputs (CdrReader) count a message
    too short for its type as rejected; the node goes on."""
    pytest.importorskip("rclpy")
    from heli_ft_control.ros.node import HeliNode
    from heli_ft_control.wire.codec import CdrReader

    class Node:
        def __init__(self) -> None:
            self.why = []

        def reject(self, what: str) -> None:
            self.why.append(what)
    node, reader = Node(), CdrReader("heli_msgs/msg/TrajectoryReference")
    raw = REF.encode(7 * DT_NS, *([0.5] * 18))
    assert HeliNode.read_input(node, reader, raw, "reference") == (7 * DT_NS, tuple([0.5] * 18))
    assert HeliNode.read_input(node, reader, raw[:30], "reference") is None
    assert HeliNode.read_input(node, reader, b"", "reference") is None
    assert node.why == ["reference: malformed CDR (30 bytes)", "reference: malformed CDR (0 bytes)"]


def test_observer_wire_update_is_measure_then_predict_in_one_call():
    v = _defaults("observer")
    two = DisturbanceObserver(model_from(v), observer_config_from(v))
    one = DisturbanceObserver(model_from(v), observer_config_from(v))
    w2, w1 = ck.ObserverWire(two, DT, DT_NS, 1e6), ck.ObserverWire(one, DT, DT_NS, 1e6)
    rng = np.random.default_rng(5)
    for k, (s, _, _) in enumerate(_flight(200)):
        vals = np.concatenate([s[n] for n in ("position", "velocity", "euler", "angular_velocity", "flapping")])
        raw_state = state_values_cdr(STATE, k * DT_NS, k, vals.tolist(), 0, 0)
        cmd = CMD.encode(k * DT_NS, *(0.01 * rng.normal(size=4) + np.array([0.08, 0, 0, 0])).tolist())
        if k == 0:
            w2.measure(raw_state)
            w1.measure(raw_state)
            want = w2.predict(cmd, 1, 0)
            got = w1.update(ck.EMPTY, cmd, 1, 0)                # state_0 already taken in
        else:
            w2.measure(raw_state)
            want = w2.predict(cmd, k + 1, 0)
            got = w1.update(raw_state, cmd, k + 1, 0)
        assert got == want, f"step {k}"
    assert np.array_equal(one.z, two.z)

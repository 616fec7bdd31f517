"""The byte layouts computed from the message definitions (heli_ft_control/wire/layout.py)
against an independent encoding: rosbags' serializer, fed a message whose every value
differs, for each flat type the nodes write or check. Every offset, size, value position
and input spec must read those values back."""
from __future__ import annotations

import struct

import numpy as np
import pytest

from heli_ft_control.control.observer import Z_TO_MESSAGE
from heli_ft_control.wire import codec
from heli_ft_control.wire import wires as ck
from heli_ft_control.wire.codec import CdrEncoder, CdrReader
from heli_ft_control.wire.layout import field_offsets, value_count, value_slices
from heli_ft_control.wire.msgdefs import typestore

FRAMES = {"heli_msgs/msg/HeliState": "ned", "heli_msgs/msg/TrajectoryReference": "ned",
          "heli_msgs/msg/DisturbanceEstimate": "ned", "heli_msgs/msg/ActuatorCommand": "body",
          "heli_msgs/msg/ControllerDiagnostics": "ned"}
REASON = "a guard"          # a string after the header (ControllerDiagnostics.guard_reason)


def _message(ros_type: str, frame: str):
    """(rosbags message, {field: its values as CdrEncoder takes them}) with every value distinct."""
    from rosbags.typesys.store import Nodetype
    store = typestore()
    cls = store.types
    counter = iter(range(1, 10_000))
    kwargs, values = {}, {}
    for name, (node, detail) in store.fielddefs[ros_type][1]:
        if node == Nodetype.NAME:
            assert detail == "std_msgs/msg/Header"
            kwargs[name] = cls[detail](stamp=cls["builtin_interfaces/msg/Time"](sec=1234, nanosec=5678), frame_id=frame)
            continue
        if node == Nodetype.ARRAY:
            (_, (base, _)), count = detail
            vals = [float(next(counter)) + 0.25 for _ in range(count)]
            kwargs[name], values[name] = np.array(vals, dtype=np.float64), vals
            assert base == "float64"
            continue
        base = detail[0]
        if base == "string":
            kwargs[name], values[name] = REASON, [len(REASON) + 1, REASON.encode() + b"\0"]
        elif base == "bool":
            kwargs[name], values[name] = True, [True]
        elif base == "float64":
            v = float(next(counter)) + 0.5
            kwargs[name], values[name] = v, [v]
        else:
            v = next(counter)
            kwargs[name], values[name] = v, [v]
    return cls[ros_type](**kwargs), values


@pytest.mark.parametrize("ros_type", sorted(FRAMES))
def test_computed_offsets_sizes_and_value_positions_read_rosbags_bytes(ros_type):
    frame = FRAMES[ros_type]
    msg, values = _message(ros_type, frame)
    raw = bytes(typestore().serialize_cdr(msg, ros_type))
    offsets, _, size = field_offsets(ros_type, {"header.frame_id": frame, "guard_reason": REASON})
    assert size == len(raw)
    assert struct.unpack_from("<iI", raw, offsets["header"][0]) == (1234, 5678)
    for name, (off, kind, f, width, count) in offsets.items():
        if kind in ("prim", "array"):
            assert list(struct.unpack_from(f"<{count}{f}", raw, off)) == values[name], name
        elif kind == "string" and name != "header.frame_id":
            assert raw[off:off + 4 + len(REASON) + 1] == struct.pack("<I", len(REASON) + 1) + REASON.encode() + b"\0"
    # the values after the stamp in the order value_slices places them: rosbags' bytes exactly
    slices = value_slices(ros_type)
    flat = [None] * value_count(ros_type)
    for name, sl in slices.items():
        flat[sl] = values[name]
    strings = {"guard_reason": REASON} if "guard_reason" in slices else {}
    ours = CdrEncoder(ros_type, frame, strings).encode(1234 * 1_000_000_000 + 5678, *flat)
    assert ours == raw


@pytest.mark.parametrize("name", ["STATE_IN", "REFERENCE_IN", "ESTIMATE_IN", "COMMAND_IN"])
def test_input_specs_read_the_checked_values_of_rosbags_bytes(name):
    spec = getattr(ck, name)
    msg, values = _message(spec.ros_type, spec.frame)
    raw = bytes(typestore().serialize_cdr(msg, spec.ros_type))
    # the compiled reader's tail: after the header's frame_id, 8-aligned in the payload
    pos = 16 + struct.unpack_from("<I", raw, 12)[0]
    pos += (-(pos - 4)) % 8
    assert spec.tail_bytes == len(raw) - pos
    checked = list(struct.unpack_from(f"<{spec.n_checked}d", raw, pos + 8 * spec.n_after))
    first, last = ck.INPUTS[name][3:]             # the fields the spec was asked for
    names = list(value_slices(spec.ros_type))
    expect = [v for n in names[names.index(first):names.index(last) + 1] for v in values[n]]
    assert checked == expect
    if spec.by == ck.BY_STEP_FIELD:
        assert struct.unpack_from("<Q", raw, pos)[0] == values["step"][0]
    assert ck.zero_message(spec)[:pos] == CdrEncoder(spec.ros_type, spec.frame).encode(0, *[0] * value_count(
        spec.ros_type))[:pos]


def test_the_compiled_calls_layout_and_the_checked_slices_match_the_definitions():
    ck.check_layouts()
    assert np.array_equal(ck.z_to_message(), Z_TO_MESSAGE)
    for ros_type, sl, fields in (("heli_msgs/msg/HeliState", codec.STATE_CHECKED,
                                  ("position", "velocity", "euler", "angular_velocity")),
                                 ("heli_msgs/msg/DisturbanceEstimate", codec.ESTIMATE_CHECKED,
                                  ("force", "force_rate", "force_accel", "moment", "moment_rate", "moment_accel"))):
        msg, values = _message(ros_type, "ned")
        _, read = CdrReader(ros_type).read(bytes(typestore().serialize_cdr(msg, ros_type)))
        assert list(read[sl]) == [v for f in fields for v in values[f]]

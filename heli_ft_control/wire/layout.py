"""Byte layouts of the flat message types, computed from their definitions.

:func:`field_offsets` is the one walk of a layout (the top-level fields of the type's
ros2msg schema, ``wire.cdr.layout_plan``, placed with CDR's alignment): the general
encoder's struct format (``wire.codec.CdrEncoder``), the compiled nodes' encode plans and
input checks (``wire.kernels``) and the value positions the nodes check all come from it, as
rosbags derives its serializers from the definition. Nothing here counts bytes by hand;
``test/unit/wire/test_layout.py`` checks every figure against rosbags' own encoding.
"""
from __future__ import annotations

from collections import namedtuple
from functools import lru_cache

# which step a message carries (InputSpec.by)
BY_STAMP, BY_STEP_FIELD = 0, 1

# How the compiled input check (wire.kernels.peek) reads one message type: ``by``; the 8-byte
# fields at the start of the tail (the fields after the header) before the checked ones
# (``n_after``, e.g. HeliState.step); the float64 values checked (``n_checked``); the tail's
# length (``tail_bytes``); and the type and frame_id it is encoded with.
InputSpec = namedtuple("InputSpec", "by n_after n_checked tail_bytes ros_type frame")


def field_offsets(ros_type: str, strings: dict[str, str]) -> tuple[dict, list, int]:
    """({field: (byte offset in the raw message, kind, struct code, size, count)}, layout plan,
    message size) of a flat type in little-endian CDR; string fields take the fixed values in
    ``strings`` (``header.frame_id`` included), whose lengths fix the layout.

    Alignment is relative to the payload (after the 4-byte encapsulation), as in Fast CDR."""
    from heli_ft_control.wire.cdr import layout_plan
    from heli_ft_control.wire.msgdefs import full_msgdef
    plan = layout_plan(full_msgdef(ros_type))
    if plan is None:
        raise ValueError(f"{ros_type} is not a flat message")
    out, pos = {}, 0
    for name, kind, f, size, count in plan:
        pos += (-pos) % (4 if kind in ("time", "string") else size)
        out[name] = (4 + pos, kind, f, size, count)
        pos += 8 if kind == "time" else (4 + len(strings[name].encode()) + 1) if kind == "string" else size * count
    return out, plan, 4 + pos


@lru_cache(maxsize=None)
def value_slices(ros_type: str) -> dict[str, slice]:
    """{field: slice of its values} among the values of every field after the header, in
    message order, arrays flattened and a string taking two (length + 1, bytes): the values
    ``CdrEncoder.encode`` takes after the stamp and ``CdrReader.read`` returns."""
    from heli_ft_control.wire.cdr import layout_plan
    from heli_ft_control.wire.msgdefs import full_msgdef
    plan = layout_plan(full_msgdef(ros_type))
    if plan is None:
        raise ValueError(f"{ros_type} is not a flat message")
    out, i = {}, 0
    for name, kind, _, _, count in plan[2:] if plan[1][0] == "header.frame_id" else plan[1:]:
        n = 2 if kind == "string" else count
        out[name] = slice(i, i + n)
        i += n
    return out


def value_count(ros_type: str) -> int:
    """How many values follow the stamp in ``CdrEncoder.encode`` of ``ros_type``."""
    slices = value_slices(ros_type)
    return max((s.stop for s in slices.values()), default=0)


def values_between(ros_type: str, first: str, last: str) -> slice:
    """The values of the fields ``first`` .. ``last`` (message order), as one slice."""
    s = value_slices(ros_type)
    return slice(s[first].start, s[last].stop)


@lru_cache(maxsize=None)
def input_spec(ros_type: str, frame: str, by: int, first: str, last: str) -> InputSpec:
    """The :class:`InputSpec` of ``ros_type`` whose checked values are the float64 fields
    ``first`` .. ``last``. The tail must start with an 8-aligned 8-byte field (the compiled
    reader's assumption) and, for BY_STEP_FIELD, that field is the uint64 step."""
    offsets, plan, size = field_offsets(ros_type, {"header.frame_id": frame})
    tail = [name for name, kind, *_ in plan if kind in ("prim", "array")]
    start = offsets[tail[0]]
    if start[3] != 8 or (start[0] - 4) % 8:
        raise ValueError(f"{ros_type}: the first field after the header ({tail[0]}) is not an aligned 8-byte field")
    if by == BY_STEP_FIELD and start[2] != "Q":
        raise ValueError(f"{ros_type}: {tail[0]} is not a uint64 step")
    names = tail[tail.index(first):tail.index(last) + 1]
    pos = offsets[first][0]
    for name in names:
        off, _, f, width, count = offsets[name]
        if f != "d" or off != pos:
            raise ValueError(f"{ros_type}: {name} is not a float64 field right after the one before")
        pos += width * count
    skip = offsets[first][0] - start[0]
    if skip % 8:
        raise ValueError(f"{ros_type}: the fields before {first} are not 8-byte fields")
    return InputSpec(by, skip // 8, (pos - offsets[first][0]) // 8, size - start[0], ros_type, frame)

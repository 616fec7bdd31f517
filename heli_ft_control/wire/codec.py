"""Raw CDR of the heli_msgs types <-> core values: the general (uncompiled) codec.

The nodes' per-step path works on raw CDR (docs/GRAPH.md, "Speed of the graph"):
:class:`CdrEncoder` packs a message into the exact bytes rclpy's serializer would produce
(one precompiled ``struct`` per type, published with ``Publisher.publish(bytes)``), and
:class:`CdrReader` unpacks the stamp and the fixed tail of a raw message in one call. The
message-object functions further down are for tools and plugins that use rclpy messages.
"""
from __future__ import annotations

import math
import struct

import numpy as np

from heli_ft_control.control.observer import DisturbanceEstimateValue
from heli_ft_control.control.reference import ReferenceSample
from heli_ft_control.stamps import NS_PER_S
from heli_ft_control.wire.layout import field_offsets, values_between

_ENCAPSULATION_LE = b"\x00\x01\x00\x00"       # CDR, little endian, no options


def _layout(ros_type: str, strings: dict[str, str]) -> tuple[str, list, list[int]]:
    """(struct format after the 4-byte encapsulation, plan, offsets of the padding bytes) of a
    flat type in little-endian CDR (:func:`field_offsets`)."""
    offsets, plan, size = field_offsets(ros_type, strings)
    fmt, pos, padding = [], 4, []
    for name, (off, kind, f, width, count) in offsets.items():
        if off > pos:
            fmt.append(f"{off - pos}x")
            padding.extend(range(pos, off))
        if kind == "time":
            fmt.append("iI")
            pos = off + 8
        elif kind == "string":
            n = len(strings[name].encode()) + 1
            fmt.append(f"I{n}s")
            pos = off + 4 + n
        else:
            fmt.append(f"{count}{f}")
            pos = off + width * count
    return "".join(fmt), plan, padding


class CdrEncoder:
    """Packs one flat message type into CDR bytes, identical to rclpy's serialization.

    ``encode(stamp_ns, *values)``: the header's stamp, then every field after the header in
    message order (arrays flattened); each string field after the header takes two values
    (length + 1, bytes with the NUL), which must match the ``strings`` the encoder was made
    with (e.g. an empty ``guard_reason``: ``1, b"\0"``). Padding bytes are zero; rclpy's
    serializer leaves them as they happened to be in memory, so only they may differ."""

    def __init__(self, ros_type: str, frame_id: str = "", strings: dict[str, str] | None = None) -> None:
        strings = dict(strings or {})
        strings["header.frame_id"] = frame_id
        fmt, plan, self.padding = _layout(ros_type, strings)
        self.has_header = len(plan) > 1 and plan[1][0] == "header.frame_id"
        self._st = struct.Struct("<4s" + fmt)
        fid = frame_id.encode() + b"\0"
        self._fid = (len(fid), fid)
        self.size = self._st.size

    def encode(self, stamp_ns: int, *values) -> bytes:
        sec, nsec = divmod(stamp_ns, NS_PER_S)
        if self.has_header:
            return self._st.pack(_ENCAPSULATION_LE, sec, nsec, *self._fid, *values)
        return self._st.pack(_ENCAPSULATION_LE, sec, nsec, *values)


class CdrReader:
    """Unpacks a raw flat message: ``read(raw) -> (stamp_ns, values)``, values being every
    field after the header in message order (arrays flattened, strings as bytes). Any
    header frame_id length and either byte order are read."""

    def __init__(self, ros_type: str) -> None:
        from heli_ft_control.wire.cdr import layout_plan
        from heli_ft_control.wire.msgdefs import full_msgdef
        plan = layout_plan(full_msgdef(ros_type))
        if plan is None or len(plan) < 2 or plan[1][0] != "header.frame_id" or any(
                k not in ("prim", "array") for _, k, _, _, _ in plan[2:]):
            raise ValueError(f"{ros_type}: not a header followed by fixed-size fields")
        self.plan = plan[2:]
        self._tails: dict[tuple[bool, int], struct.Struct] = {}

    def _tail(self, little: bool, phase: int) -> struct.Struct:
        fmt, pos = ["<" if little else ">"], phase
        for _, _, f, size, count in self.plan:
            pad = (-pos) % size
            if pad:
                fmt.append(f"{pad}x")
            fmt.append(f"{count}{f}")
            pos += pad + size * count
        st = self._tails[(little, phase)] = struct.Struct("".join(fmt))
        return st

    def read(self, raw: bytes) -> tuple[int, tuple]:
        little = raw[1] == 1
        sec, nsec, n = struct.unpack_from("<iII" if little else ">iII", raw, 4)
        pos = 16 + n
        key = (little, (pos - 4) % 8)
        st = self._tails.get(key) or self._tail(*key)
        return sec * NS_PER_S + nsec, st.unpack_from(raw, pos)


def check_values(values, limit: float) -> str | None:
    """None if every value is finite and |value| <= limit, else why not (for the rejection log)."""
    total = sum(values)                      # NaN or Inf anywhere makes the sum non-finite
    if total - total == 0.0 and max(values) <= limit and min(values) >= -limit:
        return None
    if not all(math.isfinite(v) for v in values):
        return "not finite"
    return f"a value beyond {limit:g} (out of range)"


# ---------------------------------------------------------------- per-step raw CDR of each type
# The values a node checks of an input (CdrReader.read's values), from the message layout on
# first use: HeliState position .. angular_velocity; DisturbanceEstimate the 18 estimates
# (a TrajectoryReference's are all checked).
_CHECKED = {"STATE_CHECKED": ("heli_msgs/msg/HeliState", "position", "angular_velocity"),
            "ESTIMATE_CHECKED": ("heli_msgs/msg/DisturbanceEstimate", "force", "moment_accel")}
_NO_WIND = (0.0, 0.0)


def __getattr__(name: str):
    if name in _CHECKED:                # computed on first use, then a module attribute
        sl = globals()[name] = values_between(*_CHECKED[name])
        return sl
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def state_arrays_from_values(vals: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(position, velocity, euler, angular_velocity) of a HeliState tail, each its own array."""
    a = np.array(vals[1:13])
    return a[0:3], a[3:6], a[6:9], a[9:12]


def reference_from_values(vals: tuple, t: float) -> ReferenceSample:
    return ReferenceSample(t=t, pos=np.array(vals[0:15]).reshape(5, 3), yaw=vals[15], yaw_rate=vals[16],
                           yaw_accel=vals[17])


def estimate_from_values(vals: tuple) -> DisturbanceEstimateValue:
    return DisturbanceEstimateValue.from_array(np.array(vals[0:18]).reshape(6, 3))


def estimate_values_cdr(enc: CdrEncoder, stamp_ns: int, values: list, rejected: int) -> bytes:
    """DisturbanceEstimate from its 18 values in message order (``DisturbanceObserver.update_values``)."""
    return enc.encode(stamp_ns, *values, *_NO_WIND, rejected)


def reference_cdr(enc: CdrEncoder, stamp_ns: int, ref: ReferenceSample) -> bytes:
    return enc.encode(stamp_ns, *np.asarray(ref.pos, dtype=float).ravel().tolist(), float(ref.yaw),
                      float(ref.yaw_rate), float(ref.yaw_accel))


def command_cdr(enc: CdrEncoder, stamp_ns: int, u) -> bytes:
    return enc.encode(stamp_ns, *np.asarray(u, dtype=float).tolist())


_NO_DIAGNOSTICS = {"thrust": 0.0, "thrust_rate": 0.0, "thrust_accel": 0.0, "e1": (0.0,) * 3, "e2": (0.0,) * 3,
                   "e3": (0.0,) * 3, "e4": (0.0,) * 3, "e_yaw": 0.0, "e_yaw_rate": 0.0, "xi2": (0.0,) * 3,
                   "xi3": (0.0,) * 3, "xi4": (0.0,) * 3, "xi2_yaw": 0.0, "transition_moment": (0.0,) * 3,
                   "saturated": False}


def diagnostics_cdr(enc: CdrEncoder, stamp_ns: int, mode: int, d: dict | None, rejected: int) -> bytes:
    """ControllerDiagnostics of a step whose guard did not fire (empty guard_reason); ``d``
    None (a plugin without the built-in laws' diagnostics) gives zeros."""
    d = _NO_DIAGNOSTICS if d is None else d
    return enc.encode(stamp_ns, mode, float(d["thrust"]), float(d["thrust_rate"]), float(d["thrust_accel"]),
                      *d["e1"], *d["e2"], *d["e3"], *d["e4"], float(d["e_yaw"]), float(d["e_yaw_rate"]),
                      *d["xi2"], *d["xi3"], *d["xi4"], float(d["xi2_yaw"]), *d["transition_moment"],
                      bool(d["saturated"]), False, 1, b"\0", rejected)


def state_values(d: dict):
    return d["position"] + d["velocity"] + d["euler"] + d["angular_velocity"]

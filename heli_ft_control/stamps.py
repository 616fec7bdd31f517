"""Lockstep time: step k <-> stamp t_k = k * T_c, in integer nanoseconds (docs/GRAPH.md).

The one place that converts between step indices, stamps and raw CDR headers. Base layer:
imports nothing of the project and no ROS.
"""
from __future__ import annotations

import struct

NS_PER_S = 1_000_000_000


def period_ns(period_s: float) -> int:
    """A period in seconds as integer nanoseconds."""
    return int(round(period_s * NS_PER_S))


def step_of_ns(ns: int, dt_ns: int) -> int:
    """Lockstep index of a stamp in nanoseconds."""
    return int(round(ns / dt_ns))


def step_ns(k: int, dt_ns: int) -> int:
    """Stamp of step k in nanoseconds."""
    return k * dt_ns


def split_ns(ns: int) -> tuple[int, int]:
    """(sec, nanosec) of a stamp in nanoseconds, as builtin_interfaces/Time holds it."""
    return divmod(ns, NS_PER_S)


def header_stamp_ns(data: bytes) -> int:
    """Stamp of a CDR message whose first field is a Header or a builtin_interfaces/Time."""
    little = data[1] == 1
    sec, nsec = struct.unpack_from("<iI" if little else ">iI", data, 4)
    return sec * NS_PER_S + nsec


def step_of_cdr(data: bytes, dt_ns: int) -> int:
    """Lockstep index of a raw CDR message stamped with a Header."""
    return step_of_ns(header_stamp_ns(data), dt_ns)

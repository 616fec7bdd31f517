"""A small CDR decoder for flat messages (a Header, primitives, fixed-size primitive arrays).

The bags' own ros2msg schema defines the layout, so nothing is assumed about the message
version; types the decoder does not cover (dynamic arrays, other nested types) get
``None`` from :func:`plan_for` and are left to rosbags' generic deserializer. About ten
times faster than the generic path for the recorder's topics.
"""
from __future__ import annotations

import re
import struct

_PRIM = {"float64": ("d", 8), "float32": ("f", 4), "int64": ("q", 8), "uint64": ("Q", 8), "int32": ("i", 4),
         "uint32": ("I", 4), "int16": ("h", 2), "uint16": ("H", 2), "int8": ("b", 1), "uint8": ("B", 1),
         "byte": ("B", 1), "char": ("B", 1), "bool": ("?", 1), "boolean": ("?", 1)}


def plan_for(msgdef: str):
    """[(name, kind, fmt, size, count)] for the top-level type of a ros2msg schema, or None."""
    main = msgdef.split("\n" + "=" * 80 + "\n", 1)[0]
    plan = []
    for line in main.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        if len(parts) < 2 or "=" in line:
            continue                                   # constants take no space
        ftype, name = parts[0], parts[1]
        if ftype in ("std_msgs/Header", "Header", "builtin_interfaces/Time"):
            plan.append((name, "time", "i I", 4, 1))
            if ftype != "builtin_interfaces/Time":
                plan.append((name + ".frame_id", "string", "", 4, 1))
            continue
        m = re.fullmatch(r"([a-z0-9]+)(\[(\d+)\])?", ftype)
        if not m:
            return None
        base, _, count = m.groups()
        if base == "string" and count is None:
            plan.append((name, "string", "", 4, 1))
            continue
        if base not in _PRIM:
            return None
        fmt, size = _PRIM[base]
        plan.append((name, "array" if count else "prim", fmt, size, int(count) if count else 1))
    return plan


def decode(plan, data: bytes) -> dict:
    little = data[1] == 1
    e = "<" if little else ">"
    pos = 4
    out = {}
    for name, kind, fmt, size, count in plan:
        if kind == "time":
            pos += (-(pos - 4)) % 4
            sec, nsec = struct.unpack_from(e + "iI", data, pos)
            pos += 8
            out[name] = sec * 1_000_000_000 + nsec
        elif kind == "string":
            pos += (-(pos - 4)) % 4
            (n,) = struct.unpack_from(e + "I", data, pos)
            pos += 4
            out[name] = data[pos:pos + max(0, n - 1)].decode("utf-8", "replace")
            pos += n
        else:
            pos += (-(pos - 4)) % size
            vals = struct.unpack_from(e + fmt * count, data, pos)
            pos += size * count
            out[name] = vals if kind == "array" else vals[0]
    return out


class Decoder:
    """decode() for one plan, with the fixed tail after the Header compiled into one struct per alignment."""

    def __init__(self, plan) -> None:
        self.plan = plan
        self.fast = (len(plan) >= 2 and plan[0][1] == "time" and plan[1][1] == "string"
                     and all(k in ("prim", "array") for _, k, _, _, _ in plan[2:]))
        self._tails: dict[tuple[bool, int], tuple[struct.Struct, list]] = {}

    def _tail(self, little: bool, phase: int):
        key = (little, phase)
        if key not in self._tails:
            fmt = ["<" if little else ">"]
            pos = phase
            layout = []
            i = 0
            for name, kind, f, size, count in self.plan[2:]:
                pad = (-pos) % size
                if pad:
                    fmt.append(f"{pad}x")
                fmt.append(f"{count}{f}")
                pos += pad + size * count
                layout.append((name, i, count, kind == "array"))
                i += count
            self._tails[key] = (struct.Struct("".join(fmt)), layout)
        return self._tails[key]

    def __call__(self, data: bytes) -> dict:
        if not self.fast:
            return decode(self.plan, data)
        little = data[1] == 1
        sec, nsec, n = struct.unpack_from("<iII" if little else ">iII", data, 4)
        pos = 16 + n
        st, layout = self._tail(little, (pos - 4) % 8)
        vals = st.unpack_from(data, pos)
        out = {self.plan[0][0]: sec * 1_000_000_000 + nsec,
               self.plan[1][0]: data[16:16 + max(0, n - 1)].decode("utf-8", "replace")}
        for name, i, count, is_array in layout:
            out[name] = vals[i:i + count] if is_array else vals[i]
        return out

"""Full ROS 2 message definitions (ros2msg schema text) and type hashes from installed packages.

A ``ros2msg`` schema is the type's .msg text followed, for every nested type, by a line of
80 '=' , ``MSG: pkg/Type`` and that type's text (the layout rosbag2 writes).
"""
from __future__ import annotations

import json
import re
from functools import lru_cache
from pathlib import Path

PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
              "int64", "uint64", "string", "wstring"}
SEP = "=" * 80


def _share(pkg: str) -> Path:
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory(pkg))


def _split(ros_type: str) -> tuple[str, str]:
    parts = ros_type.split("/")
    if len(parts) == 3:
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise ValueError(f"not a ROS message type: {ros_type!r}")


@lru_cache(maxsize=None)
def msg_text(ros_type: str) -> str:
    pkg, name = _split(ros_type)
    return (_share(pkg) / "msg" / f"{name}.msg").read_text()


def _nested(ros_type: str) -> list[str]:
    pkg, _ = _split(ros_type)
    out = []
    for line in msg_text(ros_type).splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        ftype = line.split()[0]
        base = re.sub(r"\[.*\]$", "", ftype)
        base = re.sub(r"<=\d+$", "", base)
        if base in PRIMITIVES:
            continue
        if "/" not in base:
            base = "std_msgs/Header" if base == "Header" else f"{pkg}/{base}"
        out.append(base)
    return out


@lru_cache(maxsize=None)
def full_msgdef(ros_type: str) -> str:
    """The ros2msg schema text of ``ros_type`` (pkg/msg/Type) with all dependencies."""
    seen: list[str] = []
    stack = list(_nested(ros_type))
    while stack:
        t = stack.pop(0)
        key = "/".join(_split(t))
        if key in seen:
            continue
        seen.append(key)
        stack.extend(_nested(t))
    text = msg_text(ros_type)
    for dep in seen:
        text += f"\n{SEP}\nMSG: {dep}\n{msg_text(dep)}"
    return text


@lru_cache(maxsize=None)
def type_hash(ros_type: str) -> str:
    """RIHS01 type hash from the rosidl-generated JSON description (empty if unavailable)."""
    pkg, name = _split(ros_type)
    try:
        doc = json.loads((_share(pkg) / "msg" / f"{name}.json").read_text())
    except (OSError, ValueError):
        return ""
    full = f"{pkg}/msg/{name}"
    for entry in doc.get("type_hashes", []):
        if entry.get("type_name") == full:
            return entry.get("hash_string", "")
    return ""

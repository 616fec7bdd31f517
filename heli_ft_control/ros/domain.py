"""DDS isolation: loopback-only discovery and a free ROS_DOMAIN_ID per running graph.

A domain id is "taken" while a process holds an exclusive lock on
``$TMPDIR/heli_ft_control-domain-<id>.lock`` *and* the TCP port that ROS 2's
``domain_coordinator`` uses for it (``domain_coordinator.impl.PORT_BASE + id``, bound on
loopback, never listened on). Both die with the process, so a crashed run never leaks an
id. Ids 1..101 are valid for Fast DDS on Linux; 0 is left to whatever else the machine runs.

Why not ``domain_coordinator.domain_id()`` alone (ros-jazzy-domain-coordinator 0.12.0,
in the venv): (1) it only sees other domain_coordinator users, not the lock files that
every running graph and test of this project holds; (2) it is a generator context
manager that catches ``OSError`` around its ``yield``, so an ``OSError`` raised inside
the ``with`` block (a missing file, a refused socket) comes out as ``RuntimeError:
generator didn't stop after throw()`` and the real error is lost (reproduced with 0.12.0);
(3) it always probes from id 1 and binds on every interface. Holding its port as well
keeps our graphs and ROS 2 tooling that uses it (launch_testing, ament_cmake_ros'
isolated tests) from picking the same id.
"""
from __future__ import annotations

import fcntl
import os
import socket
import tempfile
from typing import IO

try:
    from domain_coordinator.impl import PORT_BASE
except ImportError:  # not installed: the same constant (ros2/ament_cmake_ros, domain_coordinator/impl.py)
    PORT_BASE = 32768

DOMAIN_MIN = 1
DOMAIN_MAX = 101
LOCALHOST = "LOCALHOST"


class DomainLease:
    """An exclusive claim on one ROS_DOMAIN_ID, released by :meth:`release` or at exit."""

    def __init__(self, domain_id: int, handle: IO[str] | None, port: socket.socket | None = None) -> None:
        self.domain_id = domain_id
        self._handle = handle
        self._port = port

    def release(self) -> None:
        if self._port is not None:
            self._port.close()
            self._port = None
        if self._handle is not None:
            self._handle.close()
            self._handle = None

    def __enter__(self) -> "DomainLease":
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def _lock_path(domain_id: int) -> str:
    return os.path.join(tempfile.gettempdir(), f"heli_ft_control-domain-{domain_id}.lock")


def _claim_port(domain_id: int) -> socket.socket | None:
    """Bind domain_coordinator's port for ``domain_id`` on loopback; None if it is taken."""
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        s.bind(("127.0.0.1", PORT_BASE + domain_id))
    except OSError:
        s.close()
        return None
    return s


def lease_domain(start: int | None = None) -> DomainLease:
    """Claim the first free domain id, searching from ``start`` (default: pid-based spread)."""
    span = DOMAIN_MAX - DOMAIN_MIN + 1
    first = (os.getpid() % span) if start is None else (start - DOMAIN_MIN) % span
    for i in range(span):
        domain_id = DOMAIN_MIN + (first + i) % span
        handle = open(_lock_path(domain_id), "w", encoding="utf-8")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        port = _claim_port(domain_id)
        if port is None:
            handle.close()
            continue
        handle.write(str(os.getpid()))
        handle.flush()
        return DomainLease(domain_id, handle, port)
    raise RuntimeError(f"no free ROS_DOMAIN_ID in {DOMAIN_MIN}..{DOMAIN_MAX}")


def graph_environment(domain_id: int, base: dict[str, str] | None = None) -> dict[str, str]:
    """Environment for the processes of one graph: its own domain, discovery on loopback.

    A user's explicit ROS_AUTOMATIC_DISCOVERY_RANGE is kept; otherwise LOCALHOST. The
    project's Fast DDS discovery profile is added (:func:`dds_defaults`).
    """
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", LOCALHOST)
    dds_defaults(env)
    return env


PROFILE_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"


def dds_defaults(env) -> None:
    """Point Fast DDS at config/fastdds_profile.xml (longer initial announcements; docs/GRAPH.md,
    "Discovery at start-up") unless the user set their own profile file or another RMW.
    ``env`` is a dict or ``os.environ`` (then call it before the process's first participant)."""
    if PROFILE_VARIABLE in env or env.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") != "rmw_fastrtps_cpp":
        return
    from heli_ft_control.param_files import default_config_path
    profile = default_config_path("fastdds_profile.xml")
    if profile.is_file():
        env[PROFILE_VARIABLE] = str(profile)

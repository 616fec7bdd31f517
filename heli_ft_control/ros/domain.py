"""DDS isolation: loopback-only discovery and a free ROS_DOMAIN_ID per running graph.

A domain id is "taken" while a process holds an exclusive lock on
``$TMPDIR/heli_ft_control-domain-<id>.lock``; the lock dies with the process, so a
crashed run never leaks an id. Ids 1..101 are valid for Fast DDS on Linux; 0 is left
to whatever else the machine runs.
"""
from __future__ import annotations

import fcntl
import os
import tempfile
from typing import IO

DOMAIN_MIN = 1
DOMAIN_MAX = 101
LOCALHOST = "LOCALHOST"


class DomainLease:
    """An exclusive claim on one ROS_DOMAIN_ID, released by :meth:`release` or at exit."""

    def __init__(self, domain_id: int, handle: IO[str] | None) -> None:
        self.domain_id = domain_id
        self._handle = handle

    def release(self) -> None:
        if self._handle is not None:
            self._handle.close()
            self._handle = None

    def __enter__(self) -> "DomainLease":
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def _lock_path(domain_id: int) -> str:
    return os.path.join(tempfile.gettempdir(), f"heli_ft_control-domain-{domain_id}.lock")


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
        handle.write(str(os.getpid()))
        handle.flush()
        return DomainLease(domain_id, handle)
    raise RuntimeError(f"no free ROS_DOMAIN_ID in {DOMAIN_MIN}..{DOMAIN_MAX}")


def graph_environment(domain_id: int, base: dict[str, str] | None = None) -> dict[str, str]:
    """Environment for the processes of one graph: its own domain, discovery on loopback.

    A user's explicit ROS_AUTOMATIC_DISCOVERY_RANGE is kept; otherwise LOCALHOST.
    """
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", LOCALHOST)
    return env

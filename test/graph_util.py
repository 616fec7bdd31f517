"""Helpers for the graph tests: run sil / nodes as real processes on the test's domain."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from ament_index_python.packages import get_package_prefix

LIB = Path(get_package_prefix("heli_ft_control")) / "lib" / "heli_ft_control"


def exe(name: str) -> str:
    return str(LIB / name)


def run_sil(args: list[str], env: dict, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([exe("sil"), "--progress", "never", *args], env=env, capture_output=True, text=True,
                          timeout=timeout)


def start_sil(args: list[str], env: dict) -> subprocess.Popen:
    return subprocess.Popen([exe("sil"), "--progress", "never", *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def batch_of(out: Path) -> Path:
    return (out / "latest").resolve()


def node_pids(name: str, domain: str) -> list[int]:
    """PIDs of the running node executable ``name`` on ROS domain ``domain``."""
    pids = []
    target = exe(name)
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            cmd = (d / "cmdline").read_bytes().split(b"\0")
            env = (d / "environ").read_bytes().split(b"\0")
        except OSError:
            continue
        if any(c.decode(errors="replace") == target for c in cmd[:2]) and f"ROS_DOMAIN_ID={domain}".encode() in env:
            pids.append(int(d.name))
    return pids


def python() -> str:
    return sys.executable


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


SHORT = """/**:
  ros__parameters:
    seed: {seed}
    duration: {duration}
    control_period: 0.005
plant:
  ros__parameters:
    servo_lag: {lag}
"""


def short_config(tmp: Path, seed: int = 0, duration: float = 2.0, lag: float = 0.01, extra: str = "") -> Path:
    return write(tmp / f"short-{seed}-{duration}-{lag}.yaml", SHORT.format(seed=seed, duration=duration, lag=lag) + extra)


os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

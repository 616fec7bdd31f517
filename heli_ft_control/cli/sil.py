"""``sil``: start the whole graph for one controller (or all three, one after the other).

sil [--controller ft_do|ft|bs|all] [--seed N] [--config FILE] [--duration S] [--out DIR]
    [--realtime] [--timeout S] [--progress auto|always|never]

Each graph runs on its own free ROS_DOMAIN_ID (unless ROS_DOMAIN_ID is set) with
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (unless set). Runs land in
``<out>/<batch>/<mode>/`` (rosbag2 MCAP), node logs in ``<out>/<batch>/logs/``, the
comparison table in ``<out>/<batch>/table.{md,csv,json}``; ``<out>/latest`` points at the
batch. Exit status: 0 all runs finished, 1 a run diverged or failed (the message names the
node and the reason), 2 bad arguments or parameters (nothing started), 130 interrupted.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

from heli_ft_control.bag.read import read_run
from heli_ft_control.config import COMMON, default_config_path, load_run_config, read_param_file, write_param_file
from heli_ft_control.control.controllers import MODES
from heli_ft_control.ros.domain import graph_environment, lease_domain
from heli_ft_control.ros.graph import RunOutcome, run_graph
from heli_ft_control.errors import BagError, ConfigError
from heli_ft_control.analysis.report import comparison, console_table, write_tables


def git_commit() -> str:
    """The package's git commit (recorded in the bag), or '' outside a checkout."""
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5,
                             cwd=Path(__file__).resolve().parent)
        return out.stdout.strip() if out.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError):
        return ""


class Progress:
    """One-line progress bar on stderr (simulated time and real-time factor)."""

    def __init__(self, when: str, label: str, duration: float) -> None:
        self.enabled = when == "always" or (when == "auto" and sys.stderr.isatty())
        self.label = label
        self.duration = duration
        self.last = 0.0

    def update(self, sim: float, wall: float) -> None:
        if not self.enabled or time.monotonic() - self.last < 0.2:
            return
        self.last = time.monotonic()
        frac = min(1.0, sim / self.duration) if self.duration else 1.0
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        rtf = sim / wall if wall > 0 else 0.0
        sys.stderr.write(f"\r{self.label:<6} [{bar}] {sim:6.2f}/{self.duration:g} s sim  {rtf:5.2f}x real time ")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


def run_params(mode: str, args, cfg_path: Path, batch: Path, logs: Path) -> Path:
    """Write the run's merged parameter file (rcl lets a params file win over -p)."""
    logs.mkdir(parents=True, exist_ok=True)
    overrides = {
        COMMON: {"use_sim_time": True},
        "plant": {"use_sim_time": False},
        "controller": {"mode": mode},
        "recorder": {"output_dir": str(batch), "run_id": mode, "controller_mode": mode,
                     "git_commit": git_commit() or "unknown"},
    }
    if args.seed is not None:
        overrides[COMMON]["seed"] = int(args.seed)
    if args.duration is not None:
        overrides[COMMON]["duration"] = float(args.duration)
    if args.realtime:
        overrides[COMMON]["realtime"] = True
    if args.timeout:
        overrides["plant"]["command_timeout"] = float(args.timeout)
    run_params = logs / "params.yaml"
    overrides["recorder"]["config_file"] = str(run_params)
    write_param_file(read_param_file(cfg_path), overrides, run_params)
    return run_params


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="sil", description="Run the heli_ft_control ROS 2 graph (plant, reference, "
                                 "observer, controller, recorder) and compare the controllers from the bags.")
    ap.add_argument("--controller", default="ft_do", choices=list(MODES) + ["all"])
    ap.add_argument("--seed", type=int, default=None, help="run seed (default: the config's)")
    ap.add_argument("--config", default=None, help="ROS 2 parameter YAML (default: config/scenario.yaml)")
    ap.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the config's)")
    ap.add_argument("--out", default="bags", help="output folder (default: bags)")
    ap.add_argument("--realtime", action="store_true", help="pace the plant by the wall clock")
    ap.add_argument("--timeout", type=float, default=None, help="wall seconds the plant waits for a command")
    ap.add_argument("--progress", choices=["auto", "always", "never"], default="auto",
                    help="progress bar on stderr (auto: when stderr is a terminal)")
    return ap


def main(argv: list[str] | None = None) -> int:
    from heli_ft_control.ros.shutdown import finish
    return finish(_main(argv))      # after DDS was used: exit now, skipping finalization (ros/shutdown.py)


def _main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    cfg_path = Path(args.config).resolve() if args.config else default_config_path()
    try:
        cfg = load_run_config(cfg_path)
        if args.seed is not None and not (0 <= args.seed < 2**31):
            raise ConfigError(f"--seed must be in [0, 2^31), got {args.seed}")
        if args.duration is not None:
            n = args.duration / cfg.control_period
            if not args.duration > 0 or abs(n - round(n)) > 1e-6:
                raise ConfigError(f"--duration {args.duration} must be a positive multiple of the control period "
                                  f"{cfg.control_period} s")
        if args.timeout is not None and not args.timeout > 0:
            raise ConfigError(f"--timeout must be > 0, got {args.timeout}")
    except ConfigError as exc:
        print(f"sil: error: {exc}", file=sys.stderr)
        return 2
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    modes = list(MODES) if args.controller == "all" else [args.controller]
    seed = args.seed if args.seed is not None else cfg.seed
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    out_root = Path(args.out).resolve()
    batch = out_root / f"sil-{stamp}-seed{seed}"
    n = 1
    while batch.exists():
        n += 1
        batch = out_root / f"sil-{stamp}-seed{seed}-{n}"
    batch.mkdir(parents=True)
    latest = out_root / "latest"
    try:
        if latest.is_symlink() or latest.exists():
            latest.unlink()
        latest.symlink_to(batch.name)
    except OSError:
        pass

    interrupted: list[bool] = []
    previous = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, lambda *_: interrupted.append(True))
    signal.signal(signal.SIGTERM, lambda *_: interrupted.append(True))
    outcomes: list[RunOutcome] = []
    try:
        for mode in modes:
            user_domain = os.environ.get("ROS_DOMAIN_ID")
            lease = None if user_domain else lease_domain()
            domain = int(user_domain) if user_domain else lease.domain_id
            try:
                env = graph_environment(domain)
                print(f"sil: {mode}: seed {seed}, ROS_DOMAIN_ID {domain}, "
                      f"discovery {env['ROS_AUTOMATIC_DISCOVERY_RANGE']}, bag {batch / mode}", flush=True)
                logs = batch / "logs" / mode
                params = run_params(mode, args, cfg_path, batch, logs)
                progress = Progress(args.progress, mode, load_run_config(params).duration)
                try:
                    oc = run_graph(mode, params, batch / mode, logs, env, domain, interrupted, progress.update)
                finally:
                    progress.close()
            finally:
                if lease is not None:
                    lease.release()
            outcomes.append(oc)
            rtf = f", {oc.sim / oc.wall:.2f}x real time" if oc.wall > 0 and oc.sim > 0 else ""
            print(f"sil: {mode}: {oc.message} ({oc.sim:.2f} s simulated in {oc.wall:.2f} s wall{rtf})", flush=True)
            for e in oc.node_errors:
                print(f"sil: {mode}: {e}", flush=True)
            if interrupted:
                break
    finally:
        signal.signal(signal.SIGINT, previous)

    runs, bag_errors = [], []
    for oc in outcomes:
        try:
            runs.append(read_run(oc.folder))
        except BagError as exc:
            bag_errors.append(f"{oc.mode}: {exc}")
    for e in bag_errors:
        print(f"sil: bag check failed: {e}", file=sys.stderr)
    if runs:
        comp = comparison(runs)
        files = write_tables(comp, batch)
        print()
        print(f"Comparison from the bags (seed {seed}; the helicopter parameters are the project's representative "
              "values, not the paper's lost Table 1):")
        print(console_table(comp))
        print(f"\ntables: {', '.join(str(f) for f in files)}")
    if interrupted:
        print("sil: interrupted; the bags written so far are closed and readable", file=sys.stderr)
        return 130
    failed = [oc for oc in outcomes if oc.status != "finished" or oc.node_errors]
    if failed or bag_errors:
        for oc in failed:
            print(f"sil: FAILED {oc.mode}: {oc.message}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

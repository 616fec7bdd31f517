"""``simulate``: the in-process closed loop (no ROS) and the paper's comparison table.

simulate --controller {ft_do,ft,bs,all,pkg.module:Class} [--seed N | --seeds A:B] [--jobs K]
         [--config FILE] [--duration S] [--json OUT] [--progress auto|always|never]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

from heli_ft_control.config import COMMON, SCHEMA_BY_NAME, RunConfig, check_value, load_run_config
from heli_ft_control.control.plugins import CONTROLLERS as REGISTERED
from heli_ft_control.control.plugins import check_controller
from heli_ft_control.errors import ConfigError
from heli_ft_control.metrics import (
    AXES,
    CONTROLLER_LABELS,
    CONTROLLERS,
    METRIC_LABELS,
    METRICS,
    PAPER_TABLE2,
    format_table,
    ordering_holds,
)
from heli_ft_control.sim import campaign, plan


def parse_seeds(text: str) -> range:
    """'A:B' -> A..B-1 (Python-style half-open range), 0 <= A < B <= 2^31."""
    try:
        a, b = text.split(":")
        seeds = range(int(a), int(b))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--seeds expects A:B with integers 0 <= A < B, got {text!r}") from None
    if seeds.start < 0 or seeds.stop > 2**31:
        raise argparse.ArgumentTypeError(f"--seeds {text!r}: seeds must be in [0, 2^31)")
    if not seeds:
        raise argparse.ArgumentTypeError(f"--seeds {text!r} is empty (expects A:B with A < B)")
    return seeds


def build_parser(prog: str = "simulate") -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=prog, description="Run the closed loop in process (no ROS) and print the "
                                 "paper's Table 2 layout with our numbers beside the paper's.")
    ap.add_argument("--controller", default=None, metavar="{" + ",".join(list(REGISTERED) + ["all"]) + ",pkg.module:Class}",
                    help="a registered law, all three, or a controller plugin class (default: the parameter file's "
                         "controller.plugin if set, else all)")
    ap.add_argument("--seed", type=int, default=None, help="run seed (default: the config's)")
    ap.add_argument("--seeds", type=parse_seeds, default=None, metavar="A:B", help="Monte Carlo over seeds A..B-1")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes for --seeds (default 1; at most the "
                    "cores unless --force)")
    ap.add_argument("--config", default=None, help="ROS 2 parameter YAML (default: config/scenario.yaml)")
    ap.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the config's)")
    ap.add_argument("--json", default=None, metavar="OUT", help="write all results as JSON")
    ap.add_argument("--progress", choices=("auto", "always", "never"), default="auto",
                    help="progress bar on stderr for --seeds (auto: when stderr is a terminal)")
    ap.add_argument("--force", action="store_true",
                    help=f"run a plan above the limits ({plan.MAX_RUNS} runs or {plan.MAX_HOURS:g} h of estimated wall "
                         "time) and keep a --jobs above the cores")
    return ap


def configure(args: argparse.Namespace) -> RunConfig:
    cfg = load_run_config(args.config)
    if args.seed is not None:
        if not 0 <= args.seed < 2**31:
            raise ConfigError(f"--seed must be in [0, 2^31), got {args.seed}")
        cfg = cfg.with_seed(args.seed)
    if args.duration is not None:
        check_value(SCHEMA_BY_NAME[COMMON]["duration"], args.duration, "--duration: ")
        n = args.duration / cfg.control_period
        if abs(n - round(n)) > 1e-6:
            raise ConfigError(f"--duration {args.duration} must be a positive multiple of the control period "
                              f"{cfg.control_period} s")
        cfg = replace(cfg, duration=float(args.duration))
    return cfg


class Summary:
    """Per controller, over the runs as they come (memory does not grow with their number):
    mean/std of each metric and axis over runs that finished, divergences and failures; with
    all three built-in laws, the paper's ordering over seeds where all three finished."""

    def __init__(self, modes: list[str]) -> None:
        self.modes = modes
        self.n = {m: 0 for m in modes}
        self.ok = {m: 0 for m in modes}
        self.mean = {m: {ax: {met: 0.0 for met in METRICS} for ax in AXES} for m in modes}
        self.m2 = {m: {ax: {met: 0.0 for met in METRICS} for ax in AXES} for m in modes}
        self.div = {m: [0, []] for m in modes}          # count, first seeds
        self.fail = {m: [0, []] for m in modes}
        self.ordering = all(m in modes for m in CONTROLLERS)
        self.compared = 0
        self.per_axis = {ax: 0 for ax in AXES}
        self.all_axes = 0
        self._seed = None
        self._of_seed: dict[str, dict] = {}

    def add(self, r: dict) -> None:
        m = r["controller"]
        self.n[m] += 1
        if r["diverged"] is not None or r.get("failed"):
            d = self.div[m] if r["diverged"] is not None else self.fail[m]
            d[0] += 1
            if len(d[1]) < 10:
                d[1].append(r["seed"])
        else:
            self.ok[m] += 1
            k = self.ok[m]
            for ax in AXES:
                for met in METRICS:
                    x = r["metrics"][ax][met]
                    delta = x - self.mean[m][ax][met]
                    self.mean[m][ax][met] += delta / k
                    self.m2[m][ax][met] += delta * (x - self.mean[m][ax][met])
        if self.ordering:
            if r["seed"] != self._seed:
                self._flush()
                self._seed = r["seed"]
            self._of_seed[m] = r

    def _flush(self) -> None:
        v = self._of_seed
        self._of_seed = {}
        if all(c in v and v[c]["diverged"] is None and not v[c].get("failed") for c in CONTROLLERS):
            holds = ordering_holds({c: v[c]["metrics"] for c in CONTROLLERS})
            self.compared += 1
            for ax in AXES:
                self.per_axis[ax] += holds[ax]
            self.all_axes += all(holds.values())

    def result(self) -> dict:
        self._flush()
        out: dict = {"controllers": {}, "ordering": {}}
        for m in self.modes:
            k = self.ok[m]
            stats = {ax: {met: {"mean": self.mean[m][ax][met] if k else float("nan"),
                                "std": math.sqrt(self.m2[m][ax][met] / (k - 1)) if k > 1 else 0.0}
                          for met in METRICS} for ax in AXES}
            out["controllers"][m] = {"runs": self.n[m], "diverged": self.div[m][0], "failed": self.fail[m][0],
                                     "stats": stats, "diverged_seeds": self.div[m][1], "failed_seeds": self.fail[m][1]}
        if self.ordering:
            out["ordering"] = {"seeds_compared": self.compared, "per_axis": self.per_axis, "all_axes": self.all_axes,
                               "metric": "mean_abs"}
        return out


def summarize(results: list[dict], modes: list[str]) -> dict:
    """Summary of a list of results (Summary, all at once)."""
    s = Summary(modes)
    for r in results:
        s.add(r)
    return s.result()


def format_summary(summary: dict, modes: list[str], labels: dict[str, str] | None = None) -> str:
    labels = {**CONTROLLER_LABELS, **(labels or {})}
    lines = []
    for met in METRICS:
        lines.append(f"{METRIC_LABELS[met]:<16}" + "".join(f"{ax.upper():>22}" for ax in AXES)
                     + ("   | paper" if met == "mean_abs" else ""))
        for mode in modes:
            st = summary["controllers"][mode]["stats"]
            row = f"  {labels.get(mode, mode)[:14]:<14}" + "".join(
                f"{st[ax][met]['mean']:>12.4f} ± {st[ax][met]['std']:<7.4f}" for ax in AXES)
            if met == "mean_abs" and mode in PAPER_TABLE2:
                row += "   | " + " ".join(f"{PAPER_TABLE2[mode][ax]:.4f}" for ax in AXES)
            lines.append(row)
    lines.append("")
    for mode in modes:
        c = summary["controllers"][mode]
        extra = f" (seeds {c['diverged_seeds']}{'...' if c['diverged'] > 10 else ''})" if c["diverged"] else ""
        line = f"  {labels.get(mode, mode):<6} diverged in {c['diverged']} of {c['runs']} runs{extra}"
        if c.get("failed"):
            line += (f"; FAILED in {c['failed']} (seeds {c['failed_seeds']}{'...' if c['failed'] > 10 else ''}: "
                     "the controller raised or returned no valid command)")
        lines.append(line)
    o = summary.get("ordering")
    if o:
        n = o["seeds_compared"]
        lines.append(f"  paper ordering FT+DO < FT < BS (mean |e|) over {n} seeds where no controller diverged: "
                     + ", ".join(f"{ax.upper()} {o['per_axis'][ax]}/{n}" for ax in AXES)
                     + f", all three axes {o['all_axes']}/{n}")
    return "\n".join(lines)


LIMIT_KEYS = ("command_clipped_steps", "actuator_saturated_steps", "actuator_rate_limited_steps")


class Limits:
    """Per controller, over its runs as they come: the steps each limit was hit, and in how many runs."""

    def __init__(self, modes: list[str]) -> None:
        self.modes = modes
        self.tot = {m: dict.fromkeys(LIMIT_KEYS, 0) for m in modes}
        self.hit = dict.fromkeys(modes, 0)
        self.runs = dict.fromkeys(modes, 0)

    def add(self, r: dict) -> None:
        m, x = r["controller"], r.get("limits") or {}
        self.runs[m] += 1
        self.hit[m] += any(x.values())
        for k in LIMIT_KEYS:
            self.tot[m][k] += int(x.get(k, 0))


def format_limits(limits: Limits, labels: dict[str, str] | None = None) -> str:
    """Per controller, over its runs: the steps each limit was hit (never a silent clip)."""
    labels = {**CONTROLLER_LABELS, **(labels or {})}
    lines = []
    for mode in limits.modes:
        tot = limits.tot[mode]
        lines.append(f"limits hit by {labels.get(mode, mode)} [steps, summed over runs]: law's command clip "
                     f"{tot['command_clipped_steps']}, servo position limit {tot['actuator_saturated_steps']}, servo rate "
                     f"limit {tot['actuator_rate_limited_steps']} (in {limits.hit[mode]} of {limits.runs[mode]} runs)")
    return "\n".join(lines)


def format_plugin_row(mode: str, label: str, metrics: dict, note: str | None) -> str:
    """One line of a plugin controller's metrics (the table above lists the built-in laws)."""
    cells = "; ".join(f"{METRIC_LABELS[m]} " + " ".join(f"{metrics[ax][m]:.4f}" for ax in AXES) for m in METRICS)
    return f"{label} [{mode}] (X Y Z): {cells}" + (f"   {note}" if note else "")


def ending(r: dict) -> str | None:
    """The note of a run that did not finish: DIVERGED (a guard fired) or FAILED (the controller)."""
    if r["diverged"]:
        return f"DIVERGED at t = {r['diverged']['time']:.3f} s ({r['diverged']['reason']})"
    if r.get("failed"):
        return f"FAILED at t = {r['sim_time']:.3f} s: {r['failed']}"
    return None


class JsonOut:
    """``--json OUT``, opened before the first run (so a bad path fails before any work) and
    written as the runs come (OUT.tmp, renamed to OUT at the end)."""

    def __init__(self, path: str, cfg: RunConfig, seeds, modes: list[str]) -> None:
        self.path = Path(path)
        if self.path.is_dir():
            raise ConfigError(f"--json {path}: is a directory")
        self.tmp = self.path.with_name(self.path.name + ".tmp")
        try:
            self.f = open(self.tmp, "w", encoding="utf-8")
        except OSError as exc:
            raise ConfigError(f"--json {path}: cannot be written: {exc.strerror or exc}") from None
        self.f.write('{"config": ' + json.dumps(cfg.source) + ', "seeds": [')
        for i, s in enumerate(seeds):
            self.f.write((", " if i else "") + str(int(s)))
        self.f.write('], "controllers": ' + json.dumps(modes) + ', "runs": [')
        self.first = True

    def add(self, r: dict) -> None:
        self.f.write(("" if self.first else ",") + "\n " + json.dumps(r))
        self.first = False

    def close(self, summary: dict | None) -> None:
        self.f.write('\n], "summary": ' + json.dumps(summary, indent=1) + "}\n")
        self.f.close()
        os.replace(self.tmp, self.path)

    def abandon(self) -> None:
        self.f.close()
        self.tmp.unlink(missing_ok=True)


def plan_modes(args, cfg: RunConfig) -> list[str]:
    """The controllers of the run: --controller, else the parameter file's controller.plugin,
    else all three built-in laws."""
    if args.controller is not None:
        return list(CONTROLLERS) if args.controller == "all" else [args.controller]
    if cfg.controller.mode not in REGISTERED:
        return [cfg.controller.mode]       # controller.plugin of the file
    return list(CONTROLLERS)


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        cfg, modes, labels, seeds, jobs, size = plan_campaign(args)
        out = JsonOut(args.json, cfg, seeds, modes) if args.json else None
    except ConfigError as exc:
        print(f"simulate: error: {exc}", file=sys.stderr)
        return 2
    if len(seeds) > 1:
        print(size, file=sys.stderr, flush=True)
    # ft_do, ft, bs keep their table labels; a plugin is shown by its name
    labels = {m: CONTROLLER_LABELS.get(m, lab) for m, lab in labels.items()}
    t0 = time.perf_counter()
    progress = {"auto": None, "always": True, "never": False}[args.progress]
    acc = Summary(modes)
    limits = Limits(modes)
    single = [] if len(seeds) == 1 else None
    n_runs = n_bad = 0
    sim = 0.0
    try:
        for r in campaign.iterate(cfg, seeds, modes, jobs, progress=progress, total=len(seeds) * len(modes)):
            r = r.as_dict()
            acc.add(r)
            limits.add(r)
            n_runs += 1
            n_bad += r["diverged"] is not None or bool(r["failed"])
            sim += r["sim_time"]
            if out is not None:
                out.add(r)
            if single is not None:
                single.append(r)
    except ConfigError as exc:
        if out is not None:
            out.abandon()
        print(f"simulate: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        if out is not None:
            out.abandon()
        print(f"\nsimulate: interrupted after {n_runs} run(s); nothing written", file=sys.stderr)
        return 130
    wall = time.perf_counter() - t0
    print_config(cfg)
    summary = None
    if single is not None:
        print_single(single, seeds[0], modes, labels)
    else:
        summary = acc.result()
        print(f"seeds {seeds[0]}..{seeds[-1]} ({len(seeds)} seeds), mean ± std over runs that did not diverge")
        print(format_summary(summary, modes, labels))
    print(format_limits(limits, labels))
    print(f"{n_runs} run(s), {sim:.0f} simulated s in {wall:.2f} s wall ({sim / wall:.1f}x real time overall)")
    if out is not None:
        out.close(summary)
    return 1 if n_bad else 0


def plan_campaign(args):
    """The config, the controllers and their labels, the seeds, the worker count and the plan's
    size line; ConfigError naming a bad argument or plugin."""
    cfg = configure(args)
    modes = plan_modes(args, cfg)
    labels = {}
    for mode in modes:
        try:
            labels[mode] = check_controller(mode)
        except ConfigError as exc:
            where = "--controller" if args.controller else f"{cfg.source}: parameter 'controller.plugin'"
            raise ConfigError(f"{where}: {exc}") from None
    seeds = args.seeds if args.seeds is not None else range(cfg.seed, cfg.seed + 1)
    jobs, note = plan.cap_jobs(args.jobs, args.force)
    if note:
        print(f"simulate: {note}", file=sys.stderr)
    size = plan.size_plan({m: len(seeds) for m in modes}, cfg.duration, min(jobs, len(seeds) * len(modes)),
                          args.force, "simulate")
    return cfg, modes, labels, seeds, jobs, size


def print_config(cfg: RunConfig) -> None:
    print(f"config {cfg.source}; duration {cfg.duration:g} s; control period {cfg.control_period * 1e3:g} ms; "
          f"plant RK4 {cfg.plant.integration_step * 1e3:g} ms; servo lag {cfg.plant.servo_lag:g} s")
    airframe = cfg.airframe or "representative"
    if airframe == "representative":
        print("NOTE: the helicopter parameters are the project's representative values (unsourced), "
              "not the paper's lost Table 1.")
    else:
        print(f"airframe {airframe} (its sources: docs/MODEL.md, \"Airframes\")")


def print_single(single: list[dict], seed: int, modes: list[str], labels: dict[str, str]) -> None:
    """The results of one seed: the paper's table for the built-in laws, a row per plugin, the ordering."""
    per = {r["controller"]: r["metrics"] for r in single}
    notes = {r["controller"]: ending(r) for r in single if ending(r)}
    print(f"seed {seed}")
    builtin = [m for m in modes if m in CONTROLLERS]
    if builtin:
        print(format_table({m: per[m] for m in builtin}, {m: notes[m] for m in builtin if m in notes}))
    for mode in (m for m in modes if m not in CONTROLLERS):
        print(format_plugin_row(mode, labels[mode], per[mode], notes.get(mode)))
    if not all(m in modes for m in CONTROLLERS):
        return
    if any(m in notes for m in CONTROLLERS):
        print("paper ordering FT+DO < FT < BS (mean |e|): not compared, "
              + ", ".join(f"{CONTROLLER_LABELS[m]} {notes[m].split(' ')[0].lower()}" for m in CONTROLLERS
                          if m in notes)
              + " (the runs cover different time spans)")
    else:
        holds = ordering_holds(per)
        print("paper ordering FT+DO < FT < BS (mean |e|): "
              + ", ".join(f"{ax.upper()} {'holds' if holds[ax] else 'fails'}" for ax in AXES))


if __name__ == "__main__":
    sys.exit(main())
